// EnvBatch<Task, Rng>: N independent instances of one task with structure-of-arrays outputs
// (STYLE.md B.7). The batch owns only the double-precision states, the per-env random streams and the
// episode step counters; observations, rewards and flags are written into caller buffers, row i for
// env i, so a caller can run step_range over disjoint slices on different threads.
//
//   step_range(b, begin, end, actions, out)   for i in [begin, end):
//       params_i = unscale(actions.params row i)       (learner [−1, 1] → environment units)
//       reward[i], terminated[i], truncated[i] =       (terminated and truncated never both set)
//       if the episode ended: final_obs row i = its last observation, then auto-reset
//       obs row i = the observation to act on next (the new episode's first after a reset)
//
// Env i draws from its own stream, seeded from (seed, i), so results do not depend on how the range
// is sliced or threaded. Nothing is allocated while stepping, and dispatch is static (templates): the
// physics cores are instantiated for each random source in envs/*.cpp.
#pragma once

#include <cstdint>
#include <vector>

#include "envs/goal.h"
#include "envs/pendulum.h"
#include "envs/platform.h"
#include "envs/rng.h"
#include "envs/spec.h"

namespace hsac::envs {

// what a task returns from one step
struct TaskStep {
    double reward;
    bool terminated;
    bool time_limit;  // the task's own time limit ended the episode (Goal's 100th step)
    int frames;       // physics frames run (1 for Pendulum)
};

struct PlatformTask {
    using State = PlatformState;
    static constexpr const EnvSpec& spec = kPlatformSpec;

    template <class Rng>
    static void on_seed(State&, Rng&) {}

    template <class Rng>
    static void reset(State& s, Rng&) {
        platform_reset(s);
    }

    template <class Rng>
    static TaskStep step(State& s, Rng& rng, int k, const double* params) {
        const PlatformStepResult r = platform_step(s, rng, k, params);
        return {r.reward, r.terminal, false, r.frames};
    }

    static void observe(float* obs, const State& s) { platform_observe_mpdqn(obs, s); }

    static void unscale(double* params, const float* scaled) { platform_unscale_params(params, scaled); }
};

struct GoalTask {
    using State = GoalState;
    static constexpr const EnvSpec& spec = kGoalSpec;

    // gym-goal's seed() calls reset(): the first episode's y is the second uniform after seeding
    template <class Rng>
    static void on_seed(State& s, Rng& rng) {
        goal_reset(s, rng);
    }

    template <class Rng>
    static void reset(State& s, Rng& rng) {
        goal_reset(s, rng);
    }

    template <class Rng>
    static TaskStep step(State& s, Rng& rng, int k, const double* params) {
        const GoalStepResult r = goal_step(s, rng, k, params);
        return {r.reward, r.terminal && !r.time_limit, r.time_limit, r.frames};
    }

    static void observe(float* obs, const State& s) { goal_observe_mpdqn(obs, s); }

    static void unscale(double* params, const float* scaled) { goal_unscale_params(params, scaled); }
};

struct PendulumTask {
    using State = PendulumState;
    static constexpr const EnvSpec& spec = kPendulumSpec;

    template <class Rng>
    static void on_seed(State&, Rng&) {}

    template <class Rng>
    static void reset(State& s, Rng& rng) {
        pendulum_reset(s, rng);
    }

    template <class Rng>
    static TaskStep step(State& s, Rng&, int, const double* params) {
        return {pendulum_step(s, params[0]).reward, false, false, 1};
    }

    static void observe(float* obs, const State& s) { pendulum_observe(obs, s); }

    static void unscale(double* params, const float* scaled) { pendulum_unscale_params(params, scaled); }
};

// per-env streams: the training generator keyed by (seed, env id), or gym's stream for seed + env id
inline void seed_env_rng(StreamRng& r, std::uint64_t seed, std::uint64_t id) {
    r = stream_rng(seed, id);
}

inline void seed_env_rng(NumpyRng& r, std::uint64_t seed, std::uint64_t id) {
    r = numpy_rng_from_seed(seed + id);
}

template <class Task, class Rng = StreamRng>
struct EnvBatch {
    using State = typename Task::State;
    int n = 0;
    std::vector<State> state;       // [n]
    std::vector<Rng> rng;           // [n]
    std::vector<int> episode_step;  // [n] steps taken in the current episode
};

// the learner's actions for a batch: discrete[i] ∈ [0, K) (may be null when K = 0) and
// params row i = all parameter blocks concatenated ([n × spec.num_params], in [−1, 1])
struct BatchActions {
    const std::int32_t* discrete;
    const float* params;
};

// caller-owned outputs, rows indexed by env id; frames may be null
struct BatchOutputs {
    float* obs;                // [n × obs_dim]
    float* final_obs;          // [n × obs_dim], written only for rows whose episode ended
    float* reward;             // [n]
    std::uint8_t* terminated;  // [n]
    std::uint8_t* truncated;   // [n]
    std::int32_t* frames;      // [n] or null
};

// owning storage for BatchOutputs, sized once (setup code, not the hot path)
struct BatchBuffers {
    std::vector<float> obs, final_obs, reward;
    std::vector<std::uint8_t> terminated, truncated;
    std::vector<std::int32_t> frames;

