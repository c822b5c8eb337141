// The bf16 dense forward (kernels/dense_bf16.h): an AVX512-BF16 register tile and its scalar twin.
//
// Kernel: tiles of kMR rows × kNV panels (16 fp32 outputs each): kMR·kNV zmm accumulators. For
// every input pair k the tile loads its kNV panels' 32-bf16 rows of W once and, per row, broadcasts
// that row's bf16 pair (one 32-bit word) against them with vdpbf16ps. The inputs are converted to
// bf16 once per call into the caller's scratch (vcvtne2ps2bf16, 32 values per instruction), padded
// to an even count. No per-call weight work: the pack is made once per parameter change.
#include "kernels/dense_bf16.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <utility>

#if HSAC_SIMD && defined(__AVX512BF16__) && defined(__AVX512BW__) && defined(__AVX512VL__)
#define HSAC_BF16_KERNEL 1
#include <immintrin.h>

#include "kernels/simd.h"
#else
#define HSAC_BF16_KERNEL 0
#endif

namespace hsac::kernels {

namespace {

inline std::uint32_t bits_of(float f) {
    std::uint32_t u;
    std::memcpy(&u, &f, sizeof u);
    return u;
}

float act_scalar(float z, Act act) {
    return act_apply<float>(z, act);
}

}  // namespace

bf16 bf16_from_float(float f) {
    std::uint32_t u = bits_of(f);
    if ((u & 0x7F800000u) == 0x7F800000u && (u & 0x007FFFFFu) != 0)
        return static_cast<bf16>((u >> 16) | 0x0040u);                          // NaN: quiet, sign kept
    if ((u & 0x7F800000u) == 0) return static_cast<bf16>((u >> 16) & 0x8000u);  // zero, denormal → ±0
    u += 0x7FFFu + ((u >> 16) & 1u);                                            // nearest, ties to even
    return static_cast<bf16>(u >> 16);
}

float bf16_to_float(bf16 h) {
    const std::uint32_t u = std::uint32_t(h) << 16;
    float f;
    std::memcpy(&f, &u, sizeof f);
    return f;
}

namespace {

// the scalar pack of an (O outputs, I inputs) matrix whose element (o, i) is src[o·so + i·si]:
// W itself (so = I, si = 1) or the transpose of a row-major m (so = 1, si = m's row length)
void pack_strided(bf16* wp, const float* src, int I, int O, std::size_t so, std::size_t si) {
    const int P = (I + 1) / 2, panels = (O + kBf16NR - 1) / kBf16NR;
    for (int p = 0; p < panels; p++)
        for (int k = 0; k < P; k++)
            for (int j = 0; j < kBf16NR; j++)
                for (int h = 0; h < 2; h++) {
                    const int o = p * kBf16NR + j, i = 2 * k + h;
                    const float v = o < O && i < I ? src[std::size_t(o) * so + std::size_t(i) * si] : 0.0f;
                    wp[(std::size_t(p) * std::size_t(P) + std::size_t(k)) * 2 * kBf16NR +
                       std::size_t(2 * j + h)] = bf16_from_float(v);
                }
}

// the pack of mᵀ (C outputs by R inputs): entry (panel p, pair k, lane j, h) = m[2k + h][p·16 + j]
void pack_t_ref(bf16* wp, const float* m, int R, int C) {
    pack_strided(wp, m, R, C, 1, std::size_t(C));
}

}  // namespace

void dense_bf16_pack_ref(bf16* wp, const float* w, int I, int O) {
    pack_strided(wp, w, I, O, std::size_t(I), 1);
}

void dense_forward_bf16_ref(float* y, const float* x, const bf16* wp, const float* b, int B, int I, int O,
                            Act act) {
    const int P = (I + 1) / 2;
    for (int r = 0; r < B; r++)
        for (int o = 0; o < O; o++) {
            const int p = o / kBf16NR, j = o % kBf16NR;
            float acc = 0.0f;
            for (int k = 0; k < P; k++) {
                const bf16* wk =
                    wp + (std::size_t(p) * std::size_t(P) + std::size_t(k)) * 2 * kBf16NR + 2 * j;
                const float x0 =
                    bf16_to_float(bf16_from_float(x[std::size_t(r) * std::size_t(I) + std::size_t(2 * k)]));
                const float x1 = 2 * k + 1 < I
                                     ? bf16_to_float(bf16_from_float(
                                           x[std::size_t(r) * std::size_t(I) + std::size_t(2 * k + 1)]))
                                     : 0.0f;
                acc += x1 * bf16_to_float(wk[1]);
                acc += x0 * bf16_to_float(wk[0]);
            }
            if (b) acc += b[o];
            y[std::size_t(r) * std::size_t(O) + std::size_t(o)] = act_scalar(acc, act);
        }
}

namespace {

// dz = dy ⊙ act'(y) of element k: stored into dz when given (then read back: dz may alias dy)
struct BackwardDz {
    const float *dy, *y;
    Act act;

