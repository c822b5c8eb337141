// Scalar references for the optimiser and vector primitives.
#include <algorithm>
#include <cmath>

#include "kernels/optim.h"

namespace hsac::kernels {

template <class T>
void adam_step_ref(T* p, T* m, T* v, const T* g, std::size_t n, const AdamConfig& cfg, std::int64_t t) {
    const T b1 = T(cfg.beta1), b2 = T(cfg.beta2);
    const T c1 = T(1) / (T(1) - static_cast<T>(std::pow(double(cfg.beta1), double(t))));
    const T c2 = T(1) / (T(1) - static_cast<T>(std::pow(double(cfg.beta2), double(t))));
    for (std::size_t k = 0; k < n; k++) {
        m[k] = b1 * m[k] + (T(1) - b1) * g[k];
        v[k] = b2 * v[k] + (T(1) - b2) * g[k] * g[k];
        p[k] -= T(cfg.lr) * (m[k] * c1) / (std::sqrt(v[k] * c2) + T(cfg.eps));
    }
}

template <class T>
void polyak_blend_ref(T* target, const T* src, std::size_t n, T tau) {
    for (std::size_t k = 0; k < n; k++) target[k] = (T(1) - tau) * target[k] + tau * src[k];
}

template <class T>
void vec_zero_ref(T* x, std::size_t n) {
    for (std::size_t k = 0; k < n; k++) x[k] = T(0);
}

template <class T>
void vec_scale_ref(T* x, std::size_t n, T s) {
    for (std::size_t k = 0; k < n; k++) x[k] *= s;
}

template <class T>
double vec_sq_norm_ref(const T* x, std::size_t n) {
    double acc = 0.0;
    for (std::size_t k = 0; k < n; k++) acc += double(x[k]) * double(x[k]);
    return acc;
}

template <class T>
double grad_clip_global_norm_ref(T* g, std::size_t n, T max_norm) {
    const double norm = std::sqrt(vec_sq_norm_ref(g, n));
    if (max_norm > T(0) && norm > double(max_norm))
        vec_scale_ref(g, n, static_cast<T>(double(max_norm) / norm));
    return norm;
}

template <class T>
void vec_min_ref(T* out, const T* a, const T* b, std::size_t n) {
    for (std::size_t k = 0; k < n; k++) out[k] = std::min(a[k], b[k]);
}

#define HSAC_OPTIM_REF_INSTANTIATE(T)                                                                   \
    template void adam_step_ref<T>(T*, T*, T*, const T*, std::size_t, const AdamConfig&, std::int64_t); \
    template void polyak_blend_ref<T>(T*, const T*, std::size_t, T);                                    \
    template void vec_zero_ref<T>(T*, std::size_t);                                                     \
    template void vec_scale_ref<T>(T*, std::size_t, T);                                                 \
    template double vec_sq_norm_ref<T>(const T*, std::size_t);                                          \
    template double grad_clip_global_norm_ref<T>(T*, std::size_t, T);                                   \
    template void vec_min_ref<T>(T*, const T*, const T*, std::size_t);

HSAC_OPTIM_REF_INSTANTIATE(float)
HSAC_OPTIM_REF_INSTANTIATE(double)

}  // namespace hsac::kernels
