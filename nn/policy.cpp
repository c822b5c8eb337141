#include "nn/policy.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "kernels/categorical.h"
#include "kernels/squashed_gaussian.h"
#include "nn/kern.h"

namespace hsac::nn {

Policy policy_layout(ParamLayout& layout, const PolicySpec& spec) {
    if (spec.obs < 1)
        throw std::invalid_argument("policy: observation size must be ≥ 1, got " + std::to_string(spec.obs));
    if (!(spec.log_std_min < spec.log_std_max))
        throw std::invalid_argument("policy: log-std range [" + std::to_string(spec.log_std_min) + ", " +
                                    std::to_string(spec.log_std_max) + "] is empty");
    Policy pol;
    pol.spec = spec;
    pol.lay = action_layout(spec.space);
    if (!spec.passthrough.empty()) {
        const std::size_t want = std::size_t(pol.lay.C) * std::size_t(spec.obs + 1);
        if (spec.passthrough.size() != want)
            throw std::invalid_argument("policy: the passthrough has " +
                                        std::to_string(spec.passthrough.size()) +
                                        " values, C × (obs + 1) = " + std::to_string(want));
        for (float v : spec.passthrough)
            if (!std::isfinite(v)) throw std::invalid_argument("policy: a passthrough value is not finite");
    }
    pol.n_head = pol.lay.n_logits + 2 * pol.lay.C;
    pol.begin = layout.size;
    MlpSpec ms;
    ms.in = spec.obs;
    ms.hidden = spec.hidden;
    ms.out = pol.n_head;
    ms.act = spec.act;
    ms.out_act = kernels::Act::Identity;
    ms.init = spec.init;
    ms.out_gain = spec.head_gain;
    pol.net = mlp_layout(layout, ms);
    for (const ActionHead& h : pol.lay.heads)
        pol.flow_off.push_back(h.flows ? layout_reserve(layout, std::size_t(h.flows) * (h.dims + 2)) : 0);
    pol.end = layout.size;
    return pol;
}

template <class T>
void policy_init(T* params, const Policy& pol, std::uint64_t seed) {
    mlp_init(params, pol.net, seed);
    std::mt19937_64 rng(seed ^ 0xD1B54A32D192ED03ull);
    std::normal_distribution<double> n01(0.0, 1.0);
    for (std::size_t h = 0; h < pol.lay.heads.size(); h++) {
        const ActionHead& hd = pol.lay.heads[h];
        for (int t = 0; t < hd.flows; t++) {
            T* p = params + pol.flow_off[h] + std::size_t(t) * (hd.dims + 2);
            for (int d = 0; d < hd.dims; d++) p[d] = T(double(pol.spec.flow_z0_std) * n01(rng));
            // y = x: beta = 0, the identity
            p[hd.dims] = T(0);
            p[hd.dims + 1] = T(0);
        }
    }
}

template <class T>
PolicyCache<T> policy_cache_create(const Policy& pol, int max_batch) {
    PolicyCache<T> c;
    c.max_batch = max_batch;
    c.mlp = mlp_cache_create<T>(pol.net, max_batch);
    const ActionLayout& L = pol.lay;
    const std::size_t Bm = std::size_t(max_batch);
    const std::size_t H = L.heads.size();
    auto carve = [&](Workspace<T>& ws) {
        c.logits = workspace_alloc(ws, Bm * L.n_logits);
        c.p = workspace_alloc(ws, Bm * L.n_logits);
        c.logp = workspace_alloc(ws, Bm * L.n_logits);
        c.entropy = workspace_alloc(ws, Bm * L.D);
        T** cont[] = {&c.mean,  &c.lsraw,    &c.rho,   &c.u,  &c.lg, &c.z,     &c.b,     &c.ls,
                      &c.a_env, &c.eps_zero, &c.delem, &c.dz, &c.du, &c.dmean, &c.dlsraw};
        for (T** q : cont) *q = workspace_alloc(ws, Bm * L.C);
        c.ell = workspace_alloc(ws, Bm * H);
        c.dell = workspace_alloc(ws, Bm * H);
        c.ellk = workspace_alloc(ws, Bm * L.Kc);
        c.lo = workspace_alloc(ws, std::size_t(L.C));
        c.hi = workspace_alloc(ws, std::size_t(L.C));
        c.zs.assign(H, nullptr);
        c.logdet.assign(H, nullptr);
        for (std::size_t h = 0; h < H; h++) {
            const ActionHead& hd = L.heads[h];
            if (!hd.flows) continue;
            c.zs[h] = workspace_alloc(ws, std::size_t(hd.flows + 1) * hd.dims * Bm);
            c.logdet[h] = workspace_alloc(ws, Bm);
        }
        int maxk = 0;
        for (int k : L.K) maxk = k > maxk ? k : maxk;
        c.dhead = workspace_alloc(ws, Bm * pol.n_head);
        c.dlogits = workspace_alloc(ws, Bm * maxk);
        const std::size_t soa = std::size_t(L.max_head_dims + 2) * Bm;
        c.soa_a = workspace_alloc(ws, soa);
        c.soa_b = workspace_alloc(ws, soa);
        c.soa_c = workspace_alloc(ws, soa);
        int nmax = 0, flow_heads = 0;
        for (const ActionHead& hd : L.heads) {
            nmax = hd.flows > nmax ? hd.flows : nmax;
            flow_heads += hd.flows ? 1 : 0;
        }
        c.group_zs = workspace_alloc(ws, std::size_t(nmax + 1) * L.max_head_dims * flow_heads * Bm);
        c.group_logdet = workspace_alloc(ws, std::size_t(flow_heads) * Bm);
    };
    Workspace<T> counter;
    carve(counter);
    workspace_reserve(c.mem, counter.top);
    carve(c.mem);
    for (std::size_t k = 0; k < Bm * L.C; k++) c.eps_zero[k] = T(0);
    for (int j = 0; j < L.C; j++) {
        c.lo[j] = T(L.lo[std::size_t(j)]);
        c.hi[j] = T(L.hi[std::size_t(j)]);
    }
    c.pick_storage.assign(Bm, 0);
    c.pick = c.pick_storage.data();
    // group the flow heads by shape, once
    std::vector<char> taken(H, 0);
    for (std::size_t h = 0; h < H; h++) {
        if (!L.heads[h].flows || taken[h]) continue;
        c.group_begin.push_back(static_cast<int>(c.group_heads.size()));
        for (std::size_t h2 = h; h2 < H; h2++)
            if (!taken[h2] && L.heads[h2].flows == L.heads[h].flows && L.heads[h2].dims == L.heads[h].dims) {
                taken[h2] = 1;
                c.group_heads.push_back(static_cast<int>(h2));
            }
    }
    c.group_begin.push_back(static_cast<int>(c.group_heads.size()));
    c.group_params.assign(c.group_heads.size(), nullptr);
    return c;
}

namespace {

// dst (B, w) packed = columns [c0, c0 + w) of src (B, ld)
template <class T>
void gather_cols(T* dst, const T* src, int B, int ld, int c0, int w) {
    for (int r = 0; r < B; r++)
        for (int j = 0; j < w; j++) dst[std::size_t(r) * w + j] = src[std::size_t(r) * ld + c0 + j];
}

// columns [c0, c0 + w) of dst (B, ld) += src (B, w) packed
template <class T>
void scatter_add_cols(T* dst, const T* src, int B, int ld, int c0, int w) {
    for (int r = 0; r < B; r++)
        for (int j = 0; j < w; j++) dst[std::size_t(r) * ld + c0 + j] += src[std::size_t(r) * w + j];
}

// row-major (B, ld) columns [c0, c0 + m) to column-major (m, B), and back
template <class T>
void to_soa(T* soa, const T* rows, int B, int ld, int c0, int m) {
    for (int d = 0; d < m; d++)
        for (int r = 0; r < B; r++) soa[std::size_t(d) * B + r] = rows[std::size_t(r) * ld + c0 + d];
}

template <class T>
void from_soa(T* rows, const T* soa, int B, int ld, int c0, int m) {
    for (int d = 0; d < m; d++)
        for (int r = 0; r < B; r++) rows[std::size_t(r) * ld + c0 + d] = soa[std::size_t(d) * B + r];
}

template <class T>
void zero(T* x, std::size_t n) {
    for (std::size_t k = 0; k < n; k++) x[k] = T(0);
}

// does head h enter the log-density of discrete action k?
inline bool head_used_by(const ActionHead& h, int k) {
    return h.action < 0 || h.action == k;
}

}  // namespace

namespace {

// u = W_j · obs_r + b_j of the frozen passthrough's row w = [W_j | b_j] (PolicySpec::passthrough)
template <class T>
double passthrough_pre(const float* w, const T* obs_r, int O) {
    double u = double(w[O]);
    for (int i = 0; i < O; i++) u += double(w[i]) * double(obs_r[i]);
    return u;
}

// mean (B, C) += atanh(clamp(W obs + b)) of the frozen passthrough
template <class T>
void passthrough_add(T* mean, const T* obs, const Policy& pol, int B) {
    const int C = pol.lay.C, O = pol.spec.obs;
    const float* P = pol.spec.passthrough.data();
    for (int r = 0; r < B; r++)
        for (int j = 0; j < C; j++) {
            const double u =
                passthrough_pre(P + std::size_t(j) * std::size_t(O + 1), obs + std::size_t(r) * O, O);
            mean[std::size_t(r) * C + j] +=
                T(std::atanh(std::clamp(u, -kPassthroughClamp, kPassthroughClamp)));
        }
}

// dobs (B, obs) += the passthrough's share of dL/dobs, dmean · W_j / (1 − u²) (0 where u is clamped)
template <class T>
void passthrough_backward(T* dobs, const T* dmean, const T* obs, const Policy& pol, int B) {
    const int C = pol.lay.C, O = pol.spec.obs;
    const float* P = pol.spec.passthrough.data();
    for (int r = 0; r < B; r++)
        for (int j = 0; j < C; j++) {
            const float* w = P + std::size_t(j) * std::size_t(O + 1);
            const double u = passthrough_pre(w, obs + std::size_t(r) * O, O);
            if (std::fabs(u) >= kPassthroughClamp) continue;
            const double g = double(dmean[std::size_t(r) * C + j]) / (1.0 - u * u);
            for (int i = 0; i < O; i++) dobs[std::size_t(r) * O + i] += T(g * double(w[i]));
        }
}

template <class T>
void policy_forward_impl(PolicyCache<T>& c, const T* obs, const T* eps, const T* params, const Policy& pol,
                         int B, bool grouped, const T* packed = nullptr) {
    const ActionLayout& L = pol.lay;
    c.B = B;
    const T* head = mlp_forward(c.mlp, obs, params, pol.net, B, packed);
    // discrete components: packed logits, then log-softmax, probabilities and exact entropy
    for (int i = 0; i < L.D; i++) {
        const std::size_t off = std::size_t(B) * L.logit_off[std::size_t(i)];
        const int K = L.K[std::size_t(i)];
        gather_cols(c.logits + off, head, B, pol.n_head, L.logit_off[std::size_t(i)], K);
        kern::categorical_forward(c.logp + off, c.p + off, c.entropy + std::size_t(i) * B, c.logits + off, B,
                                  K);
    }
    const std::size_t H = L.heads.size();
    if (L.C == 0) {
        zero(c.ellk, std::size_t(B) * L.Kc);
        return;
    }
    // continuous heads: Gaussian sample, flows, squash, bounds (all elementwise stages over B·C at once)
    const int n = B * L.C;
    gather_cols(c.mean, head, B, pol.n_head, L.n_logits, L.C);
    if (!pol.spec.passthrough.empty()) passthrough_add(c.mean, obs, pol, B);
    gather_cols(c.lsraw, head, B, pol.n_head, L.n_logits + L.C, L.C);
    c.eps = eps ? eps : c.eps_zero;
    kern::gaussian_forward(c.u, c.rho, c.lg, c.mean, c.lsraw, c.eps, n, T(pol.spec.log_std_min),
                           T(pol.spec.log_std_max));
    for (int k = 0; k < n; k++) c.z[k] = c.u[k];
    if (grouped) {
        // heads of one shape share the lanes: rows of head g at [g·B, (g + 1)·B) of each state
        for (std::size_t gi = 0; gi + 1 < c.group_begin.size(); gi++) {
            const int g0 = c.group_begin[gi], G = c.group_begin[gi + 1] - g0;
            const ActionHead& shape = L.heads[std::size_t(c.group_heads[std::size_t(g0)])];
            const int m = shape.dims, N = shape.flows, R = G * B;
            const std::size_t S = std::size_t(m) * R;
            for (int g = 0; g < G; g++) {
                const auto h = std::size_t(c.group_heads[std::size_t(g0 + g)]);
                c.group_params[std::size_t(g0 + g)] = params + pol.flow_off[h];
                for (int d = 0; d < m; d++)
                    for (int r = 0; r < B; r++)
                        c.group_zs[std::size_t(d) * R + std::size_t(g) * B + r] =
                            c.u[std::size_t(r) * L.C + L.heads[h].col + d];
            }
            kern::radial_flows_forward_grouped(c.group_zs, c.group_logdet, c.group_params.data() + g0, N, B,
                                               m, G);
            for (int g = 0; g < G; g++) {
                const auto h = std::size_t(c.group_heads[std::size_t(g0 + g)]);
                for (int d = 0; d < m; d++)
                    for (int r = 0; r < B; r++)
                        c.z[std::size_t(r) * L.C + L.heads[h].col + d] =
                            c.group_zs[std::size_t(N) * S + std::size_t(d) * R + std::size_t(g) * B + r];
                for (int r = 0; r < B; r++) c.logdet[h][r] = c.group_logdet[std::size_t(g) * B + r];
            }
        }
    } else {
        for (std::size_t h = 0; h < H; h++) {
            const ActionHead& hd = L.heads[h];
            if (!hd.flows) continue;
            to_soa(c.zs[h], c.u, B, L.C, hd.col, hd.dims);
            kern::radial_flows_forward(c.zs[h], c.logdet[h], params + pol.flow_off[h], hd.flows, B, hd.dims);
            from_soa(c.z, c.zs[h] + std::size_t(hd.flows) * hd.dims * B, B, L.C, hd.col, hd.dims);
        }
    }
    kern::tanh_squash_forward(c.b, c.ls, c.z, n);
    if constexpr (kern::kFast<T>)
        kernels::scale_to_bounds(c.a_env, c.b, c.lo, c.hi, B, L.C);
    else
        kernels::scale_to_bounds_ref(c.a_env, c.b, c.lo, c.hi, B, L.C);
    // per-head log-density: Gaussian and squash terms over the head's dims, minus the flows' log-dets
    for (int r = 0; r < B; r++) {
        for (std::size_t h = 0; h < H; h++) {
            const ActionHead& hd = L.heads[h];
            T s = T(0);
            for (int d = 0; d < hd.dims; d++) {
                const std::size_t k = std::size_t(r) * L.C + hd.col + d;
                s += c.lg[k] + c.ls[k];
            }
            if (hd.flows) s -= c.logdet[h][r];
            c.ell[std::size_t(r) * H + h] = s;
        }
        for (int k = 0; k < L.Kc; k++) {
            T s = T(0);
            for (std::size_t h = 0; h < H; h++)
                if (head_used_by(L.heads[h], k)) s += c.ell[std::size_t(r) * H + h];
            c.ellk[std::size_t(r) * L.Kc + k] = s;
        }
    }
}

}  // namespace

template <class T>
void policy_forward(PolicyCache<T>& c, const T* obs, const T* eps, const T* params, const Policy& pol, int B,
                    const T* packed) {
    policy_forward_impl(c, obs, eps, params, pol, B, false, packed);
}

template <class T>
void policy_backward(T* dobs, T* grads, PolicyCache<T>& c, const PolicyGrad<T>& up, const T* obs,
                     const T* params, const Policy& pol) {
    const ActionLayout& L = pol.lay;
    const int B = c.B;
    zero(c.dhead, std::size_t(B) * pol.n_head);
    for (int i = 0; i < L.D; i++) {
        const std::size_t off = std::size_t(B) * L.logit_off[std::size_t(i)];
        const int K = L.K[std::size_t(i)];
        zero(c.dlogits, std::size_t(B) * K);
        kern::categorical_backward(c.dlogits, up.dp ? up.dp + off : nullptr,
                                   up.dlogp ? up.dlogp + off : nullptr,
                                   up.dentropy ? up.dentropy + std::size_t(i) * B : nullptr, c.p + off,
                                   c.logp + off, c.entropy + std::size_t(i) * B, B, K);
        scatter_add_cols(c.dhead, c.dlogits, B, pol.n_head, L.logit_off[std::size_t(i)], K);
    }
    const std::size_t H = L.heads.size();
    if (L.C > 0) {
        const int n = B * L.C;
        // gradient on each head's log-density, from dell directly and from every action that uses it
        for (int r = 0; r < B; r++)
            for (std::size_t h = 0; h < H; h++) {
                T g = up.dell ? up.dell[std::size_t(r) * H + h] : T(0);
                if (up.dellk)
                    for (int k = 0; k < L.Kc; k++)
                        if (head_used_by(L.heads[h], k)) g += up.dellk[std::size_t(r) * L.Kc + k];
                c.dell[std::size_t(r) * H + h] = g;
                for (int d = 0; d < L.heads[h].dims; d++)
                    c.delem[std::size_t(r) * L.C + L.heads[h].col + d] = g;
            }
        // ell = Σ lg + Σ ls − Σ logdet: every element term sees dell, each log-det −dell
        zero(c.dz, std::size_t(n));
        kern::tanh_squash_backward(c.dz, up.dsample, c.delem, c.b, n);
        for (int k = 0; k < n; k++) c.du[k] = c.dz[k];
        for (std::size_t h = 0; h < H; h++) {
            const ActionHead& hd = L.heads[h];
            if (!hd.flows) continue;
            const std::size_t S = std::size_t(hd.dims) * B;
            T* dzN = c.soa_a;
            T* dlogdet = c.soa_a + S;
            T* du0 = c.soa_b;
            to_soa(dzN, c.dz, B, L.C, hd.col, hd.dims);
            for (int r = 0; r < B; r++) dlogdet[r] = -c.dell[std::size_t(r) * H + h];
            zero(du0, S);
            kern::radial_flows_backward(du0, grads + pol.flow_off[h], c.soa_c, dzN, dlogdet, c.zs[h],
                                        params + pol.flow_off[h], hd.flows, B, hd.dims);
            from_soa(c.du, du0, B, L.C, hd.col, hd.dims);
        }
        zero(c.dmean, std::size_t(n));
        zero(c.dlsraw, std::size_t(n));
        kern::gaussian_backward(c.dmean, c.dlsraw, c.du, c.delem, c.lsraw, c.rho, c.eps, n,
                                T(pol.spec.log_std_min), T(pol.spec.log_std_max));
        scatter_add_cols(c.dhead, c.dmean, B, pol.n_head, L.n_logits, L.C);
        scatter_add_cols(c.dhead, c.dlsraw, B, pol.n_head, L.n_logits + L.C, L.C);
        if (dobs && !pol.spec.passthrough.empty()) passthrough_backward(dobs, c.dmean, obs, pol, B);
    }
    mlp_backward(dobs, grads, c.mlp, c.dhead, obs, params, pol.net, B);
}

void policy_act(std::int32_t* a_d, float* a_env, PolicyCache<float>& c, const float* obs, const float* eps,
                const float* u, const float* params, const Policy& pol, int B, const float* packed) {
    const ActionLayout& L = pol.lay;
    policy_forward_impl(c, obs, eps, params, pol, B, true, packed);
    for (int i = 0; i < L.D; i++) {
        const float* p = c.p + std::size_t(B) * L.logit_off[std::size_t(i)];
        if (u)
            kernels::categorical_sample(c.pick, p, u + std::size_t(i) * B, B, L.K[std::size_t(i)]);
        else
            kernels::categorical_argmax(c.pick, p, B, L.K[std::size_t(i)]);
        for (int r = 0; r < B; r++) a_d[std::size_t(r) * L.D + i] = c.pick[r];
    }
    if (a_env)
        for (int k = 0; k < B * L.C; k++) a_env[k] = c.a_env[k];
}

template void policy_init<float>(float*, const Policy&, std::uint64_t);
template void policy_init<double>(double*, const Policy&, std::uint64_t);
template PolicyCache<float> policy_cache_create<float>(const Policy&, int);
template PolicyCache<double> policy_cache_create<double>(const Policy&, int);
template void policy_forward<float>(PolicyCache<float>&, const float*, const float*, const float*,
                                    const Policy&, int, const float*);
template void policy_forward<double>(PolicyCache<double>&, const double*, const double*, const double*,
                                     const Policy&, int, const double*);
template void policy_backward<float>(float*, float*, PolicyCache<float>&, const PolicyGrad<float>&,
                                     const float*, const float*, const Policy&);
template void policy_backward<double>(double*, double*, PolicyCache<double>&, const PolicyGrad<double>&,
                                      const double*, const double*, const Policy&);

}  // namespace hsac::nn
