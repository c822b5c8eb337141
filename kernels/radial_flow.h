// Stacked radial flows (Rezende & Mohamed 2015) with global parameters, vectorised over the batch
// (algorithm.md §5). For one flow with parameters z0 (m), x, y:
//
//   alpha = eˣ, beta = −alpha + eʸ (so beta > −alpha: invertible), v = z − z0,
//   r = sqrt(‖v‖² + kRadialEps), h = 1/(alpha + r), f(z) = z + beta·h·v,
//   log|det ∂f/∂z| = L = (m − 1)·log(1 + beta·h) + log(1 + alpha·beta·h²).
//
// y = x gives beta = 0: the identity, L = 0 (the initialisation). The epsilon keeps v/r defined at
// z = z0; the map, its log-det and the gradients all use the same r, so they stay consistent.
//
// Layouts: states are column-major (m, B), element (row b, dim d) at z[d·B + b], so one SIMD lane is
// one row whatever m is. A stack of N flows keeps N + 1 states zs ((N + 1), m, B) for the backward
// pass. Parameters of flow t are [z0 (m) | x | y], m + 2 floats, the N flows packed one after another.
// Any alignment. Flop model: about (6m + 20)·B per flow forward, (14m + 40)·B backward.
#pragma once

namespace hsac::kernels {

// guards r = ‖z − z0‖ near 0 (added to ‖v‖² under the square root)
inline constexpr double kRadialEps = 1e-12;

// parameters per flow for dimension m
inline constexpr int radial_param_count(int m) {
    return m + 2;
}

// zs[0] (m, B) is read; zs[t] = f_t(zs[t − 1]) is written for t = 1..N, and logdet (B) = Σ_t L_t is
// written (0 when N = 0). params holds N·(m + 2) floats.
void radial_flows_forward(float* zs, float* logdet, const float* params, int N, int B, int m);

// Backward of radial_flows_forward for upstream gradients dzN = dLoss/dzs[N] (m, B) and
// dlogdet = dLoss/dlogdet (B); either may be null (zero). Accumulates dz (m, B) += dLoss/dzs[0] (dz may
// be null) and dparams (N·(m + 2)) += the gradients of every z0, x and y (reduced over the batch in
// double). g ((m + 2), B) is caller scratch, overwritten. zs is the forward state stack.
void radial_flows_backward(float* dz, float* dparams, float* g, const float* dzN, const float* dlogdet,
                           const float* zs, const float* params, int N, int B, int m);

// G independent stacks of N flows over m dimensions, evaluated together (forward only; the acting
// path): stack g has its parameters at params[g] (N·(m + 2) floats) and its rows at [g·B, (g + 1)·B)
// of every state, zs ((N + 1), m, G·B); logdet (G·B) is written, zs[1..N] too. One lane is one
// (stack, row) pair, so at batch 1 the stacks of several flow heads share the SIMD lanes and their
// latency chains overlap instead of running one after another. Same arithmetic per lane as
// radial_flows_forward.
void radial_flows_forward_grouped(float* zs, float* logdet, const float* const* params, int N, int B, int m,
                                  int G);

// scalar references (the specification); instantiated for float and double
template <class T>
void radial_flows_forward_ref(T* zs, T* logdet, const T* params, int N, int B, int m);

template <class T>
void radial_flows_forward_grouped_ref(T* zs, T* logdet, const T* const* params, int N, int B, int m, int G);

template <class T>
void radial_flows_backward_ref(T* dz, T* dparams, T* g, const T* dzN, const T* dlogdet, const T* zs,
                               const T* params, int N, int B, int m);

}  // namespace hsac::kernels
