// The hybrid policy: one MLP torso whose last layer is the head for every action representation,
// followed by the categorical and squashed-Gaussian stages (with optional radial flows per head).
//
//   obs ─► MLP ─► [ logits (n_logits) | mean (C) | raw log-std (C) ]
//                     │                    │
//        categorical per component     u = mean + σ·eps ─► flows (per head) ─► b = tanh(z) ─► a = bounds(b)
//        p, logp, entropy              ell_h = Σ (Gaussian eps-form + squash) − Σ log-det   per head
//                                      ellk_k = Σ of the heads that action k uses (all when independent)
//
// Output layouts (all in the cache, valid until the next forward on it):
// - p, logp: component-major blocks, component i is (B, K_i) packed at offset B·logit_off[i]
//   (for one discrete component simply (B, K)); entropy: (D, B), component i at i·B;
// - sample b (normalised, what the critic takes), a_env (environment units), u, z: (B, C);
// - ell: (B, H) per head; ellk: (B, Kc) per discrete action of the conditioning component (Kc = 1
//   without discrete components) — the log-density the learner weighs by p_k.
// Log-densities are in the normalised units of b (algorithm.md §7.2). Functions are templates over
// float (SIMD kernels) and double (references, for finite-difference tests).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/dense.h"
#include "nn/action_space.h"
#include "nn/arena.h"
#include "nn/mlp.h"