    float operator()(std::size_t k) const {
        return act == Act::Identity ? dy[k] : dy[k] * act_grad_from_output<float>(y[k], act);
    }
};

}  // namespace

void dense_backward_bf16_ref(float* dx, float* dw, float* db, float* dz, const float* dy, const float* y,
                             const float* x, const bf16* wpt, int B, int I, int O, Act act, bool dx_assign) {
    const std::size_t n = std::size_t(B) * std::size_t(O);
    const BackwardDz dz_of{dy, y, act};
    if (dz)
        for (std::size_t k = 0; k < n; k++) dz[k] = dz_of(k);
    const auto g_at = [&](std::size_t k) { return dz ? dz[k] : dz_of(k); };
    const auto bf = [](float v) { return bf16_to_float(bf16_from_float(v)); };
    if (db)
        for (int r = 0; r < B; r++)
            for (int o = 0; o < O; o++) db[o] += g_at(std::size_t(r) * std::size_t(O) + std::size_t(o));
    // dx[r][i] += Σ over pairs of outputs (2m, 2m + 1), the odd product first: Wᵀ's pack holds W[o][i]
    const int PO = (O + 1) / 2;
    for (int r = 0; dx && r < B; r++)
        for (int i = 0; i < I; i++) {
            const int p = i / kBf16NR, j = i % kBf16NR;
            float acc = 0.0f;
            for (int k = 0; k < PO; k++) {
                const bf16* wk =
                    wpt + (std::size_t(p) * std::size_t(PO) + std::size_t(k)) * 2 * kBf16NR + 2 * j;
                const float g0 = bf(g_at(std::size_t(r) * std::size_t(O) + std::size_t(2 * k)));
                const float g1 =
                    2 * k + 1 < O ? bf(g_at(std::size_t(r) * std::size_t(O) + std::size_t(2 * k + 1))) : 0.0f;
                acc += g1 * bf16_to_float(wk[1]);
                acc += g0 * bf16_to_float(wk[0]);
            }
            float& d = dx[std::size_t(r) * std::size_t(I) + std::size_t(i)];
            d = (dx_assign ? 0.0f : d) + acc;
        }
    // dW[o][i] += Σ over pairs of batch rows (2m, 2m + 1), the odd product first
    const int PB = (B + 1) / 2;
    for (int o = 0; dw && o < O; o++)
        for (int i = 0; i < I; i++) {
            float acc = 0.0f;
            for (int k = 0; k < PB; k++) {
                const float g0 = bf(g_at(std::size_t(2 * k) * std::size_t(O) + std::size_t(o)));
                const float x0 = bf(x[std::size_t(2 * k) * std::size_t(I) + std::size_t(i)]);
                const bool odd = 2 * k + 1 < B;
                const float g1 =
                    odd ? bf(g_at(std::size_t(2 * k + 1) * std::size_t(O) + std::size_t(o))) : 0.0f;
                const float x1 = odd ? bf(x[std::size_t(2 * k + 1) * std::size_t(I) + std::size_t(i)]) : 0.0f;
                acc += g1 * x1;
                acc += g0 * x0;
            }
            dw[std::size_t(o) * std::size_t(I) + std::size_t(i)] += acc;
        }
}

#if HSAC_BF16_KERNEL

namespace {

constexpr int kNV = 2;   // panels per tile: 32 outputs
constexpr int kMR = 12;  // rows per tile: 24 accumulators

// the first n lanes of a 16-lane register (n ≤ 0: none, n ≥ 16: all)
inline __mmask16 first_lanes(int n) {
    return static_cast<__mmask16>(n >= 16 ? 0xFFFFu : n > 0 ? (1u << n) - 1u : 0u);
}

inline __m512 act_zmm(__m512 v, Act act) {
    switch (act) {
        case Act::Identity:
            return v;
        case Act::Relu:
            return _mm512_max_ps(v, _mm512_setzero_ps());
        case Act::LeakyRelu: {
            const __mmask16 neg = _mm512_cmp_ps_mask(v, _mm512_setzero_ps(), _CMP_LE_OQ);
            return _mm512_mask_mul_ps(v, neg, v, _mm512_set1_ps(kLeakySlope));
        }
        case Act::Tanh:
            return xsimd::tanh(simd::fbatch(v));
    }
    return v;
}

// rows r0 … r0+mr−1 × panels p0 … p0+nv−1 of y (row stride ldy, O columns); xw the rows' bf16
// pairs as 32-bit words, pair k of row r at xw[r·sr + k·sk] (P pairs); accumulate: y += the product
// (no bias, no activation) instead of y = act(product + b)
template <int MR, int NV>
void tile(float* y, const std::uint32_t* xw, std::size_t sr, std::size_t sk, const bf16* wp, const float* b,
          int r0, int p0, int P, int O, int ldy, bool accumulate, Act act) {
    __m512 acc[MR][NV];
#pragma GCC unroll 16
    for (int r = 0; r < MR; r++)
#pragma GCC unroll 4
        for (int v = 0; v < NV; v++) acc[r][v] = _mm512_setzero_ps();
    const bf16* w0 = wp + std::size_t(p0) * std::size_t(P) * 2 * kBf16NR;
    for (int k = 0; k < P; k++) {
        __m512bh wv[NV];
#pragma GCC unroll 4
        for (int v = 0; v < NV; v++)
            wv[v] = reinterpret_cast<__m512bh>(
                _mm512_loadu_si512(w0 + (std::size_t(v) * std::size_t(P) + std::size_t(k)) * 2 * kBf16NR));
#pragma GCC unroll 16
        for (int r = 0; r < MR; r++) {
            const __m512bh xr = reinterpret_cast<__m512bh>(
                _mm512_set1_epi32(static_cast<int>(xw[std::size_t(r0 + r) * sr + std::size_t(k) * sk])));
#pragma GCC unroll 4
            for (int v = 0; v < NV; v++) acc[r][v] = _mm512_dpbf16_ps(acc[r][v], xr, wv[v]);
        }
    }
    // the epilogue's choices made once per tile (at a short pair loop, a 64-wide layer's 32 pairs,
    // per-row branches weigh): the same operations on every output, so the same bits
    __mmask16 m[NV];
#pragma GCC unroll 4
    for (int v = 0; v < NV; v++) {
        const int n = std::min(kBf16NR, O - (p0 + v) * kBf16NR);
        m[v] = first_lanes(n);
    }
    const auto dst = [&](int r, int v) {
        return y + std::size_t(r0 + r) * std::size_t(ldy) + std::size_t((p0 + v) * kBf16NR);
    };
    if (accumulate) {
#pragma GCC unroll 4
        for (int v = 0; v < NV; v++)
#pragma GCC unroll 16
            for (int r = 0; r < MR; r++)
                _mm512_mask_storeu_ps(dst(r, v), m[v],
                                      _mm512_add_ps(_mm512_maskz_loadu_ps(m[v], dst(r, v)), acc[r][v]));
        return;
    }
#pragma GCC unroll 4
    for (int v = 0; v < NV; v++) {
        const __m512 bias = b ? _mm512_maskz_loadu_ps(m[v], b + (p0 + v) * kBf16NR) : _mm512_setzero_ps();
#pragma GCC unroll 16
        for (int r = 0; r < MR; r++) acc[r][v] = _mm512_add_ps(acc[r][v], bias);
    }
    const auto each = [&](auto f) {
#pragma GCC unroll 16
        for (int r = 0; r < MR; r++)
#pragma GCC unroll 4
            for (int v = 0; v < NV; v++) acc[r][v] = f(acc[r][v]);
    };
    switch (act) {
        case Act::Identity:
            break;
        case Act::Relu:
            each([](__m512 x) { return act_zmm(x, Act::Relu); });
            break;
        case Act::LeakyRelu:
            each([](__m512 x) { return act_zmm(x, Act::LeakyRelu); });
            break;
        case Act::Tanh:
            each([](__m512 x) { return act_zmm(x, Act::Tanh); });
            break;
    }
#pragma GCC unroll 4
    for (int v = 0; v < NV; v++)
#pragma GCC unroll 16
        for (int r = 0; r < MR; r++) _mm512_mask_storeu_ps(dst(r, v), m[v], acc[r][v]);
}

using TileFn = void (*)(float*, const std::uint32_t*, std::size_t, std::size_t, const bf16*, const float*,
                        int, int, int, int, int, bool, Act);

template <int... R>
constexpr auto tiles_for(std::integer_sequence<int, R...>) {
    struct Row {
        TileFn fn[kNV];
    };

    return std::array<Row, sizeof...(R)>{Row{{&tile<R + 1, 1>, &tile<R + 1, 2>}}...};
}

const auto kTiles = tiles_for(std::make_integer_sequence<int, kMR>{});

bool cpu_has_bf16() {
    static const bool has = __builtin_cpu_supports("avx512bf16") && __builtin_cpu_supports("avx512bw") &&
                            __builtin_cpu_supports("avx512vl");
    return has;
}

// y (M, N; row stride ldy) = act(A · Bᵀ + b), or y += A · Bᵀ: A as M rows of P bf16-pair words
// (row r's pair k at aw[r·sr + k·sk]), B packed (N outputs by P input pairs)
void gemm(float* y, int ldy, const std::uint32_t* aw, std::size_t sr, std::size_t sk, const bf16* bp,
          const float* b, int M, int P, int N, bool accumulate, Act act) {
    const int panels = (N + kBf16NR - 1) / kBf16NR;
    // full kMR-row tiles, but a short remainder (256 = 21·12 + 4) is merged with the last full tile
    // and split in two halves: two 8-row tiles (16 chains each) instead of a 4-row one (8 chains, too
    // few to hide vdpbf16ps's latency). Each output is one chain over k whatever its tile, so the
    // bits do not change.
    const int rem = M % kMR, split = rem > 0 && rem < kMR / 2 + 2 && M > kMR ? kMR + rem : 0;
    for (int p0 = 0; p0 < panels; p0 += kNV) {
        const int nv = std::min(kNV, panels - p0);
        const auto run = [&](int r0, int mr) {
            kTiles[std::size_t(mr - 1)].fn[nv - 1](y, aw, sr, sk, bp, b, r0, p0, P, N, ldy, accumulate, act);
        };
        int r0 = 0;
        for (; r0 + kMR <= M - split; r0 += kMR) run(r0, kMR);
        if (split > 0) {
            run(r0, split / 2);
            run(r0 + split / 2, split - split / 2);
        } else if (r0 < M) {
            run(r0, M - r0);
        }
    }
}

// both rows rounded (vcvtne2ps2bf16: a's 16 bf16 in the low half, b's in the high half), and the
// 16 pair words a[j] | b[j] << 16 of them (one vpermw)
struct Bf16Pair {
    __m512i halves, words;
};

inline Bf16Pair bf16_pair(__m512 a, __m512 b) {
    // word j takes halves' elements j (a[j]) and 16 + j (b[j])
    const __m512i interleave = _mm512_set_epi16(31, 15, 30, 14, 29, 13, 28, 12, 27, 11, 26, 10, 25, 9, 24, 8,
                                                23, 7, 22, 6, 21, 5, 20, 4, 19, 3, 18, 2, 17, 1, 16, 0);
    const __m512i h = reinterpret_cast<__m512i>(_mm512_cvtne2ps_pbh(b, a));
    return {h, _mm512_permutexvar_epi16(interleave, h)};
}

// pack_t_ref's layout from pair words of two rows of m: panel p, pair k is m's rows 2k and 2k + 1 at
// columns p·16 … p·16 + 15, interleaved (no transposition: the pairs run down m's rows). Blocks of
// kPackRows pairs: each block's rows are read in order and each panel gets a contiguous run of the
// block's pairs (one panel at a time over all k would read m down its columns, a line per pair, and
// all k per panel in turn would write a line per 1–2 KB)
constexpr int kPackRows = 8;

void pack_t_fast(bf16* wp, const float* m, int R, int C) {
    const int P = (R + 1) / 2, panels = (C + kBf16NR - 1) / kBf16NR;
    auto* out = reinterpret_cast<std::uint32_t*>(wp);
    for (int k0 = 0; k0 < P; k0 += kPackRows) {
        const int k1 = std::min(P, k0 + kPackRows);
        for (int p = 0; p < panels; p++) {
            const int c0 = p * kBf16NR, n = std::min(kBf16NR, C - c0);
            const __mmask16 mk = first_lanes(n);
            for (int k = k0; k < k1; k++) {
                const float* r0 = m + std::size_t(2 * k) * std::size_t(C) + std::size_t(c0);
                const __m512 a = _mm512_maskz_loadu_ps(mk, r0);
                const __m512 b = 2 * k + 1 < R ? _mm512_maskz_loadu_ps(mk, r0 + C) : _mm512_setzero_ps();
                // lanes past n are zeros of both rows: zero words, as the layout wants
                _mm512_storeu_si512(out + (std::size_t(p) * std::size_t(P) + std::size_t(k)) * kBf16NR,
                                    bf16_pair(a, b).words);
            }
        }
    }
}

// pack_ref's layout: per panel of 16 rows of W and 16 input pairs, each row's 32 values rounded
// into 16 pair words (consecutive inputs pair up by themselves), then a 16 × 16 word transpose puts
// pair k of the 16 rows into one vector
void pack_fast(bf16* wp, const float* w, int I, int O) {
    const int P = (I + 1) / 2, panels = (O + kBf16NR - 1) / kBf16NR;
    for (int p = 0; p < panels; p++) {
        const int o0 = p * kBf16NR, no = std::min(kBf16NR, O - o0);
        for (int k0 = 0; k0 < P; k0 += 16) {
            const int c0 = 2 * k0, nc = std::min(32, I - c0), nk = std::min(16, P - k0);
            const __mmask16 lo = first_lanes(nc), hi = first_lanes(nc - 16);
            __m512 v[16];
            for (int r = 0; r < 16; r++) {
                if (r >= no) {
                    v[r] = _mm512_setzero_ps();
                    continue;
                }
                const float* row = w + std::size_t(o0 + r) * std::size_t(I) + std::size_t(c0);
                const __m512bh h =
                    _mm512_cvtne2ps_pbh(_mm512_maskz_loadu_ps(hi, row + 16), _mm512_maskz_loadu_ps(lo, row));
                v[r] = reinterpret_cast<__m512>(h);
            }
            simd::transpose16(v);
            for (int k = 0; k < nk; k++)
                _mm512_storeu_ps(
                    reinterpret_cast<float*>(wp + (std::size_t(p) * std::size_t(P) + std::size_t(k0 + k)) *
                                                      2 * kBf16NR),
                    v[k]);
        }
    }
}

}  // namespace

bool dense_bf16_available() {
    return cpu_has_bf16();
}

void dense_bf16_pack_t(bf16* wp, const float* m, int R, int C) {
    if (cpu_has_bf16())
        pack_t_fast(wp, m, R, C);
    else
        pack_t_ref(wp, m, R, C);
}

void dense_bf16_pack(bf16* wp, const float* w, int I, int O) {
    if (cpu_has_bf16())
        pack_fast(wp, w, I, O);
    else
        dense_bf16_pack_ref(wp, w, I, O);
}

const char* dense_bf16_unavailable_reason() {
    return cpu_has_bf16() ? "" : "this CPU lacks AVX512-BF16, -BW or -VL (the build has the kernel)";
}

void bf16_convert(bf16* dst, const float* src, std::size_t n) {
    std::size_t k = 0;
    if (cpu_has_bf16())
        for (; k + 32 <= n; k += 32) {
            const __m512bh h = _mm512_cvtne2ps_pbh(_mm512_loadu_ps(src + k + 16), _mm512_loadu_ps(src + k));
            _mm512_storeu_si512(dst + k, reinterpret_cast<__m512i>(h));
        }
    if (cpu_has_bf16())
        for (; k < n; k += 16) {  // the tail, 16 (masked) at a time: rows of a dozen inputs are all tail
            const __mmask16 m = first_lanes(static_cast<int>(n - k));
            const __m256bh h = _mm512_cvtneps_pbh(_mm512_maskz_loadu_ps(m, src + k));
            _mm256_mask_storeu_epi16(dst + k, m, reinterpret_cast<__m256i>(h));
        }
    for (; k < n; k++) dst[k] = bf16_from_float(src[k]);
}

void dense_forward_bf16(float* y, const float* x, const bf16* wp, const float* b, int B, int I, int O,
                        Act act, bf16* xs) {
    if (!cpu_has_bf16()) {
        dense_forward_bf16_ref(y, x, wp, b, B, I, O, act);
        return;
    }
    // the inputs as bf16 pairs, rows padded to an even length
    const int P = (I + 1) / 2;
    if (I % 2 == 0)  // rows need no padding: one conversion of the whole matrix
        bf16_convert(xs, x, std::size_t(B) * std::size_t(I));
    else
        for (int r = 0; r < B; r++) {
            bf16* row = xs + std::size_t(r) * std::size_t(P) * 2;
            bf16_convert(row, x + std::size_t(r) * std::size_t(I), std::size_t(I));
            row[I] = 0;
        }
    gemm(y, O, reinterpret_cast<const std::uint32_t*>(xs), std::size_t(P), 1, wp, b, B, P, O, false, act);
}

void dense_backward_bf16(float* dx, float* dw, float* db, float* dz, const float* dy, const float* y,
                         const float* x, const bf16* wpt, int B, int I, int O, Act act, bf16* scratch,
                         bool dx_assign) {
    if (!cpu_has_bf16()) {
        dense_backward_bf16_ref(dx, dw, db, dz, dy, y, x, wpt, B, I, O, act, dx_assign);
        return;
    }
    // One pass over dy, 16 outputs × a pair of rows at a time, in the reference's operation order:
    // dz = dy ⊙ act'(y) (stored when dz is given), db += Σ_r dz[r] row by row, and dz rounded to
    // bf16 twice: rows as pairs along O for dx (a_dx, rows padded to an even length) and pair words
    // of rows 2k, 2k + 1 for dW (aw[k·O + o], pairs along the batch).
    const int PO = (O + 1) / 2, PB = (B + 1) / 2;
    bf16* a_dx = scratch;
    auto* aw = reinterpret_cast<std::uint32_t*>(scratch + (dx ? std::size_t(B) * std::size_t(PO) * 2 : 0));
    const __m512 one = _mm512_set1_ps(1.0f), zero = _mm512_setzero_ps();
    const auto dz_of = [&](std::size_t at, __mmask16 m) {
        const __m512 dv = _mm512_maskz_loadu_ps(m, dy + at);
        if (act == Act::Identity) return dv;
        const __m512 yv = _mm512_maskz_loadu_ps(m, y + at);
        __m512 d = one;
        if (act == Act::Relu || act == Act::LeakyRelu)
            d = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(yv, zero, _CMP_GT_OQ),
                                     act == Act::Relu ? zero : _mm512_set1_ps(kLeakySlope), one);
        else if (act == Act::Tanh)
            d = _mm512_sub_ps(one, _mm512_mul_ps(yv, yv));
        return _mm512_mul_ps(dv, d);
    };
    // rows outer, so that dy, y and the roundings are read and written in order (16 outputs at a
    // time down the batch touch a line per row 4·O bytes apart); db is still added to row by row
    for (int r = 0; r < B; r += 2) {
        const bool two = r + 1 < B;
        for (int o0 = 0; o0 < O; o0 += 16) {
            const __mmask16 m = first_lanes(O - o0);
            const std::size_t at0 = std::size_t(r) * std::size_t(O) + std::size_t(o0);
            const std::size_t at1 = at0 + std::size_t(O);
            const __m512 d0 = dz_of(at0, m), d1 = two ? dz_of(at1, m) : zero;
            if (dz) {
                _mm512_mask_storeu_ps(dz + at0, m, d0);
                if (two) _mm512_mask_storeu_ps(dz + at1, m, d1);
            }
            if (db) {
                __m512 acc = _mm512_add_ps(_mm512_maskz_loadu_ps(m, db + o0), d0);
                if (two) acc = _mm512_add_ps(acc, d1);
                _mm512_mask_storeu_ps(db + o0, m, acc);
            }
            const Bf16Pair both = bf16_pair(d0, d1);
            const __m256i h0 = _mm512_castsi512_si256(both.halves),
                          h1 = _mm512_extracti64x4_epi64(both.halves, 1);
            if (dx) {
                bf16* row = a_dx + std::size_t(r) * std::size_t(PO) * 2 + std::size_t(o0);
                _mm256_mask_storeu_epi16(row, m, h0);
                if (two) _mm256_mask_storeu_epi16(row + std::size_t(PO) * 2, m, h1);
            }
            if (dw)
                _mm512_mask_storeu_epi32(aw + std::size_t(r / 2) * std::size_t(O) + std::size_t(o0), m,
                                         both.words);
        }
    }
    if (dx) {
        if (O % 2)
            for (int r = 0; r < B; r++) a_dx[std::size_t(r) * std::size_t(PO) * 2 + std::size_t(O)] = 0;
        // accumulate = false stores the product plus a zero bias: the bits of adding it to zeros
        gemm(dx, I, reinterpret_cast<const std::uint32_t*>(a_dx), std::size_t(PO), 1, wpt, nullptr, B, PO, I,
             !dx_assign, Act::Identity);
    }
    if (dw) {
        // B = xᵀ packed (I outputs by batch pairs), two rows of x interleaved per panel
        bf16* xp = reinterpret_cast<bf16*>(aw) + std::size_t(O) * std::size_t(PB) * 2;
        pack_t_fast(xp, x, B, I);
        gemm(dw, I, aw, 1, std::size_t(O), xp, nullptr, O, PB, I, true, Act::Identity);
    }
}

