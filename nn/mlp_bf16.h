// An MLP's forward and backward with bf16 products (kernels/dense_bf16.h), for issue 19's bf16
// learner path: the fp32 parameters stay the master copy (Adam, losses and activations are fp32);
// mlp_bf16_pack rounds each layer's W once per parameter change into the forward pack and the
// backward's Wᵀ pack (where bf16 pays, below), and the passes round the layer inputs and upstream
// gradients per call.
//
// Same cache, same contracts as mlp_forward / mlp_backward (nn/mlp.h) for float, with two
// differences: networks with layer norm are refused (std::invalid_argument), and a layer whose
// backward runs in bf16 computes every column of its dx (no dx_begin: a caller that needs only some
// columns reads those).
#pragma once

#include <cstddef>
#include <vector>

#include "kernels/dense_bf16.h"
#include "nn/mlp.h"

namespace hsac::nn {

// the layers' weights in bf16: w (dense_bf16_pack) and wt (dense_bf16_pack_t), layer after layer
// (storage for every layer; filled where bf16 pays)
struct MlpBf16 {
    std::vector<kernels::bf16> w, wt;
    std::vector<std::size_t> w_off, wt_off;  // per layer
    bool wt_packed = false;                  // wt filled by the last mlp_bf16_pack (backward passes need it)
};

// Where bf16 pays (docs/PERF.md, "Where bf16 does not pay"): a layer's forward runs on the bf16 kernels when
// it has at least one full bf16 panel of outputs, its backward when it also has at least two panels of
// inputs. Thinner layers (the heads of a few outputs, a first layer of a dozen inputs going backward)
// leave most of each 32-bf16 register empty and run slower in bf16 than in fp32 at the learner's
// sizes, so they run the fp32 kernels on the fp32 master weights, and their bf16 packs are not made.
//
// The first layer stays fp32 in both directions: it reads the raw observation (and the actions), and
// rounding those to bf16's 8 significant bits cost Goal about 0.017 P(goal) per seed over 19 seeds
// (docs/PERF.md, "Learning parity"), for a layer that holds a few percent of the flops.
inline bool bf16_forward_pays(int layer, int /*I*/, int O) {
    return layer > 0 && O >= kernels::kBf16NR;
}

inline bool bf16_backward_pays(int layer, int I, int O) {
    return layer > 0 && O >= kernels::kBf16NR && I >= 2 * kernels::kBf16NR;
}

// the packs' storage for net (allocated once; std::invalid_argument for a net with layer norm);
// forward_only leaves out the Wᵀ packs' storage (wt stays empty), for a network that is only run
// forward
MlpBf16 mlp_bf16_create(const Mlp& net, bool forward_only = false);

// p = net's weights in params, rounded to bf16; backward = false skips the Wᵀ packs, for a network
// that is only ever run forward (a target critic), and mlp_backward_bf16 then refuses p; a
// forward-only p takes only backward = false (std::invalid_argument otherwise)
void mlp_bf16_pack(MlpBf16& p, const float* params, const Mlp& net, bool backward = true);

// bf16 scratch values the passes need for up to max_batch rows
std::size_t mlp_bf16_scratch_size(const Mlp& net, int max_batch);

// mlp_forward with bf16 products: every layer's output into the cache, the network output returned
const float* mlp_forward_bf16(MlpCache<float>& cache, const float* x, const float* params, const Mlp& net,
                              int B, const MlpBf16& p, kernels::bf16* scratch);

// mlp_backward of the last mlp_forward_bf16 on this cache, with bf16 products and the weights read
// from p (params: the fp32 weights of the layers where bf16 does not pay): grads (null: input
// gradients only) and dx (null: skipped; every column) accumulate
void mlp_backward_bf16(float* dx, float* grads, MlpCache<float>& cache, const float* dy, const float* x,
                       const float* params, const Mlp& net, int B, const MlpBf16& p, kernels::bf16* scratch);

}  // namespace hsac::nn
