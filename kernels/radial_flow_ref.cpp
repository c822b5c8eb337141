// Scalar references for the radial flows: the specification the SIMD kernels are tested against.
#include <cmath>
#include <cstddef>

#include "kernels/radial_flow.h"

namespace hsac::kernels {

template <class T>
void radial_flows_forward_ref(T* zs, T* logdet, const T* params, int N, int B, int m) {
    const std::size_t S = std::size_t(m) * B;  // floats per state
    for (int b = 0; b < B; b++) logdet[b] = T(0);
    for (int t = 0; t < N; t++) {
        const T* p = params + std::size_t(t) * (m + 2);
        const T alpha = std::exp(p[m]);
        const T beta = -alpha + std::exp(p[m + 1]);
        const T* zin = zs + std::size_t(t) * S;
        T* zout = zs + std::size_t(t + 1) * S;
        for (int b = 0; b < B; b++) {
            T r2 = 0;
            for (int d = 0; d < m; d++) {
                const T v = zin[std::size_t(d) * B + b] - p[d];
                r2 += v * v;
            }
            const T r = std::sqrt(r2 + T(kRadialEps));
            const T h = T(1) / (alpha + r);
            const T bh = beta * h;
            for (int d = 0; d < m; d++) {
                const T z = zin[std::size_t(d) * B + b];
                zout[std::size_t(d) * B + b] = z + bh * (z - p[d]);
            }
            // log1p keeps L exactly 0 at beta = 0 and accurate near it
            logdet[b] += T(m - 1) * std::log1p(bh) + std::log1p(alpha * bh * h);
        }
    }
}

template <class T>
void radial_flows_backward_ref(T* dz, T* dparams, T* g, const T* dzN, const T* dlogdet, const T* zs,
                               const T* params, int N, int B, int m) {
    const std::size_t S = std::size_t(m) * B;
    // g[0, S) is the running gradient; two per-row coefficients live after it
    T* bh_row = g + S;
    T* cv_row = g + S + B;
    for (std::size_t k = 0; k < S; k++) g[k] = dzN ? dzN[k] : T(0);
    const T m1 = T(m - 1);
    for (int t = N - 1; t >= 0; t--) {
        const T* p = params + std::size_t(t) * (m + 2);
        T* dp = dparams + std::size_t(t) * (m + 2);
        const T alpha = std::exp(p[m]);
        const T ey = std::exp(p[m + 1]);
        const T beta = -alpha + ey;
        const T* zin = zs + std::size_t(t) * S;
        // parameter gradients are sums over the batch: accumulate them in double
        double dalpha = 0, dbeta = 0;
        for (int b = 0; b < B; b++) {
            T r2 = 0, vg = 0;
            for (int d = 0; d < m; d++) {
                const T v = zin[std::size_t(d) * B + b] - p[d];
                r2 += v * v;
                vg += v * g[std::size_t(d) * B + b];
            }
            const T r = std::sqrt(r2 + T(kRadialEps));
            const T h = T(1) / (alpha + r);
            const T bh = beta * h;
            const T A = T(1) + bh;
            const T Bq = T(1) + alpha * bh * h;
            const T gL = dlogdet ? dlogdet[b] : T(0);
            const T bh2 = bh * h;
            // dL/dr through both log terms (algorithm.md §5.2)
            const T dLdr = m1 * (-bh2) / A - T(2) * alpha * bh2 * h / Bq;
            bh_row[b] = bh;
            cv_row[b] = (-bh2 * vg + gL * dLdr) / r;
            dalpha += double(-bh2 * vg + gL * (m1 * (-bh2) / A + bh2 * (T(1) - T(2) * alpha * h) / Bq));
            dbeta += double(h * vg + gL * (m1 * h / A + alpha * h * h / Bq));
        }
        // dz = (1 + beta h) g + cv·v; the map gives dz0 = g − dz_map and the log-det dz0 = −dz_logdet
        for (int d = 0; d < m; d++) {
            double dz0 = 0;
            for (int b = 0; b < B; b++) {
                const std::size_t k = std::size_t(d) * B + b;
                const T delta = bh_row[b] * g[k] + cv_row[b] * (zin[k] - p[d]);
                dz0 -= double(delta);
                g[k] += delta;
            }
            dp[d] += T(dz0);
        }
        // beta depends on both x and y
        dp[m] += T(double(alpha) * (dalpha - dbeta));
        dp[m + 1] += T(double(ey) * dbeta);
    }
    if (dz)
        for (std::size_t k = 0; k < S; k++) dz[k] += g[k];
}

template <class T>
void radial_flows_forward_grouped_ref(T* zs, T* logdet, const T* const* params, int N, int B, int m, int G) {
    const int R = G * B;  // lanes: (stack, row) pairs
    const std::size_t S = std::size_t(m) * R;
    for (int l = 0; l < R; l++) logdet[l] = T(0);
    for (int t = 0; t < N; t++) {
        const T* zin = zs + std::size_t(t) * S;
        T* zout = zs + std::size_t(t + 1) * S;
        for (int l = 0; l < R; l++) {
            const T* p = params[l / B] + std::size_t(t) * (m + 2);
            const T alpha = std::exp(p[m]);
            const T beta = -alpha + std::exp(p[m + 1]);
            T r2 = 0;
            for (int d = 0; d < m; d++) {
                const T v = zin[std::size_t(d) * R + l] - p[d];
                r2 += v * v;
            }
            const T h = T(1) / (alpha + std::sqrt(r2 + T(kRadialEps)));
            const T bh = beta * h;
            for (int d = 0; d < m; d++) {
                const T z = zin[std::size_t(d) * R + l];
                zout[std::size_t(d) * R + l] = z + bh * (z - p[d]);
            }
            logdet[l] += T(m - 1) * std::log1p(bh) + std::log1p(alpha * bh * h);
        }
    }
}

template void radial_flows_forward_ref<float>(float*, float*, const float*, int, int, int);
template void radial_flows_forward_ref<double>(double*, double*, const double*, int, int, int);
template void radial_flows_forward_grouped_ref<float>(float*, float*, const float* const*, int, int, int,
                                                      int);
template void radial_flows_forward_grouped_ref<double>(double*, double*, const double* const*, int, int, int,
                                                       int);
template void radial_flows_backward_ref<float>(float*, float*, float*, const float*, const float*,
                                               const float*, const float*, int, int, int);
template void radial_flows_backward_ref<double>(double*, double*, double*, const double*, const double*,
                                                const double*, const double*, int, int, int);

}  // namespace hsac::kernels