    BatchOutputs view() {
        return {obs.data(),        final_obs.data(), reward.data(),
                terminated.data(), truncated.data(), frames.data()};
    }
};

inline BatchBuffers batch_buffers(const EnvSpec& spec, int n) {
    BatchBuffers b;
    b.obs.assign(std::size_t(n) * spec.obs_dim, 0.0f);
    b.final_obs.assign(std::size_t(n) * spec.obs_dim, 0.0f);
    b.reward.assign(std::size_t(n), 0.0f);
    b.terminated.assign(std::size_t(n), 0);
    b.truncated.assign(std::size_t(n), 0);
    b.frames.assign(std::size_t(n), 0);
    return b;
}

// n environments; env i's stream is seeded from (seed, i). Call reset_range before the first step.
template <class Task, class Rng>
EnvBatch<Task, Rng> env_batch_create(int n, std::uint64_t seed) {
    EnvBatch<Task, Rng> b;
    b.n = n;
    b.state.resize(std::size_t(n));
    b.rng.resize(std::size_t(n));
    b.episode_step.assign(std::size_t(n), 0);
    for (int i = 0; i < n; i++) {
        seed_env_rng(b.rng[i], seed, std::uint64_t(i));
        Task::on_seed(b.state[i], b.rng[i]);
    }
    return b;
}

// starts a new episode in envs [begin, end) and writes their observations: obs rows begin..end =
template <class Task, class Rng>
void reset_range(EnvBatch<Task, Rng>& b, int begin, int end, float* obs) {
    const int od = Task::spec.obs_dim;
    for (int i = begin; i < end; i++) {
        Task::reset(b.state[i], b.rng[i]);
        b.episode_step[i] = 0;
        Task::observe(obs + std::size_t(i) * od, b.state[i]);
    }
}

// steps envs [begin, end) once (see the header comment); rows outside the range are untouched
template <class Task, class Rng>
void step_range(EnvBatch<Task, Rng>& b, int begin, int end, const BatchActions& a, const BatchOutputs& out) {
    const EnvSpec& spec = Task::spec;
    const int od = spec.obs_dim, np = spec.num_params;
    double params[kMaxParams];
    for (int i = begin; i < end; i++) {
        Task::unscale(params, a.params + std::size_t(i) * np);
        const int k = spec.num_discrete > 0 ? a.discrete[i] : 0;
        const TaskStep r = Task::step(b.state[i], b.rng[i], k, params);
        b.episode_step[i]++;
        const bool truncated = !r.terminated && (r.time_limit || b.episode_step[i] >= spec.max_episode_steps);
        out.reward[i] = static_cast<float>(r.reward);
        out.terminated[i] = r.terminated;
        out.truncated[i] = truncated;
        if (out.frames) out.frames[i] = r.frames;
        float* o = out.obs + std::size_t(i) * od;
        if (r.terminated || truncated) {
            Task::observe(out.final_obs + std::size_t(i) * od, b.state[i]);
            Task::reset(b.state[i], b.rng[i]);
            b.episode_step[i] = 0;
        }
        Task::observe(o, b.state[i]);
    }
}

#define HSAC_ENV_BATCH_EXTERN(T, R)                                                       \
    extern template EnvBatch<T, R> env_batch_create<T, R>(int, std::uint64_t);            \
    extern template void reset_range<T, R>(EnvBatch<T, R>&, int, int, float*);            \
    extern template void step_range<T, R>(EnvBatch<T, R>&, int, int, const BatchActions&, \
                                          const BatchOutputs&);
HSAC_ENV_BATCH_EXTERN(PlatformTask, StreamRng)
HSAC_ENV_BATCH_EXTERN(PlatformTask, NumpyRng)
HSAC_ENV_BATCH_EXTERN(GoalTask, StreamRng)
HSAC_ENV_BATCH_EXTERN(GoalTask, NumpyRng)
HSAC_ENV_BATCH_EXTERN(PendulumTask, StreamRng)
#undef HSAC_ENV_BATCH_EXTERN

}  // namespace hsac::envs
