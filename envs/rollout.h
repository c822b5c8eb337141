// Fixed policies run through an env's batch, for the statistics `hsac rollout` prints and the tests
// check against the originals (specs/box2d.md §7.5): the env's own heuristic controller, uniform
// random actions, or the no-op action (choice 0, every parameter at 0 in the learner's units, the
// middle of its range).
//
// Episodes are spread evenly over the batch's envs (env i runs its share, then idles), so the sample
// is not biased towards short episodes; results depend on (seed, envs), never on timing.
#pragma once

#include <cstdint>
#include <string_view>

#include "envs/registry.h"

namespace hsac::envs {

enum class RolloutPolicy { Heuristic, Random, Noop };

// "heuristic" | "random" | "noop", or false
bool rollout_policy_parse(std::string_view name, RolloutPolicy& out);

struct RolloutStats {
    long episodes = 0;
    long steps = 0;
    double return_mean = 0, return_std = 0, return_min = 0, return_max = 0;  // std: population
    double length_mean = 0, length_std = 0;
    // the share of episodes ending in each outcome (they sum to 1): the task's success state,
    // any other termination, the time limit
    double success = 0, terminated = 0, truncated = 0;
};

// runs `episodes` episodes of `policy` on `num_envs` envs of `env` seeded with `seed` (the random
// policy draws from its own stream of the same seed). Throws std::invalid_argument for a heuristic
// the env does not have, or counts below 1.
RolloutStats rollout(const EnvInfo& env, RolloutPolicy policy, long episodes, std::uint64_t seed,
                     int num_envs);

}  // namespace hsac::envs