namespace hsac::nn {

struct PolicySpec {
    int obs = 0;
    std::vector<int> hidden = {256, 256};
    kernels::Act act = kernels::Act::Relu;
    ActionSpace space;
    float log_std_min = -5.0f;  // smooth tanh rescale of the log-std into [min, max] (algorithm.md §7.1)
    float log_std_max = 2.0f;
    Init init = Init::Orthogonal;
    float head_gain = 0.01f;   // orthogonal gain of the head: near-uniform p and near-zero means at start
    float flow_z0_std = 0.1f;  // flow centres start at N(0, std²); flows start at the identity (y = x = 0)
    // MP-DQN's frozen passthrough layer (its initial parameter policy): empty, or C × (obs + 1)
    // row-major [W | b] in normalised action units. Each Gaussian mean gets a constant (not learned)
    // offset atanh(clamp(W_j · obs + b_j, ±kPassthroughClamp)), so a network whose mean outputs are
    // 0 acts the passthrough's parameters tanh(atanh(·)) = W_j · obs + b_j.
    std::vector<float> passthrough;
};

inline constexpr double kPassthroughClamp = 0.999;

struct Policy {
    PolicySpec spec;
    ActionLayout lay;
    Mlp net;                            // obs → [logits | mean | raw log-std]
    std::vector<std::size_t> flow_off;  // per head: its N·(m + 2) flow parameters (N = 0: unused)
    std::size_t begin = 0, end = 0;     // block range of the whole policy
    int n_head = 0;                     // network output width
};

// validates the spec (std::invalid_argument) and reserves the policy's parameters in layout
Policy policy_layout(ParamLayout& layout, const PolicySpec& spec);

// seeded initialisation of every policy parameter in params (a block of the layout)
template <class T>
void policy_init(T* params, const Policy& pol, std::uint64_t seed);

template <class T>
struct PolicyCache {
    int max_batch = 0;
    int B = 0;  // rows of the last forward
    MlpCache<T> mlp;
    T* logits = nullptr;  // component-major, like p
    T* p = nullptr;
    T* logp = nullptr;
    T* entropy = nullptr;    // (D, B)
    T* mean = nullptr;       // (B, C)
    T* lsraw = nullptr;      // raw log-std head outputs (B, C)
    T* rho = nullptr;        // bounded log-std (B, C)
    T* u = nullptr;          // Gaussian sample (B, C)
    T* lg = nullptr;         // per-element Gaussian log-density terms (B, C)
    T* z = nullptr;          // after the flows (B, C)
    T* b = nullptr;          // tanh(z): the normalised action (B, C)
    T* ls = nullptr;         // per-element squash terms (B, C)
    T* a_env = nullptr;      // environment units (B, C)
    T* ell = nullptr;        // (B, H)
    T* ellk = nullptr;       // (B, Kc)
    std::vector<T*> zs;      // per head with flows: state stack ((N + 1), m, B)
    std::vector<T*> logdet;  // per head with flows: (B)
    const T* eps = nullptr;  // the eps of the last forward (a zero block when it was null)
    T* eps_zero = nullptr;
    T* lo = nullptr;  // bounds per sample column (C)
    T* hi = nullptr;
    std::int32_t* pick = nullptr;  // (B) acting scratch
    std::vector<std::int32_t> pick_storage;
    // backward scratch
    T* dhead = nullptr;
    T* dlogits = nullptr;
    T* dell = nullptr;
    T* delem = nullptr;
    T* dz = nullptr;
    T* du = nullptr;
    T* dmean = nullptr;
    T* dlsraw = nullptr;
    T* soa_a = nullptr;  // (max_head_dims + 2, B) flow gradient scratch
    T* soa_b = nullptr;
    T* soa_c = nullptr;
    // acting: flow heads of equal (dims, flows) evaluated as one grouped stack (group g: heads
    // group_heads[group_begin[g] .. group_begin[g + 1]))
    std::vector<int> group_heads, group_begin;
    std::vector<const T*> group_params;
    T* group_zs = nullptr;
    T* group_logdet = nullptr;
    Workspace<T> mem;
};

template <class T>
PolicyCache<T> policy_cache_create(const Policy& pol, int max_batch);

// Forward pass over B ≤ max_batch observations obs (B, obs). eps (B, C) are the standard-normal
// draws of the continuous sample; null gives the deterministic sample u = mean (then through the
// flows and tanh). eps must stay alive until policy_backward. Writes every output of the cache.
// packed (optional): the torso and head weights pre-packed by nn::mlp_pack(packed, params, pol.net).
template <class T>
void policy_forward(PolicyCache<T>& cache, const T* obs, const T* eps, const T* params, const Policy& pol,
                    int B, const T* packed = nullptr);

// upstream gradients of a loss with respect to the forward outputs; every pointer may be null
// (zero) and each has the layout of the output it differentiates
template <class T>
struct PolicyGrad {
    const T* dp = nullptr;        // like p
    const T* dlogp = nullptr;     // like logp
    const T* dentropy = nullptr;  // (D, B)
    const T* dsample = nullptr;   // (B, C): with respect to b, the normalised action
    const T* dell = nullptr;      // (B, H)
    const T* dellk = nullptr;     // (B, Kc)
};

// Backward of the last policy_forward on cache. Accumulates grads (the block, at the policy's
// offsets: torso, head and flow parameters) and dobs (B, obs) += dLoss/dobs (dobs may be null).
template <class T>
void policy_backward(T* dobs, T* grads, PolicyCache<T>& cache, const PolicyGrad<T>& up, const T* obs,
                     const T* params, const Policy& pol);

// Action selection for B rows (float only; the acting path): the forward pass of policy_forward,
// with flow heads of equal shape evaluated together (so the cache's per-head flow states are not
// filled: do not call policy_backward after policy_act). a_d (B, D) row-major receives one
// action per discrete component, sampled with the uniforms u (D, B) (component-major) or the argmax
// when u is null; a_env (B, C) receives every head's continuous action in environment units (null:
// skipped), from eps (B, C) or deterministic when eps is null. The normalised actions and all
// log-probabilities stay in the cache. packed (optional): the torso and head pre-packed by
// nn::mlp_pack; with it every row's actions are the same bits whatever B is (the kernels' batch
// invariance, kernels/dense.h), so one agent acting alone gets its row of a batched call.
void policy_act(std::int32_t* a_d, float* a_env, PolicyCache<float>& cache, const float* obs,
                const float* eps, const float* u, const float* params, const Policy& pol, int B,
                const float* packed = nullptr);

// pointers into the cache for discrete component i
template <class T>
const T* policy_probs(const PolicyCache<T>& cache, const Policy& pol, int i) {
    return cache.p + std::size_t(cache.B) * pol.lay.logit_off[std::size_t(i)];
}

template <class T>
const T* policy_logprobs(const PolicyCache<T>& cache, const Policy& pol, int i) {
    return cache.logp + std::size_t(cache.B) * pol.lay.logit_off[std::size_t(i)];
}

}  // namespace hsac::nn
