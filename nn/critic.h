// Q critics: an ensemble of N MLPs (N = 2: the twins of algorithm.md §1; more: REDQ, Chen et al.
// 2021) over [obs | continuous action] returning Q for every discrete action (algorithm.md §1, §3),
// single-pass or multi-pass (MP-DQN, Bester et al. 2019), with joint or factored heads for several
// discrete components (§3.6), and input gradients for the actor step.
//
// Continuous input: the ActionLayout's critic slots (each continuous component once, normalised
// units). Outputs per row, n_out of them:
//   D = 0: 1;  D = 1: K;  D > 1: Joint Π K_i (index critic_joint_index) or Factored Σ K_i
//   (component i's block at the action layout's logit_off[i]).
// Multi-pass (needs D = 1 and continuous components that depend on the discrete action): pass k
// sees in its slots the independent components, head k of each Conditioned component and action
// k's own parameter vector, zeros in every other PerAction slot; only output k of pass k is used.
//
// Two ways in:
// - critic_forward/critic_backward on stored transitions (obs, a^c in slot layout): one row per
//   transition; for a multi-pass critic the row's pass is the taken action (other actions' slots are
//   zeroed, so only x_{a^d} matters, as MP-DQN's loss does);
// - critic_forward_actions/critic_backward_actions on the policy's samples (B, C): single-pass
//   returns Q (B, n_out); multi-pass runs B·K rows (row b·K + k is pass k of state b) and returns
//   qsel (B, K) with qsel[b, k] = Q_pass k[k]. The backward scatters dQ/da back to the samples of
//   the heads each pass used.
// Functions are templates over float (SIMD kernels) and double (references, for tests).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "kernels/dense.h"
#include "nn/action_space.h"
#include "nn/arena.h"
#include "nn/mlp.h"

