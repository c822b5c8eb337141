// The Hybrid SAC learner: twin critics (or an ensemble of N, REDQ-style) with targets, the hybrid
// policy, two temperatures, and the
// update step of algorithm.md §2.3 for every representation: one discrete component (cases 1–5 and
// their mixes with independent continuous actions) and several (case 6, §3.6: joint or factored
// critic heads, one temperature per component, continuous components independent). Design:
//
//   batch (s, a^d, a^c, r, s', terminated)
//     │  critic step: y = r·scale + γ(1 − terminated)·V̄(s'), V̄ from the current actor at s' and the
//     │  target critics (one multi-pass batch of Kc·B rows when the parameters depend on a^d; min
//     │  over both twins, or over a random subset of an ensemble); ½(Q_i(s, a^c)[a^d] − y)² on the
//     │  taken action only, for every critic i
//     │  actor step: fresh eps, Q̂_k = min_i Q_i(s, a_k)[k] (or the ensemble mean) on the
//     │  (just-updated) online critics,
//     │  J = Σ_k p_k (α_d logp_k + α_c ℓ_k − Q̂_k): logits through categorical_backward, parameters
//     │  pathwise through the critics' input gradients (weighted per ContWeighting)
//     │  temperature step: log α_d against H̄_d (ε-greedy entropy), log α_c against H̄_c
//     ▼  Polyak: target ← (1 − τ)·target + τ·online, every update
//
// Memory: every parameter block, Adam moment, cache and scratch buffer is allocated in the
// constructor, sized for cfg.max_batch; update() and act() allocate nothing. The class is a
// template over T = float (training, SIMD kernels) and double (finite-difference tests of the full
// losses through the same code).
#pragma once

#include <cstdint>
#include <memory>
#include <numeric>
#include <string>
#include <string_view>
#include <vector>

#include "nn/arena.h"
#include "nn/critic.h"
#include "nn/mlp_bf16.h"
#include "nn/policy.h"
#include "rl/learner_config.h"
#include "rl/rng.h"

namespace hsac::rl {

// a minibatch, row-major (B rows); action_c holds every head's normalised sample (B, C)
template <class T>
struct LearnerBatch {
    const T* obs = nullptr;                    // (B, obs_dim)
    const T* next_obs = nullptr;               // (B, obs_dim)
    const std::int32_t* action_d = nullptr;    // (B, D) (unused without a discrete component)
    const T* action_c = nullptr;               // (B, C) (unused without continuous heads)
    const T* reward = nullptr;                 // (B)
    const std::uint8_t* terminated = nullptr;  // (B)
    // staged returns (n-step and Monte-Carlo, rl/staging.h); null discount: one-step rows, γ
    StagedReturns<T> ret{};
    // prioritised replay: importance weights (B) of the rows in the critic loss (null: 1), and an
    // output (B, null: not formed) the critic step fills with each row's |Q_i(s, a) − y| averaged
    // over the critics, the rows' new priorities
    const T* weight = nullptr;
    T* td = nullptr;
};

struct UpdateStats {
    double critic_loss = 0;           // mean over both critics
    double actor_loss = 0;            // J of the last actor step
    double q_mean = 0;                // mean Q_1(s, a)[a^d] of the batch
    double alpha_d = 0, alpha_c = 0;  // after the step (means over per-component / per-action alphas)
    double entropy_d = 0;             // mean discrete entropy (Σ over components)
    double entropy_c = 0;             // mean Σ_k p_k (−ℓ_k)
    double critic_grad_norm = 0, actor_grad_norm = 0;
    bool actor_stepped = false;
};

// the target critics of update u of a run with this seed: M distinct members of N, ascending (all of
// them when M = N), from splitmix64 of (seed, u) alone, so a resumed run draws the same subsets
void critic_subset_draw(int* out, std::uint64_t seed, std::uint64_t u, int N, int M);

template <class T>
class LearnerT {
public:
    explicit LearnerT(const LearnerConfig& cfg);
    LearnerT(const LearnerT&) = delete;
    LearnerT& operator=(const LearnerT&) = delete;

    // one full update (critic, actor and temperatures every policy_delay-th call, Polyak), drawing
    // its noise from the learner's own stream: deterministic for a seed
    UpdateStats update(const LearnerBatch<T>& batch, int B);

    // The pieces, with the noise supplied (tests). Each zeroes and fills its gradient block and
    // returns the loss: critic_grads the sum of every critic's loss (each descends its own) (eps_next
    // (B, C) for the sample at s'); actor_grads the actor objective J at eps (B, C), the critics held fixed;
    // the temperature gradients use the policy quantities of the last actor_grads.
    double critic_grads(const LearnerBatch<T>& batch, int B, const T* eps_next);
    double actor_grads(const LearnerBatch<T>& batch, int B, const T* eps);
    void alpha_grads(int B);

    // Action selection for B ≤ max_batch states (no allocation): a_d (B, D) and the normalised
    // continuous actions b (B, C) (what the replay stores) and a_env (B, C) in environment units;
    // any of the three may be null. Stochastic mode draws from rng. Shares its caches with update():
    // never call both at once on one learner (the trainer acts through its own PolicySnapshot copy).
    void act(std::int32_t* a_d, T* b, T* a_env, const T* obs, int B, ActMode mode, RngStream& rng);

