// The distribution-matching toy: estimators, fit loop and quadrature (algorithm.md §8).
#include "research/toy.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <ctime>
#include <limits>
#include <stdexcept>
#include <type_traits>

#include "kernels/optim.h"
#include "kernels/radial_flow.h"
#include "kernels/squashed_gaussian.h"

namespace hsac::research {

using rl::RngStream;

namespace {

constexpr double kLog2 = 0.69314718055994530942;
constexpr double kLog2Pi = 1.83787706640934548356;
constexpr double kTwoPi = 6.28318530717958647692;
// a point within this distance of a mode centre counts towards the mode's mass (§8.3)
constexpr double kModeRadius = 1.5;

// The training policy's kernels: float runs the SIMD versions (routed to the references when
// HSAC_SIMD=OFF), double the scalar references. No other implementation of the sample path exists.
template <class T>
struct Kern;

template <>
struct Kern<float> {
    static void gauss_fwd(float* u, float* rho, float* logp, const float* mean, const float* o,
                          const float* eps, int n, float rmin, float rmax) {
        kernels::gaussian_forward(u, rho, logp, mean, o, eps, n, rmin, rmax);
    }

    static void gauss_bwd(float* dmean, float* dout, const float* du, const float* dlogp, const float* o,
                          const float* rho, const float* eps, int n, float rmin, float rmax) {
        kernels::gaussian_backward(dmean, dout, du, dlogp, o, rho, eps, n, rmin, rmax);
    }

    static void flows_fwd(float* zs, float* logdet, const float* p, int N, int B, int m) {
        kernels::radial_flows_forward(zs, logdet, p, N, B, m);
    }

    static void flows_bwd(float* dz, float* dp, float* g, const float* dzN, const float* dlogdet,
                          const float* zs, const float* p, int N, int B, int m) {
        kernels::radial_flows_backward(dz, dp, g, dzN, dlogdet, zs, p, N, B, m);
    }
};

template <>
struct Kern<double> {
    static void gauss_fwd(double* u, double* rho, double* logp, const double* mean, const double* o,
                          const double* eps, int n, double rmin, double rmax) {
        kernels::gaussian_forward_ref(u, rho, logp, mean, o, eps, n, rmin, rmax);
    }

    static void gauss_bwd(double* dmean, double* dout, const double* du, const double* dlogp, const double* o,
                          const double* rho, const double* eps, int n, double rmin, double rmax) {
        kernels::gaussian_backward_ref(dmean, dout, du, dlogp, o, rho, eps, n, rmin, rmax);
    }

    static void flows_fwd(double* zs, double* logdet, const double* p, int N, int B, int m) {
        kernels::radial_flows_forward_ref(zs, logdet, p, N, B, m);
    }

