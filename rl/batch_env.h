// What the trainer and evaluate_policy need from a batch of environments. envs/ implements it
// through an adapter in apps/, so rl never includes envs. Called once per slice, never per row.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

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

class PolicySnapshot;

// the env state of a batch whose envs are not in this process (dist/: MPI actors): a trainer
// loading it keeps its freshly created envs and says so (Trainer::env_state_restored), enough for
// evaluation and export, not for resuming
inline constexpr const char* kEnvStateAbsent = "hsac-env-state-absent";

// the magic of a batch's state whose envs live in other processes but travel with it (dist/: the
// MPI actors' envs, streams and in-flight rows): only a batch of the same kind loads it; a trainer
// whose own envs are in-process keeps them, as for kEnvStateAbsent
inline constexpr std::string_view kEnvStateRemoteMagic = "hsac-remote-actors";

// whether blob is an nn::BlobWriter blob with kEnvStateRemoteMagic (u64 length, then the magic)
inline bool is_remote_env_state(std::string_view blob) {
    const std::size_t n = kEnvStateRemoteMagic.size();
    if (blob.size() < sizeof(std::uint64_t) + n) return false;
    std::uint64_t len = 0;
    std::memcpy(&len, blob.data(), sizeof len);
    return len == n && blob.substr(sizeof len, n) == kEnvStateRemoteMagic;
}

// how stale the policy copies of a batch that acts on its own were (dist/: MPI actors), over the
// row batches consumed since the last take: the learner's update count when a batch was consumed
// minus the update count of the parameters it was acted with
struct ActingLag {
    int actors = 0, actors_live = 0;
    std::int64_t batches = 0;  // row batches consumed
    double lag_sum = 0;        // Σ lag over them
    std::int64_t lag_max = 0;
};

// a tick of a batch that acts on its own (BatchEnv::acts): the actions taken, their behaviour
// log-probabilities, the step outputs, and which rows still have an env behind them
struct ActingIO {
    std::int32_t* ad;  // (N, max(D, 1))
    float* ac;         // (N, max(C, 1))
    float* logp_d;     // (N)
    float* logp_c;     // (N)
    EnvStepIO step;
    // (N): 0 for rows with no step this tick: their env is gone, or (dist/ without --deterministic)
    // it delivered nothing yet; such a row's obs is the one it holds, nothing else of it is read
    std::uint8_t* live;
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

    // true for a batch whose envs act themselves with copies of the policy (dist/: MPI actors):
    // the trainer then calls act_and_step instead of acting and step_range
    virtual bool acts() const { return false; }

    // tick `tick`'s actions and steps of every env; `warmup`: the trainer's warm-up (uniform
    // actions); `snapshot` holds the newest actor the learner published
    virtual void act_and_step(std::int64_t tick, bool warmup, const PolicySnapshot& snapshot,
                              const ActingIO& io);

    // a batch that acts on its own: its staleness since the last call (then reset); false for the
    // others
    virtual bool take_acting_lag(ActingLag* out) {
        (void)out;
        return false;
    }
};

}  // namespace hsac::rl