    // The soft value the critic step bootstraps from, V̄(s) = Σ_k π_k (min_i Q̄_i − α_d log π_k −
    // α_c ℓ_k), of B ≤ max_batch states with the current actor and the target critics; eps (B, C)
    // is the continuous noise (unused without continuous heads). For the bootstrapped tails of
    // truncated Monte-Carlo returns. Shares caches with update(): never call both at once.
    void soft_values(T* v, const T* obs, int B, const T* eps);

    // the weights (w_d, w_c) of the staged entropy penalties (losses.h staged_targets) now
    void penalty_weights(T* w_d, T* w_c) const;

    // parameter blocks (params, grads) and their sizes
    T* actor_params() { return actor_.p; }

    T* actor_grad() { return actor_.g; }

    // the weights that evaluations, model selection and policy files read: the averaged actor with
    // actor_ema > 0, else the actor's own (actor_size values either way)
    const T* policy_params() const { return actor_avg_.empty() ? actor_.p : actor_avg_.data(); }

    std::size_t actor_size() const { return actor_.n; }

    T* critic_params() { return critic_.p; }

    const nn::Critic& critic() const { return critic_net_; }

    T* critic_grad() { return critic_.g; }

    std::size_t critic_size() const { return critic_.n; }

    T* target_params() { return target_.data(); }

    const nn::Policy& policy() const { return policy_; }

    const nn::ActionLayout& layout() const { return policy_.lay; }

    const LearnerConfig& config() const { return cfg_; }

    double alpha_d() const;  // mean over the per-component temperatures
    double alpha_d(int i) const;
    double alpha_c() const;  // mean over the per-action temperatures
    double alpha_c(int k) const;

    // the temperature steps' targets: H̄_d summed over the discrete components (as entropy_d is; 0
    // without one), and H̄_c averaged over the continuous temperatures
    double target_entropy_d() const { return std::accumulate(target_d_.begin(), target_d_.end(), 0.0); }

    double target_entropy_c() const {
        return std::accumulate(target_c_.begin(), target_c_.end(), 0.0) / double(target_c_.size());
    }

    // temperature gradients of the last alpha_grads: [log α_d (1, or D per component), log α_c (1 or Kc)]
    const std::vector<double>& alpha_grad() const { return alpha_g_; }

    std::uint64_t updates() const { return updates_; }

    // whether the update runs bf16 products, and why not when bf16 was asked for and cannot run
    // ("" otherwise)
    bool bf16() const { return bf16_; }

    const std::string& precision_note() const { return precision_note_; }

    // the name of the first piece of state holding a non-finite value ("actor params", "critic adam
    // v", "target critics", "temperatures", ... as load_state names them) with that value in *value,
    // or "" when all are finite; O(parameters), for the trainer's checks before a checkpoint
    std::string nonfinite_state(double* value) const;

    // every piece of state (parameters, targets, Adam moments and steps, temperatures, counters,
    // RNG position) as one versioned blob with a checksum, and back. load_state throws
    // std::runtime_error naming the problem (wrong magic, version, shape or checksum) and leaves
    // the learner unchanged on failure.
    std::string save_state() const;
    void load_state(std::string_view blob);

private:
    // a parameter block with its gradient and Adam moments
    struct Block {
        std::size_t n = 0;
        T *p = nullptr, *g = nullptr, *m = nullptr, *v = nullptr;
        std::int64_t t = 0;
        nn::Workspace<T> mem;
    };

    // one shard's caches, scratch and gradient outputs (shard 0 writes the blocks' own gradients)
    struct Work {
        nn::PolicyCache<T> pc;
        nn::CriticCache<T> cc;
        nn::Workspace<T> mem;
        std::vector<T*> dq;  // per critic: the upstream of its backward
        T *slots = nullptr, *qmin = nullptr, *dqhat = nullptr, *dqnone = nullptr, *v = nullptr, *y = nullptr;
        T *dsample = nullptr, *dp = nullptr, *dlogp = nullptr, *dellk = nullptr, *ell = nullptr;
        T *alpha_ck = nullptr, *alpha_di = nullptr;
        T *cg = nullptr, *ag = nullptr;
        double q_mean = 0, entropy_d = 0, entropy_c = 0;
        std::vector<double> alpha_g;
        std::vector<kernels::bf16> bf_scratch;  // the bf16 passes' scratch (precision = bf16)
    };

    void block_create(Block& blk, std::size_t n);
    void work_create(Work& w, int rows, bool first);
    void adam(Block& blk, float lr);
    // f(begin, end) over [0, n), in parallel chunks when the update is sharded
    template <class F>
    void ranges(std::size_t n, F&& f) const;
    // runs piece(work, rows, n, eps) on every shard's rows and combines the results and the
    // critic (critic = true) or actor gradients into the block, weighted by rows
    template <class F>
    double sharded(const LearnerBatch<T>& batch, int B, const T* eps, bool critic, F&& piece);
    double shard_weight(int sh, int B) const;