    static void flows_bwd(double* dz, double* dp, double* g, const double* dzN, const double* dlogdet,
                          const double* zs, const double* p, int N, int B, int m) {
        kernels::radial_flows_backward_ref(dz, dp, g, dzN, dlogdet, zs, p, N, B, m);
    }
};

// log(1 + e^x) without overflow
double softplus(double x) {
    return (x > 0 ? x : 0) + std::log1p(std::exp(-std::fabs(x)));
}

// uniform in (0, 1), never 0: 53 random bits centred in their cell
double uniform_open(RngStream& rng) {
    return (double(rng.next_u64() >> 11) + 0.5) * 0x1p-53;
}

// untempered normalised log p of the mixture at one point (first coordinate x1, r2 = Σ_{d≥2} x_d²),
// and optionally d log p / d x1 (the other coordinates' gradient is −x_d / sd², the same for every k)
double mixture_log_density(double* dx1, double x1, double r2, const ToyTarget& t) {
    const int K = int(t.weights.size());
    const double inv_var = 1.0 / (t.sd * t.sd);
    double lk[8] = {};  // K ≤ 8 (toy_target_make builds 2 components)
    int kmax = 0;
    for (int k = 0; k < K; k++) {
        const double d = x1 - t.centres[std::size_t(k)];
        lk[k] = t.log_weights[std::size_t(k)] - 0.5 * d * d * inv_var;
        if (lk[k] > lk[kmax]) kmax = k;
    }
    // log-sum-exp about the largest term; the responsibilities give its gradient
    double s = 1, gs = (t.centres[std::size_t(kmax)] - x1) * inv_var;
    for (int k = 0; k < K; k++) {
        if (k == kmax) continue;
        const double e = std::exp(lk[k] - lk[kmax]);
        s += e;
        gs += e * (t.centres[std::size_t(k)] - x1) * inv_var;
    }
    if (dx1) *dx1 = gs / s;
    return lk[kmax] + std::log(s) - 0.5 * r2 * inv_var + t.dim * t.log_norm_dim;
}

// kernel bounds of the free log-std: wide and symmetric, so o = atanh(rho / R) is well conditioned
constexpr double kFreeLogStdBound = 10.0;

// What the policy head kernel sees for the base's log-std parameters s (m): its input o, its bounds,
// and d rho / d s · (d rho / d o)⁻¹, the factor that turns the kernel's dLoss/do into dLoss/ds.
// TanhBounded: o = s (the training head). Free: s = rho itself, fed through o = atanh(s / R) with
// bounds ±R, which the kernel maps back to rho = s; the factor is 1 / (R (1 − (s/R)²)).
template <class T>
struct Head {
    T o[2];
    double chain[2];
    T rmin, rmax;
};

template <class T>
Head<T> base_head(const T* params, int m, const ToyConfig& cfg) {
    Head<T> hd{};
    if (cfg.log_std == ToyLogStd::TanhBounded) {
        hd.rmin = T(cfg.log_std_min);
        hd.rmax = T(cfg.log_std_max);
        for (int d = 0; d < m; d++) {
            hd.o[d] = params[m + d];
            hd.chain[d] = 1.0;
        }
        return hd;
    }
    hd.rmin = T(-kFreeLogStdBound);
    hd.rmax = T(kFreeLogStdBound);
    for (int d = 0; d < m; d++) {
        const double t = std::clamp(double(params[m + d]) / kFreeLogStdBound, -1.0 + 1e-12, 1.0 - 1e-12);
        hd.o[d] = T(std::atanh(t));
        hd.chain[d] = 1.0 / (kFreeLogStdBound * (1.0 - t * t));
    }
    return hd;
}

// per-dimension rho of the base Gaussian, computed by the policy kernel itself (eps = 0)
template <class T>
void base_rho(T* rho, const T* params, int m, const ToyConfig& cfg) {
    const Head<T> hd = base_head(params, m, cfg);
    T u[2], logp[2];
    const T zero[2] = {T(0), T(0)};
    Kern<T>::gauss_fwd(u, rho, logp, params, hd.o, zero, m, hd.rmin, hd.rmax);
}

// w = J⁻ᵀ v for the stack's Jacobian J = J_N ⋯ J_1 at the forward states zs. Each J_t = A I − c v vᵀ
// (A = 1 + beta h, c = beta h² / r, with the kernels' r) is symmetric, so J⁻ᵀ = J_N⁻¹ ⋯ J_1⁻¹ and
// each factor is inverted in closed form (Sherman–Morrison). w (m, B) is updated in place.
template <class T>
void flows_jacobian_inverse_t(T* w, const T* zs, const T* params, int N, int B, int m) {
    const std::size_t S = std::size_t(m) * B;
    for (int t = 0; t < N; t++) {
        const T* p = params + std::size_t(t) * (m + 2);
        const double alpha = std::exp(double(p[m]));
        const double beta = -alpha + std::exp(double(p[m + 1]));
        const T* z = zs + std::size_t(t) * S;
        for (int b = 0; b < B; b++) {
            double v2 = 0, vg = 0;
            for (int d = 0; d < m; d++) {
                const double v = double(z[std::size_t(d) * B + b]) - double(p[d]);
                v2 += v * v;
                vg += v * double(w[std::size_t(d) * B + b]);
            }
            const double r = std::sqrt(v2 + kernels::kRadialEps);
            const double h = 1.0 / (alpha + r);
            const double A = 1.0 + beta * h;
            const double c = beta * h * h / r;
            const double k = c * vg / (A * (A - c * v2));
            for (int d = 0; d < m; d++) {
                const std::size_t i = std::size_t(d) * B + b;
                const double v = double(z[i]) - double(p[d]);
                w[i] = T(double(w[i]) / A + k * v);
            }
        }
    }
}

// broadcast the global mean and the head's log-std input to every row, as a policy head outputs them
template <class T>
void broadcast_base(ToyWorkspace<T>& ws, const T* params, const ToyConfig& cfg) {
    const int m = ws.m, B = ws.B;
    const Head<T> hd = base_head(params, m, cfg);
    ws.rmin = hd.rmin;
    ws.rmax = hd.rmax;
    for (int d = 0; d < m; d++) {
        ws.chain[std::size_t(d)] = hd.chain[d];
        std::fill_n(ws.mean.data() + std::size_t(d) * B, B, params[d]);
        std::fill_n(ws.o.data() + std::size_t(d) * B, B, hd.o[d]);
    }
}

// grad[0, 2m) += the batch sums of dmean and dout (times the head's chain factor), in double
template <class T>
void reduce_base(T* grad, const ToyWorkspace<T>& ws) {
    const int m = ws.m, B = ws.B;
    for (int d = 0; d < m; d++) {
        double sm = 0, so = 0;
        for (int b = 0; b < B; b++) {
            sm += double(ws.dmean[std::size_t(d) * B + b]);
            so += double(ws.dout[std::size_t(d) * B + b]);
        }
        grad[d] += T(sm);
        grad[m + d] += T(so * ws.chain[std::size_t(d)]);
    }
}

// the backward of one path (the forward states are in ws.zs, its noise is eps): upstream ws.dx on the
// sample, ws.dlogdet on the log-det and ws.dlogp_gauss on the Gaussian term
template <class T>
void path_backward(T* grad, ToyWorkspace<T>& ws, const T* params, const T* eps) {
    const int m = ws.m, N = ws.N, B = ws.B;
    const std::size_t S = std::size_t(m) * B;
    std::fill(ws.du.begin(), ws.du.end(), T(0));
    std::fill(ws.dmean.begin(), ws.dmean.end(), T(0));
    std::fill(ws.dout.begin(), ws.dout.end(), T(0));
    T* dflows = grad ? grad + 2 * m : ws.dparams_scratch.data();
    Kern<T>::flows_bwd(ws.du.data(), dflows, ws.g.data(), ws.dx.data(), ws.dlogdet.data(), ws.zs.data(),
                       params + 2 * m, N, B, m);
    Kern<T>::gauss_bwd(ws.dmean.data(), ws.dout.data(), ws.du.data(), ws.dlogp_gauss.data(), ws.o.data(),
                       ws.rho.data(), eps, int(S), ws.rmin, ws.rmax);
    if (grad) reduce_base(grad, ws);
}

// log q (B) from the Gaussian terms and the log-det of the current forward pass
template <class T>
void sum_logq(ToyWorkspace<T>& ws) {
    const int m = ws.m, B = ws.B;
    for (int b = 0; b < B; b++) {
        double s = -double(ws.logdet[b]);
        for (int d = 0; d < m; d++) s += double(ws.logp_gauss[std::size_t(d) * B + b]);
        ws.logq[b] = T(s);
    }
}

// the forward pass of the policy from base noise eps: states in ws.zs, log q in ws.logq
template <class T>
void path_forward(ToyWorkspace<T>& ws, const T* params, const T* eps, const ToyConfig& cfg) {
    const int m = ws.m, N = ws.N, B = ws.B;
    broadcast_base(ws, params, cfg);
    Kern<T>::gauss_fwd(ws.zs.data(), ws.rho.data(), ws.logp_gauss.data(), ws.mean.data(), ws.o.data(), eps,
                       m * B, ws.rmin, ws.rmax);
    Kern<T>::flows_fwd(ws.zs.data(), ws.logdet.data(), params + 2 * m, N, B, m);
    sum_logq(ws);
}

// the base noise that maps to the base points u (m, B) under the current mean and sigma
template <class T>
void base_noise(T* eps, const T* u, const T* params, int m, int B, const ToyConfig& cfg) {
    T rho[2];
    base_rho(rho, params, m, cfg);
    for (int d = 0; d < m; d++) {
        const double inv_sigma = std::exp(-double(rho[d]));
        for (int b = 0; b < B; b++) {
            const std::size_t i = std::size_t(d) * B + b;
            eps[i] = T((double(u[i]) - double(params[d])) * inv_sigma);
        }
    }
}

}  // namespace

bool toy_policy_parse(ToyPolicy* out, const std::string& name) {
    if (name == "gaussian")
        *out = ToyPolicy::Gaussian;
    else if (name == "flow")
        *out = ToyPolicy::Flow;
    else
        return false;
    return true;
}

bool toy_objective_parse(ToyObjective* out, const std::string& name) {
    if (name == "rkl")
        *out = ToyObjective::ReverseKl;
    else if (name == "fkl")
        *out = ToyObjective::ForwardKl;
    else if (name == "fkl_target")
        *out = ToyObjective::ForwardKlTarget;
    else if (name == "js")
        *out = ToyObjective::Js;
    else if (name == "switch")
        *out = ToyObjective::Switch;
    else
        return false;
    return true;
}

const char* toy_policy_name(ToyPolicy p) {
    return p == ToyPolicy::Flow ? "flow" : "gaussian";
}

const char* toy_objective_name(ToyObjective o) {
    switch (o) {
        case ToyObjective::ReverseKl:
            return "rkl";
        case ToyObjective::ForwardKl:
            return "fkl";
        case ToyObjective::ForwardKlTarget:
            return "fkl_target";
        case ToyObjective::Js:
            return "js";
        case ToyObjective::Switch:
            return "switch";
    }
    return "?";
}

void toy_config_check(const ToyConfig& cfg) {
    if (cfg.dim != 1 && cfg.dim != 2) throw std::invalid_argument("toy: dim must be 1 or 2");
    if (!(cfg.alpha > 0) || !std::isfinite(cfg.alpha)) throw std::invalid_argument("toy: alpha must be > 0");
    if (cfg.steps < 0) throw std::invalid_argument("toy: steps must be >= 0");
    if (cfg.batch < 1) throw std::invalid_argument("toy: batch must be >= 1");
    if (cfg.flows < 0 || cfg.flows > 64) throw std::invalid_argument("toy: flows must be in [0, 64]");
    if (!(cfg.sigma0 > 0)) throw std::invalid_argument("toy: sigma0 must be > 0");
    const double r0 = std::log(double(cfg.sigma0));
    if (cfg.log_std == ToyLogStd::TanhBounded) {
        if (!(cfg.log_std_min < cfg.log_std_max))
            throw std::invalid_argument("toy: log_std_min must be < max");
        if (!(r0 > double(cfg.log_std_min) && r0 < double(cfg.log_std_max)))
            throw std::invalid_argument("toy: log(sigma0) must lie strictly inside the log-std bounds");
    } else if (!(std::fabs(r0) < 0.5 * kFreeLogStdBound)) {
        throw std::invalid_argument("toy: |log(sigma0)| must be < 5 for the free log-std");
    }
}

ToyTarget toy_target_make(int dim, double alpha) {
    if (dim != 1 && dim != 2) throw std::invalid_argument("toy: dim must be 1 or 2");
    if (!(alpha > 0)) throw std::invalid_argument("toy: alpha must be > 0");
    ToyTarget t;
    t.dim = dim;
    t.weights = {0.5, 0.5};
    t.centres = {-2.0, 2.0};
    t.sd = 0.5;
    t.alpha = alpha;
    for (double w : t.weights) t.log_weights.push_back(std::log(w));
    t.log_norm_dim = -0.5 * (kLog2Pi + 2.0 * std::log(t.sd));
    if (alpha == 1.0) return t;  // normalised as it stands
    // tempered: first coordinate by quadrature on a table wide enough for the flattened tails
    const double half = 6.0 + 14.0 * t.sd * std::sqrt(std::max(1.0, alpha));
    t.table_step = 1e-3;
    t.table_lo = t.centres.front() - half;
    const int n = int(std::lround((t.centres.back() - t.centres.front() + 2 * half) / t.table_step)) + 1;
    std::vector<double> lp(std::size_t(n), 0.0);
    double lmax = -std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; i++) {
        const double x = t.table_lo + i * t.table_step;
        // the one-dimensional mixture: the 2-D density without its y factor
        ToyTarget one = t;
        one.dim = 1;
        lp[std::size_t(i)] = mixture_log_density(nullptr, x, 0.0, one) / alpha;
        lmax = std::max(lmax, lp[std::size_t(i)]);
    }
    // cumulative trapezoid of exp(lp − lmax)
    t.table_cdf.assign(std::size_t(n), 0.0);
    for (int i = 1; i < n; i++)
        t.table_cdf[std::size_t(i)] =
            t.table_cdf[std::size_t(i - 1)] +
            0.5 * t.table_step *
                (std::exp(lp[std::size_t(i - 1)] - lmax) + std::exp(lp[std::size_t(i)] - lmax));
    const double z1 = t.table_cdf.back();
    for (auto& c : t.table_cdf) c /= z1;
    t.log_z = lmax + std::log(z1);
    // each further coordinate: ∫ N(y; 0, sd²)^{1/alpha} dy = (2π sd²)^{−1/(2alpha)} · sqrt(2π sd² alpha)
    const double lv = std::log(kTwoPi * t.sd * t.sd);
    for (int d = 1; d < dim; d++) t.log_z += -lv / (2 * alpha) + 0.5 * (lv + std::log(alpha));
    return t;
}

