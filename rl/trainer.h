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
// - Action spaces: any the learner takes, several discrete components included. The env gets ad
//   (N, max(D, 1)) and ac (N, max(C, 1)); warm-up draws one uniform action per component; a
//   transition's logp_d is the sum over components; the collapse monitor counts per component.
// - Nothing on the hot path allocates, locks or makes a per-row virtual call (BatchEnv is called
//   once per slice).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "nn/blob.h"
#include "rl/acting.h"
#include "rl/batch_env.h"
#include "rl/collapse_monitor.h"
#include "rl/episode_book.h"
#include "rl/evaluate.h"
#include "rl/learner.h"
#include "rl/policy_snapshot.h"
#include "rl/priority_tree.h"
#include "rl/replay_ring.h"
#include "rl/rng.h"
#include "rl/staging.h"

namespace hsac::rl {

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
    // n-step returns: each row bootstraps from the state n steps on (rl/staging.h); with nstep > 1
    // or the learner's mc_beta > 0, episodes are staged and enter the replay when they end
    int nstep = 1;
    // prioritised replay (Schaul et al. 2016, proportional; rl/priority_tree.h): rows drawn with
    // probability p_i / Σ p, p_i = (|δ_i| + per_eps)^per_alpha after each row's last update (new
    // rows: the largest priority so far), stratified over the batch; the critic loss weighs row i by
    // (n·P(i))^−β / max over the batch, β from per_beta to 1 over per_beta_updates updates (0: fixed)
    double per_alpha = 0.0;  // 0: uniform replay
    double per_beta = 0.4;
    std::int64_t per_beta_updates = 0;
    double per_eps = 1e-6;
    // mirror augmentation: every second row of each update's batch (rows 1, 3, 5, ...) is reflected
    // by the task's symmetry (envs/registry.h EnvMirror) before the update: these observation columns
    // of obs and next_obs and these parameter columns of action_c change sign, the reward, discrete
    // action and returns stay. The replay keeps what happened; the rows sampled are uniform, so each
    // update sees half of them reflected. Prioritised replay orders a batch's rows by their place in
    // the replay, so there each row is reflected with probability 1/2 instead, by bits of
    // splitmix64(seed, update). Off when mirror is false; apps fill the columns from the env
    bool mirror = false;
    std::vector<int> mirror_obs, mirror_params;
    std::uint64_t seed = 0;
};

void trainer_config_validate(const TrainerConfig& cfg);

// TrainerConfig::mirror's reflection, in place: in rows 1, 3, 5, ... < rows of v (which null), or in
// the rows b with which[b] != 0, the obs_cols of obs and next_obs (obs_dim wide) and the param_cols
// of action_c (cont_dim wide) change sign
void mirror_rows(const BatchView& v, int rows, int obs_dim, int cont_dim, const std::vector<int>& obs_cols,
                 const std::vector<int>& param_cols, const std::uint8_t* which = nullptr);

// which[b] for b < rows: independent fair bits from splitmix64 of (seed, update), for mirror_rows
void mirror_draw(std::uint8_t* which, int rows, std::uint64_t seed, std::uint64_t update);

// one row of the learning curve (metrics.csv)
struct TrainMetrics {
    std::int64_t env_steps = 0, updates = 0, episodes = 0;
    double wall_s = 0;
    EvalResult eval;
    double train_return_mean = 0;   // over the last 100 training episodes
    UpdateStats last;               // the last update's statistics
    double target_entropy_d = 0;    // the discrete target entropy of the last update (it may anneal)
    double env_s = 0, learn_s = 0;  // time spent in act_step and learn so far (the overlap ratio)
    double eval_s = 0, ckpt_s = 0;  // time spent in evaluations and checkpoint writes (serial)
    // the parameter-collapse monitor (algorithm.md §7.7, rl/collapse_monitor.h), over the policy's
    // own training actions since the previous evaluation (warm-up excluded): how often each discrete
    // action was chosen (Σ K_i, component-major: component 0's K_0 actions, then component 1's, ...)
    // and each Gaussian head's mean bounded log-std (H heads, averaged over its dims)
    std::vector<double> action_freq, head_log_std;
    // a batch that acts on its own (dist/: MPI actors), over the rows since the previous evaluation
    bool remote_acting = false;
    ActingLag acting;
};

