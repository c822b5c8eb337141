// Dense layer kernels: register-blocked AVX-512/AVX2 microkernels over xsimd batches.
// HSAC_SIMD=0 routes to the scalar references.
//
// Forward, y = act(x · Wᵀ + b), two paths:
//   packed  (B ≥ kDotMaxB and O > kDotMaxO): W is repacked per call, KC columns at a time, into
//           k-major panels of NR = 2·kW outputs (zero-padded), so each step of the k loop loads two
//           weight vectors and broadcasts MR = 12 inputs into 24 accumulators (the GEMM shape that
//           keeps both FMA pipes busy). Packing costs O·I moves, amortised over B rows.
//           Rows left over from the MR-row tiles go through tiles spanning several panels (k is
//           never split into partial sums), so each output is one FMA chain along k in every tile
//           shape: a row's result does not depend on the batch (dense_forward_packed's invariance).
//   dot     (acting batches, thin heads O ≤ 8): rows of x against rows of W along I, RB rows by OB
//           outputs of vector accumulators, one horizontal sum per output. No packing: W streams once.
// Every loop over a tile dimension carries `#pragma GCC unroll`: without it gcc 12 keeps the
// accumulator arrays on the stack and stores all 24 of them each iteration (store-bound, half speed).
// Backward never packs: dW += dzᵀ·x broadcasts dz[b][o] against rows of x; dx += dz·W broadcasts
// dz[b][o] against rows of W. Both are 6 × 4-vector register tiles (24 accumulators).
#include "kernels/dense.h"

#if HSAC_SIMD
#include <algorithm>
#include <array>
#include <cstdint>
#include <utility>

#include "kernels/simd.h"
#endif