template <class T>
void toy_target_log_density(T* logp, T* dx, const T* x, const ToyTarget& target, int B) {
    const int m = target.dim;
    const double inv_alpha = 1.0 / target.alpha, inv_var = 1.0 / (target.sd * target.sd);
    for (int b = 0; b < B; b++) {
        double r2 = 0;
        for (int d = 1; d < m; d++)
            r2 += double(x[std::size_t(d) * B + b]) * double(x[std::size_t(d) * B + b]);
        double d1 = 0;
        const double lp = mixture_log_density(dx ? &d1 : nullptr, double(x[b]), r2, target);
        logp[b] = T(lp * inv_alpha - target.log_z);
        if (dx) {
            dx[b] = T(d1 * inv_alpha);
            for (int d = 1; d < m; d++)
                dx[std::size_t(d) * B + b] = T(-double(x[std::size_t(d) * B + b]) * inv_var * inv_alpha);
        }
    }
}

template <class T>
void toy_normal_fill(T* x, RngStream& rng, std::size_t n) {
    for (std::size_t k = 0; k < n; k += 2) {
        if constexpr (std::is_same_v<T, float>) {
            // float math from 24-bit uniforms for the fit's noise (the hot loop)
            const float u1 = (float(rng.next_u32() >> 8) + 0.5f) * 0x1p-24f;
            const float u2 = float(rng.next_u32() >> 8) * 0x1p-24f;
            const float rad = std::sqrt(-2.0f * std::log(u1));
            const float ang = 6.28318530718f * u2;
            x[k] = rad * std::cos(ang);
            if (k + 1 < n) x[k + 1] = rad * std::sin(ang);
        } else {
            const double rad = std::sqrt(-2.0 * std::log(uniform_open(rng)));
            const double ang = kTwoPi * uniform_open(rng);
            x[k] = T(rad * std::cos(ang));
            if (k + 1 < n) x[k + 1] = T(rad * std::sin(ang));
        }
    }
}