#else  // no AVX512-BF16 in this build: the reference

bool dense_bf16_available() {
    return false;
}

void dense_bf16_pack_t(bf16* wp, const float* m, int R, int C) {
    pack_t_ref(wp, m, R, C);
}

void dense_bf16_pack(bf16* wp, const float* w, int I, int O) {
    dense_bf16_pack_ref(wp, w, I, O);
}

const char* dense_bf16_unavailable_reason() {
#if !HSAC_SIMD
    return "this build has no SIMD kernels (HSAC_SIMD=OFF)";
#else
    return "this build was compiled without AVX512-BF16, -BW and -VL (-march lacks one of them)";
#endif
}

void bf16_convert(bf16* dst, const float* src, std::size_t n) {
    for (std::size_t k = 0; k < n; k++) dst[k] = bf16_from_float(src[k]);
}

void dense_forward_bf16(float* y, const float* x, const bf16* wp, const float* b, int B, int I, int O,
                        Act act, bf16*) {
    dense_forward_bf16_ref(y, x, wp, b, B, I, O, act);
}

void dense_backward_bf16(float* dx, float* dw, float* db, float* dz, const float* dy, const float* y,
                         const float* x, const bf16* wpt, int B, int I, int O, Act act, bf16*,
                         bool dx_assign) {
    dense_backward_bf16_ref(dx, dw, db, dz, dy, y, x, wpt, B, I, O, act, dx_assign);
}

#endif

}  // namespace hsac::kernels
