// Acting for the trainer's act node: the action draws of warm-up and of the stochastic policy for
// the N training envs, with the behaviour log-probabilities the replay keeps. The state is the act
// node's own (a copy of the newest published actor and a policy cache: the learner's caches belong
// to the learn node) and is sized once, so a tick allocates nothing.
#pragma once

#include <cstdint>
#include <vector>

#include "nn/policy.h"
#include "rl/rng.h"

namespace hsac::rl {

struct ActingState {
    std::vector<float> params;  // the actor acted with: a copy of a PolicySnapshot version
    std::uint64_t version = 0;  // that version
    nn::PolicyCache<float> cache;
    std::vector<float> eps;  // (N, C) standard normals
    std::vector<float> uni;  // (max(D, 1), N) uniforms, component-major (what policy_act takes)
    RngStream rng{0, 0};     // every acting draw, warm-up included
};

// state for N envs acting with pol, starting from params (n_params floats: pol's block), drawing
// from rng
ActingState acting_create(const nn::Policy& pol, const float* params, std::size_t n_params, int N,
                          RngStream rng);

// Warm-up actions: ad (N, max(D, 1)) one uniform choice per discrete component (0 without
// discrete components) and ac (N, cd) uniform in [−1, 1], drawn env by env (components first).
void acting_random(std::int32_t* ad, float* ac, RngStream& rng, const nn::ActionLayout& lay, int cd, int N);

// Policy actions for obs (N, obs) with st.params: samples every discrete component (ad (N,
// max(D, 1)), 0 without discrete components) and the continuous heads (ac (N, C) normalised, left
// as it is when C = 0), with noise from st.rng; logp_d (N) = Σ over components of log p of the
// taken action, logp_c (N) = the log-density of the taken parameters (0 where absent). The cache
// keeps the forward outputs (e.g. the bounded log-stds for the collapse monitor).
void acting_policy(std::int32_t* ad, float* ac, float* logp_d, float* logp_c, ActingState& st,
                   const float* obs, const nn::Policy& pol, int N);

}  // namespace hsac::rl
