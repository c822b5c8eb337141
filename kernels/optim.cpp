// SIMD optimiser and vector primitives; HSAC_SIMD=0 routes each to its scalar reference.
#include "kernels/optim.h"

#include <cmath>

#include "kernels/simd.h"

namespace hsac::kernels {

#if HSAC_SIMD
using simd::fbatch;
using simd::kW;

void adam_step(float* p, float* m, float* v, const float* g, std::size_t n, const AdamConfig& cfg,
               std::int64_t t) {
    // same operation order as adam_step_ref, so float results agree to rounding
    const float c1 = 1.0f / (1.0f - static_cast<float>(std::pow(double(cfg.beta1), double(t))));
    const float c2 = 1.0f / (1.0f - static_cast<float>(std::pow(double(cfg.beta2), double(t))));
    const fbatch b1(cfg.beta1), b2(cfg.beta2), ob1(1.0f - cfg.beta1), ob2(1.0f - cfg.beta2);
    const fbatch vc1(c1), vc2(c2), lr(cfg.lr), eps(cfg.eps);
    auto body = [&](fbatch pk, fbatch mk, fbatch vk, fbatch gk, fbatch& po, fbatch& mo, fbatch& vo) {
        mo = b1 * mk + ob1 * gk;
        vo = b2 * vk + ob2 * gk * gk;
        po = pk - lr * (mo * vc1) / (xsimd::sqrt(vo * vc2) + eps);
    };
    std::size_t k = 0;
    for (; k + kW <= n; k += kW) {
        fbatch po, mo, vo;
        body(simd::load(p + k), simd::load(m + k), simd::load(v + k), simd::load(g + k), po, mo, vo);
        simd::store(p + k, po);
        simd::store(m + k, mo);
        simd::store(v + k, vo);
    }
    if (k < n) {
        const int r = static_cast<int>(n - k);
        fbatch po, mo, vo;
        body(simd::load_partial(p + k, r), simd::load_partial(m + k, r), simd::load_partial(v + k, r),
             simd::load_partial(g + k, r), po, mo, vo);
        simd::store_partial(p + k, po, r);
        simd::store_partial(m + k, mo, r);
        simd::store_partial(v + k, vo, r);
    }
}

void polyak_blend(float* target, const float* src, std::size_t n, float tau) {
    const fbatch a(1.0f - tau), b(tau);
    std::size_t k = 0;
    for (; k + kW <= n; k += kW)
        simd::store(target + k, a * simd::load(target + k) + b * simd::load(src + k));
    if (k < n) {
        const int r = static_cast<int>(n - k);
        simd::store_partial(target + k,
                            a * simd::load_partial(target + k, r) + b * simd::load_partial(src + k, r), r);
    }
}

void vec_zero(float* x, std::size_t n) {
    const fbatch z(0.0f);
    std::size_t k = 0;
    for (; k + kW <= n; k += kW) simd::store(x + k, z);
    if (k < n) simd::store_partial(x + k, z, static_cast<int>(n - k));
}

void vec_scale(float* x, std::size_t n, float s) {
    const fbatch vs(s);
    std::size_t k = 0;
    for (; k + kW <= n; k += kW) simd::store(x + k, simd::load(x + k) * vs);
    if (k < n) {
        const int r = static_cast<int>(n - k);
        simd::store_partial(x + k, simd::load_partial(x + k, r) * vs, r);
    }
}

double vec_sq_norm(const float* x, std::size_t n) {
    // float partial sums over short blocks, folded into double so long blocks keep their precision
    constexpr std::size_t kBlock = 1024;
    double acc = 0.0;
    std::size_t k = 0;
    while (k < n) {
        const std::size_t end = k + kBlock < n ? k + kBlock : n;
        fbatch s0(0.0f), s1(0.0f);
        for (; k + 2 * kW <= end; k += 2 * kW) {
            const fbatch a = simd::load(x + k), b = simd::load(x + k + kW);
            s0 = simd::fma(a, a, s0);
            s1 = simd::fma(b, b, s1);
        }
        for (; k < end; k += kW) {
            const int r = end - k < std::size_t(kW) ? static_cast<int>(end - k) : kW;
            const fbatch a = simd::load_partial(x + k, r);
            s0 = simd::fma(a, a, s0);
        }
        acc += double(simd::hsum(s0 + s1));
    }
    return acc;
}

double grad_clip_global_norm(float* g, std::size_t n, float max_norm) {
    const double norm = std::sqrt(vec_sq_norm(g, n));
    if (max_norm > 0.0f && norm > double(max_norm))
        vec_scale(g, n, static_cast<float>(double(max_norm) / norm));
    return norm;
}

void vec_min(float* out, const float* a, const float* b, std::size_t n) {
    std::size_t k = 0;
    for (; k + kW <= n; k += kW) simd::store(out + k, xsimd::min(simd::load(a + k), simd::load(b + k)));
    if (k < n) {
        const int r = static_cast<int>(n - k);
        simd::store_partial(out + k, xsimd::min(simd::load_partial(a + k, r), simd::load_partial(b + k, r)),
                            r);
    }
}

#else  // scalar build

void adam_step(float* p, float* m, float* v, const float* g, std::size_t n, const AdamConfig& cfg,
               std::int64_t t) {
    adam_step_ref(p, m, v, g, n, cfg, t);
}

void polyak_blend(float* target, const float* src, std::size_t n, float tau) {
    polyak_blend_ref(target, src, n, tau);
}

void vec_zero(float* x, std::size_t n) {
    vec_zero_ref(x, n);
}

void vec_scale(float* x, std::size_t n, float s) {
    vec_scale_ref(x, n, s);
}

double vec_sq_norm(const float* x, std::size_t n) {
    return vec_sq_norm_ref(x, n);
}

double grad_clip_global_norm(float* g, std::size_t n, float max_norm) {
    return grad_clip_global_norm_ref(g, n, max_norm);
}

void vec_min(float* out, const float* a, const float* b, std::size_t n) {
    vec_min_ref(out, a, b, n);
}

#endif

}  // namespace hsac::kernels
