// Scalar references for the categorical kernels: the specification the SIMD versions are tested against.
#include <cmath>

#include "kernels/categorical.h"

namespace hsac::kernels {

template <class T>
void categorical_forward_ref(T* logp, T* p, T* entropy, const T* logits, int B, int K) {
    for (int b = 0; b < B; b++) {
        const T* l = logits + std::size_t(b) * K;
        T* lp = logp + std::size_t(b) * K;
        T* pr = p + std::size_t(b) * K;
        // subtract the max so exp never overflows and the largest term is exactly 1
        T m = l[0];
        for (int k = 1; k < K; k++) m = l[k] > m ? l[k] : m;
        T s = 0;
        for (int k = 0; k < K; k++) s += std::exp(l[k] - m);
        // (l − m) − log s rather than l − (m + log s): exact for the largest logit even when |m| is huge
        const T ls = std::log(s);
        T h = 0;
        for (int k = 0; k < K; k++) {
            lp[k] = (l[k] - m) - ls;
            pr[k] = std::exp(lp[k]);
            h -= pr[k] * lp[k];
        }
        entropy[b] = h;
    }
}

template <class T>
void categorical_backward_ref(T* dlogits, const T* dp, const T* dlogp, const T* dentropy, const T* p,
                              const T* logp, const T* entropy, int B, int K) {
    for (int b = 0; b < B; b++) {
        const std::size_t o = std::size_t(b) * K;
        const T dh = dentropy ? dentropy[b] : T(0);
        const T h = entropy[b];
        // t_j collects every path into p_j and logp_j; the softmax Jacobian then removes its mean
        T sum = 0;
        for (int k = 0; k < K; k++) {
            const T t = (dp ? p[o + k] * dp[o + k] : T(0)) + (dlogp ? dlogp[o + k] : T(0)) -
                        dh * p[o + k] * (logp[o + k] + h);
            sum += t;
        }
        for (int k = 0; k < K; k++) {
            const T t = (dp ? p[o + k] * dp[o + k] : T(0)) + (dlogp ? dlogp[o + k] : T(0)) -
                        dh * p[o + k] * (logp[o + k] + h);
            dlogits[o + k] += t - p[o + k] * sum;
        }
    }
}

template <class T>
void categorical_sample_ref(std::int32_t* action, const T* p, const T* u, int B, int K) {
    for (int b = 0; b < B; b++) {
        const T* pr = p + std::size_t(b) * K;
        int last = 0;
        for (int k = 0; k < K; k++)
            if (pr[k] > T(0)) last = k;
        // rounding may leave the cumulative sum just below u near 1: fall back to the last live action
        int pick = last;
        T c = 0;
        for (int k = 0; k < K; k++) {
            c += pr[k];
            if (u[b] < c && pr[k] > T(0)) {
                pick = k;
                break;
            }
        }
        action[b] = pick;
    }
}

template <class T>
void categorical_argmax_ref(std::int32_t* action, const T* p, int B, int K) {
    for (int b = 0; b < B; b++) {
        const T* pr = p + std::size_t(b) * K;
        int best = 0;
        for (int k = 1; k < K; k++)
            if (pr[k] > pr[best]) best = k;
        action[b] = best;
    }
}

template void categorical_forward_ref<float>(float*, float*, float*, const float*, int, int);
template void categorical_forward_ref<double>(double*, double*, double*, const double*, int, int);
template void categorical_backward_ref<float>(float*, const float*, const float*, const float*, const float*,
                                              const float*, const float*, int, int);
template void categorical_backward_ref<double>(double*, const double*, const double*, const double*,
                                               const double*, const double*, const double*, int, int);
template void categorical_sample_ref<float>(std::int32_t*, const float*, const float*, int, int);
template void categorical_sample_ref<double>(std::int32_t*, const double*, const double*, int, int);
template void categorical_argmax_ref<float>(std::int32_t*, const float*, int, int);
template void categorical_argmax_ref<double>(std::int32_t*, const double*, int, int);

}  // namespace hsac::kernels
