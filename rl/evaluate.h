// Evaluation of a policy on fresh environments: needs only an nn::Policy, its parameters and a
// BatchEnv (no learner, ring or trainer), so a policy file can be evaluated as well as a run.
#pragma once

#include <algorithm>
#include <cstdint>

#include "nn/policy.h"
#include "rl/batch_env.h"
#include "rl/learner_config.h"

namespace hsac::rl {

struct EvalResult {
    int episodes = 0;
    double return_mean = 0, return_std = 0, success_rate = 0, length_mean = 0;
};

// the size of the env batch to create for an evaluation of `episodes` episodes on at most
// max_envs envs (what Trainer::evaluate passes its EnvFactory)
inline int evaluate_num_envs(int max_envs, int episodes) {
    return std::min(max_envs, episodes);
}

// the seed of a run's evaluation after env_steps training steps (the trainer's periodic and final
// evaluations, and `hsac eval`'s default, so it reproduces the run's number)
inline std::uint64_t evaluation_seed(std::uint64_t run_seed, std::int64_t env_steps) {
    return run_seed * 1000003 + std::uint64_t(env_steps);
}

// Runs `episodes` whole episodes of the policy pol with parameters params (pol's block, as
// nn::policy_layout laid it out) on env, a freshly created batch of M = env.num_envs() envs
// (reset here first). Env i runs episodes i, i + M, ..., so short episodes are not
// over-represented and the result does not depend on timing. mode Deterministic: the argmax of
// every discrete component and the mean through the flows; Stochastic: samples, with noise from
// RngStream(seed, 77). Actions go to the env as BatchEnv::step_range takes them: ad (M, max(1, D)),
// the normalised continuous sample (M, max(1, C)). Throws std::invalid_argument for episodes < 1,
// an env whose observation size differs from the policy's, or mode BestOfN (it needs critics).
// Rows act through pre-packed weights, so each row's actions are the bits it would get alone
// (nn::policy_act's batch invariance). Allocates its buffers (once per call; not a hot path).
EvalResult evaluate_policy(const nn::Policy& pol, const float* params, BatchEnv& env, int episodes,
                           std::uint64_t seed, ActMode mode);

}  // namespace hsac::rl
