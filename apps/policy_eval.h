// A trained policy as `hsac eval` sees it, shared by `hsac eval`, `hsac export` and the end of `hsac
// train`: a policy file from a trainer or a checkpoint, the env it names, and the env's held-out suite
// run on it (pre-packed weights; deterministic actions, or sampled ones from a seed).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "apps/train_config.h"
#include "envs/registry.h"
#include "nn/policy_file.h"
#include "rl/trainer.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

// the trainer's current policy as a policy file holds it, with the run's final-evaluation protocol
nn::PolicyFile policy_of_trainer(const RunConfig& cfg, rl::Trainer& trainer);

// the policy of a checkpoint; env_steps receives the checkpoint's
nn::PolicyFile policy_of_checkpoint(const std::string& path, std::int64_t& env_steps);

// the env a policy file names, refused (UsageError) when its observation or actions differ from the env's
const envs::EnvInfo& policy_env(const nn::PolicyFile& f);

// the env settings the policy was trained with (its file's env_options, checked against the env's
// row; the defaults when it has none)
std::vector<double> policy_env_options(const nn::PolicyFile& f);

// the env's held-out suite `which` driven by the policy, deterministically (argmax, mean action), or
// with sampled actions drawn from stochastic_seed's stream when given; UsageError when the env has
// none or does not know the selector (`what` names the caller in the message: "eval --paths")
envs::EnvSuiteReport suite_run(const nn::PolicyFile& f, const std::string& which, const std::string& what,
                               std::optional<std::uint64_t> stochastic_seed = std::nullopt);

// the suite's summary as one JSON object: {"paths": which, key: value, ...}, null for a value with
// nothing to measure (NaN)
nlohmann::json suite_summary_json(const envs::EnvSuiteReport& rep, const std::string& which);

// the suite's summary as text, in the report's order: " key value" each (%.4g; "n/a" for NaN)
std::string suite_summary_text(const envs::EnvSuiteReport& rep);

}  // namespace hsac::apps
