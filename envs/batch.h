// EnvBatch<Task, Rng>: N independent instances of one task with structure-of-arrays outputs
// (STYLE.md B.7). The batch owns the task states, the per-env random streams and the episode step
// counters; observations, rewards and flags are written into caller buffers, row i for env i, so a
// caller can run step_range over disjoint slices on different threads.
//
//   step_range(b, begin, end, actions, out)   for i in [begin, end):
//       params_i = unscale(actions.params row i)       (learner [−1, 1] → environment units)
//       reward[i], terminated[i], truncated[i], success[i] =   (terminated and truncated never both)
//       if the episode ended: final_obs row i = its last observation, then auto-reset
//       obs row i = the observation to act on next (the new episode's first after a reset)
//
// Env i draws from its own stream, seeded from (seed, i), so results do not depend on how the range
// is sliced or threaded. Nothing is allocated while stepping, and dispatch is static (templates).
//
// A task is a struct of static functions (see envs/platform.h for one):
//   State                          the physics state of one env
//   spec                           its EnvSpec (observation width, action description, time limit)
//   on_seed(State&, Rng&)          after the stream is seeded (Goal: gym's seed() resets once)
//   reset(State&, Rng&)            starts an episode: the state must be a function of the stream
//   step(State&, Rng&, const int32_t* ad, const double* params) → TaskStep
//   observe(float* obs, const State&), unscale(double* params, const float* scaled)
//   valid(const State&) → bool     a state read from a checkpoint can be stepped: every double finite
//                                  and within the task's physical bounds, every counter in range
//                                  (batch_load refuses the others by env; bounded values also bound
//                                  every physics loop, see each task)
//
// Env lifecycle (envs/README.md "State that lives on the heap"). States are constructed and
// destroyed with the batch, serially (env_batch_create and the destructor; Box2D worlds must not be
// created concurrently). A checkpoint of a batch (batch_save / batch_load) is:
//   - trivially copyable State: the states' bytes, the streams and the step counters;
//   - any other State (a Box2D world, anything with pointers): for each env, its stream as it was at
//     its episode's reset and the actions of the episode so far. Loading resets from that stream and
//     replays the actions, which rebuilds the state exactly (the physics is deterministic); the
//     replayed stream must end equal to the saved current one, or the load is refused. The actions
//     are recorded while stepping into buffers sized once (max_episode_steps rows per env).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "envs/rng.h"
#include "envs/spec.h"

namespace hsac::envs {

// what a task returns from one step
struct TaskStep {
    double reward;
    bool terminated;
    bool time_limit;  // the task's own time limit ended the episode (Goal's 100th step)
    int frames;       // physics frames run (1 for Pendulum)
    bool success;     // the episode ended in the task's success state (Goal: scored)
};

// per-env streams: the training generator keyed by (seed, env id), or gym's stream for seed + env id
inline void seed_env_rng(StreamRng& r, std::uint64_t seed, std::uint64_t id) {
    r = stream_rng(seed, id);
}

inline void seed_env_rng(NumpyRng& r, std::uint64_t seed, std::uint64_t id) {
    r = numpy_rng_from_seed(seed + id);
}

// lo ≤ v ≤ hi, false for NaN (the tasks' valid() hooks)
inline bool within(double v, double lo, double hi) {
    return v >= lo && v <= hi;
}

template <class Task>
inline constexpr bool kPlainState = std::is_trivially_copyable_v<typename Task::State>;

template <class Task, class Rng = StreamRng>
struct EnvBatch {
    using State = typename Task::State;
    int n = 0;
    std::vector<State> state;       // [n]
    std::vector<Rng> rng;           // [n]
    std::vector<int> episode_step;  // [n] steps taken in the current episode
    // heap-state tasks only (empty otherwise): the stream at each episode's reset and the episode's
    // actions, for checkpoints (see the lifecycle note)
    std::vector<Rng> reset_rng;       // [n]
    std::vector<std::int32_t> log_d;  // [n × max_episode_steps × max(D, 1)]
    std::vector<float> log_p;         // [n × max_episode_steps × C]
};

// the learner's actions for a batch: discrete row i = max(D, 1) choices (may be null when D = 0),
// params row i = every parameter column ([n × C], in [−1, 1])
struct BatchActions {
    const std::int32_t* discrete;
    const float* params;
};

// caller-owned outputs, rows indexed by env id; frames and success may be null
struct BatchOutputs {
    float* obs;                // [n × obs_dim]
    float* final_obs;          // [n × obs_dim], written only for rows whose episode ended
    float* reward;             // [n]
    std::uint8_t* terminated;  // [n]
    std::uint8_t* truncated;   // [n]
    std::int32_t* frames;      // [n] or null
    std::uint8_t* success;     // [n] or null: the step ended the episode in the success state
};

// owning storage for BatchOutputs, sized once (setup code, not the hot path)
struct BatchBuffers {
    std::vector<float> obs, final_obs, reward;
    std::vector<std::uint8_t> terminated, truncated, success;
    std::vector<std::int32_t> frames;

