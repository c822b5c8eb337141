// The one place xsimd is named: a fixed float batch type for the build's best architecture, plus the
// partial loads and stores (tails) that xsimd 8.1 lacks. Include only from kernels/*.cpp.
#pragma once

#include <cstddef>

#include <xsimd/xsimd.hpp>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace hsac::kernels::simd {

using fbatch = xsimd::batch<float>;
inline constexpr int kW = static_cast<int>(fbatch::size);  // float lanes

inline fbatch load(const float* p) {
    return fbatch::load_unaligned(p);
}

inline void store(float* p, fbatch v) {
    v.store_unaligned(p);
}

inline fbatch splat(float s) {
    return fbatch(s);
}

// a·b + c, fused. xsimd 8.1 has no avx512 fma overload: its generic fallback is a·b + c, which
// -ffp-contract=off keeps unfused (half the peak), so avx512 builds call the intrinsic
inline fbatch fma(fbatch a, fbatch b, fbatch c) {
#if defined(__AVX512F__)
    if constexpr (kW == 16) return fbatch(_mm512_fmadd_ps(a, b, c));
#endif
    return xsimd::fma(a, b, c);
}

inline float hsum(fbatch v) {
    return xsimd::hadd(v);
}

// lanes [0, n) from p, the rest zero; 0 ≤ n ≤ kW; never reads past p + n
inline fbatch load_partial(const float* p, int n) {
#if defined(__AVX512F__)
    if constexpr (kW == 16) {
        return fbatch(_mm512_maskz_loadu_ps(static_cast<__mmask16>((1u << n) - 1u), p));
    }
#endif
    alignas(64) float tmp[kW] = {};
    for (int k = 0; k < n; k++) tmp[k] = p[k];
    return fbatch::load_aligned(tmp);
}

// lanes [0, n) to p; never writes past p + n
inline void store_partial(float* p, fbatch v, int n) {
#if defined(__AVX512F__)
    if constexpr (kW == 16) {
        _mm512_mask_storeu_ps(p, static_cast<__mmask16>((1u << n) - 1u), v);
        return;
    }
#endif
    alignas(64) float tmp[kW];
    v.store_aligned(tmp);
    for (int k = 0; k < n; k++) p[k] = tmp[k];
}

// n ≤ kW lanes: a full load or store when n = kW, a masked one in the tail
inline fbatch load_n(const float* p, int n) {
    return n == kW ? load(p) : load_partial(p, n);
}

inline void store_n(float* p, fbatch v, int n) {
    if (n == kW) {
        store(p, v);
    } else {
        store_partial(p, v, n);
    }
}

}  // namespace hsac::kernels::simd
