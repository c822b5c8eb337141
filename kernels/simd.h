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

#if defined(__AVX512F__)
// r[j] (row j, 16 floats) → r[k] (column k: row j's element k in lane j): 16 × 16 floats in registers,
// unpacks within 128-bit lanes, then a 4 × 4 transpose of the lanes
inline void transpose16(__m512 r[16]) {
    __m512 t[16];
#pragma GCC unroll 8
    for (int i = 0; i < 8; i++) {
        t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
        t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
    }
    // per 128-bit lane L, u[4g + c] holds column 4L + c of rows 4g … 4g + 3
    __m512 u[16];
#pragma GCC unroll 4
    for (int g = 0; g < 4; g++) {
        const __m512d a = _mm512_castps_pd(t[4 * g]), b = _mm512_castps_pd(t[4 * g + 1]),
                      c = _mm512_castps_pd(t[4 * g + 2]), d = _mm512_castps_pd(t[4 * g + 3]);
        u[4 * g] = _mm512_castpd_ps(_mm512_unpacklo_pd(a, c));
        u[4 * g + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(a, c));
        u[4 * g + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(b, d));
        u[4 * g + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(b, d));
    }
    // column 4L + c gathers lane L of u[c], u[4 + c], u[8 + c], u[12 + c]
#pragma GCC unroll 4
    for (int c = 0; c < 4; c++) {
        const __m512 lo01 = _mm512_shuffle_f32x4(u[c], u[4 + c], 0x44),
                     hi01 = _mm512_shuffle_f32x4(u[c], u[4 + c], 0xEE);
        const __m512 lo23 = _mm512_shuffle_f32x4(u[8 + c], u[12 + c], 0x44),
                     hi23 = _mm512_shuffle_f32x4(u[8 + c], u[12 + c], 0xEE);
        r[c] = _mm512_shuffle_f32x4(lo01, lo23, 0x88);
        r[4 + c] = _mm512_shuffle_f32x4(lo01, lo23, 0xDD);
        r[8 + c] = _mm512_shuffle_f32x4(hi01, hi23, 0x88);
        r[12 + c] = _mm512_shuffle_f32x4(hi01, hi23, 0xDD);
    }
}

// lane m = hsum(v[m]) for 16 vectors at once, with hsum's additions (xsimd's hadd: halves of 8, then
// of 4, then pairs, then the two pair sums), so the same bits: 15 vector additions instead of 16
// reductions. Each level adds the two halves of two inputs' pieces in one vector; after the fourth,
// lane 4k + j holds the sum of the input fed as k + 4j, so the inputs go in that order.
inline __m512 hsum16(const __m512 v[16]) {
    const auto fed = [&](int u) { return v[4 * (u % 4) + u / 4]; };  // fed input u = k + 4j is v[4k + j]
    __m512 a[8], b[4], c[2];
#pragma GCC unroll 8
    for (int m = 0; m < 8; m++) {  // a: the 8 + 8 halves (lanes 0-7 of fed input 2m, 8-15 of 2m + 1)
        const __m512 p = fed(2 * m), q = fed(2 * m + 1);
        a[m] = _mm512_add_ps(_mm512_shuffle_f32x4(p, q, 0xEE), _mm512_shuffle_f32x4(p, q, 0x44));
    }
#pragma GCC unroll 4
    for (int n = 0; n < 4; n++)  // b: 4 + 4, one 128-bit lane per input
        b[n] = _mm512_add_ps(_mm512_shuffle_f32x4(a[2 * n], a[2 * n + 1], 0x88),
                             _mm512_shuffle_f32x4(a[2 * n], a[2 * n + 1], 0xDD));
#pragma GCC unroll 2
    for (int q = 0; q < 2; q++)  // c: adjacent pairs
        c[q] = _mm512_add_ps(_mm512_shuffle_ps(b[2 * q], b[2 * q + 1], 0x88),
                             _mm512_shuffle_ps(b[2 * q], b[2 * q + 1], 0xDD));
    return _mm512_add_ps(_mm512_shuffle_ps(c[0], c[1], 0x88), _mm512_shuffle_ps(c[0], c[1], 0xDD));
}
#endif

}  // namespace hsac::kernels::simd