namespace hsac::nn {

enum class CriticHeads : int {
    Joint = 0,     // one output per joint discrete action (exact; Π K_i outputs)
    Factored = 1,  // one K_i block per component (branching heads; Σ K_i outputs)
};

struct CriticSpec {
    int obs = 0;
    std::vector<int> hidden = {256, 256};
    kernels::Act act = kernels::Act::Relu;
    Init init = Init::Orthogonal;
    bool multipass = false;
    CriticHeads heads = CriticHeads::Joint;
    bool layer_norm = false;  // layer norm on every hidden layer (nn/mlp.h)
    int ensemble = 2;         // critics in the ensemble (1 … kMaxCritics)
};

inline constexpr int kMaxCritics = 32;
static_assert(kMaxCritics <= 64, "critic subsets are 64-bit masks");

struct Critic {
    CriticSpec spec;
    ActionLayout lay;
    std::vector<Mlp> q;  // the ensemble (spec.ensemble members), adjacent in the block
    int in = 0;          // obs + lay.critic_cont
    int n_out = 0;       // outputs per row
    int passes = 1;      // K for a multi-pass critic
    int sel = 0;         // width of critic_forward_actions' output: n_out, or K when multi-pass
    std::size_t begin = 0, end = 0;
};

// validates the spec against the action space (std::invalid_argument names the problem: Conditioned
// components need a multi-pass critic, multi-pass needs one discrete component and dependent
// continuous components, the ensemble size) and reserves every member in layout
Critic critic_layout(ParamLayout& layout, const CriticSpec& spec, const ActionSpace& space);

// seeded initialisation of every member (different streams; members 0 and 1 draw what the twins
// always drew)
template <class T>
void critic_init(T* params, const Critic& cr, std::uint64_t seed);

// output index of the joint discrete action a (D entries) for Joint heads: mixed radix with the
// last component fastest, Σ_i a_i Π_{j>i} K_j
int critic_joint_index(const Critic& cr, const std::int32_t* a);

template <class T>
struct CriticCache {
    int max_batch = 0;
    int rows = 0;  // rows of the last forward
    int B = 0;
    bool actions = false;  // the last forward was critic_forward_actions
    const std::int32_t* pass =
        nullptr;                      // the pass array of the last critic_forward (kept alive by the caller)
    std::vector<MlpCache<T>> mlp;     // one per member
    T* in = nullptr;                  // (rows, in) assembled inputs
    std::vector<const T*> q;          // per member: (rows, n_out) outputs of the last forward
    std::vector<T*> qsel;             // per member: (B, sel) outputs of critic_forward_actions
    std::vector<std::uint8_t> fresh;  // per member: computed by the last forward (its backward may run)
    T* dq = nullptr;                  // (rows, n_out) scratch
    T* din = nullptr;                 // (rows, in) scratch
    T* base = nullptr;                // (max_batch, hidden[0]) the shared observation part
    T* wt = nullptr;                  // (critic_cont, hidden[0]) layer 0's action columns, transposed
    Workspace<T> mem;
};

// a cache for up to max_batch states (multi-pass critics hold max_batch·K rows)
template <class T>
CriticCache<T> critic_cache_create(const Critic& cr, int max_batch);

// Q of stored transitions: obs (B, obs), ac (B, critic_cont) in slot layout (ignored when there is
// no continuous input), pass (B) the taken discrete action for a multi-pass critic (null otherwise:
// all slots as given). Writes cache.q[i] of every member i, each (B, n_out).
// packed (optional, every forward here): every member's weights pre-packed by critic_pack from params
template <class T>
void critic_forward(CriticCache<T>& cache, const T* obs, const T* ac, const std::int32_t* pass,
                    const T* params, const Critic& cr, int B, const T* packed = nullptr);

// floats of critic_pack's output and the pack (every member, nn::mlp_pack each)
std::size_t critic_packed_size(const Critic& cr);
template <class T>
void critic_pack(T* packed, const T* params, const Critic& cr);

// Backward of the last critic_forward: dq (one (B, n_out) upstream per member; a null entry skips
// that member). Accumulates grads (the members' offsets) and dac (B, critic_cont) += dLoss/da^c (null:
// skipped; for a multi-pass critic only the slots the row's pass used receive gradient).
template <class T>
void critic_backward(T* grads, T* dac, CriticCache<T>& cache, std::span<const T* const> dq, const T* params,
                     const Critic& cr);

// Q at the policy's samples: obs (B, obs), sample (B, C) the policy's normalised actions (head
// layout; ignored without continuous heads). Writes cache.qsel[i], each (B, sel), of the members in
// `which` (distinct members, empty: every member; the others' outputs are left as they were;
// std::invalid_argument for an index out of range or repeated).
// A multi-pass critic's K passes of a row share its observation: layer 0's observation part is
// computed once per row and continued over the action inputs once per pass (kernels::
// dense_forward_continue), the same bits as K whole rows where the kernels' FMA chains allow the
// split (float, the packed path, no layer norm), K whole rows otherwise.
// whether critic_forward_actions of B states computes layer 0's observation part once per state
// (packed: with pre-packed weights); for flop counts
bool critic_shares_observation(const Critic& cr, int B, bool packed);

template <class T>
void critic_forward_actions(CriticCache<T>& cache, const T* obs, const T* sample, const T* params,
                            const Critic& cr, int B, const T* packed = nullptr,
                            std::span<const int> which = {});

// Backward of the last critic_forward_actions for dqsel (one (B, sel) per member; a null entry skips
// that member, and members the forward left out must be null). Accumulates dsample (B, C) +=
// dLoss/dsample (null: skipped) and grads += the members' parameter gradients (null: skipped — the
// actor step holds the critics fixed and needs only dsample).
template <class T>
void critic_backward_actions(T* dsample, T* grads, CriticCache<T>& cache, std::span<const T* const> dqsel,
                             const T* params, const Critic& cr);

}  // namespace hsac::nn
