// Categorical distributions over K logits per row: log-softmax, probabilities, exact entropy, sampling
// from caller-supplied uniforms, and the backward pass (algorithm.md §6.2).
//
// Layouts: logits, logp, p, dlogits, dp and dlogp are (B, K) row-major with packed rows; entropy and
// dentropy have B entries. Any alignment. Flop model: forward about 4·B·K plus B·K exp and B log.
#pragma once

#include <cstdint>

namespace hsac::kernels {

// logp = l − logsumexp(l) (row max subtracted first), p = exp(logp), entropy = −Σ_k p·logp.
// logp, p and entropy are written. Never forms log(p + ε): logp stays finite whatever the logits.
void categorical_forward(float* logp, float* p, float* entropy, const float* logits, int B, int K);

// Backward of categorical_forward for a loss whose partial derivatives with respect to p, logp and
// entropy are dp (B, K), dlogp (B, K) and dentropy (B); each may be null (zero). With
// t_j = p_j·dp_j + dlogp_j − dH·p_j·(logp_j + H), accumulates dlogits_j += t_j − p_j·Σ_k t_k.
// p, logp and entropy are the forward outputs.
void categorical_backward(float* dlogits, const float* dp, const float* dlogp, const float* dentropy,
                          const float* p, const float* logp, const float* entropy, int B, int K);

// Inverse-CDF sampling: action[b] = the smallest k with u[b] < Σ_{j≤k} p_j, for u[b] in [0, 1).
// Should rounding leave u[b] at or above the row total, the last k with p_k > 0 is chosen. Written.
void categorical_sample(std::int32_t* action, const float* p, const float* u, int B, int K);

// action[b] = argmax_k p[b, k] (the first maximum); the deterministic policy. Written.
void categorical_argmax(std::int32_t* action, const float* p, int B, int K);

// scalar references (the specification); instantiated for float and double
template <class T>
void categorical_forward_ref(T* logp, T* p, T* entropy, const T* logits, int B, int K);

template <class T>
void categorical_backward_ref(T* dlogits, const T* dp, const T* dlogp, const T* dentropy, const T* p,
                              const T* logp, const T* entropy, int B, int K);

template <class T>
void categorical_sample_ref(std::int32_t* action, const T* p, const T* u, int B, int K);

template <class T>
void categorical_argmax_ref(std::int32_t* action, const T* p, int B, int K);

}  // namespace hsac::kernels