// A run that diverged: a loss, the batch's mean Q or a gradient norm of the tick's last update, or
// the actor's parameters (before an evaluation; before a checkpoint, any parameter, target or Adam
// moment of the learner) became non-finite, or the critic
// loss left every reachable range. Trainer::run throws it at the end of the first tick (or before the
// evaluation or checkpoint) that shows it, before the diverged state is published to the acting
// policy, evaluated or checkpointed: the newest checkpoint written is the last good state. what():
// "<quantity> is <value> at update <u> (env steps <s>)".
class DivergenceError : public std::runtime_error {
public:
    DivergenceError(std::string quantity, double value, std::int64_t update, std::int64_t env_steps);

    const std::string& quantity() const { return quantity_; }

    std::int64_t update() const { return update_; }

    std::int64_t env_steps() const { return env_steps_; }

private:
    std::string quantity_;
    std::int64_t update_ = 0, env_steps_ = 0;
};

// evaluation: a fresh env batch for a seed (called once per evaluation, not on the hot path)
using EnvFactory = std::function<std::unique_ptr<BatchEnv>(std::uint64_t seed, int n)>;

class Trainer;

// the hooks apps/ plugs in: metrics rows, progress lines and checkpoint writes
struct TrainerHooks {
    std::function<void(const TrainMetrics&)> on_eval;
    std::function<void(const TrainMetrics&)> on_progress;  // about once a second
    // a checkpoint is due: the trainer's state is whole (save_state or save_state_to it)
    std::function<void(const Trainer& trainer, std::int64_t env_steps)> on_checkpoint;
};

// The trainer sequences the graph's nodes; the state each node owns is a plain struct of its own:
// acting (act_step), the tick's env I/O (act_step writes, commit reads), the learn node's minibatch
// and stream, the collapse monitor (act_step adds, evaluations take), episode book-keeping,
// counters and timers (commit).
class Trainer {
public:
    Trainer(const LearnerConfig& lcfg, const TrainerConfig& tcfg, std::unique_ptr<BatchEnv> env,
            EnvFactory make_eval);
    ~Trainer();
    Trainer(const Trainer&) = delete;
    Trainer& operator=(const Trainer&) = delete;

    // trains until a budget is met (or stop_at, if smaller and > 0), then runs the final evaluation
    // when the budget is reached; returns the last metrics. Throws DivergenceError (see there).
    TrainMetrics run(const TrainerHooks& hooks, std::int64_t stop_at = 0);

    // evaluate_policy of the learner's current policy weights (the averaged actor with actor_ema, else
    // the actor) on fresh envs from the EnvFactory
    // (evaluate_num_envs(eval_envs, episodes) of them), in the configured eval_mode
    EvalResult evaluate(int episodes, std::uint64_t seed);

    // the whole training state (learner, ring contents, envs, counters, streams) as one blob
    std::string save_state() const;

    // the same blob as a string field of w, written in place (a checkpoint nests it without copying
    // the replay)
    void save_state_to(nn::BlobWriter& w) const;

    // FNV-1a of the state save_state writes, with its timers zeroed: equal for two runs that computed
    // the same (a resumed run and an uninterrupted one), whatever their wall times
    std::uint64_t state_hash() const;
    // Every field is checked against this trainer's config and spec (shapes, actions < K, finite
    // values, counters consistent with each other and with the replay); a bad one is refused with
    // std::runtime_error naming it, and the trainer is left unchanged.
    void load_state(const std::string& blob);

    Learner& learner() { return *learner_; }

    // the action layout acted in (D discrete components: BatchEnv gets max(D, 1) per env)
    const nn::ActionLayout& layout() const { return learner_->layout(); }

    std::int64_t env_steps() const { return count_.env_steps; }

    std::int64_t episodes() const { return book_.episodes; }

    // rows waiting in per-episode staging (0 when rows go straight to the ring)
    std::int64_t staged_rows() const { return stage_.rows ? staging_rows(*stage_.rows) : 0; }

    // rows inserted into the replay so far (env steps minus staged rows)
    std::uint64_t committed() const { return count_.committed; }

    // a budget is met: the run is over (its final evaluation is done)
    bool finished() const;

    // false after load_state of a distributed run's checkpoint (kEnvStateAbsent or
    // kEnvStateRemoteMagic) into envs of this process's own: the learner, replay and counters are
    // back, the envs are fresh ones
    bool env_state_restored() const { return env_restored_; }

private:
    void write_state(nn::BlobWriter& w, bool timers) const;  // the fields after magic and version

