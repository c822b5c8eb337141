// summary.json of a run (DESIGN.md §4): what the run was (env, preset, seed) and what it reached
// (budget counters, wall time and rates, the final evaluation, the temperatures, where the time went).
// Keys other tools rely on: env, seed, env_steps, episodes, updates, wall_s, env_steps_per_s,
// updates_per_s, eval_episodes, eval_return_mean, and eval_goal_rate for envs with a success metric.
// alpha_d is kept for an env without a discrete component (Pendulum), where it is the unused initial
// temperature (a number, for readers that expect one); metrics.csv leaves its column empty there.
#pragma once

#include <cstdint>
#include <string>

#include "rl/trainer.h"

#include <nlohmann/json.hpp>

namespace hsac::run {

struct RunInfo {
    std::string env, preset;
    std::uint64_t seed = 0;
    bool has_success = false;  // the env has a success metric: eval_goal_rate is written
};

nlohmann::json summary_json(const RunInfo& info, const rl::TrainMetrics& m);

// DIR/summary.json as an object, or null when it is missing or is not a JSON object
nlohmann::json summary_read(const std::string& run_dir);

}  // namespace hsac::run
