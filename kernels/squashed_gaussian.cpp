// SIMD squashed-Gaussian stages, vectorised over the flat element array; HSAC_SIMD=0 routes each to
// its scalar reference. The transcendental work (tanh, exp, log1p) is where the time goes.
#include "kernels/squashed_gaussian.h"

#include <cstddef>

#include "kernels/simd.h"

namespace hsac::kernels {

#if HSAC_SIMD
using simd::fbatch;
using simd::kW;

namespace {

// calls body(k, r) for every chunk of at most kW elements of [0, n)
template <class F>
inline void chunks(int n, F&& body) {
    int k = 0;
    for (; k + kW <= n; k += kW) body(k, kW);
    if (k < n) body(k, n - k);
}

inline fbatch softplus(fbatch x) {
    return xsimd::max(x, fbatch(0.0f)) + xsimd::log1p(xsimd::exp(-xsimd::abs(x)));
}

}  // namespace

void gaussian_forward(float* u, float* rho, float* logp, const float* mean, const float* o, const float* eps,
                      int n, float rmin, float rmax) {
    const fbatch half_range((rmax - rmin) * 0.5f), lo(rmin), one(1.0f), half(0.5f);
    const fbatch half_log_2pi(0.918938533204672742f);
    chunks(n, [&](int k, int r) {
        const fbatch e = simd::load_n(eps + k, r);
        const fbatch rh = simd::fma(half_range, xsimd::tanh(simd::load_n(o + k, r)) + one, lo);
        simd::store_n(rho + k, rh, r);
        simd::store_n(u + k, simd::fma(xsimd::exp(rh), e, simd::load_n(mean + k, r)), r);
        simd::store_n(logp + k, -(half * e * e) - half_log_2pi - rh, r);
    });
}

void gaussian_backward(float* dmean, float* dout, const float* du, const float* dlogp, const float* o,
                       const float* rho, const float* eps, int n, float rmin, float rmax) {
    const fbatch half_range((rmax - rmin) * 0.5f), one(1.0f), zero(0.0f);
    chunks(n, [&](int k, int r) {
        const fbatch g = du ? simd::load_n(du + k, r) : zero;
        const fbatch gl = dlogp ? simd::load_n(dlogp + k, r) : zero;
        const fbatch t = xsimd::tanh(simd::load_n(o + k, r));
        if (du) simd::store_n(dmean + k, simd::load_n(dmean + k, r) + g, r);
        const fbatch drho = g * xsimd::exp(simd::load_n(rho + k, r)) * simd::load_n(eps + k, r) - gl;
        simd::store_n(dout + k,
                      simd::fma(drho * half_range, (one - t) * (one + t), simd::load_n(dout + k, r)), r);
    });
}

void tanh_squash_forward(float* b, float* logp, const float* z, int n) {
    const fbatch log2(0.693147180559945309f), m2(-2.0f);
    chunks(n, [&](int k, int r) {
        const fbatch x = simd::load_n(z + k, r);
        simd::store_n(b + k, xsimd::tanh(x), r);
        simd::store_n(logp + k, m2 * (log2 - x - softplus(m2 * x)), r);
    });
}

void tanh_squash_backward(float* dz, const float* db, const float* dlogp, const float* b, int n) {
    const fbatch one(1.0f), two(2.0f), zero(0.0f);
    chunks(n, [&](int k, int r) {
        const fbatch bb = simd::load_n(b + k, r);
        const fbatch g = db ? simd::load_n(db + k, r) * ((one - bb) * (one + bb)) : zero;
        const fbatch gl = dlogp ? simd::load_n(dlogp + k, r) * (two * bb) : zero;
        simd::store_n(dz + k, simd::load_n(dz + k, r) + g + gl, r);
    });
}

void scale_to_bounds(float* a, const float* b, const float* lo, const float* hi, int B, int m) {
    // B·m multiply-adds with a per-column broadcast of period m (1–3 for Platform/Goal): memory-bound
    // and too short to pay for lane shuffles, so the scalar reference does it
    scale_to_bounds_ref(a, b, lo, hi, B, m);
}

#else  // scalar build

void gaussian_forward(float* u, float* rho, float* logp, const float* mean, const float* o, const float* eps,
                      int n, float rmin, float rmax) {
    gaussian_forward_ref(u, rho, logp, mean, o, eps, n, rmin, rmax);
}

void gaussian_backward(float* dmean, float* dout, const float* du, const float* dlogp, const float* o,
                       const float* rho, const float* eps, int n, float rmin, float rmax) {
    gaussian_backward_ref(dmean, dout, du, dlogp, o, rho, eps, n, rmin, rmax);
}

void tanh_squash_forward(float* b, float* logp, const float* z, int n) {
    tanh_squash_forward_ref(b, logp, z, n);
}

void tanh_squash_backward(float* dz, const float* db, const float* dlogp, const float* b, int n) {
    tanh_squash_backward_ref(dz, db, dlogp, b, n);
}

void scale_to_bounds(float* a, const float* b, const float* lo, const float* hi, int B, int m) {
    scale_to_bounds_ref(a, b, lo, hi, B, m);
}

#endif

}  // namespace hsac::kernels
