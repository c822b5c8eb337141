// Hybrid SAC losses over a batch, with their hand-written gradients (algorithm.md §2.2–§2.3, §6,
// §7.6–§7.7). Network-free: every function reads per-row, per-discrete-action arrays and writes the
// gradients that the learner back-propagates through the actor and critic networks.
//
// Shapes: B rows, K discrete actions (one discrete component). p, logp (B, K) come from
// kernels::categorical_forward; ell (B, K) is the log-density of the continuous sample drawn for
// action k in row b (all k share one sample when the continuous part does not depend on k); q1, q2,
// qmin (B, K) are critic outputs at those samples. ell may be null when there is no continuous part
// (case 1). alpha_c has K entries (equal unless per-action temperatures are on). Row-major, packed.
// Templates are instantiated for float (training) and double (finite-difference tests).
#pragma once

#include <cstdint>

namespace hsac::rl {

// how the continuous actor and temperature terms weight discrete action k (algorithm.md §7.7)
enum class ContWeighting : int {
    Paper = 0,           // w_k = p_k: the joint objective, exactly
    Floor = 1,           // w_k = max(p_k, floor)
    Mixture = 2,         // w_k = (1 − mix)·p_k + mix/K
    Uniform = 3,         // entropy term 1/K, Q term p_k
    PerActionAlpha = 4,  // w_k = p_k, one temperature per discrete action, each with its own target
};

struct ContWeightingConfig {
    ContWeighting mode = ContWeighting::Paper;
    double floor = 0.1 / 3.0;  // Floor: w_min (≈ 0.1/K)
    double mix = 0.2;          // Mixture: lambda
};

// the entropy of an epsilon-greedy policy over K actions: the default discrete target entropy
// (algorithm.md §4; 0.291 for K = 3, eps = 0.1)
double epsgreedy_entropy(int K, double eps);

// per-row weights of the continuous entropy term (w_ent) and of the Q term (w_q) in the continuous
// actor gradient, each (B, K), written
template <class T>
void cont_weights(T* w_ent, T* w_q, const T* p, const ContWeightingConfig& cfg, int B, int K);

// soft value, exact over the discrete actions: v[b] = Σ_k p_k (qmin_k − alpha_c[k]·ell_k) − alpha_d Σ_k p_k
// logp_k. v (B) is written; ell may be null.
template <class T>
void soft_value(T* v, const T* p, const T* logp, const T* qmin, const T* ell, T alpha_d, const T* alpha_c,
                int B, int K);

// TD targets y = reward_scale·r + gamma·(1 − terminated)·vbar (bootstraps through truncation:
// only true terminals stop it). y (B) is written.
template <class T>
void td_targets(T* y, const T* r, const std::uint8_t* terminated, const T* vbar, T gamma, T reward_scale,
                int B);

// The staged-return columns of a minibatch (rl/staging.h), (B) each.
template <class T>
struct StagedReturns {
    const T* discount = nullptr;  // γ^m: s' lies m steps after s (m = 1 for one-step rows)
    const T* pen_d = nullptr;     // entropy penalties of the m − 1 intermediate steps (see staging.h)
    const T* pen_c = nullptr;
    const T* mc_return = nullptr;  // G: reward_scale · Σ γ^k r (+ the bootstrapped tail), critic units
    const T* mc_pen_d = nullptr;   // entropy penalties of every later step of the episode
    const T* mc_pen_c = nullptr;
};

// Targets from staged returns, per row b:
//   y1 = reward_scale·r − w_d·pen_d − w_c·pen_c + (terminated ? 0 : discount·vbar)
//   y  = β·(mc_return − w_d·mc_pen_d − w_c·mc_pen_c) + (1 − β)·y1
// (w_d, w_c) weigh the penalties: (α_d, α_c) now for penalties stored as log-probability sums,
// (1, 1) for penalties stored with the temperatures of collection time, (0, 0) for none. With
// β = 0 the Monte-Carlo columns are not read. y (B) is written.
template <class T>
void staged_targets(T* y, const T* r, const std::uint8_t* terminated, const T* vbar,
                    const StagedReturns<T>& s, T reward_scale, T w_d, T w_c, T beta, int B);

// DQN-style critic loss at the taken action only: returns mean_b ½ w_b (q[b, a_b] − y_b)² and writes
// dq (B, K) = w_b (q[b, a_b] − y_b)/B at a_b, 0 elsewhere; w_b = weight[b] (importance weights of
// prioritised replay), or 1 when weight is null. td (B, null: skipped) += |q[b, a_b] − y_b|.
template <class T>
T critic_loss(T* dq, const T* q, const std::int32_t* action, const T* y, int B, int K,
              const T* weight = nullptr, T* td = nullptr);

// Actor loss J = mean_b Σ_k p_k (alpha_d logp_k + alpha_c[k] ell_k − min(q1_k, q2_k)), returned (the
// joint objective, for logging whatever the weighting). Gradients written, each (B, K):
//   dp, dlogp: the logit gradient's inputs for kernels::categorical_backward, which turns them into
//     dJ/dl_j = p_j (c_j − Σ_k p_k c_k)/B with c_k = alpha_d logp_k − Qhat_k (+ alpha_c[k] ell_k when
//     include_cont_in_discrete; the paper's variant leaves it out);
//   dell = alpha_c[k]·w_ent_k/B (null when ell is null);
//   dq1, dq2 = −w_q_k/B on the smaller critic (ties go to critic 1), 0 on the other.
// With ContWeighting::Paper and include_cont_in_discrete these are exactly ∇J (finite-difference
// tested); otherwise they are the gradient of the documented surrogate with p held constant in the
// continuous terms and ell, Qhat held constant in the discrete one.
template <class T>
T actor_loss(T* dp, T* dlogp, T* dell, T* dq1, T* dq2, const T* p, const T* logp, const T* ell, const T* q1,
             const T* q2, T alpha_d, const T* alpha_c, bool include_cont_in_discrete,
             const ContWeightingConfig& cfg, int B, int K);

// dL/dlog(alpha_d) for L = log(alpha_d)·mean_b(H_b − target): mean_b(entropy_b) − target
template <class T>
double alpha_d_grad(const T* entropy, double target, int B);

// dL/dlog(alpha_c) for L = log(alpha_c)·(Ĥ − target). Shared temperature: g[0] = mean_b Σ_k w_ent_k(−ell_k)
// − target[0]. PerActionAlpha: g[k] = mean_b(−ell_k) − target[k] for each k. g has 1 or K entries.
template <class T>
void alpha_c_grad(double* g, const T* p, const T* ell, const double* target, const ContWeightingConfig& cfg,
                  int B, int K);

// ---- several discrete components (case 6, algorithm.md §3.6) ----------------------------------
//
// D ≥ 2 components with K_i actions; the continuous part (if any) is independent of the discrete
// choice: one sample per row with log-density ell (B). p, logp are component-major (component i is
// (B, K_i) at p + B·off[i], as nn::PolicyCache lays them out). Critic outputs q (B, n_out):
//   Joint (6a, exact): n_out = Π K_i, joint action a at Σ_i a_i Π_{j>i} K_j (last component fastest);
//   Factored (6b, branching heads): n_out = Σ K_i, component i's block at off[i]; each head is
//     regressed on the same target and approximates the marginal E_{a_−i}[Q | a_i].
// Temperatures: one alpha_d[i] per component (each against its own target entropy), one alpha_c.
struct MultiDiscrete {
    int D = 0;
    const int* K = nullptr;    // (D)
    const int* off = nullptr;  // (D) first logit of each component (= its factored block)
    bool joint = true;
    int n_out = 0;  // Π K_i (joint) or Σ K_i (factored)
};

// joint output index of the row-major action tuple a (D entries)
int multi_joint_index(const MultiDiscrete& md, const std::int32_t* a);

// soft value v (B), exact over the discrete actions:
//   joint:    Σ_a Π_i p_i(a_i) qmin[a] − alpha_c ell + Σ_i alpha_d[i] H(p_i)
//   factored: (1/D) Σ_i Σ_k p_i(k) qmin_i(k) − alpha_c ell + Σ_i alpha_d[i] H(p_i)
// (ell may be null: no continuous part)
template <class T>
void multi_soft_value(T* v, const T* p, const T* logp, const T* qmin, const T* ell, const T* alpha_d,
                      T alpha_c, const MultiDiscrete& md, int B);

// critic loss at the taken action tuple a (B, D): joint ½(q[a] − y)², factored Σ_i ½(q_i[a_i] − y)²,
// each row weighted by weight[b] (null: 1), mean over the batch; dq (B, n_out) written (zero except
// at the taken entries); td (B, null: skipped) += |q[a] − y| (factored: the mean over the heads)
template <class T>
T multi_critic_loss(T* dq, const T* q, const std::int32_t* a, const T* y, const MultiDiscrete& md, int B,
                    const T* weight = nullptr, T* td = nullptr);

// Actor objective, returned, with Qhat = min(q1, q2) element-wise:
//   joint:    J = mean_b [ Σ_i alpha_d[i] Σ_k p_i logp_i + alpha_c ell − Σ_a Π_i p_i(a_i) Qhat[a] ]
//   factored: J = mean_b Σ_i [ Σ_k p_i(k) (alpha_d[i] logp_i(k) − Qhat_i(k)) + alpha_c ell ]
//             (the per-component losses of §3.6 summed, each with the continuous term: the
//             continuous part is D × the mean-of-heads SAC objective, the logits see the unscaled Q_i)
// Both are multilinear in the p_i, so ∂J/∂p_i(k) (others held) is the exact gradient: for the joint
// head it is alpha_d[i] logp_i(k) − Qm_i(k), Qm_i the marginal of Qhat under the other components.
// Writes dp, dlogp (component-major like p), dell (B) (null without continuous part), dq1, dq2
// (B, n_out) on the smaller twin (ties go to critic 1).
template <class T>
T multi_actor_loss(T* dp, T* dlogp, T* dell, T* dq1, T* dq2, const T* p, const T* logp, const T* ell,
                   const T* q1, const T* q2, const T* alpha_d, T alpha_c, const MultiDiscrete& md, int B);

}  // namespace hsac::rl
