// Scalar references for the squashed Gaussian stages: the specification the SIMD kernels follow.
#include <cmath>
#include <cstddef>

#include "kernels/squashed_gaussian.h"

namespace hsac::kernels {

namespace {

// log(1 + e^x) without overflow or loss for large |x|
template <class T>
T softplus(T x) {
    return (x > T(0) ? x : T(0)) + std::log1p(std::exp(-std::fabs(x)));
}

}  // namespace

template <class T>
void gaussian_forward_ref(T* u, T* rho, T* logp, const T* mean, const T* o, const T* eps, int n, T rmin,
                          T rmax) {
    const T half_range = (rmax - rmin) / T(2);
    const T half_log_2pi = T(0.91893853320467274178);  // log(2π)/2
    for (int k = 0; k < n; k++) {
        const T r = rmin + half_range * (std::tanh(o[k]) + T(1));
        rho[k] = r;
        u[k] = mean[k] + std::exp(r) * eps[k];
        // eps form: d/dmean is exactly 0, rho enters only through −rho
        logp[k] = -eps[k] * eps[k] / T(2) - half_log_2pi - r;
    }
}

template <class T>
void gaussian_backward_ref(T* dmean, T* dout, const T* du, const T* dlogp, const T* o, const T* rho,
                           const T* eps, int n, T rmin, T rmax) {
    const T half_range = (rmax - rmin) / T(2);
    for (int k = 0; k < n; k++) {
        const T g = du ? du[k] : T(0);
        const T gl = dlogp ? dlogp[k] : T(0);
        const T t = std::tanh(o[k]);
        dmean[k] += g;
        // pathwise through sigma·eps, plus the explicit −rho of the log-density
        dout[k] += (g * std::exp(rho[k]) * eps[k] - gl) * half_range * (T(1) - t) * (T(1) + t);
    }
}

template <class T>
void tanh_squash_forward_ref(T* b, T* logp, const T* z, int n) {
    const T log2 = T(0.69314718055994530942);
    for (int k = 0; k < n; k++) {
        b[k] = std::tanh(z[k]);
        logp[k] = -T(2) * (log2 - z[k] - softplus(-T(2) * z[k]));
    }
}

template <class T>
void tanh_squash_backward_ref(T* dz, const T* db, const T* dlogp, const T* b, int n) {
    for (int k = 0; k < n; k++) {
        // (1 − b)(1 + b) keeps relative accuracy near saturation
        const T g = db ? db[k] * (T(1) - b[k]) * (T(1) + b[k]) : T(0);
        dz[k] += g + (dlogp ? dlogp[k] * T(2) * b[k] : T(0));
    }
}

template <class T>
void scale_to_bounds_ref(T* a, const T* b, const T* lo, const T* hi, int B, int m) {
    for (int r = 0; r < B; r++) {
        for (int j = 0; j < m; j++) {
            const std::size_t k = std::size_t(r) * m + j;
            a[k] = (hi[j] + lo[j]) / T(2) + (hi[j] - lo[j]) / T(2) * b[k];
        }
    }
}

template void gaussian_forward_ref<float>(float*, float*, float*, const float*, const float*, const float*,
                                          int, float, float);
template void gaussian_forward_ref<double>(double*, double*, double*, const double*, const double*,
                                           const double*, int, double, double);
template void gaussian_backward_ref<float>(float*, float*, const float*, const float*, const float*,
                                           const float*, const float*, int, float, float);
template void gaussian_backward_ref<double>(double*, double*, const double*, const double*, const double*,
                                            const double*, const double*, int, double, double);
template void tanh_squash_forward_ref<float>(float*, float*, const float*, int);
template void tanh_squash_forward_ref<double>(double*, double*, const double*, int);
template void tanh_squash_backward_ref<float>(float*, const float*, const float*, const float*, int);
template void tanh_squash_backward_ref<double>(double*, const double*, const double*, const double*, int);
template void scale_to_bounds_ref<float>(float*, const float*, const float*, const float*, int, int);
template void scale_to_bounds_ref<double>(double*, const double*, const double*, const double*, int, int);

}  // namespace hsac::kernels
