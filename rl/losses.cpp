#include "rl/losses.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace hsac::rl {

namespace {

inline std::ptrdiff_t at(int b, int k, int K) {
    return static_cast<std::ptrdiff_t>(b) * K + k;
}

// the entropy-term and Q-term weights of discrete action k with probability pk
template <class T>
struct Weights {
    T ent, q;
};

template <class T>
inline Weights<T> weights_of(T pk, const ContWeightingConfig& cfg, int K) {
    switch (cfg.mode) {
        case ContWeighting::Paper:
        case ContWeighting::PerActionAlpha:
            return {pk, pk};
        case ContWeighting::Floor: {
            const T w = std::max(pk, T(cfg.floor));
            return {w, w};
        }
        case ContWeighting::Mixture: {
            const T w = (T(1) - T(cfg.mix)) * pk + T(cfg.mix) / T(K);
            return {w, w};
        }
        // the entropy floor only: the Q term keeps optimising the expected return
        case ContWeighting::Uniform:
            return {T(1) / T(K), pk};
    }
    return {pk, pk};
}

}  // namespace

double epsgreedy_entropy(int K, double eps) {
    if (K <= 1) return 0.0;
    const double top = 1.0 - eps + eps / K, rest = eps / K;
    double h = -top * std::log(top);
    if (rest > 0) h -= (K - 1) * rest * std::log(rest);
    return h;
}

template <class T>
void cont_weights(T* w_ent, T* w_q, const T* p, const ContWeightingConfig& cfg, int B, int K) {
    for (int b = 0; b < B; b++)
        for (int k = 0; k < K; k++) {
            const Weights<T> w = weights_of(p[at(b, k, K)], cfg, K);
            w_ent[at(b, k, K)] = w.ent;
            w_q[at(b, k, K)] = w.q;
        }
}

template <class T>
void soft_value(T* v, const T* p, const T* logp, const T* qmin, const T* ell, T alpha_d, const T* alpha_c,
                int B, int K) {
    for (int b = 0; b < B; b++) {
        T acc = T(0);
        for (int k = 0; k < K; k++) {
            const std::ptrdiff_t i = at(b, k, K);
            T inner = qmin[i] - alpha_d * logp[i];
            if (ell) inner -= alpha_c[k] * ell[i];
            acc += p[i] * inner;
        }
        v[b] = acc;
    }
}

template <class T>
void td_targets(T* y, const T* r, const std::uint8_t* terminated, const T* vbar, T gamma, T reward_scale,
                int B) {
    for (int b = 0; b < B; b++) y[b] = reward_scale * r[b] + (terminated[b] ? T(0) : gamma * vbar[b]);
}

template <class T>
T critic_loss(T* dq, const T* q, const std::int32_t* action, const T* y, int B, int K) {
    const T inv_b = T(1) / T(B);
    double loss = 0;
    for (int b = 0; b < B; b++) {
        for (int k = 0; k < K; k++) dq[at(b, k, K)] = T(0);
        const std::ptrdiff_t i = at(b, action[b], K);
        const T e = q[i] - y[b];
        loss += 0.5 * double(e) * double(e);
        dq[i] = e * inv_b;
    }
    return static_cast<T>(loss / B);
}

template <class T>
T actor_loss(T* dp, T* dlogp, T* dell, T* dq1, T* dq2, const T* p, const T* logp, const T* ell, const T* q1,
             const T* q2, T alpha_d, const T* alpha_c, bool include_cont_in_discrete,
             const ContWeightingConfig& cfg, int B, int K) {
    const T inv_b = T(1) / T(B);
    double loss = 0;
    for (int b = 0; b < B; b++) {
        for (int k = 0; k < K; k++) {
            const std::ptrdiff_t i = at(b, k, K);
            const bool first = q1[i] <= q2[i];
            const T qhat = first ? q1[i] : q2[i];
            const T cont = ell ? alpha_c[k] * ell[i] : T(0);
            loss += double(p[i]) * (double(alpha_d) * double(logp[i]) + double(cont) - double(qhat));
            // discrete part: J_d = Σ p_k (alpha_d logp_k + c'_k) with c'_k constant; ∂/∂p and ∂/∂logp
            dp[i] = (alpha_d * logp[i] + (include_cont_in_discrete ? cont : T(0)) - qhat) * inv_b;
            dlogp[i] = alpha_d * p[i] * inv_b;
            // continuous part: the pathwise terms weighted by w (p held constant)
            const Weights<T> w = weights_of(p[i], cfg, K);
            if (dell) dell[i] = alpha_c[k] * w.ent * inv_b;
            dq1[i] = first ? -w.q * inv_b : T(0);
            dq2[i] = first ? T(0) : -w.q * inv_b;
        }
    }
    return static_cast<T>(loss / B);
}

template <class T>
double alpha_d_grad(const T* entropy, double target, int B) {
    double acc = 0;
    for (int b = 0; b < B; b++) acc += double(entropy[b]);
    return acc / B - target;
}

template <class T>
void alpha_c_grad(double* g, const T* p, const T* ell, const double* target, const ContWeightingConfig& cfg,
                  int B, int K) {
    if (cfg.mode == ContWeighting::PerActionAlpha) {
        // each H_k estimated from the sample drawn for k in every row
        for (int k = 0; k < K; k++) {
            double acc = 0;
            for (int b = 0; b < B; b++) acc -= double(ell[at(b, k, K)]);
            g[k] = acc / B - target[k];
        }
        return;
    }
    double acc = 0;
    for (int b = 0; b < B; b++)
        for (int k = 0; k < K; k++)
            acc -= weights_of(double(p[at(b, k, K)]), cfg, K).ent * double(ell[at(b, k, K)]);
    g[0] = acc / B - target[0];
}

#define HSAC_LOSSES_INSTANTIATE(T)                                                                        \
    template void cont_weights<T>(T*, T*, const T*, const ContWeightingConfig&, int, int);                \
    template void soft_value<T>(T*, const T*, const T*, const T*, const T*, T, const T*, int, int);       \
    template void td_targets<T>(T*, const T*, const std::uint8_t*, const T*, T, T, int);                  \
    template T critic_loss<T>(T*, const T*, const std::int32_t*, const T*, int, int);                     \
    template T actor_loss<T>(T*, T*, T*, T*, T*, const T*, const T*, const T*, const T*, const T*, T,     \
                             const T*, bool, const ContWeightingConfig&, int, int);                       \
    template double alpha_d_grad<T>(const T*, double, int);                                               \
    template void alpha_c_grad<T>(double*, const T*, const T*, const double*, const ContWeightingConfig&, \
                                  int, int);

HSAC_LOSSES_INSTANTIATE(float)
HSAC_LOSSES_INSTANTIATE(double)

}  // namespace hsac::rl
