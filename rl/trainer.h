// The trainer: a oneTBB flow graph that overlaps batched environment stepping with learner updates
// on a shared replay ring (DESIGN.md §1).
//
// Design note. Training advances in ticks; one tick is one step of all N training envs.
//
//            ┌────────────────► act_step(t): snapshot → actions for obs_t → envs over slices ──┐
//   start(t) ┤                                (parallel_for; random actions during warm-up)   ├► join ►
//   commit(t) ─► start(t+1)
//            └────────────────► learn(t): U_t updates, minibatches from the ring's first c_t ──┘
//                                          rows (c_t = rows committed before tick t)
//
//   commit(t) (serial): insert the N transitions of tick t, publish the actor to the
//   PolicySnapshot, book episode returns, evaluate / log / checkpoint when due.
//
// - Overlap: act_step and learn are independent within a tick, so on two threads the env work of
//   tick t runs beside the gradient work on data up to tick t − 1 (one tick of policy lag, as in
//   any asynchronous actor–learner).
// - Exact update-to-data ratio: once learning has started, learn(t) brings the update count to
//   floor(utd · env steps committed before tick t), so updates / env steps → utd exactly, whatever
//   the scheduling (the first learning tick catches up on the warm-up's share).
// - Bounded in-flight work: one tick at a time (commit starts the next).
// - Determinism: every random draw comes from counter-based streams keyed by (seed, purpose), the
//   envs from (seed, env id); act_step's slices touch disjoint rows; learn samples with
//   ReplayRing::sample_at at the fixed end c_t; commit is serial. The result is bit-identical for a
//   seed at any thread count, so there is no separate "deterministic mode" to forget to switch on.
// - Nothing on the hot path allocates, locks or makes a per-row virtual call (BatchEnv is called
//   once per slice).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "rl/learner.h"
#include "rl/policy_snapshot.h"
#include "rl/replay_ring.h"
#include "rl/rng.h"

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

// what the trainer needs from a batch of environments (envs/ implements it through an adapter in
// apps/, so rl never includes envs). Called once per slice, never per row.
class BatchEnv {
public:
    virtual ~BatchEnv() = default;
    virtual int num_envs() const = 0;
    virtual int obs_dim() const = 0;
    // starts episodes in [begin, end) and writes their first observations
    virtual void reset_range(int begin, int end, float* obs) = 0;
    // steps envs [begin, end) with discrete actions ad (N) and normalised parameters ac (N, C);
    // auto-resets ended episodes (see EnvStepIO)
    virtual void step_range(int begin, int end, const std::int32_t* ad, const float* ac,
                            const EnvStepIO& io) = 0;
    // every piece of env state (physics, random streams, step counters) for checkpoints
    virtual std::string save_state() const = 0;
    virtual void load_state(const std::string& blob) = 0;
};

struct TrainerConfig {
    int num_envs = 8;
    std::int64_t total_env_steps = 100000;
    // a second budget in training episodes (0: none): training ends at the first tick after which
    // either budget is met (MP-DQN's protocol counts episodes: specs/evaluation.md §2)
    std::int64_t total_episodes = 0;
    std::int64_t warmup_steps = 1000;     // uniformly random actions before this many env steps
    std::int64_t learning_starts = 1000;  // no updates before the ring holds this many transitions
    double utd = 1.0;                     // updates per env step
    int batch = 128;
    std::size_t buffer = 100000;      // replay capacity
    std::int64_t eval_every = 10000;  // env steps between evaluations (0: only the final one)
    int eval_episodes = 100;
    int final_eval_episodes = 1000;
    int eval_envs = 16;
    ActMode eval_mode = ActMode::Deterministic;
    std::int64_t checkpoint_every = 0;  // env steps between checkpoints (0: only at the end)
    int threads = 2;
    std::uint64_t seed = 0;
};

void trainer_config_validate(const TrainerConfig& cfg);

struct EvalResult {
    int episodes = 0;
    double return_mean = 0, return_std = 0, success_rate = 0, length_mean = 0;
};

// one row of the learning curve (metrics.csv)
struct TrainMetrics {
    std::int64_t env_steps = 0, updates = 0, episodes = 0;
    double wall_s = 0;
    EvalResult eval;
    double train_return_mean = 0;   // over the last 100 training episodes
    UpdateStats last;               // the last update's statistics
    double env_s = 0, learn_s = 0;  // time spent in act_step and learn so far (the overlap ratio)
    double eval_s = 0, ckpt_s = 0;  // time spent in evaluations and checkpoint writes (serial)
    // the parameter-collapse monitor (algorithm.md §7.7), over the policy's own training actions
    // since the previous evaluation (warm-up excluded): how often each discrete action was chosen
    // (K) and each Gaussian head's mean bounded log-std (H heads, averaged over its dims)
    std::vector<double> action_freq, head_log_std;
};