template <class T>
void toy_target_sample(T* x, RngStream& rng, const ToyTarget& target, int B) {
    const int m = target.dim;
    const int K = int(target.weights.size());
    // standard normals everywhere first, then each coordinate is shaped in place
    toy_normal_fill(x, rng, std::size_t(m) * B);
    const double sd_rest = target.sd * std::sqrt(target.alpha);
    for (int b = 0; b < B; b++) {
        const double u = double(rng.next_u32() >> 8) * 0x1p-24 + 0x1p-25;
        if (target.table_cdf.empty()) {
            // untempered: pick a component, then its Gaussian
            int k = 0;
            double acc = target.weights[0];
            while (k + 1 < K && u >= acc) acc += target.weights[std::size_t(++k)];
            x[b] = T(target.centres[std::size_t(k)] + target.sd * double(x[b]));
        } else {
            // inverse CDF, linear within the table cell
            const auto& c = target.table_cdf;
            const auto it = std::upper_bound(c.begin(), c.end(), u);
            const std::size_t i =
                std::size_t(std::clamp<std::ptrdiff_t>(it - c.begin(), 1, std::ptrdiff_t(c.size()) - 1));
            const double f = (u - c[i - 1]) / std::max(c[i] - c[i - 1], 1e-300);
            x[b] = T(target.table_lo + (double(i - 1) + f) * target.table_step);
        }
        for (int d = 1; d < m; d++)
            x[std::size_t(d) * B + b] = T(sd_rest * double(x[std::size_t(d) * B + b]));
    }
}