    // one past the last row of shard sh of a B-row batch (sh = −1: 0); shard sh is
    // [shard_end(sh − 1), shard_end(sh))
    int shard_end(int sh, int B) const { return (sh + 1) * B / static_cast<int>(sh_.size()); }

    // pre-packed weights: 0 actor, 1 critic, 2 target; valid until their parameters change
    const T* packed(int i) const {
        return pack_ok_[std::size_t(i)] && !bf16_ ? packs_[std::size_t(i)].data() : nullptr;
    }

    void prepack(bool actor, bool critic, bool target);
    // precision = bf16: w's caches run on the actor's pack and the online (target = false) or
    // target critics' packs, made current first (a no-op inside an update, which packs up front);
    // route_fp32: w's caches back to fp32
    void route_bf16(Work& w, bool target);
    void route_fp32(Work& w);
    void invalidate_packs();
    double critic_grads_on(Work& w, const LearnerBatch<T>& batch, int B, const T* eps_next);
    double actor_grads_on(Work& w, const LearnerBatch<T>& batch, int B, const T* eps);
    void alpha_grads_on(Work& w, int B);
    // the critic's slot layout (B, critic_cont) of stored samples b (B, C): every head's columns,
    // except that a Conditioned component's slot takes the head of the taken action
    void to_slots(T* dst, const T* b, const std::int32_t* taken, int B) const;
    void normals(T* dst, std::size_t n);
    // case 6 (D ≥ 2): the same steps with multi-component losses
    double critic_grads_multi(Work& w, const LearnerBatch<T>& batch, int B, const T* eps_next);
    // periodic resets: the last reset_layers layers of the actor and both critics redrawn
    void reset_layers();
    // MP-DQN's initial parameter policy on the actor's mean outputs (cfg.init_params)
    void init_param_policy();
    // the discrete target's ε at update u, and the targets H̄_d set from it
    double target_eps(std::uint64_t u) const;
    // lr at update u under the lr_decay schedule
    float scheduled_lr(float lr, std::uint64_t u) const;
    void discrete_targets(std::uint64_t u);
    // w.v = V̄(next_obs) (the target network's soft value of the current actor)
    void target_values(Work& w, const T* next_obs, int B, const T* eps_next);
    // w.y: the TD targets of the batch from w.v (one-step or staged returns)
    void targets(Work& w, const LearnerBatch<T>& batch, int B);
    double actor_grads_multi(Work& w, const LearnerBatch<T>& batch, int B, const T* eps);
    // ell (B) of the single independent continuous sample, gathered from the policy cache
    const T* ell_column(Work& w, int B);
    // discrete entropies summed over components, per row: Σ_i H_i
    double entropy_sum(const Work& w, int b) const;
    // td (B, null: nothing) summed over the critics → their mean
    void mean_td(T* td, int B) const;
    // subset_ = the target's critics of update u (critic_subset_draw)
    void draw_subset(std::uint64_t u);
    // the actor step over the ensemble: w.qmin (n) = the min or mean of the members' qsel (n each);
    // after the loss has put dJ/dQhat in w.dqhat, each member's share of it into w.dq
    void ensemble_q(Work& w, std::size_t n);
    void ensemble_dq(Work& w, std::size_t n);

    LearnerConfig cfg_;
    nn::Policy policy_;
    nn::Critic critic_net_;
    int Kc_ = 1, C_ = 0, obs_ = 0, cc_ = 0;
    int D_ = 0, nd_ = 1;  // discrete components; discrete temperatures (max(D, 1))
    MultiDiscrete md_;
    std::vector<int> md_k_, md_off_;
    Block actor_, critic_;
    std::vector<T> target_;
    std::vector<T> actor_avg_;  // actor_ema > 0: the averaged actor (empty otherwise)
    std::vector<double> log_alpha_, alpha_m_, alpha_v_, alpha_g_;
    std::int64_t alpha_t_ = 0;
    std::vector<double> target_d_;  // per discrete component
    std::vector<double> target_c_;
    std::vector<int> subset_;  // the target critics of this update (draw_subset)
    // precision = bf16: every network's bf16 packs (valid while pack_ok_ says so)
    bool bf16_ = false;
    std::string precision_note_;
    nn::MlpBf16 bf_actor_;
    std::vector<nn::MlpBf16> bf_critic_, bf_target_;
    std::uint64_t updates_ = 0;
    RngStream rng_;

    // shards (shard 0 sized for max_batch) and shared scratch
    std::vector<std::unique_ptr<Work>> sh_;
    std::vector<double> shard_out_;
    std::vector<T> packs_[3];
    bool pack_ok_[3] = {false, false, false};
    nn::Workspace<T> scratch_;
    T *eps_a_ = nullptr, *eps_b_ = nullptr, *tmp_p_ = nullptr, *tmp_logp_ = nullptr;
    std::vector<std::int32_t> tmp_ad_, cand_;
    std::vector<T> reset_tmp_;  // a fresh draw of a block (periodic resets; empty without them)
};

using Learner = LearnerT<float>;

}  // namespace hsac::rl
