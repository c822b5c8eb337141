#include "nn/mlp_bf16.h"

#include <algorithm>
#include <stdexcept>

namespace hsac::nn {

MlpBf16 mlp_bf16_create(const Mlp& net) {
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
    p.wt.assign(nt, 0);
    return p;
}

void mlp_bf16_pack(MlpBf16& p, const float* params, const Mlp& net) {
    if (p.w_off.size() != std::size_t(net.layers()))
        throw std::invalid_argument("bf16 MLP: the pack was made for another network");
    for (int l = 0; l < net.layers(); l++) {
        const auto L = std::size_t(l);
        const int I = net.dims[L], O = net.dims[L + 1];
        kernels::dense_bf16_pack(p.w.data() + p.w_off[L], params + net.w[L], I, O);
        kernels::dense_bf16_pack_t(p.wt.data() + p.wt_off[L], params + net.w[L], O, I);
    }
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

const float* mlp_forward_bf16(MlpCache<float>& cache, const float* x, const float* params, const Mlp& net,
                              int B, const MlpBf16& p, kernels::bf16* scratch) {
    if (net.spec.layer_norm) throw std::invalid_argument("bf16 MLP: layer norm is not supported in bf16");
    const float* in = x;
    for (int l = 0; l < net.layers(); l++) {
        const auto L = std::size_t(l);
        const kernels::Act act = l + 1 == net.layers() ? net.spec.out_act : net.spec.act;
        kernels::dense_forward_bf16(cache.act[L], in, p.w.data() + p.w_off[L], params + net.b[L], B,
                                    net.dims[L], net.dims[L + 1], act, scratch);
        in = cache.act[L];
    }
    return in;
}

void mlp_backward_bf16(float* dx, float* grads, MlpCache<float>& cache, const float* dy, const float* x,
                       const Mlp& net, int B, const MlpBf16& p, kernels::bf16* scratch) {
    const float* g = dy;
    float* gown = nullptr;  // g when it is our scratch (then dz may overwrite it in place)
    for (int l = net.layers() - 1; l >= 0; l--) {
        const auto L = std::size_t(l);
        const int I = net.dims[L], O = net.dims[L + 1];
        const kernels::Act act = l + 1 == net.layers() ? net.spec.out_act : net.spec.act;
        float* gin = dx;
        if (l > 0) {
            gin = gown == cache.g0 ? cache.g1 : cache.g0;
            std::fill(gin, gin + std::size_t(B) * std::size_t(I), 0.0f);
        }
        float* dz = gown ? gown : cache.dz;  // never the caller's dy
        kernels::dense_backward_bf16(
            gin, grads ? grads + net.w[L] : nullptr, grads ? grads + net.b[L] : nullptr, dz, g, cache.act[L],
            l > 0 ? cache.act[L - 1] : x, p.wt.data() + p.wt_off[L], B, I, O, act, scratch);
        g = gin;
        gown = gin;
    }
}

}  // namespace hsac::nn
