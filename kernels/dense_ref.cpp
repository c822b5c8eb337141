// Scalar references for the dense layer: the specification the SIMD kernels are tested against.
#include <cmath>

#include "kernels/dense.h"

namespace hsac::kernels {

template <class T>
T act_apply(T z, Act act) {
    switch (act) {
        case Act::Identity:
            return z;
        case Act::Relu:
            return z > T(0) ? z : T(0);
        case Act::LeakyRelu:
            return z > T(0) ? z : T(kLeakySlope) * z;
        case Act::Tanh:
            return std::tanh(z);
    }
    return z;
}

template <class T>
T act_grad_from_output(T y, Act act) {
    switch (act) {
        case Act::Identity:
            return T(1);
        case Act::Relu:
            return y > T(0) ? T(1) : T(0);
        // leaky relu keeps the sign of its input, so the output decides the branch
        case Act::LeakyRelu:
            return y > T(0) ? T(1) : T(kLeakySlope);
        case Act::Tanh:
            return T(1) - y * y;
    }
    return T(1);
}

template <class T>
void dense_forward_ref(T* y, const T* x, const T* w, const T* b, int B, int I, int O, Act act, int ldw) {
    const int lw = ldw > 0 ? ldw : I;
    for (int r = 0; r < B; r++) {
        const T* xr = x + static_cast<std::ptrdiff_t>(r) * I;
        T* yr = y + static_cast<std::ptrdiff_t>(r) * O;
        for (int o = 0; o < O; o++) {
            const T* wo = w + static_cast<std::ptrdiff_t>(o) * lw;
            T acc = b ? b[o] : T(0);
            for (int i = 0; i < I; i++) acc += xr[i] * wo[i];
            yr[o] = act_apply(acc, act);
        }
    }
}

template <class T>
void dense_backward_ref(T* dx, T* dw, T* db, T* dz, const T* dy, const T* y, const T* x, const T* w, int B,
                        int I, int O, Act act, int dx_begin, bool dx_assign) {
    if (dx && dx_assign)
        for (int r = 0; r < B; r++)
            for (int i = dx_begin; i < I; i++) dx[static_cast<std::ptrdiff_t>(r) * I + i] = T(0);
    // dz = dy ⊙ act'(y), written to scratch unless the activation is the identity
    const T* g = dy;
    if (act != Act::Identity || dz) {
        for (std::ptrdiff_t k = 0; k < static_cast<std::ptrdiff_t>(B) * O; k++)
            dz[k] = dy[k] * act_grad_from_output(y[k], act);
        g = dz;
    }
    for (int r = 0; r < B; r++) {
        const T* gr = g + static_cast<std::ptrdiff_t>(r) * O;
        const T* xr = x + static_cast<std::ptrdiff_t>(r) * I;
        for (int o = 0; o < O; o++) {
            if (dw) {
                T* dwo = dw + static_cast<std::ptrdiff_t>(o) * I;
                for (int i = 0; i < I; i++) dwo[i] += gr[o] * xr[i];
            }
            if (db) db[o] += gr[o];
        }
        if (dx) {
            T* dxr = dx + static_cast<std::ptrdiff_t>(r) * I;
            for (int o = 0; o < O; o++) {
                const T* wo = w + static_cast<std::ptrdiff_t>(o) * I;
                for (int i = dx_begin; i < I; i++) dxr[i] += gr[o] * wo[i];
            }
        }
    }
}

template <class T>
void dense_forward_continue_ref(T* y, const T* base, int rows_per_base, const T* xa, int ldxa, const T* wt,
                                const T* b, int R, int A, int O, Act act) {
    for (int r = 0; r < R; r++) {
        const T* br = base + static_cast<std::ptrdiff_t>(r / rows_per_base) * O;
        const T* xr = xa + static_cast<std::ptrdiff_t>(r) * ldxa;
        T* yr = y + static_cast<std::ptrdiff_t>(r) * O;
        for (int o = 0; o < O; o++) {
            T acc = br[o];
            for (int j = 0; j < A; j++) acc += xr[j] * wt[static_cast<std::ptrdiff_t>(j) * O + o];
            yr[o] = act_apply(acc + (b ? b[o] : T(0)), act);
        }
    }
}

template <class T>
void dense_forward_packed_prefix_ref(T* y, const T* x, const T* wp, int I_packed, int B, int I, int O) {
    constexpr int NR = kDensePackNR;
    for (int r = 0; r < B; r++)
        for (int o = 0; o < O; o++) {
            const T* panel = wp + static_cast<std::ptrdiff_t>(o / NR) * I_packed * NR + o % NR;
            T acc = T(0);
            for (int i = 0; i < I; i++) acc += x[static_cast<std::ptrdiff_t>(r) * I + i] * panel[i * NR];
            y[static_cast<std::ptrdiff_t>(r) * O + o] = acc;
        }
}

template <class T>
void dense_pack_ref(T* wp, const T* w, int I, int O) {
    constexpr int NR = kDensePackNR;
    if (O <= kDensePackThinO) {
        for (std::ptrdiff_t k = 0; k < static_cast<std::ptrdiff_t>(O) * I; k++) wp[k] = w[k];
        return;
    }
    const int panels = (O + NR - 1) / NR;
    for (int p = 0; p < panels; p++)
        for (int i = 0; i < I; i++)
            for (int j = 0; j < NR; j++) {
                const int o = p * NR + j;
                wp[(static_cast<std::ptrdiff_t>(p) * I + i) * NR + j] =
                    o < O ? w[static_cast<std::ptrdiff_t>(o) * I + i] : T(0);
            }
}

template <class T>
void dense_forward_packed_ref(T* y, const T* x, const T* wp, const T* b, int B, int I, int O, Act act) {
    constexpr int NR = kDensePackNR;
    if (O <= kDensePackThinO) return dense_forward_ref(y, x, wp, b, B, I, O, act);
    for (int r = 0; r < B; r++) {
        const T* xr = x + static_cast<std::ptrdiff_t>(r) * I;
        for (int o = 0; o < O; o++) {
            const T* col = wp + static_cast<std::ptrdiff_t>(o / NR) * I * NR + o % NR;
            T acc = b ? b[o] : T(0);
            for (int i = 0; i < I; i++) acc += xr[i] * col[static_cast<std::ptrdiff_t>(i) * NR];
            y[static_cast<std::ptrdiff_t>(r) * O + o] = act_apply(acc, act);
        }
    }
}

template float act_apply<float>(float, Act);
template double act_apply<double>(double, Act);
template float act_grad_from_output<float>(float, Act);
template double act_grad_from_output<double>(double, Act);
template void dense_forward_ref<float>(float*, const float*, const float*, const float*, int, int, int, Act,
                                       int);
template void dense_forward_ref<double>(double*, const double*, const double*, const double*, int, int, int,
                                        Act, int);
template void dense_forward_continue_ref<float>(float*, const float*, int, const float*, int, const float*,
                                                const float*, int, int, int, Act);
template void dense_forward_continue_ref<double>(double*, const double*, int, const double*, int,
                                                 const double*, const double*, int, int, int, Act);
template void dense_forward_packed_prefix_ref<float>(float*, const float*, const float*, int, int, int, int);
template void dense_forward_packed_prefix_ref<double>(double*, const double*, const double*, int, int, int,
                                                      int);
template void dense_pack_ref<float>(float*, const float*, int, int);
template void dense_pack_ref<double>(double*, const double*, int, int);
template void dense_forward_packed_ref<float>(float*, const float*, const float*, const float*, int, int, int,
                                              Act);
template void dense_forward_packed_ref<double>(double*, const double*, const double*, const double*, int, int,
                                               int, Act);
template void dense_backward_ref<float>(float*, float*, float*, float*, const float*, const float*,
                                        const float*, const float*, int, int, int, Act, int, bool);
template void dense_backward_ref<double>(double*, double*, double*, double*, const double*, const double*,
                                         const double*, const double*, int, int, int, Act, int, bool);

}  // namespace hsac::kernels
