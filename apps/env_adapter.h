// The bridge between envs/ and rl/: an rl::BatchEnv over any registered env (envs::AnyBatch), and
// the learner's view of an env's action description (rl never includes envs; apps wires them).
// Everything here reads the env registry (envs/registry.h); nothing names an env.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "envs/registry.h"
#include "nn/action_space.h"
#include "rl/trainer.h"

namespace hsac::apps {

// the registry row for --env NAME; throws UsageError naming the known envs
const envs::EnvInfo& env_info(const std::string& name);

// n training instances of the env seeded from (seed, env id), with its option values (empty: the
// env's defaults)
std::unique_ptr<rl::BatchEnv> env_create(const envs::EnvInfo& env, int n, std::uint64_t seed,
                                         std::span<const double> options = {});

// the learner's action space for the env's action description: the same components, parameters
// normalised to [−1, 1] (the env maps them to its own units), `flows` radial flows per head
nn::ActionSpace env_action_space(const envs::EnvInfo& env, int flows);

// one line per registered env: name, help and presets, for --help texts
std::string env_help_lines(const std::string& indent = "  ");

}  // namespace hsac::apps