    BatchOutputs view() {
        return {obs.data(),       final_obs.data(), reward.data(), terminated.data(),
                truncated.data(), frames.data(),    success.data()};
    }
};

inline BatchBuffers batch_buffers(const EnvSpec& spec, int n) {
    BatchBuffers b;
    b.obs.assign(std::size_t(n) * spec.obs_dim, 0.0f);
    b.final_obs.assign(std::size_t(n) * spec.obs_dim, 0.0f);
    b.reward.assign(std::size_t(n), 0.0f);
    b.terminated.assign(std::size_t(n), 0);
    b.truncated.assign(std::size_t(n), 0);
    b.success.assign(std::size_t(n), 0);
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
    if constexpr (!kPlainState<Task>) {
        const EnvSpec& s = Task::spec;
        const std::size_t rows = std::size_t(n) * std::size_t(s.max_episode_steps);
        b.reset_rng = b.rng;
        b.log_d.assign(rows * std::size_t(action_discrete_width(s.action)), 0);
        b.log_p.assign(rows * std::size_t(s.action.num_params), 0.0f);
    }
    return b;
}

namespace detail {

// starts env i's episode, keeping the stream it starts from when the state cannot be copied
template <class Task, class Rng>
void reset_one(EnvBatch<Task, Rng>& b, int i) {
    if constexpr (!kPlainState<Task>) b.reset_rng[i] = b.rng[i];
    Task::reset(b.state[i], b.rng[i]);
    b.episode_step[i] = 0;
}

// one step of env i with its discrete row ad and scaled parameter row p (recorded for replay when
// the state cannot be copied)
template <class Task, class Rng>
TaskStep step_one(EnvBatch<Task, Rng>& b, int i, const std::int32_t* ad, const float* p) {
    const EnvSpec& spec = Task::spec;
    if constexpr (!kPlainState<Task>) {
        const std::size_t row =
            std::size_t(i) * std::size_t(spec.max_episode_steps) + std::size_t(b.episode_step[i]);
        const int dw = action_discrete_width(spec.action), np = spec.action.num_params;
        std::copy(ad, ad + dw, b.log_d.data() + row * std::size_t(dw));
        std::copy(p, p + np, b.log_p.data() + row * std::size_t(np));
    }
    double params[kMaxParams];
    Task::unscale(params, p);
    const TaskStep r = Task::step(b.state[i], b.rng[i], ad, params);
    b.episode_step[i]++;
    return r;
}

}  // namespace detail

// starts a new episode in envs [begin, end) and writes their observations: obs rows begin..end =
template <class Task, class Rng>
void reset_range(EnvBatch<Task, Rng>& b, int begin, int end, float* obs) {
    const int od = Task::spec.obs_dim;
    for (int i = begin; i < end; i++) {
        detail::reset_one(b, i);
        Task::observe(obs + std::size_t(i) * od, b.state[i]);
    }
}

// steps envs [begin, end) once (see the header comment); rows outside the range are untouched
template <class Task, class Rng>
void step_range(EnvBatch<Task, Rng>& b, int begin, int end, const BatchActions& a, const BatchOutputs& out) {
    const EnvSpec& spec = Task::spec;
    const int od = spec.obs_dim, np = spec.action.num_params, dw = action_discrete_width(spec.action);
    constexpr std::int32_t kNone = 0;
    for (int i = begin; i < end; i++) {
        const std::int32_t* ad = spec.action.num_discrete > 0 ? a.discrete + std::size_t(i) * dw : &kNone;
        const TaskStep r = detail::step_one(b, i, ad, a.params + std::size_t(i) * np);
        const bool truncated = !r.terminated && (r.time_limit || b.episode_step[i] >= spec.max_episode_steps);
        out.reward[i] = static_cast<float>(r.reward);
        out.terminated[i] = r.terminated;
        out.truncated[i] = truncated;
        if (out.frames) out.frames[i] = r.frames;
        if (out.success) out.success[i] = r.success;
        float* o = out.obs + std::size_t(i) * od;
        if (r.terminated || truncated) {
            Task::observe(out.final_obs + std::size_t(i) * od, b.state[i]);
            detail::reset_one(b, i);
        }
        Task::observe(o, b.state[i]);
    }
}

namespace detail {

inline void bytes_put(std::string& out, const void* p, std::size_t n) {
    out.append(static_cast<const char*>(p), n);
}

// reads n bytes of `what`, refusing a short input by name
inline void bytes_get(std::string_view in, std::size_t& pos, void* p, std::size_t n, const char* what) {
    if (in.size() - pos < n) throw std::runtime_error(std::string("env state: truncated in ") + what);
    std::memcpy(p, in.data() + pos, n);
    pos += n;
}

}  // namespace detail

// The batch's checkpoint bytes (see the lifecycle note). No header or checksum: the caller wraps
// them (apps puts them in a checksummed blob with the env's name).
template <class Task, class Rng>
std::string batch_save(const EnvBatch<Task, Rng>& b) {
    static_assert(std::is_trivially_copyable_v<Rng>, "env streams must be plain data");
    std::string out;
    const std::size_t n = std::size_t(b.n);
    detail::bytes_put(out, &b.n, sizeof b.n);
    detail::bytes_put(out, b.rng.data(), n * sizeof(Rng));
    detail::bytes_put(out, b.episode_step.data(), n * sizeof(int));
    if constexpr (kPlainState<Task>) {
        detail::bytes_put(out, b.state.data(), n * sizeof(typename Task::State));
    } else {
        detail::bytes_put(out, b.reset_rng.data(), n * sizeof(Rng));
        detail::bytes_put(out, b.log_d.data(), b.log_d.size() * sizeof(std::int32_t));
        detail::bytes_put(out, b.log_p.data(), b.log_p.size() * sizeof(float));
    }
    return out;
}

// Restores what batch_save wrote into a batch of the same size; throws std::runtime_error naming the
// problem (and leaves b unchanged) for a short, long or inconsistent input.
template <class Task, class Rng>
void batch_load(EnvBatch<Task, Rng>& b, std::string_view bytes) {
    std::size_t pos = 0;
    int n = 0;
    detail::bytes_get(bytes, pos, &n, sizeof n, "the batch size");
    if (n != b.n)
        throw std::runtime_error("env state: saved for " + std::to_string(n) + " envs, this batch has " +
                                 std::to_string(b.n));
    const EnvSpec& spec = Task::spec;
    const std::size_t un = std::size_t(n);
    std::vector<Rng> rng(un);
    std::vector<int> steps(un);
    detail::bytes_get(bytes, pos, rng.data(), un * sizeof(Rng), "the env streams");
    detail::bytes_get(bytes, pos, steps.data(), un * sizeof(int), "the step counters");
    for (int i = 0; i < n; i++)
        if (!rng_valid(rng[std::size_t(i)]))
            throw std::runtime_error("env state: env " + std::to_string(i) + "'s random stream is not valid");
    for (int i = 0; i < n; i++)
        if (steps[i] < 0 || steps[i] >= spec.max_episode_steps)
            throw std::runtime_error("env state: env " + std::to_string(i) + " step counter " +
                                     std::to_string(steps[i]) + " is outside [0, " +
                                     std::to_string(spec.max_episode_steps) + ")");
    EnvBatch<Task, Rng> nb = env_batch_create<Task, Rng>(n, 0);
    nb.rng = rng;
    nb.episode_step = steps;
    if constexpr (kPlainState<Task>) {
        detail::bytes_get(bytes, pos, nb.state.data(), un * sizeof(typename Task::State),
                          "the env states (a checkpoint of a build whose env state has another size?)");
        for (int i = 0; i < n; i++)
            if (!Task::valid(nb.state[std::size_t(i)]))
                throw std::runtime_error("env state: env " + std::to_string(i) +
                                         "'s state is not valid (non-finite, out of the task's bounds or "
                                         "a counter out of range)");
    } else {
        detail::bytes_get(bytes, pos, nb.reset_rng.data(), un * sizeof(Rng), "the episode streams");
        detail::bytes_get(bytes, pos, nb.log_d.data(), nb.log_d.size() * sizeof(std::int32_t),
                          "the action log");
        detail::bytes_get(bytes, pos, nb.log_p.data(), nb.log_p.size() * sizeof(float), "the parameter log");
        // rebuild each env: reset from its episode's stream, replay the episode's actions (valid
        // streams and actions, so the rebuilt state is one the task reached itself)
        const int dw = action_discrete_width(spec.action), np = spec.action.num_params;
        for (int i = 0; i < n; i++) {
            if (!rng_valid(nb.reset_rng[std::size_t(i)]))
                throw std::runtime_error("env state: env " + std::to_string(i) +
                                         "'s episode stream is not valid");
            const std::size_t p0 = std::size_t(i) * std::size_t(spec.max_episode_steps) * std::size_t(np);
            for (std::size_t j = p0; j < p0 + std::size_t(steps[i]) * std::size_t(np); j++)
                if (!within(nb.log_p[j], -1.0, 1.0))
                    throw std::runtime_error("env state: env " + std::to_string(i) +
                                             " logged parameter is not finite or outside [-1, 1]");
            for (int j = 0; j < (spec.action.num_discrete > 0 ? steps[i] * dw : 0); j++) {
                const std::int32_t k =
                    nb.log_d[std::size_t(i) * std::size_t(spec.max_episode_steps) * dw + j];
                if (k < 0 || k >= spec.action.choices[j % dw])
                    throw std::runtime_error("env state: env " + std::to_string(i) + " logged action " +
                                             std::to_string(k) + " is out of range");
            }
            nb.rng[i] = nb.reset_rng[i];
            detail::reset_one(nb, i);
            for (int t = 0; t < steps[i]; t++) {
                const std::size_t row = std::size_t(i) * std::size_t(spec.max_episode_steps) + std::size_t(t);
                detail::step_one(nb, i, nb.log_d.data() + row * dw, nb.log_p.data() + row * np);
            }
            if (std::memcmp(&nb.rng[i], &rng[i], sizeof(Rng)) != 0)
                throw std::runtime_error("env state: replaying env " + std::to_string(i) +
                                         "'s episode did not reproduce its saved stream");
        }
    }
    if (pos != bytes.size()) throw std::runtime_error("env state: unexpected bytes after the batch");
    b = std::move(nb);
}

// A batch of any task behind one virtual call per slice (the registry's create functions return
// these; apps wraps one as the trainer's rl::BatchEnv). Never called per row.
class AnyBatch {
public:
    virtual ~AnyBatch() = default;
    virtual int num_envs() const = 0;
    virtual const EnvSpec& spec() const = 0;
    virtual void reset_range(int begin, int end, float* obs) = 0;
    virtual void step_range(int begin, int end, const BatchActions& a, const BatchOutputs& out) = 0;
    virtual std::string save() const = 0;
    virtual void load(std::string_view bytes) = 0;
    // the env's option values (EnvInfo::options order) on every instance, for the episodes to come
    // and the current ones; a task without options takes only an empty list (std::invalid_argument)
    virtual void set_options(std::span<const double> values) = 0;
};

template <class Task, class Rng = StreamRng>
class TaskBatch final : public AnyBatch {
public:
    TaskBatch(int n, std::uint64_t seed) : b_(env_batch_create<Task, Rng>(n, seed)) {}

