// SIMD categorical kernels; HSAC_SIMD=0 routes each to its scalar reference.
//
// K is small (3 for Platform and Goal), so row-wise SIMD would waste most lanes. The forward pass
// instead runs its transcendental work (B·K exp, B log) as flat SIMD loops over the packed arrays and
// keeps the cheap per-row bookkeeping (max, sums, entropy) scalar. Backward is B·K multiply-adds and
// stays scalar: SIMD does not pay at these sizes. Sampling and argmax are branchy prefix walks over K
// entries and call the references.
#include "kernels/categorical.h"

#include <cstddef>

#include "kernels/simd.h"

namespace hsac::kernels {

#if HSAC_SIMD
using simd::fbatch;
using simd::kW;

namespace {

// x = exp(x) over n packed floats
void exp_inplace(float* x, std::size_t n) {
    std::size_t k = 0;
    for (; k + kW <= n; k += kW) simd::store(x + k, xsimd::exp(simd::load(x + k)));
    if (k < n) {
        const int r = static_cast<int>(n - k);
        simd::store_partial(x + k, xsimd::exp(simd::load_partial(x + k, r)), r);
    }
}

// x = log(x) over n packed floats (the tail pads with 1 so no lane takes log 0)
void log_inplace(float* x, std::size_t n) {
    std::size_t k = 0;
    for (; k + kW <= n; k += kW) simd::store(x + k, xsimd::log(simd::load(x + k)));
    if (k < n) {
        const int r = static_cast<int>(n - k);
        alignas(64) float tmp[kW];
        for (int j = 0; j < kW; j++) tmp[j] = j < r ? x[k + j] : 1.0f;
        simd::store_partial(x + k, xsimd::log(fbatch::load_aligned(tmp)), r);
    }
}

}  // namespace

void categorical_forward(float* logp, float* p, float* entropy, const float* logits, int B, int K) {
    const std::size_t n = std::size_t(B) * K;
    // shifted logits t = l − max(l) go to logp, exp(t) to p
    for (int b = 0; b < B; b++) {
        const float* l = logits + std::size_t(b) * K;
        float m = l[0];
        for (int k = 1; k < K; k++) m = l[k] > m ? l[k] : m;
        for (int k = 0; k < K; k++) logp[std::size_t(b) * K + k] = l[k] - m;
    }
    for (std::size_t k = 0; k < n; k++) p[k] = logp[k];
    exp_inplace(p, n);
    // row sums s ≥ 1 (the max term is exactly 1); normalise p, keep s in entropy for the SIMD log
    for (int b = 0; b < B; b++) {
        float* pr = p + std::size_t(b) * K;
        float s = 0.0f;
        for (int k = 0; k < K; k++) s += pr[k];
        const float inv = 1.0f / s;
        for (int k = 0; k < K; k++) pr[k] *= inv;
        entropy[b] = s;
    }
    log_inplace(entropy, std::size_t(B));
    for (int b = 0; b < B; b++) {
        float* lp = logp + std::size_t(b) * K;
        const float* pr = p + std::size_t(b) * K;
        const float ls = entropy[b];
        float h = 0.0f;
        for (int k = 0; k < K; k++) {
            lp[k] -= ls;
            h -= pr[k] * lp[k];
        }
        entropy[b] = h;
    }
}

void categorical_backward(float* dlogits, const float* dp, const float* dlogp, const float* dentropy,
                          const float* p, const float* logp, const float* entropy, int B, int K) {
    categorical_backward_ref(dlogits, dp, dlogp, dentropy, p, logp, entropy, B, K);
}

#else  // scalar build

void categorical_forward(float* logp, float* p, float* entropy, const float* logits, int B, int K) {
    categorical_forward_ref(logp, p, entropy, logits, B, K);
}

void categorical_backward(float* dlogits, const float* dp, const float* dlogp, const float* dentropy,
                          const float* p, const float* logp, const float* entropy, int B, int K) {
    categorical_backward_ref(dlogits, dp, dlogp, dentropy, p, logp, entropy, B, K);
}

#endif

void categorical_sample(std::int32_t* action, const float* p, const float* u, int B, int K) {
    categorical_sample_ref(action, p, u, B, K);
}

void categorical_argmax(std::int32_t* action, const float* p, int B, int K) {
    categorical_argmax_ref(action, p, B, K);
}

}  // namespace hsac::kernels