namespace hsac::kernels {

#if HSAC_SIMD

namespace {

using simd::fbatch;
using simd::kW;

constexpr int kNR = kDensePackNR;          // outputs per packed panel
constexpr int kNV = kNR / kW;              // vectors per packed panel
constexpr int kMR = kW >= 16 ? 12 : 3;     // rows per packed tile: kMR·kNV accumulators
constexpr int kKC = 256;                   // k-block of the per-call pack: kNR·kKC floats (32 KiB)
constexpr int kDotMaxO = kDensePackThinO;  // thin heads use the dot path (and keep W unpacked)
constexpr int kDotMaxB = 4;                // acting batches use the dot path
constexpr int kTileV = 4;                  // backward tiles: 4 vectors along I
constexpr int kTileR = 6;                  // backward tiles: 6 rows of dW (outputs) or dx (batch rows)

static_assert(kNR % kW == 0, "a packed panel holds whole vectors");

inline std::ptrdiff_t off(int a, int lda) {
    return static_cast<std::ptrdiff_t>(a) * lda;
}

inline fbatch act_vec(fbatch v, Act act) {
    switch (act) {
        case Act::Identity:
            return v;
        case Act::Relu:
            return xsimd::max(v, fbatch(0.0f));
        case Act::LeakyRelu:
            return xsimd::select(v > fbatch(0.0f), v, v * fbatch(kLeakySlope));
        case Act::Tanh:
            return xsimd::tanh(v);
    }
    return v;
}

// act_vec on every accumulator of a tile, the switch taken once
template <int MR, int V>
inline void act_tile(fbatch (&acc)[MR][V], Act act) {
    const auto each = [&](auto f) {
#pragma GCC unroll 16
        for (int r = 0; r < MR; r++)
#pragma GCC unroll 16
            for (int v = 0; v < V; v++) acc[r][v] = f(acc[r][v]);
    };
    switch (act) {
        case Act::Identity:
            return;
        case Act::Relu:
            each([](fbatch x) { return act_vec(x, Act::Relu); });
            return;
        case Act::LeakyRelu:
            each([](fbatch x) { return act_vec(x, Act::LeakyRelu); });
            return;
        case Act::Tanh:
            each([](fbatch x) { return act_vec(x, Act::Tanh); });
            return;
    }
}

inline fbatch act_grad_vec(fbatch y, Act act) {
    switch (act) {
        case Act::Identity:
            return fbatch(1.0f);
        case Act::Relu:
            return xsimd::select(y > fbatch(0.0f), fbatch(1.0f), fbatch(0.0f));
        case Act::LeakyRelu:
            return xsimd::select(y > fbatch(0.0f), fbatch(1.0f), fbatch(kLeakySlope));
        case Act::Tanh:
            return fbatch(1.0f) - y * y;
    }
    return fbatch(1.0f);
}

using simd::load_n;
using simd::store_n;

// lanes of vector v in a panel holding no outputs
inline int lanes(int no, int v) {
    return std::clamp(no - v * kW, 0, kW);
}

// ---------------------------------------------------------------------------------------------
// forward, packed path

// packs W[o0 : o0+no, k0 : k0+kc] into dst[k·kNR + j] = W[o0+j][k0+k], zero for j ≥ no
void pack_panel(float* dst, const float* w, int I, int o0, int no, int k0, int kc) {
#if defined(__AVX512F__)
    if constexpr (kW == 16) {
        // 16 outputs × 16 columns at a time: 16 row loads, a register transpose, 16 stores of 16
        // outputs each. The scalar transposition below stores with stride kNR, a new cache line per
        // store (12 % of a 1x128, batch-32 update, which packs the actor, the critics and the targets
        // every update); a gather per destination vector reads 16 lines for 16 floats (still 16 %).
        for (int v = 0; v < kNV; v++) {
            const int n = lanes(no, v);
            float* d = dst + v * kW;
            if (n == 0) {
                for (int k = 0; k < kc; k++) _mm512_storeu_ps(d + k * kNR, _mm512_setzero_ps());
                continue;
            }
            const float* src = w + off(o0 + v * kW, I) + k0;
            for (int k = 0; k < kc; k += kW) {
                const int kb = std::min(kW, kc - k);
                const __mmask16 m = static_cast<__mmask16>((1u << kb) - 1u);
                __m512 r[16];
#pragma GCC unroll 16
                for (int j = 0; j < 16; j++)
                    r[j] = j < n ? _mm512_maskz_loadu_ps(m, src + off(j, I) + k) : _mm512_setzero_ps();
                simd::transpose16(r);
                for (int kk = 0; kk < kb; kk++) _mm512_storeu_ps(d + (k + kk) * kNR, r[kk]);
            }
        }
        return;
    }
#endif
    for (int j = 0; j < no; j++) {
        const float* src = w + off(o0 + j, I) + k0;
        for (int k = 0; k < kc; k++) dst[k * kNR + j] = src[k];
    }
    for (int j = no; j < kNR; j++)
        for (int k = 0; k < kc; k++) dst[k * kNR + j] = 0.0f;
}

// MR rows × NP panels of kNR outputs over one k-block (panel p's entries k·kNR + j at
// panel + p·pstride). first: start from the bias (or zero), else from y; last: apply the
// activation; no: valid outputs of the NP panels (stores masked past it). Every output is one FMA
// chain along k, added to the bias or to y at the end, whatever MR and NP: a row's result is the same
// bits in every tile shape, so it does not depend on the batch size or the row's place in the batch
// (batch invariance: one agent's action equals its row of a batched call). Short tiles (MR < 4) cover
// NP > 1 panels instead of splitting k, which keeps ≥ 8 chains in flight.
template <int MR, int NP>
void fwd_packed_tile(float* y, int O, const float* x, int I, const float* panel, std::ptrdiff_t pstride,
                     int kc, const float* bias, int no, bool first, bool last, Act act) {
    constexpr int V = NP * kNV;
    fbatch acc[MR][V];
#pragma GCC unroll 16
    for (int r = 0; r < MR; r++)
#pragma GCC unroll 16
        for (int v = 0; v < V; v++) acc[r][v] = fbatch(0.0f);
    const float* xr[MR];
#pragma GCC unroll 16
    for (int r = 0; r < MR; r++) xr[r] = x + off(r, I);
    for (int k = 0; k < kc; k++) {
        fbatch wv[V];
#pragma GCC unroll 16
        for (int p = 0; p < NP; p++)
#pragma GCC unroll 16
            for (int v = 0; v < kNV; v++)
                wv[p * kNV + v] = simd::load(panel + p * pstride + k * kNR + v * kW);
#pragma GCC unroll 16
        for (int r = 0; r < MR; r++) {
            const fbatch xv(xr[r][k]);
#pragma GCC unroll 16
            for (int v = 0; v < V; v++) acc[r][v] = simd::fma(xv, wv[v], acc[r][v]);
        }
    }
    // the epilogue with its choices made once per tile, not per vector (at a short k loop, as a
    // first layer of a dozen inputs has, the per-vector branches cost as much as the loop): the same
    // operations on every output as before, so the same bits
    int n[V];
#pragma GCC unroll 16
    for (int v = 0; v < V; v++) n[v] = lanes(no, v);
    if (!first) {
#pragma GCC unroll 16
        for (int r = 0; r < MR; r++)
#pragma GCC unroll 16
            for (int v = 0; v < V; v++)
                if (n[v] > 0) acc[r][v] += load_n(y + off(r, O) + v * kW, n[v]);
    } else if (bias) {
        fbatch bv[V];
#pragma GCC unroll 16
        for (int v = 0; v < V; v++) bv[v] = n[v] > 0 ? load_n(bias + v * kW, n[v]) : fbatch(0.0f);
#pragma GCC unroll 16
        for (int r = 0; r < MR; r++)
#pragma GCC unroll 16
            for (int v = 0; v < V; v++) acc[r][v] += bv[v];
    }
    if (last) act_tile<MR, V>(acc, act);
#pragma GCC unroll 16
    for (int r = 0; r < MR; r++)
#pragma GCC unroll 16
        for (int v = 0; v < V; v++)
            if (n[v] > 0) store_n(y + off(r, O) + v * kW, acc[r][v], n[v]);
}

using FwdTile = void (*)(float*, int, const float*, int, const float*, std::ptrdiff_t, int, const float*, int,
                         bool, bool, Act);

// panels per tile for MR rows: enough for MR·NP·kNV ≥ 8 independent chains
constexpr int np_for(int mr) {
    return mr * kNV >= 8 ? 1 : (8 + mr * kNV - 1) / (mr * kNV);
}

template <int... R>
constexpr auto make_fwd_tiles(std::integer_sequence<int, R...>) {
    return std::array<FwdTile, sizeof...(R)>{&fwd_packed_tile<R + 1, 1>...};
}

template <int... R>
constexpr auto make_fwd_wide_tiles(std::integer_sequence<int, R...>) {
    return std::array<FwdTile, sizeof...(R)>{&fwd_packed_tile<R + 1, np_for(R + 1)>...};
}

constexpr auto kFwdTiles = make_fwd_tiles(std::make_integer_sequence<int, kMR>{});           // one panel
constexpr auto kFwdWideTiles = make_fwd_wide_tiles(std::make_integer_sequence<int, kMR>{});  // np_for panels

// the tiles of np panels (o0 onwards, panel p at panel + p·pstride) over one k-block, all B rows:
// full kMR-row tiles panel by panel, the remaining rows np_for(rows) panels at a time when np allows
inline void forward_panels(float* y, const float* x, const float* panel, std::ptrdiff_t pstride, int np,
                           const float* b, int B, int I, int O, int o0, int k0, int kc, Act act) {
    const bool first = k0 == 0, last = k0 + kc == I;
    // rows [r0, r0 + rows) × `width` panels from panel p, with the tile for that shape
    auto tile = [&](FwdTile t, int r0, int p, int width) {
        const int op = o0 + p * kNR;
        t(y + off(r0, O) + op, O, x + off(r0, I) + k0, I, panel + p * pstride, pstride, kc,
          b ? b + op : nullptr, std::min(width * kNR, O - op), first, last, act);
    };
    int r0 = 0;
    for (; r0 + kMR <= B; r0 += kMR)
        for (int p = 0; p < np; p++) tile(kFwdTiles[kMR - 1], r0, p, 1);
    if (r0 == B) return;
    const int rows = B - r0, wide = np_for(rows);
    int p = 0;
    for (; p + wide <= np; p += wide) tile(kFwdWideTiles[rows - 1], r0, p, wide);
    for (; p < np; p++) tile(kFwdTiles[rows - 1], r0, p, 1);
}

void forward_packed_from_w(float* y, const float* x, const float* w, int ldw, const float* b, int B, int I,
                           int O, Act act) {
    alignas(64) float panel[kNR * kKC];
    for (int k0 = 0; k0 < I; k0 += kKC) {
        const int kc = std::min(kKC, I - k0);
        for (int o0 = 0; o0 < O; o0 += kNR) {
            pack_panel(panel, w, ldw, o0, std::min(kNR, O - o0), k0, kc);
            forward_panels(y, x, panel, 0, 1, b, B, I, O, o0, k0, kc, act);
        }
    }
}

void forward_prepacked(float* y, const float* x, const float* wp, const float* b, int B, int I, int O,
                       Act act) {
    // k-blocks keep the panel slices and the rows' x slices in L1, as in the per-call pack
    const int panels = (O + kNR - 1) / kNR;
    const std::ptrdiff_t pstride = off(I, kNR);
    for (int k0 = 0; k0 < I; k0 += kKC)
        forward_panels(y, x, wp + off(k0, kNR), pstride, panels, b, B, I, O, 0, k0, std::min(kKC, I - k0),
                       act);
}

// ---------------------------------------------------------------------------------------------
// forward, dot path: RB rows × OB outputs, vector accumulators along I, one horizontal sum each

template <int RB, int OB>
void fwd_dot_tile(float* y, int O, const float* x, const float* w, int ldw, const float* b, int I, Act act) {
    fbatch acc[RB][OB];
#pragma GCC unroll 16
    for (int r = 0; r < RB; r++)
#pragma GCC unroll 16
        for (int o = 0; o < OB; o++) acc[r][o] = fbatch(0.0f);
    int i = 0;
    for (; i + kW <= I; i += kW) {
        fbatch xv[RB];
#pragma GCC unroll 16
        for (int r = 0; r < RB; r++) xv[r] = simd::load(x + off(r, I) + i);
#pragma GCC unroll 16
        for (int o = 0; o < OB; o++) {
            const fbatch wv = simd::load(w + off(o, ldw) + i);
#pragma GCC unroll 16
            for (int r = 0; r < RB; r++) acc[r][o] = simd::fma(xv[r], wv, acc[r][o]);
        }
    }
    if (i < I) {
        const int n = I - i;
        fbatch xv[RB];
#pragma GCC unroll 16
        for (int r = 0; r < RB; r++) xv[r] = simd::load_partial(x + off(r, I) + i, n);
#pragma GCC unroll 16
        for (int o = 0; o < OB; o++) {
            const fbatch wv = simd::load_partial(w + off(o, ldw) + i, n);
#pragma GCC unroll 16
            for (int r = 0; r < RB; r++) acc[r][o] = simd::fma(xv[r], wv, acc[r][o]);
        }
    }
    // the RB·OB horizontal sums, 16 at a time where AVX-512 has them (hsum16: the same bits) and a
    // tile has enough of them to fill it (an acting row of 3 heads is faster one by one)
    float sum[RB * OB];
#if defined(__AVX512F__)
    if constexpr (kW == 16 && RB * OB >= 12) {
        for (int g = 0; g < RB * OB; g += 16) {
            __m512 v[16];
#pragma GCC unroll 16
            for (int m = 0; m < 16; m++)
                v[m] = g + m < RB * OB ? __m512(acc[(g + m) / OB][(g + m) % OB]) : _mm512_setzero_ps();
            const int n = std::min(16, RB * OB - g);
            _mm512_mask_storeu_ps(sum + g, static_cast<__mmask16>((1u << n) - 1u), simd::hsum16(v));
        }
    } else
#endif
    {
#pragma GCC unroll 16
        for (int r = 0; r < RB; r++)
#pragma GCC unroll 16
            for (int o = 0; o < OB; o++) sum[r * OB + o] = simd::hsum(acc[r][o]);
    }
#pragma GCC unroll 16
    for (int r = 0; r < RB; r++)
#pragma GCC unroll 16
        for (int o = 0; o < OB; o++) y[off(r, O) + o] = act_apply(sum[r * OB + o] + (b ? b[o] : 0.0f), act);
}

using DotTile = void (*)(float*, int, const float*, const float*, int, const float*, int, Act);

template <int RB, int... O>
constexpr auto make_dot_row(std::integer_sequence<int, O...>) {
    return std::array<DotTile, sizeof...(O)>{&fwd_dot_tile<RB, O + 1>...};
}

constexpr std::array<std::array<DotTile, kDotMaxO>, kDotMaxB> kDotTiles = {
    make_dot_row<1>(std::make_integer_sequence<int, kDotMaxO>{}),
    make_dot_row<2>(std::make_integer_sequence<int, kDotMaxO>{}),
    make_dot_row<3>(std::make_integer_sequence<int, kDotMaxO>{}),
    make_dot_row<4>(std::make_integer_sequence<int, kDotMaxO>{}),
};

void forward_dot(float* y, const float* x, const float* w, int ldw, const float* b, int B, int I, int O,
                 Act act) {
    // two rows per tile when the head is thin keeps 2·OB ≤ 16 accumulators plus loads in registers;
    // four rows when OB ≤ 4. Two outputs (a pair of heads) take 8 rows at a time where the batch has
    // them: 16 sums per tile, which hsum16 reduces together (each row's arithmetic is the same in
    // every tile, so its bits do not depend on B). One output stays at 4 rows: 12 or 16 rows of it
    // measured slower (load-bound, one FMA per row load).
    for (int r0 = 0; r0 < B;) {
        if (kW == 16 && O == 2 && B - r0 >= 8) {  // (AVX2's 16 registers would spill)
            fwd_dot_tile<8, 2>(y + off(r0, O), O, x + off(r0, I), w, ldw, b, I, act);
            r0 += 8;
            continue;
        }
        for (int o0 = 0; o0 < O; o0 += kDotMaxO) {
            const int ob = std::min(kDotMaxO, O - o0);
            const int rb = std::min(B - r0, ob <= 4 ? 4 : 2);
            kDotTiles[rb - 1][ob - 1](y + off(r0, O) + o0, O, x + off(r0, I), w + off(o0, ldw), ldw,
                                      b ? b + o0 : nullptr, I, act);
        }
        r0 += std::min(B - r0, O <= 4 ? 4 : 2);
    }
}

// ---------------------------------------------------------------------------------------------
// backward

// dW[o0 : o0+OB][i0 : i0+IV·kW) += Σ_b dz[b][o] · x[b][i]; the last vector holds `nl` lanes
template <int OB, int IV>
void bwd_dw_tile(float* dw, int I, const float* dz, int O, const float* x, int B, int nl) {
    fbatch acc[OB][IV];
#pragma GCC unroll 16
    for (int o = 0; o < OB; o++)
#pragma GCC unroll 16
        for (int v = 0; v < IV; v++) acc[o][v] = fbatch(0.0f);
    for (int r = 0; r < B; r++) {
        const float* xr = x + off(r, I);
        const float* gr = dz + off(r, O);
        fbatch xv[IV];
#pragma GCC unroll 16
        for (int v = 0; v < IV; v++) xv[v] = v + 1 < IV ? simd::load(xr + v * kW) : load_n(xr + v * kW, nl);
#pragma GCC unroll 16
        for (int o = 0; o < OB; o++) {
            const fbatch g(gr[o]);
#pragma GCC unroll 16
            for (int v = 0; v < IV; v++) acc[o][v] = simd::fma(g, xv[v], acc[o][v]);
        }
    }
#pragma GCC unroll 16
    for (int o = 0; o < OB; o++) {
        float* d = dw + off(o, I);
#pragma GCC unroll 16
        for (int v = 0; v < IV; v++) {
            const int n = v + 1 < IV ? kW : nl;
            store_n(d + v * kW, load_n(d + v * kW, n) + acc[o][v], n);
        }
    }
}

// dx[r0 : r0+RB][i0 : i0+IV·kW) += Σ_o dz[b][o] · W[o][i]
template <int RB, int IV>
void bwd_dx_tile(float* dx, int I, const float* dz, int O, const float* w, int nl, bool assign) {
    fbatch acc[RB][IV];
#pragma GCC unroll 16
    for (int r = 0; r < RB; r++)
#pragma GCC unroll 16
        for (int v = 0; v < IV; v++) acc[r][v] = fbatch(0.0f);
    for (int o = 0; o < O; o++) {
        const float* wo = w + off(o, I);
        fbatch wv[IV];
#pragma GCC unroll 16
        for (int v = 0; v < IV; v++) wv[v] = v + 1 < IV ? simd::load(wo + v * kW) : load_n(wo + v * kW, nl);
#pragma GCC unroll 16
        for (int r = 0; r < RB; r++) {
            const fbatch g(dz[off(r, O) + o]);
#pragma GCC unroll 16
            for (int v = 0; v < IV; v++) acc[r][v] = simd::fma(g, wv[v], acc[r][v]);
        }
    }
#pragma GCC unroll 16
    for (int r = 0; r < RB; r++) {
        float* d = dx + off(r, I);
#pragma GCC unroll 16
        for (int v = 0; v < IV; v++) {
            const int n = v + 1 < IV ? kW : nl;
            store_n(d + v * kW, (assign ? fbatch(0.0f) : load_n(d + v * kW, n)) + acc[r][v], n);
        }
    }
}

using DwTile = void (*)(float*, int, const float*, int, const float*, int, int);
using DxTile = void (*)(float*, int, const float*, int, const float*, int, bool);

template <int R, int... V>
constexpr auto make_dw_row(std::integer_sequence<int, V...>) {
    return std::array<DwTile, sizeof...(V)>{&bwd_dw_tile<R, V + 1>...};
}

template <int R, int... V>
constexpr auto make_dx_row(std::integer_sequence<int, V...>) {
    return std::array<DxTile, sizeof...(V)>{&bwd_dx_tile<R, V + 1>...};
}

template <int... R>
constexpr auto make_dw_table(std::integer_sequence<int, R...>) {
    return std::array<std::array<DwTile, kTileV>, sizeof...(R)>{
        make_dw_row<R + 1>(std::make_integer_sequence<int, kTileV>{})...};
}

template <int... R>
constexpr auto make_dx_table(std::integer_sequence<int, R...>) {
    return std::array<std::array<DxTile, kTileV>, sizeof...(R)>{
        make_dx_row<R + 1>(std::make_integer_sequence<int, kTileV>{})...};
}

constexpr auto kDwTiles = make_dw_table(std::make_integer_sequence<int, kTileR>{});
constexpr auto kDxTiles = make_dx_table(std::make_integer_sequence<int, kTileR>{});

constexpr int kPanel = kTileV * kW;  // floats of I per backward tile

#if defined(__AVX512F__)
// dW for a thin input (I ≤ kThinI: a first layer of a dozen inputs). The tiles above run along I,
// so at I = 12 a tile is 6 chains of one part-empty vector, with 7 loads per 6 FMAs. Here vectors run
// along the outputs (dz's rows) instead: NV vectors of 16 outputs × NI inputs, 2 + NI loads per
// NV·NI FMAs per row. Each output's chain is the same FMAs in the same row order from zero, added to
// dW at the end, so the bits are the tiles'; a 16 × 16 transpose puts the columns into dW's rows.
constexpr int kThinI = 16;   // inputs up to which dW takes this path
constexpr int kThinNI = 12;  // inputs per thin tile: NV·NI ≤ 24 accumulators

template <int NI, int NV>
void bwd_dw_thin_tile(float* dw, int I, const float* dz, int O, const float* x, int B, int no) {
    __m512 acc[NI][NV];
#pragma GCC unroll 16
    for (int i = 0; i < NI; i++)
#pragma GCC unroll 4
        for (int v = 0; v < NV; v++) acc[i][v] = _mm512_setzero_ps();
    __mmask16 m[NV];
#pragma GCC unroll 4
    for (int v = 0; v < NV; v++) {
        const int n = lanes(no, v);
        m[v] = static_cast<__mmask16>(n >= 16 ? 0xFFFFu : (1u << n) - 1u);
    }
    for (int r = 0; r < B; r++) {
        const float* gr = dz + off(r, O);
        const float* xr = x + off(r, I);
        __m512 g[NV];
#pragma GCC unroll 4
        for (int v = 0; v < NV; v++) g[v] = _mm512_maskz_loadu_ps(m[v], gr + v * kW);
#pragma GCC unroll 16
        for (int i = 0; i < NI; i++) {
            const __m512 xb = _mm512_set1_ps(xr[i]);
#pragma GCC unroll 4
            for (int v = 0; v < NV; v++) acc[i][v] = _mm512_fmadd_ps(g[v], xb, acc[i][v]);
        }
    }
    const __mmask16 mi = static_cast<__mmask16>((1u << NI) - 1u);
#pragma GCC unroll 4
    for (int v = 0; v < NV; v++) {
        __m512 t[16];
#pragma GCC unroll 16
        for (int i = 0; i < 16; i++) t[i] = i < NI ? acc[i][v] : _mm512_setzero_ps();
        simd::transpose16(t);  // t[j]: output v·16 + j, its NI inputs in lanes 0 … NI − 1
        const int n = lanes(no, v);
        for (int j = 0; j < n; j++) {
            float* d = dw + off(v * kW + j, I);
            _mm512_mask_storeu_ps(d, mi, _mm512_add_ps(_mm512_maskz_loadu_ps(mi, d), t[j]));
        }
    }
}

using DwThinTile = void (*)(float*, int, const float*, int, const float*, int, int);

template <int NV, int... N>
constexpr auto make_dw_thin_row(std::integer_sequence<int, N...>) {
    return std::array<DwThinTile, sizeof...(N)>{&bwd_dw_thin_tile<N + 1, NV>...};
}

// [nv − 1][ni − 1]: nv vectors of outputs (1 or 2), ni inputs
constexpr std::array<std::array<DwThinTile, kThinNI>, 2> kDwThinTiles = {
    make_dw_thin_row<1>(std::make_integer_sequence<int, kThinNI>{}),
    make_dw_thin_row<2>(std::make_integer_sequence<int, kThinNI>{})};
#endif

}  // namespace

void dense_forward(float* y, const float* x, const float* w, const float* b, int B, int I, int O, Act act,
                   int ldw) {
    const int lw = ldw > 0 ? ldw : I;
    if (B <= kDotMaxB || O <= kDotMaxO) {
        forward_dot(y, x, w, lw, b, B, I, O, act);
    } else {
        forward_packed_from_w(y, x, w, lw, b, B, I, O, act);
    }
}

bool dense_forward_is_one_chain(int B, int I, int O) {
    return !(B <= kDotMaxB || O <= kDotMaxO) && I <= kKC;
}

bool dense_forward_packed_is_one_chain(int I, int O) {
    return O > kDotMaxO && I <= kKC;
}

void dense_forward_continue(float* y, const float* base, int rows_per_base, const float* xa, int ldxa,
                            const float* wt, const float* b, int R, int A, int O, Act act) {
    // the packed tiles' epilogue after A more FMA steps of each chain: sum = acc + bias, then act;
    // four vectors of outputs at a time keep four chains in flight per broadcast
    constexpr int kV = 4;
    for (int r = 0; r < R; r++) {
        const float* br = base + off(r / rows_per_base, O);
        const float* xr = xa + off(r, ldxa);
        float* yr = y + off(r, O);
        int o0 = 0;
        for (; o0 + kV * kW <= O; o0 += kV * kW) {
            fbatch acc[kV];
#pragma GCC unroll 4
            for (int v = 0; v < kV; v++) acc[v] = simd::load(br + o0 + v * kW);
            for (int j = 0; j < A; j++) {
                const fbatch xv(xr[j]);
                const float* wj = wt + off(j, O) + o0;
#pragma GCC unroll 4
                for (int v = 0; v < kV; v++) acc[v] = simd::fma(xv, simd::load(wj + v * kW), acc[v]);
            }
#pragma GCC unroll 4
            for (int v = 0; v < kV; v++) {
                fbatch sum = acc[v];
                if (b) sum += simd::load(b + o0 + v * kW);
                simd::store(yr + o0 + v * kW, act_vec(sum, act));
            }
        }
        for (; o0 < O; o0 += kW) {
            const int n = std::min(kW, O - o0);
            fbatch acc = load_n(br + o0, n);
            for (int j = 0; j < A; j++) acc = simd::fma(fbatch(xr[j]), load_n(wt + off(j, O) + o0, n), acc);
            if (b) acc += load_n(b + o0, n);
            store_n(yr + o0, act_vec(acc, act), n);
        }
    }
}

void dense_forward_packed_prefix(float* y, const float* x, const float* wp, int I_packed, int B, int I,
                                 int O) {
    // the k loop stops after I of the pack's I_packed columns; one k-block, so first and last
    forward_panels(y, x, wp, off(I_packed, kNR), (O + kNR - 1) / kNR, nullptr, B, I, O, 0, 0, I,
                   Act::Identity);
}

void dense_pack(float* wp, const float* w, int I, int O) {
    // thin heads keep the (O, I) layout: their dot path reads it directly
    if (O <= kDotMaxO) {
        std::copy(w, w + off(O, I), wp);
        return;
    }
    for (int o0 = 0; o0 < O; o0 += kNR)
        pack_panel(wp + off(o0 / kNR, I) * kNR, w, I, o0, std::min(kNR, O - o0), 0, I);
}

void dense_forward_packed(float* y, const float* x, const float* wp, const float* b, int B, int I, int O,
                          Act act) {
    if (O <= kDotMaxO) {
        forward_dot(y, x, wp, I, b, B, I, O, act);
    } else {
        forward_prepacked(y, x, wp, b, B, I, O, act);
    }
}

void dense_backward(float* dx, float* dw, float* db, float* dz, const float* dy, const float* y,
                    const float* x, const float* w, int B, int I, int O, Act act, int dx_begin,
                    bool dx_assign) {
    // dz = dy ⊙ act'(y)
    const float* g = dy;
    if (act != Act::Identity || dz) {
        const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(B) * O;
        std::ptrdiff_t k = 0;
        for (; k + kW <= n; k += kW)
            simd::store(dz + k, simd::load(dy + k) * act_grad_vec(simd::load(y + k), act));
        if (k < n) {
            const int r = static_cast<int>(n - k);
            simd::store_partial(
                dz + k, simd::load_partial(dy + k, r) * act_grad_vec(simd::load_partial(y + k, r), act), r);
        }
        g = dz;
    }
    // db += Σ_b dz[b]
    if (db) {
        for (int o0 = 0; o0 < O; o0 += kW) {
            const int n = std::min(kW, O - o0);
            fbatch acc(0.0f);
            for (int r = 0; r < B; r++) acc += load_n(g + off(r, O) + o0, n);
            store_n(db + o0, load_n(db + o0, n) + acc, n);
        }
    }
    // dW += dzᵀ · x, tiles of kTileR outputs × kPanel inputs (skipped for an input-gradient-only pass)
    bool dw_thin = false;
#if defined(__AVX512F__)
    if constexpr (kW == 16) dw_thin = dw && I <= kThinI;
    if (dw_thin)  // thin inputs: tiles of 32 outputs × up to kThinNI inputs
        for (int i0 = 0; i0 < I; i0 += kThinNI) {
            const int ni = std::min(kThinNI, I - i0);
            for (int o0 = 0; o0 < O; o0 += 2 * kW) {
                const int no = std::min(2 * kW, O - o0);
                kDwThinTiles[no > kW ? 1 : 0][ni - 1](dw + off(o0, I) + i0, I, g + o0, O, x + i0, B, no);
            }
        }
#endif
    for (int i0 = 0; dw && !dw_thin && i0 < I; i0 += kPanel) {
        const int ni = std::min(kPanel, I - i0);
        const int nv = (ni + kW - 1) / kW, nl = ni - (nv - 1) * kW;
        for (int o0 = 0; o0 < O; o0 += kTileR) {
            const int no = std::min(kTileR, O - o0);
            kDwTiles[no - 1][nv - 1](dw + off(o0, I) + i0, I, g + o0, O, x + i0, B, nl);
        }
    }
    // dx[:, dx_begin:] += dz · W[:, dx_begin:], tiles of kTileR rows × kPanel inputs
    if (dx) {
        for (int i0 = dx_begin; i0 < I; i0 += kPanel) {
            const int ni = std::min(kPanel, I - i0);
            const int nv = (ni + kW - 1) / kW, nl = ni - (nv - 1) * kW;
            for (int r0 = 0; r0 < B; r0 += kTileR) {
                const int nr = std::min(kTileR, B - r0);
                kDxTiles[nr - 1][nv - 1](dx + off(r0, I) + i0, I, g + off(r0, O), O, w + i0, nl, dx_assign);
            }
        }
    }
}

#else  // scalar build

void dense_forward(float* y, const float* x, const float* w, const float* b, int B, int I, int O, Act act,
                   int ldw) {
    dense_forward_ref(y, x, w, b, B, I, O, act, ldw);
}

// the reference adds the bias first: no split of it has the whole forward's bits
bool dense_forward_is_one_chain(int, int, int) {
    return false;
}

bool dense_forward_packed_is_one_chain(int, int) {
    return false;
}

void dense_forward_continue(float* y, const float* base, int rows_per_base, const float* xa, int ldxa,
                            const float* wt, const float* b, int R, int A, int O, Act act) {
    dense_forward_continue_ref(y, base, rows_per_base, xa, ldxa, wt, b, R, A, O, act);
}

void dense_forward_packed_prefix(float* y, const float* x, const float* wp, int I_packed, int B, int I,
                                 int O) {
    dense_forward_packed_prefix_ref(y, x, wp, I_packed, B, I, O);
}

void dense_backward(float* dx, float* dw, float* db, float* dz, const float* dy, const float* y,
                    const float* x, const float* w, int B, int I, int O, Act act, int dx_begin,
                    bool dx_assign) {
    dense_backward_ref(dx, dw, db, dz, dy, y, x, w, B, I, O, act, dx_begin, dx_assign);
}

void dense_pack(float* wp, const float* w, int I, int O) {
    dense_pack_ref(wp, w, I, O);
}

void dense_forward_packed(float* y, const float* x, const float* wp, const float* b, int B, int I, int O,
                          Act act) {
    dense_forward_packed_ref(y, x, wp, b, B, I, O, act);
}

#endif

}  // namespace hsac::kernels
