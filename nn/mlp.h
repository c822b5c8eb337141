// Multi-layer perceptrons on arena memory: layout, seeded initialisation, forward with cached
// activations, backward that adds into the gradient block (STYLE.md B.5).
//
// An Mlp is pure layout: its layers' weight and bias offsets into a parameter block laid out by a
// ParamLayout. The same offsets address params, grads and Adam moments. Layer l has W_l (O, I)
// row-major and b_l (O); hidden layers use spec.act, the last layer spec.out_act.
// Functions are templates over T = float (SIMD kernels) and double (scalar references, for tests).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/dense.h"
#include "kernels/dense_bf16.h"
#include "nn/arena.h"

namespace hsac::nn {

struct MlpBf16;  // nn/mlp_bf16.h

enum class Init : int {
    Orthogonal = 0,  // orthogonal W (Eigen QR of a Gaussian matrix) times a gain, zero bias
    FanIn = 1,       // W and b uniform in ±1/sqrt(fan-in) (the torch.nn.Linear default)
};

struct MlpSpec {
    int in = 0;
    std::vector<int> hidden;  // widths of the hidden layers (may be empty: one linear layer)
    int out = 0;
    kernels::Act act = kernels::Act::Relu;          // hidden layers
    kernels::Act out_act = kernels::Act::Identity;  // last layer
    Init init = Init::Orthogonal;
    float out_gain = 1.0f;  // orthogonal gain of the last layer (hidden layers: sqrt 2 for (leaky) ReLU)
    // layer norm on every hidden layer, before its activation: y = act(g ⊙ (z − μ)/σ + β), with a
    // gain g (init 1) and bias β (init 0) per unit, σ = sqrt(var + 1e-5) over the row's units
    bool layer_norm = false;
};

struct Mlp {
    MlpSpec spec;
    std::vector<int> dims;                // in, hidden..., out (layers() + 1 entries)
    std::vector<std::size_t> w, b;        // per layer: offsets of W (O, I) and b (O) in the block
    std::vector<std::size_t> ln_g, ln_b;  // per hidden layer with layer norm: offsets of g and β (O)
    std::size_t begin = 0, end = 0;       // the block range this network occupies
    int max_width = 0;                    // widest layer input or output

    int layers() const { return static_cast<int>(w.size()); }
};

// parameters of a spec (weights and biases, without alignment padding)
std::size_t mlp_param_count(const MlpSpec& spec);

// validates spec (std::invalid_argument names the problem) and reserves its layers in layout
Mlp mlp_layout(ParamLayout& layout, const MlpSpec& spec);

// writes the network's parameters into params (a block of the layout), deterministically for seed
template <class T>
void mlp_init(T* params, const Mlp& net, std::uint64_t seed);

// activations of every layer for up to max_batch rows, plus backward scratch
template <class T>
struct MlpCache {
    int max_batch = 0;
    std::vector<T*> act;         // act[l]: output of layer l, (B, dims[l + 1])
    std::vector<T*> norm, rstd;  // layer norm: normalised pre-activations (B, O) and 1/σ (B) per hidden layer
    T* dz = nullptr;             // (max_batch, max_width) backward scratch
    T* g0 = nullptr;             // ping-pong gradients between layers
    T* g1 = nullptr;
    Workspace<T> mem;
    // bf16 products (float only, nn/mlp_bf16.h): while set, mlp_forward runs the layers where bf16
    // pays (nn::bf16_forward_pays) on this pack with this scratch, and mlp_backward likewise
    // (nn::bf16_backward_pays; such layers compute every dx column); the other layers run the fp32
    // kernels on `params` (and `packed`, where given, as without a pack); the caller keeps the pack
    // current
    const MlpBf16* bf16 = nullptr;
    kernels::bf16* bf16_scratch = nullptr;
};

template <class T>
MlpCache<T> mlp_cache_create(const Mlp& net, int max_batch);

// y = net(x) for B ≤ max_batch rows: x (B, in); every layer's output is written into the cache and
// the network output (B, out) is returned (it lives in cache.act.back()).
// packed (optional): every layer's weights pre-packed by mlp_pack from these params (one pack per
// parameter change instead of one per call; the biases are still read from params)
template <class T>
const T* mlp_forward(MlpCache<T>& cache, const T* x, const T* params, const Mlp& net, int B,
                     const T* packed = nullptr);

// mlp_forward's layers 1 … L − 1, on layer 0's output that the caller wrote into cache.act[0]
// (activation applied; nets without layer norm): for a caller that computes layer 0 its own way
// (the multi-pass critic's shared observation part). packed: as for mlp_forward, whole net.
template <class T>
const T* mlp_forward_rest(MlpCache<T>& cache, const T* params, const Mlp& net, int B,
                          const T* packed = nullptr);

// floats of mlp_pack's output, and the pack itself (kernels::dense_pack per layer, in order)
std::size_t mlp_packed_size(const Mlp& net);
template <class T>
void mlp_pack(T* packed, const T* params, const Mlp& net);

// Backward of the last mlp_forward on this cache, for upstream gradient dy (B, out), which is not
// modified. Accumulates grads (the block, at the network's offsets; null: input gradient only, no
// weight-gradient flops) and dx (B, in) += dLoss/dx; dx may be null when x is data. x must be the
// forward input. dx_begin: only dx's columns [dx_begin, in) are computed (the others are left as
// they are), e.g. a critic's action inputs after its observation.
template <class T>
void mlp_backward(T* dx, T* grads, MlpCache<T>& cache, const T* dy, const T* x, const T* params,
                  const Mlp& net, int B, int dx_begin = 0);

}  // namespace hsac::nn
