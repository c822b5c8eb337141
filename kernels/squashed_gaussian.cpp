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

// lanes [0, r) of p: a full load when r = kW, a masked one in the tail
inline fbatch ld(const float* p, int r) {
    return r == kW ? simd::load(p) : simd::load_partial(p, r);
}

inline void st(float* p, fbatch v, int r) {
    if (r == kW)
        simd::store(p, v);
    else
        simd::store_partial(p, v, r);
}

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
        const fbatch e = ld(eps + k, r);
        const fbatch rh = simd::fma(half_range, xsimd::tanh(ld(o + k, r)) + one, lo);
        st(rho + k, rh, r);
        st(u + k, simd::fma(xsimd::exp(rh), e, ld(mean + k, r)), r);
        st(logp + k, -(half * e * e) - half_log_2pi - rh, r);
    });
}

void gaussian_backward(float* dmean, float* dout, const float* du, const float* dlogp, const float* o,
                       const float* rho, const float* eps, int n, float rmin, float rmax) {
    const fbatch half_range((rmax - rmin) * 0.5f), one(1.0f), zero(0.0f);
    chunks(n, [&](int k, int r) {
        const fbatch g = du ? ld(du + k, r) : zero;
        const fbatch gl = dlogp ? ld(dlogp + k, r) : zero;
        const fbatch t = xsimd::tanh(ld(o + k, r));
        if (du) st(dmean + k, ld(dmean + k, r) + g, r);
        const fbatch drho = g * xsimd::exp(ld(rho + k, r)) * ld(eps + k, r) - gl;
        st(dout + k, simd::fma(drho * half_range, (one - t) * (one + t), ld(dout + k, r)), r);
    });
}

void tanh_squash_forward(float* b, float* logp, const float* z, int n) {
    const fbatch log2(0.693147180559945309f), m2(-2.0f);
    chunks(n, [&](int k, int r) {
        const fbatch x = ld(z + k, r);
        st(b + k, xsimd::tanh(x), r);
        st(logp + k, m2 * (log2 - x - softplus(m2 * x)), r);
    });
}

void tanh_squash_backward(float* dz, const float* db, const float* dlogp, const float* b, int n) {
    const fbatch one(1.0f), two(2.0f), zero(0.0f);
    chunks(n, [&](int k, int r) {
        const fbatch bb = ld(b + k, r);
        const fbatch g = db ? ld(db + k, r) * ((one - bb) * (one + bb)) : zero;
        const fbatch gl = dlogp ? ld(dlogp + k, r) * (two * bb) : zero;
        st(dz + k, ld(dz + k, r) + g + gl, r);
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
