// What the trainer and evaluate_policy need from a batch of environments. envs/ implements it
// through an adapter in apps/, so rl never includes envs. Called once per slice, never per row.
#pragma once

#include <cstdint>
#include <string>

namespace hsac::rl {

// step outputs for rows [begin, end) of a batch, written by BatchEnv::step_range (row i for env i)
struct EnvStepIO {
    float* obs;                // (N, obs_dim): the observation to act on next
    float* final_obs;          // (N, obs_dim): the true last observation of an ended episode
    float* reward;             // (N)
    std::uint8_t* terminated;  // (N)
    std::uint8_t* truncated;   // (N)
    std::uint8_t* success;     // (N): the episode ended in the task's success state (Goal: scored)
};

class BatchEnv {
public:
    virtual ~BatchEnv() = default;
    virtual int num_envs() const = 0;
    virtual int obs_dim() const = 0;

    // the longest episode (its time limit), for per-episode staging; 0: unknown (staging refused)
    virtual int max_episode_steps() const { return 0; }

    // starts episodes in [begin, end) and writes their first observations
    virtual void reset_range(int begin, int end, float* obs) = 0;
    // Steps envs [begin, end) with discrete actions ad (N, D) row-major, D = max(1, number of
    // discrete components) (a continuous-only env gets one 0 per env), and normalised parameters
    // ac (N, C) (C = max(1, continuous sample columns)); auto-resets ended episodes (see EnvStepIO).
    virtual void step_range(int begin, int end, const std::int32_t* ad, const float* ac,
                            const EnvStepIO& io) = 0;
    // every piece of env state (physics, random streams, step counters) for checkpoints
    virtual std::string save_state() const = 0;
    virtual void load_state(const std::string& blob) = 0;
};

}  // namespace hsac::rl