ToyLayout toy_layout(const ToyConfig& cfg) {
    ToyLayout l;
    l.m = cfg.dim;
    l.N = cfg.policy == ToyPolicy::Flow ? cfg.flows : 0;
    return l;
}

void toy_params_init(float* params, const ToyConfig& cfg) {
    toy_config_check(cfg);
    const ToyLayout l = toy_layout(cfg);
    const int m = l.m;
    // free: the parameter is log sigma; bounded: o with rmin + (rmax − rmin)(tanh o + 1)/2 = log sigma0
    const double lo = double(cfg.log_std_min), hi = double(cfg.log_std_max),
                 r0 = std::log(double(cfg.sigma0));
    const double s0 = cfg.log_std == ToyLogStd::Free ? r0 : std::atanh(2.0 * (r0 - lo) / (hi - lo) - 1.0);
    for (int d = 0; d < m; d++) {
        params[d] = d == 0 ? cfg.mu0 : 0.0f;
        params[m + d] = float(s0);
    }
    RngStream rng(cfg.seed, 1);
    for (int t = 0; t < l.N; t++) {
        float* p = params + l.base_count() + std::size_t(t) * (m + 2);
        float z[2];
        toy_normal_fill(z, rng, std::size_t(m));
        for (int d = 0; d < m; d++) p[d] = cfg.z0_init_sd * z[d];
        // x = y = 0: alpha = 1, beta = 0, the identity
        p[m] = 0.0f;
        p[m + 1] = 0.0f;
    }
}

ToyLossWeights toy_loss_weights(const ToyConfig& cfg, int step) {
    ToyLossWeights w;
    switch (cfg.objective) {
        case ToyObjective::ReverseKl:
            w.reverse = 1;
            break;
        case ToyObjective::ForwardKl:
            w.forward = 1;
            break;
        case ToyObjective::ForwardKlTarget:
            w.forward_target = 1;
            break;
        case ToyObjective::Js:
            w.js = 1;
            break;
        case ToyObjective::Switch: {
            const double s = cfg.steps > 0 ? double(step) / double(cfg.steps) : 0.0;
            const double fwd = cfg.switch_order == ToySwitchOrder::ReverseToForward ? s : 1.0 - s;
            w.reverse = 1.0 - fwd;
            if (cfg.switch_forward == ToyForwardEstimator::TargetSamples)
                w.forward_target = fwd;
            else
                w.forward = fwd;
            break;
        }
    }
    return w;
}

template <class T>
ToyWorkspace<T>::ToyWorkspace(const ToyLayout& layout, int batch) : m(layout.m), N(layout.N), B(batch) {
    const std::size_t S = std::size_t(m) * B;
    for (auto* v : {&mean, &o, &rho, &logp_gauss, &dlogp_target, &dx, &dlogp_gauss, &du, &dmean, &dout, &w,
                    &du_scratch, &eps_t})
        v->assign(S, T(0));
    zs.assign(std::size_t(N + 1) * S, T(0));
    xt.assign(std::size_t(N + 1) * S, T(0));
    for (auto* v : {&logdet, &logq, &logp, &dlogdet}) v->assign(std::size_t(B), T(0));
    g.assign(std::size_t(m + 2) * B, T(0));
    dparams_scratch.assign(std::max<std::size_t>(1, layout.flow_count()), T(0));
}

template <class T>
void toy_flows_inverse(T* zs, const T* params, int N, int B, int m) {
    const std::size_t S = std::size_t(m) * B;
    for (int t = N - 1; t >= 0; t--) {
        const T* p = params + std::size_t(t) * (m + 2);
        const double alpha = std::exp(double(p[m]));
        const double beta = -alpha + std::exp(double(p[m + 1]));
        const T* f = zs + std::size_t(t + 1) * S;
        T* z = zs + std::size_t(t) * S;
        for (int b = 0; b < B; b++) {
            double c2 = 0;
            for (int d = 0; d < m; d++) {
                const double wd = double(f[std::size_t(d) * B + b]) - double(p[d]);
                c2 += wd * wd;
            }
            const double c = std::sqrt(c2);
            // r ≥ 0 solves r² + (alpha + beta − c) r − alpha c = 0; the form without cancellation
            const double q = alpha + beta - c;
            const double disc = std::sqrt(q * q + 4.0 * alpha * c);
            const double r = q > 0 ? 2.0 * alpha * c / (q + disc) : 0.5 * (disc - q);
            const double scale = c > 0 ? r / c : 0.0;
            for (int d = 0; d < m; d++) {
                const std::size_t i = std::size_t(d) * B + b;
                z[i] = T(double(p[d]) + (double(f[i]) - double(p[d])) * scale);
            }
        }
    }
}

