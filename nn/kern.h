// Precision dispatch for nn/ (private to nn/*.cpp): float calls the SIMD kernels, double the scalar
// references, so every network runs in double for finite-difference tests through the same code.
#pragma once

#include <cstdint>
#include <type_traits>

#include "kernels/categorical.h"
#include "kernels/dense.h"
#include "kernels/radial_flow.h"
#include "kernels/squashed_gaussian.h"

namespace hsac::nn::kern {

using kernels::Act;

template <class T>
inline constexpr bool kFast = std::is_same_v<T, float>;

template <class T>
void dense_forward(T* y, const T* x, const T* w, const T* b, int B, int I, int O, Act act, int ldw = 0) {
    if constexpr (kFast<T>)
        kernels::dense_forward(y, x, w, b, B, I, O, act, ldw);
    else
        kernels::dense_forward_ref(y, x, w, b, B, I, O, act, ldw);
}

template <class T>
void dense_forward_continue(T* y, const T* base, int rows_per_base, const T* xa, int ldxa, const T* wt,
                            const T* b, int R, int A, int O, Act act) {
    if constexpr (kFast<T>)
        kernels::dense_forward_continue(y, base, rows_per_base, xa, ldxa, wt, b, R, A, O, act);
    else
        kernels::dense_forward_continue_ref(y, base, rows_per_base, xa, ldxa, wt, b, R, A, O, act);
}

template <class T>
void dense_forward_packed(T* y, const T* x, const T* wp, const T* b, int B, int I, int O, Act act) {
    if constexpr (kFast<T>)
        kernels::dense_forward_packed(y, x, wp, b, B, I, O, act);
    else
        kernels::dense_forward_packed_ref(y, x, wp, b, B, I, O, act);
}

template <class T>
void dense_forward_packed_prefix(T* y, const T* x, const T* wp, int I_packed, int B, int I, int O) {
    if constexpr (kFast<T>)
        kernels::dense_forward_packed_prefix(y, x, wp, I_packed, B, I, O);
    else
        kernels::dense_forward_packed_prefix_ref(y, x, wp, I_packed, B, I, O);
}

template <class T>
void dense_pack(T* wp, const T* w, int I, int O) {
    if constexpr (kFast<T>)
        kernels::dense_pack(wp, w, I, O);
    else
        kernels::dense_pack_ref(wp, w, I, O);
}

template <class T>
void dense_backward(T* dx, T* dw, T* db, T* dz, const T* dy, const T* y, const T* x, const T* w, int B, int I,
                    int O, Act act, int dx_begin = 0, bool dx_assign = false) {
    if constexpr (kFast<T>)
        kernels::dense_backward(dx, dw, db, dz, dy, y, x, w, B, I, O, act, dx_begin, dx_assign);
    else
        kernels::dense_backward_ref(dx, dw, db, dz, dy, y, x, w, B, I, O, act, dx_begin, dx_assign);
}

template <class T>
void categorical_forward(T* logp, T* p, T* h, const T* l, int B, int K) {
    if constexpr (kFast<T>)
        kernels::categorical_forward(logp, p, h, l, B, K);
    else
        kernels::categorical_forward_ref(logp, p, h, l, B, K);
}

template <class T>
void categorical_backward(T* dl, const T* dp, const T* dlogp, const T* dh, const T* p, const T* logp,
                          const T* h, int B, int K) {
    if constexpr (kFast<T>)
        kernels::categorical_backward(dl, dp, dlogp, dh, p, logp, h, B, K);
    else
        kernels::categorical_backward_ref(dl, dp, dlogp, dh, p, logp, h, B, K);
}

template <class T>
void gaussian_forward(T* u, T* rho, T* logp, const T* mean, const T* o, const T* eps, int n, T rmin, T rmax) {
    if constexpr (kFast<T>)
        kernels::gaussian_forward(u, rho, logp, mean, o, eps, n, rmin, rmax);
    else
        kernels::gaussian_forward_ref(u, rho, logp, mean, o, eps, n, rmin, rmax);
}

template <class T>
void gaussian_backward(T* dmean, T* dout, const T* du, const T* dlogp, const T* o, const T* rho, const T* eps,
                       int n, T rmin, T rmax) {
    if constexpr (kFast<T>)
        kernels::gaussian_backward(dmean, dout, du, dlogp, o, rho, eps, n, rmin, rmax);
    else
        kernels::gaussian_backward_ref(dmean, dout, du, dlogp, o, rho, eps, n, rmin, rmax);
}

template <class T>
void tanh_squash_forward(T* b, T* logp, const T* z, int n) {
    if constexpr (kFast<T>)
        kernels::tanh_squash_forward(b, logp, z, n);
    else
        kernels::tanh_squash_forward_ref(b, logp, z, n);
}

template <class T>
void tanh_squash_backward(T* dz, const T* db, const T* dlogp, const T* b, int n) {
    if constexpr (kFast<T>)
        kernels::tanh_squash_backward(dz, db, dlogp, b, n);
    else
        kernels::tanh_squash_backward_ref(dz, db, dlogp, b, n);
}

template <class T>
void radial_flows_forward(T* zs, T* logdet, const T* params, int N, int B, int m) {
    if constexpr (kFast<T>)
        kernels::radial_flows_forward(zs, logdet, params, N, B, m);
    else
        kernels::radial_flows_forward_ref(zs, logdet, params, N, B, m);
}

template <class T>
void radial_flows_forward_grouped(T* zs, T* logdet, const T* const* params, int N, int B, int m, int G) {
    if constexpr (kFast<T>)
        kernels::radial_flows_forward_grouped(zs, logdet, params, N, B, m, G);
    else
        kernels::radial_flows_forward_grouped_ref(zs, logdet, params, N, B, m, G);
}

template <class T>
void radial_flows_backward(T* dz, T* dparams, T* g, const T* dzN, const T* dlogdet, const T* zs,
                           const T* params, int N, int B, int m) {
    if constexpr (kFast<T>)
        kernels::radial_flows_backward(dz, dparams, g, dzN, dlogdet, zs, params, N, B, m);
    else
        kernels::radial_flows_backward_ref(dz, dparams, g, dzN, dlogdet, zs, params, N, B, m);
}

}  // namespace hsac::nn::kern
