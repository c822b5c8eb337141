// The tanh-squashed diagonal Gaussian of the continuous policy heads (algorithm.md §2.1, §6.1, §7.1–7.2),
// split into the stages that radial flows slot between:
//
//   o, mean, eps ──gaussian_forward──► u ──(radial flows)──► z ──tanh_squash_forward──► b ∈ (−1, 1)
//                                                                       └─ scale_to_bounds ─► a ∈ [lo, hi]
//
// Every array is elementwise over n packed floats (n = rows · dims; the caller sums the per-element
// log-density terms per component). Log-densities are in the normalised [−1, 1] units of b: the
// constant −Σ log s_j of the bounds scaling is left out (algorithm.md §7.2), so target entropies are
// in those units too. Any alignment. Flop model: about 20·n plus n tanh and n exp each way.
#pragma once

namespace hsac::kernels {

// Bounded log-std by a smooth tanh rescale of the raw head output o, then the reparameterised sample:
// rho = rmin + (rmax − rmin)·(tanh(o) + 1)/2, u = mean + exp(rho)·eps, and the eps-form Gaussian
// log-density term logp = −eps²/2 − log(2π)/2 − rho, in which mean does not appear. u, rho and logp
// (n each) are written. eps = 0 gives the deterministic u = mean.
void gaussian_forward(float* u, float* rho, float* logp, const float* mean, const float* o, const float* eps,
                      int n, float rmin, float rmax);

// Backward of gaussian_forward: with du = dLoss/du and dlogp = dLoss/dlogp (either may be null: zero),
// accumulates dmean += du and dout += (du·exp(rho)·eps − dlogp)·(rmax − rmin)·(1 − tanh²(o))/2.
// o, rho and eps are the forward inputs and output.
void gaussian_backward(float* dmean, float* dout, const float* du, const float* dlogp, const float* o,
                       const float* rho, const float* eps, int n, float rmin, float rmax);

// b = tanh(z) and the squash term as it enters the log-density, logp = −log(1 − tanh²z), computed
// stably as −2·(log 2 − z − softplus(−2z)): finite for any finite z (never log(1 − b² + ε)).
// b and logp (n each) are written.
void tanh_squash_forward(float* b, float* logp, const float* z, int n);

// Backward of tanh_squash_forward: dz += db·(1 − b²) + dlogp·2b (db and dlogp may be null: zero).
void tanh_squash_backward(float* dz, const float* db, const float* dlogp, const float* b, int n);

// Action scaling to bounds, column by column: a = (hi + lo)/2 + (hi − lo)/2 · b, with a and b (B, m)
// row-major and lo, hi (m). a is written; it may alias b.
void scale_to_bounds(float* a, const float* b, const float* lo, const float* hi, int B, int m);

// scalar references (the specification); instantiated for float and double
template <class T>
void gaussian_forward_ref(T* u, T* rho, T* logp, const T* mean, const T* o, const T* eps, int n, T rmin,
                          T rmax);

template <class T>
void gaussian_backward_ref(T* dmean, T* dout, const T* du, const T* dlogp, const T* o, const T* rho,
                           const T* eps, int n, T rmin, T rmax);

template <class T>
void tanh_squash_forward_ref(T* b, T* logp, const T* z, int n);

template <class T>
void tanh_squash_backward_ref(T* dz, const T* db, const T* dlogp, const T* b, int n);

template <class T>
void scale_to_bounds_ref(T* a, const T* b, const T* lo, const T* hi, int B, int m);

}  // namespace hsac::kernels
