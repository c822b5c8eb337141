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

// DQN-style critic loss at the taken action only: returns mean_b ½(q[b, a_b] − y_b)² and writes
// dq (B, K) = (q[b, a_b] − y_b)/B at a_b, 0 elsewhere.
template <class T>
T critic_loss(T* dq, const T* q, const std::int32_t* action, const T* y, int B, int K);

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

}  // namespace hsac::rl
