// Optimiser and vector primitives over flat parameter blocks (one arena block = one call).
//
// Every kernel works on caller-owned contiguous float arrays of n elements, any alignment; each has
// a scalar `_ref` twin instantiated for float and double. Memory-bound: reported in bytes/s.
#pragma once

#include <cstddef>
#include <cstdint>

namespace hsac::kernels {

// Adam hyperparameters; t is the 1-based step count used for bias correction
struct AdamConfig {
    float lr = 3e-4f;
    float beta1 = 0.9f;
    float beta2 = 0.999f;
    float eps = 1e-8f;
};

// one bias-corrected Adam step (Kingma & Ba, algorithm 1, eps outside the square root as in torch):
// m = β1 m + (1−β1) g; v = β2 v + (1−β2) g²; p −= lr · (m / (1−β1ᵗ)) / (sqrt(v / (1−β2ᵗ)) + eps).
// p, m, v are updated in place; g is read. t ≥ 1.
void adam_step(float* p, float* m, float* v, const float* g, std::size_t n, const AdamConfig& cfg,
               std::int64_t t);

// target = (1 − tau) · target + tau · src  (Polyak averaging of target networks)
void polyak_blend(float* target, const float* src, std::size_t n, float tau);

// x = 0
void vec_zero(float* x, std::size_t n);

// x = s · x
void vec_scale(float* x, std::size_t n, float s);

// Σ x² accumulated in double (so the norm of a million-parameter block stays exact enough)
double vec_sq_norm(const float* x, std::size_t n);

// global-norm clip: if ‖g‖ > max_norm, g *= max_norm / ‖g‖. Returns the norm before clipping.
// max_norm ≤ 0 disables clipping (the norm is still returned).
double grad_clip_global_norm(float* g, std::size_t n, float max_norm);

// out = min(a, b) element-wise (twin-critic minimum); out may alias a or b
void vec_min(float* out, const float* a, const float* b, std::size_t n);

template <class T>
void adam_step_ref(T* p, T* m, T* v, const T* g, std::size_t n, const AdamConfig& cfg, std::int64_t t);
template <class T>
void polyak_blend_ref(T* target, const T* src, std::size_t n, T tau);
template <class T>
void vec_zero_ref(T* x, std::size_t n);
template <class T>
void vec_scale_ref(T* x, std::size_t n, T s);
template <class T>
double vec_sq_norm_ref(const T* x, std::size_t n);
template <class T>
double grad_clip_global_norm_ref(T* g, std::size_t n, T max_norm);
template <class T>
void vec_min_ref(T* out, const T* a, const T* b, std::size_t n);

}  // namespace hsac::kernels