template <class T>
double toy_loss_backward(T* grad, ToyWorkspace<T>& ws, const T* params, const T* eps, const T* xt,
                         const ToyTarget& target, const ToyConfig& cfg, const ToyLossWeights& w) {
    const int m = ws.m, N = ws.N, B = ws.B;
    const std::size_t S = std::size_t(m) * B;
    const T* flow_params = params + 2 * m;
    const double inv_b = 1.0 / B;
    double loss = 0;

    if (w.reverse != 0 || w.forward != 0 || w.js != 0) {
        // policy samples x and their log q through the training kernels
        path_forward(ws, params, eps, cfg);
        const T* x = ws.zs.data() + std::size_t(N) * S;
        toy_target_log_density(ws.logp.data(), ws.dlogp_target.data(), x, target, B);
        // log r = log p − log q; forward KL and JS may use a self-normalised log Z (reverse KL needs none)
        double log_z = 0;
        if (cfg.self_normalize && (w.forward != 0 || w.js != 0)) {
            double mx = -std::numeric_limits<double>::infinity();
            for (int b = 0; b < B; b++) mx = std::max(mx, double(ws.logp[b]) - double(ws.logq[b]));
            double s = 0;
            for (int b = 0; b < B; b++) s += std::exp(double(ws.logp[b]) - double(ws.logq[b]) - mx);
            log_z = mx + std::log(s * inv_b);
        }
        // per sample: c = dLoss/d(log r) split into the reverse part and the (normalised) f-part
        double csum = 0;
        for (int b = 0; b < B; b++) {
            const double lr_raw = double(ws.logp[b]) - double(ws.logq[b]);
            const double lr = lr_raw - log_z;
            const double clamp = cfg.log_ratio_clamp;
            const bool clamped = lr > clamp;
            const double lc = clamped ? clamp : lr;
            const bool need_f = w.forward != 0 || w.js != 0;
            const double r = need_f ? std::exp(lc) : 0.0;
            const double sp = need_f ? softplus(lc) : 0.0;
            const double f_fwd = r * lc, df_fwd = clamped ? 0.0 : r * (1.0 + lc);
            const double log_2r_1r = kLog2 + lc - sp;  // log(2r / (1 + r))
            const double f_js = 0.5 * (r * log_2r_1r + kLog2 - sp),
                         df_js = clamped ? 0.0 : 0.5 * r * log_2r_1r;
            loss += inv_b * (-w.reverse * lr_raw + w.forward * f_fwd + w.js * f_js);
            const double cf = inv_b * (w.forward * df_fwd + w.js * df_js);
            ws.logdet[b] = T(cf);  // parked here until the softmax correction below
            csum += cf;
        }
        // with log r = log r~ − logmeanexp(log r~), d/d log r~_j gains −softmax_j · Σ_i c_i
        for (int b = 0; b < B; b++) {
            double c = double(ws.logdet[b]) - inv_b * w.reverse;
            if (cfg.self_normalize && (w.forward != 0 || w.js != 0))
                c -= csum * std::exp(double(ws.logp[b]) - double(ws.logq[b]) - log_z) * inv_b;
            // log r = log p(x) − Σ logp_gauss + logdet
            ws.dlogdet[b] = T(c);
            for (int d = 0; d < m; d++) {
                const std::size_t i = std::size_t(d) * B + b;
                ws.dx[i] = T(c * double(ws.dlogp_target[i]));
                ws.dlogp_gauss[i] = T(-c);
            }
        }
        path_backward(grad, ws, params, eps);
    }

    if (w.forward_target != 0) {
        // the base point and noise of each target sample: invert the flows, then undo mean and sigma
        std::copy(xt, xt + S, ws.xt.begin() + std::ptrdiff_t(std::size_t(N) * S));
        toy_flows_inverse(ws.xt.data(), flow_params, N, B, m);
        base_noise(ws.eps_t.data(), ws.xt.data(), params, m, B, cfg);
        // the training forward from that noise reproduces xt and gives log q(xt)
        path_forward(ws, params, ws.eps_t.data(), cfg);
        for (int b = 0; b < B; b++) loss -= w.forward_target * inv_b * double(ws.logq[b]);
        // ∇ₓ log q = J⁻ᵀ ∇ᵤ(log N(u) − logdet): ∇ᵤ(−logdet) from the flow backward with dlogdet = −1
        std::fill(ws.du_scratch.begin(), ws.du_scratch.end(), T(0));
        std::fill(ws.dlogdet.begin(), ws.dlogdet.end(), T(-1));
        Kern<T>::flows_bwd(ws.du_scratch.data(), ws.dparams_scratch.data(), ws.g.data(), nullptr,
                           ws.dlogdet.data(), ws.zs.data(), flow_params, N, B, m);
        T rho[2];
        base_rho(rho, params, m, cfg);
        for (int d = 0; d < m; d++) {
            const double inv_sigma = std::exp(-double(rho[d]));
            for (int b = 0; b < B; b++) {
                const std::size_t i = std::size_t(d) * B + b;
                ws.w[i] = T(-double(ws.eps_t[i]) * inv_sigma + double(ws.du_scratch[i]));
            }
        }
        flows_jacobian_inverse_t(ws.w.data(), ws.zs.data(), flow_params, N, B, m);
        // d/dθ log q(x) at fixed x = ∂G/∂θ − (∇ₓ log q)ᵀ ∂x/∂θ along the path: upstream +w on the sample
        const double c = w.forward_target * inv_b;
        for (int b = 0; b < B; b++) ws.dlogdet[b] = T(c);
        for (std::size_t i = 0; i < S; i++) {
            ws.dx[i] = T(c * double(ws.w[i]));
            ws.dlogp_gauss[i] = T(-c);
        }
        path_backward(grad, ws, params, ws.eps_t.data());
    }
    return loss;
}