    int num_envs() const override { return b_.n; }

    const EnvSpec& spec() const override { return Task::spec; }

    void reset_range(int begin, int end, float* obs) override { envs::reset_range(b_, begin, end, obs); }

    void step_range(int begin, int end, const BatchActions& a, const BatchOutputs& out) override {
        envs::step_range(b_, begin, end, a, out);
    }

    std::string save() const override { return batch_save(b_); }

    void load(std::string_view bytes) override { batch_load(b_, bytes); }

    void set_options(std::span<const double> values) override {
        if constexpr (requires(typename Task::State & st) { Task::set_options(st, values); }) {
            for (auto& st : b_.state) Task::set_options(st, values);
        } else if (!values.empty()) {
            throw std::invalid_argument("this env has no options");
        }
    }

private:
    EnvBatch<Task, Rng> b_;
};

// the registry's create function for a task: n training envs seeded from (seed, env id)
template <class Task>
std::unique_ptr<AnyBatch> any_batch_create(int n, std::uint64_t seed) {
    return std::make_unique<TaskBatch<Task>>(n, seed);
}

// explicit instantiation of a task's batch functions in the task's .cpp (declared extern in its .h)
#define HSAC_ENV_BATCH_TEMPLATES(PREFIX, T, R)                                            \
    PREFIX template EnvBatch<T, R> env_batch_create<T, R>(int, std::uint64_t);            \
    PREFIX template void reset_range<T, R>(EnvBatch<T, R>&, int, int, float*);            \
    PREFIX template void step_range<T, R>(EnvBatch<T, R>&, int, int, const BatchActions&, \
                                          const BatchOutputs&);                           \
    PREFIX template std::string batch_save<T, R>(const EnvBatch<T, R>&);                  \
    PREFIX template void batch_load<T, R>(EnvBatch<T, R>&, std::string_view);
#define HSAC_ENV_BATCH_EXTERN(T, R) HSAC_ENV_BATCH_TEMPLATES(extern, T, R)
#define HSAC_ENV_BATCH_INSTANTIATE(T, R) HSAC_ENV_BATCH_TEMPLATES(, T, R)

}  // namespace hsac::envs
