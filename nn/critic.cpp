#include "nn/critic.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "kernels/dense.h"
#include "nn/kern.h"

namespace hsac::nn {

namespace {

template <class T>
void zero(T* x, std::size_t n) {
    for (std::size_t k = 0; k < n; k++) x[k] = T(0);
}

// does pass k of a multi-pass critic put head h's sample in its slot? (every head, single-pass)
inline bool pass_uses(const ActionHead& h, int k, bool multipass) {
    return !multipass || h.action < 0 || h.action == k;
}

// cache.act[0] of net for the B·K rows in c.in (assembled by critic_forward_actions)
template <class T>
void forward_shared_layer0(CriticCache<T>& c, const T* obs, const T* params, const Critic& cr, const Mlp& net,
                           MlpCache<T>& mc, int B, const T* packed) {
    const int O = cr.spec.obs, A = cr.lay.critic_cont, H = net.dims[1], I = cr.in;
    const T* w = params + net.w[0];
    if (packed) {
        kern::dense_forward_packed_prefix(c.base, obs, packed, I, B, O, H);
    } else {
        kern::dense_forward(c.base, obs, w, static_cast<const T*>(nullptr), B, O, H, kernels::Act::Identity,
                            I);
    }
    for (int j = 0; j < A; j++)
        for (int h = 0; h < H; h++) c.wt[std::size_t(j) * H + h] = w[std::size_t(h) * I + O + j];
    const kernels::Act act = net.layers() == 1 ? net.spec.out_act : net.spec.act;
    kern::dense_forward_continue(mc.act[0], c.base, cr.passes, c.in + O, I, c.wt, params + net.b[0],
                                 B * cr.passes, A, H, act);
}

}  // namespace

bool critic_shares_observation(const Critic& cr, int B, bool packed) {
    // only where the kernels make every output one FMA chain in column order: then the split is the
    // same bits as the whole rows, whichever path the whole rows would have taken
    const Mlp& net = cr.q[0];
    const int O = cr.spec.obs, H = net.dims[1], P = cr.passes;
    if (!cr.spec.multipass || P < 2 || net.spec.layer_norm) return false;
    // prepacked: the observation part is the pack's first O columns (any B); else a per-call pack
    if (packed) return kernels::dense_forward_packed_is_one_chain(cr.in, H);
    return kernels::dense_forward_is_one_chain(B * P, cr.in, H) &&
           kernels::dense_forward_is_one_chain(B, O, H);
}

Critic critic_layout(ParamLayout& layout, const CriticSpec& spec, const ActionSpace& space) {
    if (spec.obs < 1)
        throw std::invalid_argument("critic: observation size must be ≥ 1, got " + std::to_string(spec.obs));
    Critic cr;
    cr.spec = spec;
    cr.lay = action_layout(space);
    const ActionLayout& L = cr.lay;
    if (L.has_conditioned && !spec.multipass)
        throw std::invalid_argument(
            "critic: a continuous component conditioned on the discrete action needs a multi-pass critic "
            "(one pass per discrete action, algorithm.md §3.4)");
    if (spec.multipass && L.D != 1)
        throw std::invalid_argument(
            "critic: multi-pass needs exactly one discrete component, the space has " + std::to_string(L.D));
    if (spec.multipass && !L.depends_on_discrete)
        throw std::invalid_argument(
            "critic: multi-pass needs continuous components that depend on the discrete action (per-action "
            "or "
            "conditioned); with independent ones every pass would be the same");
    if (L.D == 0) {
        cr.n_out = 1;
    } else if (L.D == 1 || spec.heads == CriticHeads::Factored) {
        cr.n_out = L.n_logits;
    } else {
        long long prod = 1;
        for (int k : L.K) prod *= k;
        if (prod > 65536)
            throw std::invalid_argument("critic: joint heads would need " + std::to_string(prod) +
                                        " outputs; use factored heads");
        cr.n_out = static_cast<int>(prod);
    }
    if (spec.ensemble < 1 || spec.ensemble > kMaxCritics)
        throw std::invalid_argument("critic: the ensemble needs 1 to " + std::to_string(kMaxCritics) +
                                    " critics, got " + std::to_string(spec.ensemble));
    cr.passes = spec.multipass ? L.Kc : 1;
    cr.sel = spec.multipass ? L.Kc : cr.n_out;
    cr.in = spec.obs + L.critic_cont;
    MlpSpec ms;
    ms.in = cr.in;
    ms.hidden = spec.hidden;
    ms.out = cr.n_out;
    ms.act = spec.act;
    ms.out_act = kernels::Act::Identity;
    ms.init = spec.init;
    ms.out_gain = 1.0f;
    ms.layer_norm = spec.layer_norm;
    cr.begin = layout.size;
    for (int i = 0; i < spec.ensemble; i++) cr.q.push_back(mlp_layout(layout, ms));
    cr.end = layout.size;
    return cr;
}

template <class T>
void critic_init(T* params, const Critic& cr, std::uint64_t seed) {
    // the twins' streams for members 0 and 1; the others from a mix of (seed, member), which no
    // member of a neighbouring seed shares
    for (std::size_t i = 0; i < cr.q.size(); i++)
        mlp_init(params, cr.q[i],
                 i < 2 ? seed * 2 + 1 + i : (seed ^ 0xC2B2AE3D27D4EB4Full) * 0x9E3779B97F4A7C15ull + i);
}

int critic_joint_index(const Critic& cr, const std::int32_t* a) {
    int j = 0;
    for (int i = 0; i < cr.lay.D; i++) j = j * cr.lay.K[std::size_t(i)] + a[i];
    return j;
}

template <class T>
CriticCache<T> critic_cache_create(const Critic& cr, int max_batch) {
    CriticCache<T> c;
    c.max_batch = max_batch;
    const int rows = max_batch * cr.passes;
    const std::size_t n = cr.q.size();
    for (const Mlp& net : cr.q) c.mlp.push_back(mlp_cache_create<T>(net, rows));
    c.q.assign(n, nullptr);
    c.qsel.assign(n, nullptr);
    c.fresh.assign(n, 0);
    auto carve = [&](Workspace<T>& ws) {
        c.in = workspace_alloc(ws, std::size_t(rows) * cr.in);
        c.din = workspace_alloc(ws, std::size_t(rows) * cr.in);
        c.dq = workspace_alloc(ws, std::size_t(rows) * cr.n_out);
        for (std::size_t i = 0; i < n; i++) c.qsel[i] = workspace_alloc(ws, std::size_t(max_batch) * cr.sel);
        const int H = cr.q[0].dims[1];
        c.base = workspace_alloc(ws, std::size_t(max_batch) * H);
        c.wt = workspace_alloc(ws, std::size_t(std::max(cr.lay.critic_cont, 1)) * H);
    };
    Workspace<T> counter;
    carve(counter);
    workspace_reserve(c.mem, counter.top);
    carve(c.mem);
    return c;
}

template <class T>
void critic_forward(CriticCache<T>& c, const T* obs, const T* ac, const std::int32_t* pass, const T* params,
                    const Critic& cr, int B, const T* packed) {
    const ActionLayout& L = cr.lay;
    const int O = cr.spec.obs, A = L.critic_cont;
    for (int r = 0; r < B; r++) {
        T* row = c.in + std::size_t(r) * cr.in;
        for (int j = 0; j < O; j++) row[j] = obs[std::size_t(r) * O + j];
        for (int j = 0; j < A; j++) row[O + j] = ac[std::size_t(r) * A + j];
        // a multi-pass row sees only the taken action's parameter vector
        if (cr.spec.multipass && pass)
            for (const ActionHead& h : L.heads)
                if (h.copy < 0 && h.action >= 0 && h.action != pass[r])
                    for (int d = 0; d < h.dims; d++) row[O + h.slot + d] = T(0);
    }
    for (std::size_t i = 0; i < cr.q.size(); i++)
        c.q[i] = mlp_forward(c.mlp[i], c.in, params, cr.q[i], B,
                             packed ? packed + i * mlp_packed_size(cr.q[0]) : nullptr);
    std::fill(c.fresh.begin(), c.fresh.end(), std::uint8_t(1));
    c.rows = B;
    c.B = B;
    c.actions = false;
    c.pass = pass;
}

std::size_t critic_packed_size(const Critic& cr) {
    return cr.q.size() * mlp_packed_size(cr.q[0]);
}

template <class T>
void critic_pack(T* packed, const T* params, const Critic& cr) {
    for (std::size_t i = 0; i < cr.q.size(); i++)
        mlp_pack(packed + i * mlp_packed_size(cr.q[0]), params, cr.q[i]);
}

template <class T>
void critic_backward(T* grads, T* dac, CriticCache<T>& c, std::span<const T* const> dq, const T* params,
                     const Critic& cr) {
    if (dq.size() != cr.q.size())
        throw std::invalid_argument("critic_backward: " + std::to_string(dq.size()) + " upstreams for " +
                                    std::to_string(cr.q.size()) + " critics");
    const ActionLayout& L = cr.lay;
    const int B = c.rows, O = cr.spec.obs, A = L.critic_cont;
    const bool want_dx = dac && A > 0;
    if (want_dx) zero(c.din, std::size_t(B) * cr.in);
    for (std::size_t i = 0; i < cr.q.size(); i++)
        if (dq[i])
            mlp_backward(want_dx ? c.din : nullptr, grads, c.mlp[i], dq[i], c.in, params, cr.q[i], B, O);
    if (!want_dx) return;
    // each slot once (a Conditioned component's copies share one); a multi-pass row's zeroed slots
    // were constants, not the stored action, and receive nothing
    for (int r = 0; r < B; r++) {
        const T* drow = c.din + std::size_t(r) * cr.in;
        for (const ActionHead& h : L.heads) {
            if (h.copy > 0) continue;
            if (cr.spec.multipass && c.pass && h.copy < 0 && h.action >= 0 && h.action != c.pass[r]) continue;
            for (int d = 0; d < h.dims; d++) dac[std::size_t(r) * A + h.slot + d] += drow[O + h.slot + d];
        }
    }
}

template <class T>
void critic_forward_actions(CriticCache<T>& c, const T* obs, const T* sample, const T* params,
                            const Critic& cr, int B, const T* packed, std::span<const int> which) {
    const ActionLayout& L = cr.lay;
    const int O = cr.spec.obs, P = cr.passes;
    const bool mp = cr.spec.multipass;
    for (int r = 0; r < B; r++) {
        for (int k = 0; k < P; k++) {
            T* row = c.in + (std::size_t(r) * P + k) * cr.in;
            for (int j = 0; j < O; j++) row[j] = obs[std::size_t(r) * O + j];
            zero(row + O, std::size_t(L.critic_cont));
            for (const ActionHead& h : L.heads)
                if (pass_uses(h, k, mp))
                    for (int d = 0; d < h.dims; d++)
                        row[O + h.slot + d] = sample[std::size_t(r) * L.C + h.col + d];
        }
    }
    const int rows = B * P;
    // on a bf16 cache too: layer 0 stays fp32 there (nn::bf16_forward_pays), and the layers after it
    // follow the cache's routing
    const bool share = critic_shares_observation(cr, B, packed != nullptr);
    std::uint64_t seen = 0;  // kMaxCritics ≤ 64
    for (const int i : which) {
        if (i < 0 || i >= int(cr.q.size()) || (seen >> i & 1u))
            throw std::invalid_argument("critic_forward_actions: member " + std::to_string(i) +
                                        " is out of range or repeated");
        seen |= std::uint64_t(1) << i;
    }
    const int n = which.empty() ? int(cr.q.size()) : int(which.size());
    std::fill(c.fresh.begin(), c.fresh.end(), std::uint8_t(which.empty() ? 1 : 0));
    for (int j = 0; j < n; j++) {
        const std::size_t i = which.empty() ? std::size_t(j) : std::size_t(which[std::size_t(j)]);
        const T* pk = packed ? packed + i * mlp_packed_size(cr.q[0]) : nullptr;
        c.fresh[i] = 1;
        if (share) {
            forward_shared_layer0(c, obs, params, cr, cr.q[i], c.mlp[i], B, pk);
            c.q[i] = mlp_forward_rest(c.mlp[i], params, cr.q[i], rows, pk);
        } else {
            c.q[i] = mlp_forward(c.mlp[i], c.in, params, cr.q[i], rows, pk);
        }
        for (int r = 0; r < B; r++)
            for (int k = 0; k < cr.sel; k++)
                c.qsel[i][std::size_t(r) * cr.sel + k] = mp ? c.q[i][(std::size_t(r) * P + k) * cr.n_out + k]
                                                            : c.q[i][std::size_t(r) * cr.n_out + k];
    }
    c.rows = rows;
    c.B = B;
    c.actions = true;
}

template <class T>
void critic_backward_actions(T* dsample, T* grads, CriticCache<T>& c, std::span<const T* const> dsel,
                             const T* params, const Critic& cr) {
    if (dsel.size() != cr.q.size())
        throw std::invalid_argument("critic_backward_actions: " + std::to_string(dsel.size()) +
                                    " upstreams for " + std::to_string(cr.q.size()) + " critics");
    const ActionLayout& L = cr.lay;
    const int B = c.B, P = cr.passes, rows = c.rows, O = cr.spec.obs;
    const bool mp = cr.spec.multipass;
    const bool want_dx = dsample && L.C > 0;
    if (want_dx) zero(c.din, std::size_t(rows) * cr.in);
    for (std::size_t i = 0; i < cr.q.size(); i++) {
        if (!dsel[i]) continue;
        if (!c.fresh[i])
            throw std::logic_error("critic_backward_actions: member " + std::to_string(i) +
                                   " was not computed by the last forward");
        const T* dq = dsel[i];
        if (mp) {
            // only output k of pass k carries gradient
            zero(c.dq, std::size_t(rows) * cr.n_out);
            for (int r = 0; r < B; r++)
                for (int k = 0; k < P; k++)
                    c.dq[(std::size_t(r) * P + k) * cr.n_out + k] = dsel[i][std::size_t(r) * P + k];
            dq = c.dq;
        }
        mlp_backward(want_dx ? c.din : nullptr, grads, c.mlp[i], dq, c.in, params, cr.q[i], rows, O);
    }
    if (!want_dx) return;
    for (int r = 0; r < B; r++)
        for (int k = 0; k < P; k++) {
            const T* drow = c.din + (std::size_t(r) * P + k) * cr.in;
            for (const ActionHead& h : L.heads)
                if (pass_uses(h, k, mp))
                    for (int d = 0; d < h.dims; d++)
                        dsample[std::size_t(r) * L.C + h.col + d] += drow[O + h.slot + d];
        }
}

template void critic_init<float>(float*, const Critic&, std::uint64_t);
template void critic_init<double>(double*, const Critic&, std::uint64_t);
template CriticCache<float> critic_cache_create<float>(const Critic&, int);
template CriticCache<double> critic_cache_create<double>(const Critic&, int);
template void critic_forward<float>(CriticCache<float>&, const float*, const float*, const std::int32_t*,
                                    const float*, const Critic&, int, const float*);
template void critic_forward<double>(CriticCache<double>&, const double*, const double*, const std::int32_t*,
                                     const double*, const Critic&, int, const double*);
template void critic_pack<float>(float*, const float*, const Critic&);
template void critic_pack<double>(double*, const double*, const Critic&);
template void critic_backward<float>(float*, float*, CriticCache<float>&, std::span<const float* const>,
                                     const float*, const Critic&);
template void critic_backward<double>(double*, double*, CriticCache<double>&, std::span<const double* const>,
                                      const double*, const Critic&);
template void critic_forward_actions<float>(CriticCache<float>&, const float*, const float*, const float*,
                                            const Critic&, int, const float*, std::span<const int>);
template void critic_forward_actions<double>(CriticCache<double>&, const double*, const double*,
                                             const double*, const Critic&, int, const double*,
                                             std::span<const int>);
template void critic_backward_actions<float>(float*, float*, CriticCache<float>&,
                                             std::span<const float* const>, const float*, const Critic&);
template void critic_backward_actions<double>(double*, double*, CriticCache<double>&,
                                              std::span<const double* const>, const double*, const Critic&);

}  // namespace hsac::nn