// evaluation: a fresh env batch for a seed (called once per evaluation, not on the hot path)
using EnvFactory = std::function<std::unique_ptr<BatchEnv>(std::uint64_t seed, int n)>;

// the hooks apps/ plugs in: metrics rows, progress lines and checkpoint writes
struct TrainerHooks {
    std::function<void(const TrainMetrics&)> on_eval;
    std::function<void(const TrainMetrics&)> on_progress;  // about once a second
    std::function<void(const std::string& blob, std::int64_t env_steps)> on_checkpoint;
};

class Trainer {
public:
    Trainer(const LearnerConfig& lcfg, const TrainerConfig& tcfg, std::unique_ptr<BatchEnv> env,
            EnvFactory make_eval);
    ~Trainer();
    Trainer(const Trainer&) = delete;
    Trainer& operator=(const Trainer&) = delete;

    // trains until a budget is met (or stop_at, if smaller and > 0), then runs the final evaluation
    // when the budget is reached; returns the last metrics
    TrainMetrics run(const TrainerHooks& hooks, std::int64_t stop_at = 0);

    // deterministic (or configured-mode) evaluation of the current policy on fresh envs
    EvalResult evaluate(int episodes, std::uint64_t seed);

    // the whole training state (learner, ring contents, envs, counters, streams) as one blob
    std::string save_state() const;
    void load_state(const std::string& blob);

    Learner& learner() { return *learner_; }

    std::int64_t env_steps() const { return env_steps_; }

    std::int64_t episodes() const { return episodes_; }

    // a budget is met: the run is over (its final evaluation is done)
    bool finished() const;

private:
    void act_step();
    void learn();
    void commit(const TrainerHooks& hooks);
    // fills m.action_freq and m.head_log_std from the accumulators and resets them
    void collapse_monitor(TrainMetrics& m);

    LearnerConfig lcfg_;
    TrainerConfig tcfg_;
    std::unique_ptr<BatchEnv> env_;
    EnvFactory make_eval_;
    std::unique_ptr<Learner> learner_;
    std::unique_ptr<ReplayRing> ring_;
    std::unique_ptr<PolicySnapshot> snapshot_;
    std::unique_ptr<BatchStorage> batch_;
    int N_ = 0, obs_dim_ = 0, C_ = 0, K_ = 0;

    // acting: its own policy copy and cache (the learner's caches belong to the learn node)
    std::vector<float> act_params_;
    std::uint64_t act_version_ = 0;
    nn::PolicyCache<float> act_cache_;
    std::vector<float> eps_, uni_;

    // per-tick buffers
    std::vector<float> obs_, next_obs_, final_obs_, reward_, ac_, logp_d_, logp_c_;
    std::vector<std::int32_t> ad_;
    std::vector<std::uint8_t> term_, trunc_, success_;
    std::vector<double> ep_return_;
    std::vector<std::int64_t> ep_id_;
    std::vector<float> ins_next_obs_;
    std::vector<double> sel_count_, rho_sum_;  // collapse monitor accumulators (act_step → commit)
    double rho_rows_ = 0;
    std::vector<std::int64_t> ins_ep_;

    // counters and streams
    std::int64_t env_steps_ = 0, updates_ = 0, episodes_ = 0, ticks_ = 0, next_eval_ = 0, next_ckpt_ = 0;
    std::uint64_t committed_ = 0;
    RngStream act_rng_, sample_rng_;
    std::vector<double> recent_returns_;  // ring of the last 100 training returns
    std::size_t recent_pos_ = 0;
    UpdateStats last_;
    double env_s_ = 0, learn_s_ = 0, eval_s_ = 0, ckpt_s_ = 0, wall0_ = 0, wall_offset_ = 0,
           last_progress_ = 0;
    TrainMetrics last_metrics_;
    bool stop_ = false;
    // release/acquire stamps at every cross-thread handoff of a tick: oneTBB's own synchronisation
    // lives in an uninstrumented library, and these make the order visible to ThreadSanitizer
    // (a few atomics per tick; the handoffs themselves are the flow graph's)
    std::atomic<std::int64_t> slices_done_{0}, act_done_{0}, learn_done_{0}, commit_done_{0};
    std::int64_t stop_at_ = 0;
};

}  // namespace hsac::rl