template <class T>
void toy_policy_sample(T* x, T* logq, ToyWorkspace<T>& ws, const T* params, const T* eps,
                       const ToyConfig& cfg) {
    const std::size_t S = std::size_t(ws.m) * ws.B;
    path_forward(ws, params, eps, cfg);
    std::copy(ws.zs.begin() + std::ptrdiff_t(std::size_t(ws.N) * S),
              ws.zs.begin() + std::ptrdiff_t(std::size_t(ws.N + 1) * S), x);
    if (logq) std::copy(ws.logq.begin(), ws.logq.end(), logq);
}

template <class T>
double toy_policy_log_density(T* logq, ToyWorkspace<T>& ws, const T* params, const T* x,
                              const ToyConfig& cfg) {
    const int m = ws.m, N = ws.N, B = ws.B;
    const std::size_t S = std::size_t(m) * B;
    std::copy(x, x + S, ws.xt.begin() + std::ptrdiff_t(std::size_t(N) * S));
    toy_flows_inverse(ws.xt.data(), params + 2 * m, N, B, m);
    base_noise(ws.eps_t.data(), ws.xt.data(), params, m, B, cfg);
    path_forward(ws, params, ws.eps_t.data(), cfg);
    std::copy(ws.logq.begin(), ws.logq.end(), logq);
    double err = 0;
    const T* xr = ws.zs.data() + std::size_t(N) * S;
    for (std::size_t i = 0; i < S; i++) err = std::max(err, std::fabs(double(xr[i]) - double(x[i])));
    return err;
}

ToyFit toy_fit(const ToyConfig& cfg, const ToyTarget& target) {
    toy_config_check(cfg);
    const ToyLayout l = toy_layout(cfg);
    const std::size_t S = std::size_t(l.m) * cfg.batch;
    ToyFit fit;
    fit.params.assign(l.total(), 0.0f);
    toy_params_init(fit.params.data(), cfg);
    std::vector<float> grad(l.total()), adam_m(l.total(), 0.0f), adam_v(l.total(), 0.0f);
    std::vector<float> eps(S), xt(S);
    ToyWorkspace<float> ws(l, cfg.batch);
    RngStream noise(cfg.seed, 3), samples(cfg.seed, 4);
    const kernels::AdamConfig base_opt{cfg.lr, 0.9f, 0.999f, 1e-8f};
    const kernels::AdamConfig flow_opt{cfg.flow_lr, 0.9f, 0.999f, 1e-8f};
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    for (int step = 0; step < cfg.steps; step++) {
        const ToyLossWeights w = toy_loss_weights(cfg, step);
        toy_normal_fill(eps.data(), noise, S);
        if (w.forward_target != 0) toy_target_sample(xt.data(), samples, target, cfg.batch);
        kernels::vec_zero(grad.data(), grad.size());
        fit.final_loss =
            toy_loss_backward(grad.data(), ws, fit.params.data(), eps.data(), xt.data(), target, cfg, w);
        kernels::grad_clip_global_norm(grad.data(), grad.size(), cfg.clip);
        // one optimiser for the base, one for the flows (§8.3), stepping together
        kernels::adam_step(fit.params.data(), adam_m.data(), adam_v.data(), grad.data(), l.base_count(),
                           base_opt, step + 1);
        if (l.N > 0)
            kernels::adam_step(fit.params.data() + l.base_count(), adam_m.data() + l.base_count(),
                               adam_v.data() + l.base_count(), grad.data() + l.base_count(), l.flow_count(),
                               flow_opt, step + 1);
    }
    fit.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    fit.cpu_seconds = double(std::clock() - c0) / CLOCKS_PER_SEC;
    return fit;
}

