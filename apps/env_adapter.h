// The bridge between envs/ and rl/: an rl::BatchEnv over an envs::EnvBatch, plus the action space
// each environment presents to the learner (rl never includes envs; apps wires them).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "nn/action_space.h"
#include "rl/trainer.h"

namespace hsac::apps {

// the environments `hsac train --env` knows
bool env_known(const std::string& name);

// "platform", "goal", "pendulum": n instances seeded from (seed, env id); throws UsageError for an
// unknown name
std::unique_ptr<rl::BatchEnv> env_create(const std::string& name, int n, std::uint64_t seed);

// the learner's view of the env: observation size and action space (parameters normalised to
// [−1, 1]; the env maps them to its own units), with `flows` radial flows per parameter head
int env_obs_dim(const std::string& name);
nn::ActionSpace env_action_space(const std::string& name, int flows);

// the env's reward scale convention (Goal: MP-DQN learns from reward / 50)
double env_reward_scale(const std::string& name);

}  // namespace hsac::apps
