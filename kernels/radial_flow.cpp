// SIMD radial flows: one lane per batch row, so the kernels vectorise for any dimension m (m is 1–3 in
// the paper's tasks, where row-wise SIMD would waste most lanes). HSAC_SIMD=0 routes to the references.
#include "kernels/radial_flow.h"

#include <cmath>
#include <cstddef>

#include "kernels/simd.h"

namespace hsac::kernels {

#if HSAC_SIMD
using simd::fbatch;
using simd::kW;

namespace {}  // namespace

void radial_flows_forward(float* zs, float* logdet, const float* params, int N, int B, int m) {
    const std::size_t S = std::size_t(m) * B;
    const fbatch eps(static_cast<float>(kRadialEps)), m1(static_cast<float>(m - 1));
    // rows outer, flows inner: the running log-det of a chunk stays in a register
    for (int k = 0; k < B; k += kW) {
        const int r = B - k < kW ? B - k : kW;
        fbatch acc(0.0f);
        for (int t = 0; t < N; t++) {
            const float* p = params + std::size_t(t) * (m + 2);
            const float alpha = std::exp(p[m]);
            const float beta = -alpha + std::exp(p[m + 1]);
            const float* zin = zs + std::size_t(t) * S + k;
            float* zout = zs + std::size_t(t + 1) * S + k;
            fbatch r2(0.0f);
            for (int d = 0; d < m; d++) {
                const fbatch v = simd::load_n(zin + std::size_t(d) * B, r) - fbatch(p[d]);
                r2 = simd::fma(v, v, r2);
            }
            const fbatch h = fbatch(1.0f) / (fbatch(alpha) + xsimd::sqrt(r2 + eps));
            const fbatch bh = fbatch(beta) * h;
            for (int d = 0; d < m; d++) {
                const fbatch z = simd::load_n(zin + std::size_t(d) * B, r);
                simd::store_n(zout + std::size_t(d) * B, simd::fma(bh, z - fbatch(p[d]), z), r);
            }
            // log1p keeps L exactly 0 at beta = 0 and accurate near it
            acc = acc + simd::fma(m1, xsimd::log1p(bh), xsimd::log1p(fbatch(alpha) * bh * h));
        }
        simd::store_n(logdet + k, acc, r);
    }
}

void radial_flows_forward_grouped(float* zs, float* logdet, const float* const* params, int N, int B, int m,
                                  int G) {
    const int R = G * B;
    const std::size_t S = std::size_t(m) * R;
    const fbatch eps(static_cast<float>(kRadialEps)), m1(static_cast<float>(m - 1));
    // alpha and beta of the stacks a chunk touches are packed densely and exponentiated together:
    // at batch 1, three heads of three flows need 2 SIMD exps instead of 6 (they are off the
    // per-flow latency chain, but not free). Flows go in blocks of kFlowBlock to bound the tables.
    constexpr int kFlowBlock = 16;
    alignas(64) float ta[kW * kFlowBlock], tb[kW * kFlowBlock];
    alignas(64) float z0[kW] = {}, av[kW] = {}, bv[kW] = {};
    const float* lane[kW];
    int gl[kW];
    for (int k = 0; k < R; k += kW) {
        const int r = R - k < kW ? R - k : kW;
        const int g_first = k / B, nd = (k + r - 1) / B - g_first + 1;
        for (int j = 0; j < r; j++) {
            gl[j] = (k + j) / B - g_first;
            lane[j] = params[(k + j) / B];
        }
        fbatch acc(0.0f);
        for (int t0 = 0; t0 < N; t0 += kFlowBlock) {
            const int nt = N - t0 < kFlowBlock ? N - t0 : kFlowBlock;
            // dense tables: entry q = g·nt + t for the chunk's distinct stacks g
            const int nq = nd * nt;
            for (int q = 0; q < nq; q++) {
                const float* p = params[g_first + q / nt] + std::size_t(t0 + q % nt) * (m + 2);
                ta[q] = p[m];
                tb[q] = p[m + 1];
            }
            for (int q = nq; q % kW; q++) ta[q] = tb[q] = 0.0f;
            for (int q = 0; q < nq; q += kW) {
                const fbatch alpha = xsimd::exp(fbatch::load_aligned(ta + q));
                (xsimd::exp(fbatch::load_aligned(tb + q)) - alpha).store_aligned(tb + q);
                alpha.store_aligned(ta + q);
            }
            for (int tt = 0; tt < nt; tt++) {
                const int t = t0 + tt;
                const std::size_t off = std::size_t(t) * (m + 2);
                for (int j = 0; j < r; j++) {
                    av[j] = ta[gl[j] * nt + tt];
                    bv[j] = tb[gl[j] * nt + tt];
                }
                // padded lanes keep alpha = beta = 0 from the zero init: h = 1/r, never stored
                const fbatch alpha = fbatch::load_aligned(av), beta = fbatch::load_aligned(bv);
                const float* zin = zs + std::size_t(t) * S + k;
                float* zout = zs + std::size_t(t + 1) * S + k;
                fbatch r2(0.0f);
                for (int d = 0; d < m; d++) {
                    for (int j = 0; j < r; j++) z0[j] = lane[j][off + d];
                    const fbatch v = simd::load_n(zin + std::size_t(d) * R, r) - fbatch::load_aligned(z0);
                    r2 = simd::fma(v, v, r2);
                }
                const fbatch h = fbatch(1.0f) / (alpha + xsimd::sqrt(r2 + eps));
                const fbatch bh = beta * h;
                for (int d = 0; d < m; d++) {
                    for (int j = 0; j < r; j++) z0[j] = lane[j][off + d];
                    const fbatch z = simd::load_n(zin + std::size_t(d) * R, r);
                    simd::store_n(zout + std::size_t(d) * R, simd::fma(bh, z - fbatch::load_aligned(z0), z),
                                  r);
                }
                // log1p keeps L exactly 0 at beta = 0; m = 1 has no (m − 1) term
                const fbatch lb = xsimd::log1p(alpha * bh * h);
                acc = acc + (m > 1 ? simd::fma(m1, xsimd::log1p(bh), lb) : lb);
            }
        }
        simd::store_n(logdet + k, acc, r);
    }
}

void radial_flows_backward(float* dz, float* dparams, float* g, const float* dzN, const float* dlogdet,
                           const float* zs, const float* params, int N, int B, int m) {
    const std::size_t S = std::size_t(m) * B;
    float* bh_row = g + S;
    float* cv_row = g + S + B;
    for (std::size_t k = 0; k < S; k++) g[k] = dzN ? dzN[k] : 0.0f;
    const fbatch eps(static_cast<float>(kRadialEps)), m1(static_cast<float>(m - 1)), one(1.0f), two(2.0f);
    for (int t = N - 1; t >= 0; t--) {
        const float* p = params + std::size_t(t) * (m + 2);
        float* dp = dparams + std::size_t(t) * (m + 2);
        const float alpha_s = std::exp(p[m]);
        const float ey = std::exp(p[m + 1]);
        const fbatch alpha(alpha_s), beta(-alpha_s + ey);
        const float* zin = zs + std::size_t(t) * S;
        // pass 1, per row: the two coefficients of dz and the alpha/beta gradients (padded lanes add 0)
        double dalpha = 0, dbeta = 0;
        for (int k = 0; k < B; k += kW) {
            const int r = B - k < kW ? B - k : kW;
            fbatch r2(0.0f), vg(0.0f);
            for (int d = 0; d < m; d++) {
                const fbatch v = simd::load_n(zin + std::size_t(d) * B + k, r) - fbatch(p[d]);
                r2 = simd::fma(v, v, r2);
                vg = simd::fma(v, simd::load_n(g + std::size_t(d) * B + k, r), vg);
            }
            const fbatch rr = xsimd::sqrt(r2 + eps);
            const fbatch h = one / (alpha + rr);
            const fbatch bh = beta * h;
            const fbatch A = one + bh;
            const fbatch bh2 = bh * h;
            const fbatch Bq = simd::fma(alpha, bh2, one);
            const fbatch gL = dlogdet ? simd::load_n(dlogdet + k, r) : fbatch(0.0f);
            const fbatch dLdr = m1 * (-bh2) / A - two * alpha * bh2 * h / Bq;
            simd::store_n(bh_row + k, bh, r);
            simd::store_n(cv_row + k, (gL * dLdr - bh2 * vg) / rr, r);
            const fbatch da = gL * (m1 * (-bh2) / A + bh2 * (one - two * alpha * h) / Bq) - bh2 * vg;
            const fbatch db = h * vg + gL * (m1 * h / A + alpha * h * h / Bq);
            dalpha += double(simd::hsum(da));
            dbeta += double(simd::hsum(db));
        }
        // pass 2, per dimension: dz = (1 + beta h) g + cv·v, and dz0 = −Σ_rows (dz − g)
        for (int d = 0; d < m; d++) {
            double dz0 = 0;
            const fbatch z0(p[d]);
            for (int k = 0; k < B; k += kW) {
                const int r = B - k < kW ? B - k : kW;
                float* gk = g + std::size_t(d) * B + k;
                const fbatch gv = simd::load_n(gk, r);
                const fbatch delta = simd::fma(
                    simd::load_n(bh_row + k, r), gv,
                    simd::load_n(cv_row + k, r) * (simd::load_n(zin + std::size_t(d) * B + k, r) - z0));
                dz0 -= double(simd::hsum(delta));
                simd::store_n(gk, gv + delta, r);
            }
            dp[d] += static_cast<float>(dz0);
        }
        // beta depends on both x and y
        dp[m] += static_cast<float>(double(alpha_s) * (dalpha - dbeta));
        dp[m + 1] += static_cast<float>(double(ey) * dbeta);
    }
    if (dz)
        for (std::size_t k = 0; k < S; k++) dz[k] += g[k];
}

#else  // scalar build

void radial_flows_forward(float* zs, float* logdet, const float* params, int N, int B, int m) {
    radial_flows_forward_ref(zs, logdet, params, N, B, m);
}

void radial_flows_backward(float* dz, float* dparams, float* g, const float* dzN, const float* dlogdet,
                           const float* zs, const float* params, int N, int B, int m) {
    radial_flows_backward_ref(dz, dparams, g, dzN, dlogdet, zs, params, N, B, m);
}

void radial_flows_forward_grouped(float* zs, float* logdet, const float* const* params, int N, int B, int m,
                                  int G) {
    radial_flows_forward_grouped_ref(zs, logdet, params, N, B, m, G);
}

#endif

}  // namespace hsac::kernels