ToyEval toy_evaluate(const ToyConfig& cfg, const ToyTarget& target, const float* params, double L) {
    const ToyLayout l = toy_layout(cfg);
    const int m = l.m;
    if (L <= 0) L = std::max(8.0, 2.0 + 6.0 * std::sqrt(cfg.alpha));
    const std::vector<double> p(params, params + l.total());
    const int K = int(target.centres.size());
    ToyEval ev;
    ev.mode_mass_quadrature.assign(std::size_t(K), 0.0);

    // quadrature over the box, in chunks of B points
    const double h = m == 1 ? 1e-3 : 0.02;
    const int n = int(std::lround(2 * L / h)) + 1;
    const int B = 4096;
    ToyWorkspace<double> ws(l, B);
    std::vector<double> x(std::size_t(m) * B), lq(B), lp(B);
    const long long total = m == 1 ? n : static_cast<long long>(n) * n;
    double mass = 0, rkl = 0, fkl = 0, js = 0, inv_err = 0;
    for (long long start = 0; start < total; start += B) {
        const int cnt = int(std::min<long long>(B, total - start));
        // pad the chunk with the last point; padded rows get zero weight
        for (int b = 0; b < B; b++) {
            const long long k = start + std::min(b, cnt - 1);
            if (m == 1) {
                x[std::size_t(b)] = -L + double(k) * h;
            } else {
                x[std::size_t(b)] = -L + double(k % n) * h;
                x[std::size_t(B + b)] = -L + double(k / n) * h;
            }
        }
        inv_err = std::max(inv_err, toy_policy_log_density(lq.data(), ws, p.data(), x.data(), cfg));
        toy_target_log_density(lp.data(), static_cast<double*>(nullptr), x.data(), target, B);
        for (int b = 0; b < cnt; b++) {
            const double q = std::exp(lq[std::size_t(b)]), pt = std::exp(lp[std::size_t(b)]);
            const double a = lq[std::size_t(b)], c = lp[std::size_t(b)];
            const double lm = std::max(a, c) + std::log1p(std::exp(-std::fabs(a - c))) - kLog2;
            // h^m cell weight (the boxes' edges carry negligible mass)
            const double wgt = m == 1 ? h : h * h;
            mass += wgt * q;
            rkl += wgt * (q > 0 ? q * (a - c) : 0.0);
            fkl += wgt * (pt > 0 ? pt * (c - a) : 0.0);
            js += wgt * 0.5 * ((pt > 0 ? pt * (c - lm) : 0.0) + (q > 0 ? q * (a - lm) : 0.0));
            for (int k = 0; k < K; k++) {
                double d2 = 0;
                for (int d = 0; d < m; d++) {
                    const double dv =
                        x[std::size_t(d) * B + b] - (d == 0 ? target.centres[std::size_t(k)] : 0.0);
                    d2 += dv * dv;
                }
                if (d2 <= kModeRadius * kModeRadius) ev.mode_mass_quadrature[std::size_t(k)] += wgt * q;
            }
        }
    }
    ev.quad_mass = mass;
    ev.rkl = rkl;
    ev.fkl = fkl;
    ev.js = js;
    ev.inverse_error = inv_err;
    char buf[96];
    std::snprintf(buf, sizeof buf, "quadrature %d-D on [-%g, %g]^%d, step %g", m, L, L, m, h);
    ev.divergence_method = buf;

    // 1e5 policy samples: moments, and the masses in 2-D
    const int ns = 100000, Bs = 5000;
    ToyWorkspace<double> wss(l, Bs);
    std::vector<double> eps(std::size_t(m) * Bs), xs(std::size_t(m) * Bs);
    RngStream rng(cfg.seed, 2);
    std::vector<double> cnt(std::size_t(K), 0.0), s1(std::size_t(m), 0.0), s2(std::size_t(m), 0.0);
    for (int start = 0; start < ns; start += Bs) {
        toy_normal_fill(eps.data(), rng, eps.size());
        toy_policy_sample(xs.data(), static_cast<double*>(nullptr), wss, p.data(), eps.data(), cfg);
        for (int b = 0; b < Bs; b++) {
            for (int d = 0; d < m; d++) {
                const double v = xs[std::size_t(d) * Bs + b];
                s1[std::size_t(d)] += v;
                s2[std::size_t(d)] += v * v;
            }
            for (int k = 0; k < K; k++) {
                double d2 = 0;
                for (int d = 0; d < m; d++) {
                    const double dv =
                        xs[std::size_t(d) * Bs + b] - (d == 0 ? target.centres[std::size_t(k)] : 0.0);
                    d2 += dv * dv;
                }
                if (d2 <= kModeRadius * kModeRadius) cnt[std::size_t(k)] += 1;
            }
        }
    }
    for (int d = 0; d < m; d++) {
        const double mu = s1[std::size_t(d)] / ns;
        ev.sample_mean.push_back(mu);
        ev.sample_sd.push_back(std::sqrt(std::max(0.0, s2[std::size_t(d)] / ns - mu * mu)));
    }
    if (m == 1) {
        ev.mode_mass = ev.mode_mass_quadrature;
        ev.mode_mass_method = "quadrature";
    } else {
        for (int k = 0; k < K; k++) ev.mode_mass.push_back(cnt[std::size_t(k)] / ns);
        ev.mode_mass_method = "samples (1e5)";
    }
    double rho[2];
    base_rho(rho, p.data(), m, cfg);
    for (int d = 0; d < m; d++) {
        ev.base_mean.push_back(p[std::size_t(d)]);
        ev.base_sigma.push_back(std::exp(rho[d]));
    }
    return ev;
}

#define HSAC_TOY_INSTANTIATE(T)                                                                            \
    template void toy_target_log_density<T>(T*, T*, const T*, const ToyTarget&, int);                      \
    template void toy_target_sample<T>(T*, RngStream&, const ToyTarget&, int);                             \
    template void toy_normal_fill<T>(T*, RngStream&, std::size_t);                                         \
    template struct ToyWorkspace<T>;                                                                       \
    template double toy_loss_backward<T>(T*, ToyWorkspace<T>&, const T*, const T*, const T*,               \
                                         const ToyTarget&, const ToyConfig&, const ToyLossWeights&);       \
    template void toy_policy_sample<T>(T*, T*, ToyWorkspace<T>&, const T*, const T*, const ToyConfig&);    \
    template double toy_policy_log_density<T>(T*, ToyWorkspace<T>&, const T*, const T*, const ToyConfig&); \
    template void toy_flows_inverse<T>(T*, const T*, int, int, int);

HSAC_TOY_INSTANTIATE(float)
HSAC_TOY_INSTANTIATE(double)

}  // namespace hsac::research
