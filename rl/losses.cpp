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
void staged_targets(T* y, const T* r, const std::uint8_t* terminated, const T* vbar,
                    const StagedReturns<T>& s, T reward_scale, T w_d, T w_c, T beta, int B) {
    for (int b = 0; b < B; b++) {
        const T y1 = reward_scale * r[b] - w_d * s.pen_d[b] - w_c * s.pen_c[b] +
                     (terminated[b] ? T(0) : s.discount[b] * vbar[b]);
        if (beta == T(0)) {
            y[b] = y1;
        } else {
            const T g = s.mc_return[b] - w_d * s.mc_pen_d[b] - w_c * s.mc_pen_c[b];
            y[b] = beta * g + (T(1) - beta) * y1;
        }
    }
}

template <class T>
T critic_loss(T* dq, const T* q, const std::int32_t* action, const T* y, int B, int K, const T* weight,
              T* td) {
    const T inv_b = T(1) / T(B);
    double loss = 0;
    for (int b = 0; b < B; b++) {
        for (int k = 0; k < K; k++) dq[at(b, k, K)] = T(0);
        const std::ptrdiff_t i = at(b, action[b], K);
        const T e = q[i] - y[b];
        if (td) td[b] += std::fabs(e);
        if (weight) {
            loss += 0.5 * double(weight[b]) * double(e) * double(e);
            dq[i] = weight[b] * e * inv_b;
        } else {
            loss += 0.5 * double(e) * double(e);
            dq[i] = e * inv_b;
        }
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

int multi_joint_index(const MultiDiscrete& md, const std::int32_t* a) {
    int idx = 0;
    for (int i = 0; i < md.D; i++) idx = idx * md.K[i] + a[i];
    return idx;
}

namespace {

// visits every joint action a of md in output order: f(index, a)
template <class F>
void for_each_joint(const MultiDiscrete& md, std::int32_t* a, F&& f) {
    for (int i = 0; i < md.D; i++) a[i] = 0;
    for (int idx = 0; idx < md.n_out; idx++) {
        f(idx, a);
        for (int i = md.D - 1; i >= 0; i--) {
            if (++a[i] < md.K[i]) break;
            a[i] = 0;
        }
    }
}

constexpr int kMaxComponents = 64;

// p_i(a_i) of row b
template <class T>
inline T comp_p(const T* p, const MultiDiscrete& md, int B, int b, int i, int k) {
    return p[std::ptrdiff_t(B) * md.off[i] + at(b, k, md.K[i])];
}

// Σ_i alpha_d[i] Σ_k p_i logp_i (= −Σ_i alpha_d[i] H_i) of row b
template <class T>
double neg_entropy_term(const T* p, const T* logp, const T* alpha_d, const MultiDiscrete& md, int B, int b) {
    double s = 0;
    for (int i = 0; i < md.D; i++)
        for (int k = 0; k < md.K[i]; k++) {
            const std::ptrdiff_t j = std::ptrdiff_t(B) * md.off[i] + at(b, k, md.K[i]);
            s += double(alpha_d[i]) * double(p[j]) * double(logp[j]);
        }
    return s;
}

}  // namespace

template <class T>
void multi_soft_value(T* v, const T* p, const T* logp, const T* qmin, const T* ell, const T* alpha_d,
                      T alpha_c, const MultiDiscrete& md, int B) {
    std::int32_t a[kMaxComponents];
    for (int b = 0; b < B; b++) {
        double e = 0;
        const T* q = qmin + at(b, 0, md.n_out);
        if (md.joint) {
            for_each_joint(md, a, [&](int idx, const std::int32_t* t) {
                double pr = 1;
                for (int i = 0; i < md.D; i++) pr *= double(comp_p(p, md, B, b, i, t[i]));
                e += pr * double(q[idx]);
            });
        } else {
            for (int i = 0; i < md.D; i++)
                for (int k = 0; k < md.K[i]; k++)
                    e += double(comp_p(p, md, B, b, i, k)) * double(q[md.off[i] + k]);
            e /= md.D;
        }
        if (ell) e -= double(alpha_c) * double(ell[b]);
        v[b] = static_cast<T>(e - neg_entropy_term(p, logp, alpha_d, md, B, b));
    }
}

template <class T>
T multi_critic_loss(T* dq, const T* q, const std::int32_t* a, const T* y, const MultiDiscrete& md, int B,
                    const T* weight, T* td) {
    const T inv_b = T(1) / T(B);
    std::fill(dq, dq + std::ptrdiff_t(B) * md.n_out, T(0));
    double loss = 0;
    const T share = md.joint ? T(1) : T(1) / T(md.D);  // td: the mean over the factored heads
    for (int b = 0; b < B; b++) {
        const std::int32_t* ab = a + at(b, 0, md.D);
        auto one = [&](int idx) {
            const T d = q[at(b, idx, md.n_out)] - y[b];
            if (td) td[b] += share * std::fabs(d);
            if (weight) {
                loss += 0.5 * double(weight[b]) * double(d) * double(d);
                dq[at(b, idx, md.n_out)] = weight[b] * d * inv_b;
            } else {
                loss += 0.5 * double(d) * double(d);
                dq[at(b, idx, md.n_out)] = d * inv_b;
            }
        };
        if (md.joint) {
            one(multi_joint_index(md, ab));
        } else {
            for (int i = 0; i < md.D; i++) one(md.off[i] + ab[i]);
        }
    }
    return static_cast<T>(loss / B);
}

template <class T>
T multi_actor_loss(T* dp, T* dlogp, T* dell, T* dq1, T* dq2, const T* p, const T* logp, const T* ell,
                   const T* q1, const T* q2, const T* alpha_d, T alpha_c, const MultiDiscrete& md, int B) {
    const T inv_b = T(1) / T(B);
    const std::ptrdiff_t nl = std::ptrdiff_t(B) * (md.off[md.D - 1] + md.K[md.D - 1]);
    std::fill(dp, dp + nl, T(0));
    std::fill(dq1, dq1 + std::ptrdiff_t(B) * md.n_out, T(0));
    std::fill(dq2, dq2 + std::ptrdiff_t(B) * md.n_out, T(0));
    const double heads = md.joint ? 1.0 : double(md.D);  // copies of the continuous term in J
    std::int32_t a[kMaxComponents];
    double loss = 0;
    for (int b = 0; b < B; b++) {
        const std::ptrdiff_t r = at(b, 0, md.n_out);
        auto qhat_to = [&](int idx, T w) {
            // w·Qhat[idx] enters J with a minus sign; its gradient goes to the smaller twin
            if (q1[r + idx] <= q2[r + idx]) {
                dq1[r + idx] -= w * inv_b;
                return q1[r + idx];
            }
            dq2[r + idx] -= w * inv_b;
            return q2[r + idx];
        };
        double jb = neg_entropy_term(p, logp, alpha_d, md, B, b);
        if (ell) {
            jb += heads * double(alpha_c) * double(ell[b]);
            if (dell) dell[b] = static_cast<T>(heads) * alpha_c * inv_b;
        }
        if (md.joint) {
            for_each_joint(md, a, [&](int idx, const std::int32_t* t) {
                double pr = 1;
                for (int i = 0; i < md.D; i++) pr *= double(comp_p(p, md, B, b, i, t[i]));
                const T qh = qhat_to(idx, static_cast<T>(pr));
                jb -= pr * double(qh);
                // ∂/∂p_i(t_i) of −Π p Qhat: the product over the other components
                for (int i = 0; i < md.D; i++) {
                    double rest = 1;
                    for (int j = 0; j < md.D; j++)
                        if (j != i) rest *= double(comp_p(p, md, B, b, j, t[j]));
                    dp[std::ptrdiff_t(B) * md.off[i] + at(b, t[i], md.K[i])] -=
                        static_cast<T>(rest) * qh * inv_b;
                }
            });
        } else {
            for (int i = 0; i < md.D; i++)
                for (int k = 0; k < md.K[i]; k++) {
                    const T pk = comp_p(p, md, B, b, i, k);
                    const T qh = qhat_to(md.off[i] + k, pk);
                    jb -= double(pk) * double(qh);
                    dp[std::ptrdiff_t(B) * md.off[i] + at(b, k, md.K[i])] -= qh * inv_b;
                }
        }
        for (int i = 0; i < md.D; i++)
            for (int k = 0; k < md.K[i]; k++) {
                const std::ptrdiff_t j = std::ptrdiff_t(B) * md.off[i] + at(b, k, md.K[i]);
                dp[j] += alpha_d[i] * logp[j] * inv_b;
                dlogp[j] = alpha_d[i] * p[j] * inv_b;
            }
        loss += jb;
    }
    return static_cast<T>(loss / B);
}

#define HSAC_LOSSES_INSTANTIATE(T)                                                                           \
    template void cont_weights<T>(T*, T*, const T*, const ContWeightingConfig&, int, int);                   \
    template void soft_value<T>(T*, const T*, const T*, const T*, const T*, T, const T*, int, int);          \
    template void td_targets<T>(T*, const T*, const std::uint8_t*, const T*, T, T, int);                     \
    template void staged_targets<T>(T*, const T*, const std::uint8_t*, const T*, const StagedReturns<T>&, T, \
                                    T, T, T, int);                                                           \
    template T critic_loss<T>(T*, const T*, const std::int32_t*, const T*, int, int, const T*, T*);          \
    template T actor_loss<T>(T*, T*, T*, T*, T*, const T*, const T*, const T*, const T*, const T*, T,        \
                             const T*, bool, const ContWeightingConfig&, int, int);                          \
    template double alpha_d_grad<T>(const T*, double, int);                                                  \
    template void alpha_c_grad<T>(double*, const T*, const T*, const double*, const ContWeightingConfig&,    \
                                  int, int);                                                                 \
    template void multi_soft_value<T>(T*, const T*, const T*, const T*, const T*, const T*, T,               \
                                      const MultiDiscrete&, int);                                            \
    template T multi_critic_loss<T>(T*, const T*, const std::int32_t*, const T*, const MultiDiscrete&, int,  \
                                    const T*, T*);                                                           \
    template T multi_actor_loss<T>(T*, T*, T*, T*, T*, const T*, const T*, const T*, const T*, const T*,     \
                                   const T*, T, const MultiDiscrete&, int);

HSAC_LOSSES_INSTANTIATE(float)
HSAC_LOSSES_INSTANTIATE(double)

}  // namespace hsac::rl
