#include "nn/mlp_bf16.h"

#include <algorithm>
#include <stdexcept>

namespace hsac::nn {

MlpBf16 mlp_bf16_create(const Mlp& net, bool forward_only) {
    if (net.spec.layer_norm) throw std::invalid_argument("bf16 MLP: layer norm is not supported in bf16");
    MlpBf16 p;
    std::size_t nw = 0, nt = 0;
    for (int l = 0; l < net.layers(); l++) {
        const int I = net.dims[std::size_t(l)], O = net.dims[std::size_t(l) + 1];
        p.w_off.push_back(nw);
        p.wt_off.push_back(nt);
        nw += kernels::dense_bf16_packed_size(I, O);
        nt += kernels::dense_bf16_packed_size(O, I);
    }
    p.w.assign(nw, 0);
    p.wt.assign(forward_only ? 0 : nt, 0);
    return p;
}

void mlp_bf16_pack(MlpBf16& p, const float* params, const Mlp& net, bool backward) {
    if (p.w_off.size() != std::size_t(net.layers()))
        throw std::invalid_argument("bf16 MLP: the pack was made for another network");
    if (backward && p.wt.empty())  // made forward-only
        throw std::invalid_argument("bf16 MLP: a forward-only pack has no storage for Wᵀ");
    for (int l = 0; l < net.layers(); l++) {
        const auto L = std::size_t(l);
        const int I = net.dims[L], O = net.dims[L + 1];
        if (bf16_forward_pays(l, I, O))
            kernels::dense_bf16_pack(p.w.data() + p.w_off[L], params + net.w[L], I, O);
        if (backward && bf16_backward_pays(l, I, O))
            kernels::dense_bf16_pack_t(p.wt.data() + p.wt_off[L], params + net.w[L], O, I);
    }
    p.wt_packed = backward;
}

std::size_t mlp_bf16_scratch_size(const Mlp& net, int max_batch) {
    std::size_t n = 0;
    for (int l = 0; l < net.layers(); l++) {
        const int I = net.dims[std::size_t(l)], O = net.dims[std::size_t(l) + 1];
        n = std::max({n, kernels::dense_bf16_scratch_size(max_batch, I),
                      kernels::dense_bf16_backward_scratch_size(max_batch, I, O)});
    }
    return n;
}

namespace {

// nn/mlp.cpp's passes with the cache routed to p for the call: while a cache carries a pack they
// run each layer's dense product where bf16 pays on the bf16 kernels; the cache's own routing is
// restored after
struct Routed {
    MlpCache<float>& cache;
    const MlpBf16* was;
    kernels::bf16* was_scratch;

    Routed(MlpCache<float>& c, const MlpBf16& p, kernels::bf16* scratch)
        : cache(c), was(c.bf16), was_scratch(c.bf16_scratch) {
        c.bf16 = &p;
        c.bf16_scratch = scratch;
    }

    ~Routed() {
        cache.bf16 = was;
        cache.bf16_scratch = was_scratch;
    }
};

}  // namespace

const float* mlp_forward_bf16(MlpCache<float>& cache, const float* x, const float* params, const Mlp& net,
                              int B, const MlpBf16& p, kernels::bf16* scratch) {
    if (net.spec.layer_norm) throw std::invalid_argument("bf16 MLP: layer norm is not supported in bf16");
    const Routed routed(cache, p, scratch);
    return mlp_forward(cache, x, params, net, B);
}

void mlp_backward_bf16(float* dx, float* grads, MlpCache<float>& cache, const float* dy, const float* x,
                       const float* params, const Mlp& net, int B, const MlpBf16& p, kernels::bf16* scratch) {
    const Routed routed(cache, p, scratch);
    mlp_backward(dx, grads, cache, dy, x, params, net, B);
}

}  // namespace hsac::nn
