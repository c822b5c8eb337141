// What a learner needs to know about an environment's spaces (DESIGN.md §3): the observation width,
// one discrete component with K choices (K = 0 for a continuous-only task), and one parameter vector
// per discrete action (or one vector for K = 0). Parameters reach the environment in [−1, 1] and are
// mapped to [low, high] per element; the bounds below are those of the environment's own units.
#pragma once

namespace hsac::envs {

inline constexpr int kMaxDiscrete = 4;
inline constexpr int kMaxParams = 8;

struct EnvSpec {
    const char* name;
    int obs_dim;
    int num_discrete;                // K; 0 means continuous only
    int param_dims[kMaxDiscrete];    // parameters of discrete action k (entry 0 when K = 0)
    int param_offset[kMaxDiscrete];  // start of action k's block in the concatenated vector
    int num_params;                  // total over all blocks
    float param_low[kMaxParams];     // per concatenated parameter, environment units
    float param_high[kMaxParams];
    int max_episode_steps;  // the time limit that sets `truncated`
};

}  // namespace hsac::envs