    // one tick's env I/O (N rows; ad (N, max(D, 1)), ac (N, max(C, 1)))
    struct Tick {
        std::vector<float> obs, next_obs, final_obs, reward, ac, logp_d, logp_c;
        std::vector<std::int32_t> ad;
        std::vector<std::uint8_t> term, trunc, success;
        std::vector<std::uint8_t>
            live;  // rows with an env behind them (all, unless a self-acting batch lost some)
        std::int64_t live_rows = 0;  // how many
        // the live rows packed together for the replay (a self-acting batch that lost envs only)
        std::vector<float> pk_obs, pk_next_obs, pk_ac, pk_reward, pk_logp_d, pk_logp_c;
        std::vector<std::int32_t> pk_ad;
        std::vector<std::uint8_t> pk_term, pk_trunc;
        std::vector<std::int64_t> pk_ep;
        std::vector<float> ins_next_obs;  // the transitions' s': final_obs where an episode ended
        std::vector<std::int64_t> ins_ep;
    };

    // the learn node's own state
    struct Learn {
        std::unique_ptr<BatchStorage> batch;
        RngStream rng{0, 0};  // minibatch draws
        UpdateStats last;
        // prioritised replay (null tree: uniform): the batch's transition numbers, importance
        // weights and |δ| (sized once)
        std::unique_ptr<PriorityTree> tree;
        std::vector<std::uint64_t> seq;
        std::vector<float> weight, td;
        std::vector<double> prio;        // the drawn rows' priorities
        std::vector<double> point;       // the stratified draws, then the new priorities
        std::vector<std::size_t> leaf;   // their leaves (PriorityTree::find_many / set_many)
        std::vector<std::uint8_t> flip;  // mirror with prioritised replay: the rows reflected
    };

    struct Counters {
        std::int64_t env_steps = 0, updates = 0, ticks = 0, next_eval = 0, next_ckpt = 0;
        std::uint64_t committed = 0;  // rows inserted into the ring (learn samples below it)
    };

    // per-episode staging (null when rows go straight to the ring) and the truncated tails' V̄
    struct Stage {
        std::unique_ptr<Staging> rows;
        std::vector<float> tail_obs, tail_eps, tail_v;
        RngStream rng{0, 0};  // the tails' continuous noise
    };

    // seconds: spent in the nodes, and the run's wall clock (across resumes)
    struct Timers {
        double env_s = 0, learn_s = 0, eval_s = 0, ckpt_s = 0;
        double wall0 = 0, wall_offset = 0, last_progress = 0;
    };

    void act_step();
    void learn();
    void commit(const TrainerHooks& hooks);
    // the tick's rows into the ring: straight, or through staging as their episodes end
    void insert_tick();
    // the live rows of a tick whose self-acting batch lost envs, packed, into the ring
    void insert_live_rows();
    // prioritised replay: a batch drawn from the tree into the learn batch (seqs, importance
    // weights), and the priorities of the rows just inserted / just updated
    void sample_prioritised(const BatchView& v, std::uint64_t end);
    void prioritise_new(std::uint64_t from, std::uint64_t to);
    void prioritise_batch();
    // records the first divergence (see DivergenceError) and stops the run; true if diverged
    bool diverged_stats();
    // the actor's parameters (before an evaluation), and with whole the learner's entire state
    // (before a checkpoint)
    bool diverged_params(bool whole);
    // the metrics row of now (no evaluation, no collapse monitor)
    TrainMetrics metrics(double now) const;
    ReplaySpec replay_spec() const;
    StagingSpec staging_spec() const;

    LearnerConfig lcfg_;
    TrainerConfig tcfg_;
    std::unique_ptr<BatchEnv> env_;
    EnvFactory make_eval_;
    std::unique_ptr<Learner> learner_;
    std::unique_ptr<ReplayRing> ring_;
    std::unique_ptr<PolicySnapshot> snapshot_;
    int N_ = 0, obs_dim_ = 0;
    int cd_ = 1, dd_ = 1;             // columns of ac and ad per env: max(C, 1), max(D, 1)
    std::vector<int> action_bounds_;  // K_i per ad column (1 for the zero column when D = 0)

    ActingState act_;
    Tick tick_;
    Learn learn_;
    Stage stage_;
    CollapseMonitor monitor_;
    EpisodeBook book_;
    Counters count_;
    Timers time_;
    TrainMetrics last_metrics_;
    bool stop_ = false;
    bool env_restored_ = true;
    std::int64_t stop_at_ = 0;
    std::unique_ptr<DivergenceError> diverged_;  // set by commit, thrown by run
    // release/acquire stamps at every cross-thread handoff of a tick: oneTBB's own synchronisation
    // lives in an uninstrumented library, and these make the order visible to ThreadSanitizer
    // (a few atomics per tick; the handoffs themselves are the flow graph's)
    std::atomic<std::int64_t> slices_done_{0}, act_done_{0}, learn_done_{0}, commit_done_{0};
};

}  // namespace hsac::rl
