#include "nn/mlp.h"

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <Eigen/Dense>

#include "nn/kern.h"
#include "nn/mlp_bf16.h"

namespace hsac::nn {

namespace {

// gain of a hidden layer for its activation (torch.nn.init.calculate_gain)
double hidden_gain(kernels::Act act) {
    switch (act) {
        case kernels::Act::Relu:
            return std::sqrt(2.0);
        case kernels::Act::LeakyRelu:
            return std::sqrt(2.0 / (1.0 + double(kernels::kLeakySlope) * double(kernels::kLeakySlope)));
        case kernels::Act::Tanh:
            return 5.0 / 3.0;
        case kernels::Act::Identity:
            return 1.0;
    }
    return 1.0;
}

// orthogonal (O, I) matrix with orthonormal rows or columns, signs fixed by R's diagonal (Saxe et al.)
Eigen::MatrixXd orthogonal(int O, int I, std::mt19937_64& rng) {
    std::normal_distribution<double> n01(0.0, 1.0);
    const int rows = O > I ? O : I, cols = O > I ? I : O;
    Eigen::MatrixXd a(rows, cols);
    for (int j = 0; j < cols; j++)
        for (int i = 0; i < rows; i++) a(i, j) = n01(rng);
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
    Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(rows, cols);
    const Eigen::MatrixXd r = qr.matrixQR().topRows(cols).triangularView<Eigen::Upper>();
    for (int j = 0; j < cols; j++)
        if (r(j, j) < 0) q.col(j) = -q.col(j);
    if (O >= I) return q;  // (O, I), orthonormal columns
    return q.transpose();  // (O, I), orthonormal rows
}

constexpr double kLayerNormEps = 1e-5;

// y = act(g ⊙ n + β), n = (z − μ)/σ per row, from z in y (B, O) in place; keeps n and 1/σ
template <class T>
void layer_norm_forward(T* y, T* norm, T* rstd, const T* g, const T* beta, int B, int O, kernels::Act act) {
    for (int r = 0; r < B; r++) {
        T* z = y + std::size_t(r) * O;
        T* n = norm + std::size_t(r) * O;
        double mu = 0;
        for (int o = 0; o < O; o++) mu += double(z[o]);
        mu /= O;
        double var = 0;
        for (int o = 0; o < O; o++) var += (double(z[o]) - mu) * (double(z[o]) - mu);
        const double rs = 1.0 / std::sqrt(var / O + kLayerNormEps);
        rstd[r] = T(rs);
        for (int o = 0; o < O; o++) {
            n[o] = T((double(z[o]) - mu) * rs);
            z[o] = kernels::act_apply<T>(g[o] * n[o] + beta[o], act);
        }
    }
}

// dz (B, O) = dL/dz from dy and the forward's y, n, 1/σ; adds dL/dg and dL/dβ (null: skipped).
// dz may alias dy (each row is read before it is written).
template <class T>
void layer_norm_backward(T* dz, T* dg, T* dbeta, const T* dy, const T* y, const T* norm, const T* rstd,
                         const T* g, int B, int O, kernels::Act act) {
    for (int r = 0; r < B; r++) {
        const std::size_t row = std::size_t(r) * O;
        const T* n = norm + row;
        double s1 = 0, s2 = 0;  // mean of dn and of dn ⊙ n
        for (int o = 0; o < O; o++) {
            const double dp = double(dy[row + std::size_t(o)]) *
                              double(kernels::act_grad_from_output<T>(y[row + std::size_t(o)], act));
            if (dg) dg[o] += T(dp * double(n[o]));
            if (dbeta) dbeta[o] += T(dp);
            const double dn = dp * double(g[o]);
            s1 += dn;
            s2 += dn * double(n[o]);
            dz[row + std::size_t(o)] = T(dn);  // dn for now
        }
        s1 /= O;
        s2 /= O;
        for (int o = 0; o < O; o++)
            dz[row + std::size_t(o)] =
                T(double(rstd[r]) * (double(dz[row + std::size_t(o)]) - s1 - double(n[o]) * s2));
    }
}

}  // namespace

std::size_t mlp_param_count(const MlpSpec& spec) {
    std::size_t n = 0;
    int prev = spec.in;
    for (int h : spec.hidden) {
        n += std::size_t(prev) * h + h + (spec.layer_norm ? 2 * std::size_t(h) : 0);
        prev = h;
    }
    return n + std::size_t(prev) * spec.out + spec.out;
}

Mlp mlp_layout(ParamLayout& layout, const MlpSpec& spec) {
    if (spec.in < 1)
        throw std::invalid_argument("mlp: input width must be ≥ 1, got " + std::to_string(spec.in));
    if (spec.out < 1)
        throw std::invalid_argument("mlp: output width must be ≥ 1, got " + std::to_string(spec.out));
    for (int h : spec.hidden)
        if (h < 1) throw std::invalid_argument("mlp: hidden widths must be ≥ 1, got " + std::to_string(h));
    Mlp net;
    net.spec = spec;
    net.dims.push_back(spec.in);
    for (int h : spec.hidden) net.dims.push_back(h);
    net.dims.push_back(spec.out);
    net.begin = layout.size;
    for (std::size_t l = 0; l + 1 < net.dims.size(); l++) {
        net.w.push_back(layout_reserve(layout, std::size_t(net.dims[l]) * net.dims[l + 1]));
        net.b.push_back(layout_reserve(layout, std::size_t(net.dims[l + 1])));
        const bool hidden = l + 2 < net.dims.size();
        net.ln_g.push_back(spec.layer_norm && hidden ? layout_reserve(layout, std::size_t(net.dims[l + 1]))
                                                     : 0);
        net.ln_b.push_back(spec.layer_norm && hidden ? layout_reserve(layout, std::size_t(net.dims[l + 1]))
                                                     : 0);
    }
    net.end = layout.size;
    for (int d : net.dims) net.max_width = d > net.max_width ? d : net.max_width;
    return net;
}

template <class T>
void mlp_init(T* params, const Mlp& net, std::uint64_t seed) {
    std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull);
    for (int l = 0; l < net.layers(); l++) {
        const int I = net.dims[std::size_t(l)], O = net.dims[std::size_t(l) + 1];
        T* w = params + net.w[std::size_t(l)];
        T* b = params + net.b[std::size_t(l)];
        const bool last = l + 1 == net.layers();
        if (net.spec.init == Init::Orthogonal) {
            const double gain = last ? double(net.spec.out_gain) : hidden_gain(net.spec.act);
            const Eigen::MatrixXd q = orthogonal(O, I, rng);
            for (int o = 0; o < O; o++)
                for (int i = 0; i < I; i++) w[std::size_t(o) * I + i] = T(gain * q(o, i));
            for (int o = 0; o < O; o++) b[o] = T(0);
        } else {
            const double bound = 1.0 / std::sqrt(double(I));
            std::uniform_real_distribution<double> u(-bound, bound);
            for (std::size_t k = 0; k < std::size_t(O) * I; k++) w[k] = T(u(rng));
            for (int o = 0; o < O; o++) b[o] = T(u(rng));
        }
        if (net.spec.layer_norm && !last)
            for (int o = 0; o < O; o++) {
                params[net.ln_g[std::size_t(l)] + std::size_t(o)] = T(1);
                params[net.ln_b[std::size_t(l)] + std::size_t(o)] = T(0);
            }
    }
}

template <class T>
MlpCache<T> mlp_cache_create(const Mlp& net, int max_batch) {
    MlpCache<T> c;
    c.max_batch = max_batch;
    auto carve = [&](Workspace<T>& ws) {
        c.act.assign(std::size_t(net.layers()), nullptr);
        for (int l = 0; l < net.layers(); l++)
            c.act[std::size_t(l)] =
                workspace_alloc(ws, std::size_t(max_batch) * net.dims[std::size_t(l) + 1]);
        c.norm.assign(std::size_t(net.layers()), nullptr);
        c.rstd.assign(std::size_t(net.layers()), nullptr);
        if (net.spec.layer_norm)
            for (int l = 0; l + 1 < net.layers(); l++) {
                c.norm[std::size_t(l)] =
                    workspace_alloc(ws, std::size_t(max_batch) * net.dims[std::size_t(l) + 1]);
                c.rstd[std::size_t(l)] = workspace_alloc(ws, std::size_t(max_batch));
            }
        const std::size_t wide = std::size_t(max_batch) * net.max_width;
        c.dz = workspace_alloc(ws, wide);
        c.g0 = workspace_alloc(ws, wide);
        c.g1 = workspace_alloc(ws, wide);
    };
    Workspace<T> counter;
    carve(counter);
    workspace_reserve(c.mem, counter.top);
    carve(c.mem);
    return c;
}

namespace {

// layers [from, L) of mlp_forward on input `in` (x, or cache.act[from − 1])
template <class T>
const T* forward_layers(MlpCache<T>& cache, const T* in, const T* params, const Mlp& net, int B,
                        const T* packed, int from) {
    for (int l = from; l < net.layers(); l++) {
        const auto L = std::size_t(l);
        const bool ln = net.spec.layer_norm && l + 1 < net.layers();
        const kernels::Act act = l + 1 == net.layers() ? net.spec.out_act : net.spec.act;
        const kernels::Act dense_act = ln ? kernels::Act::Identity : act;  // layer norm comes first
        const int I = net.dims[L], O = net.dims[L + 1];
        const MlpBf16* bf = nullptr;
        if constexpr (std::is_same_v<T, float>) bf = cache.bf16;
        if (bf && bf16_forward_pays(l, I, O)) {
            if constexpr (std::is_same_v<T, float>)
                kernels::dense_forward_bf16(cache.act[L], in, bf->w.data() + bf->w_off[L], params + net.b[L],
                                            B, I, O, dense_act, cache.bf16_scratch);
        } else if (packed) {
            kern::dense_forward_packed(cache.act[L], in, packed, params + net.b[L], B, I, O, dense_act);
        } else {
            kern::dense_forward(cache.act[L], in, params + net.w[L], params + net.b[L], B, I, O, dense_act);
        }
        if (ln)
            layer_norm_forward(cache.act[L], cache.norm[L], cache.rstd[L], params + net.ln_g[L],
                               params + net.ln_b[L], B, O, act);
        in = cache.act[L];
        if (packed) packed += kernels::dense_packed_size(I, O);
    }
    return in;
}

}  // namespace

template <class T>
const T* mlp_forward(MlpCache<T>& cache, const T* x, const T* params, const Mlp& net, int B,
                     const T* packed) {
    return forward_layers(cache, x, params, net, B, packed, 0);
}

template <class T>
const T* mlp_forward_rest(MlpCache<T>& cache, const T* params, const Mlp& net, int B, const T* packed) {
    if (net.spec.layer_norm)
        throw std::invalid_argument("mlp_forward_rest: layer 0 with layer norm is mlp_forward's to compute");
    if (packed) packed += kernels::dense_packed_size(net.dims[0], net.dims[1]);
    return forward_layers(cache, cache.act[0], params, net, B, packed, 1);
}

std::size_t mlp_packed_size(const Mlp& net) {
    std::size_t n = 0;
    for (int l = 0; l < net.layers(); l++)
        n += kernels::dense_packed_size(net.dims[std::size_t(l)], net.dims[std::size_t(l) + 1]);
    return n;
}

template <class T>
void mlp_pack(T* packed, const T* params, const Mlp& net) {
    for (int l = 0; l < net.layers(); l++) {
        const int I = net.dims[std::size_t(l)], O = net.dims[std::size_t(l) + 1];
        kern::dense_pack(packed, params + net.w[std::size_t(l)], I, O);
        packed += kernels::dense_packed_size(I, O);
    }
}

template <class T>
void mlp_backward(T* dx, T* grads, MlpCache<T>& cache, const T* dy, const T* x, const T* params,
                  const Mlp& net, int B, int dx_begin) {
    const MlpBf16* bf = nullptr;
    if constexpr (std::is_same_v<T, float>) bf = cache.bf16;
    const T* g = dy;
    T* gown = nullptr;  // g when it is our scratch (then dz may overwrite it in place)
    for (int l = net.layers() - 1; l >= 0; l--) {
        const auto L = std::size_t(l);
        const int I = net.dims[L], O = net.dims[L + 1];
        const kernels::Act act = l + 1 == net.layers() ? net.spec.out_act : net.spec.act;
        // the layer below receives its gradient in the free ping-pong buffer, set rather than added
        // to (dx_assign: no zeroing pass); the caller's dx accumulates
        T* gin = dx;
        if (l > 0) gin = gown == cache.g0 ? cache.g1 : cache.g0;
        // dz never overwrites the caller's dy
        T* dz = gown ? gown : cache.dz;
        const bool ln = net.spec.layer_norm && l + 1 < net.layers();
        if (ln) {
            // through the activation and the norm: dz = dL/d(pre-norm), in the free scratch
            T* dpre = gown ? gown : cache.dz;
            layer_norm_backward(dpre, grads ? grads + net.ln_g[L] : nullptr,
                                grads ? grads + net.ln_b[L] : nullptr, g, cache.act[L], cache.norm[L],
                                cache.rstd[L], params + net.ln_g[L], B, O, act);
            g = dpre;
        }
        if (bf && bf16_backward_pays(l, I, O)) {
            if (!bf->wt_packed)
                throw std::logic_error("bf16 MLP backward: its pack was made forward-only (no Wᵀ)");
            if constexpr (std::is_same_v<T, float>)
                // no fp32 dz: the bf16 products read only its roundings
                kernels::dense_backward_bf16(
                    gin, grads ? grads + net.w[L] : nullptr, grads ? grads + net.b[L] : nullptr, nullptr, g,
                    cache.act[L], l > 0 ? cache.act[L - 1] : x, bf->wt.data() + bf->wt_off[L], B, I, O,
                    ln ? kernels::Act::Identity : act, cache.bf16_scratch, l > 0);
        } else {
            kern::dense_backward(gin, grads ? grads + net.w[L] : nullptr, grads ? grads + net.b[L] : nullptr,
                                 dz, g, cache.act[L], l > 0 ? cache.act[L - 1] : x, params + net.w[L], B, I,
                                 O, ln ? kernels::Act::Identity : act, l > 0 ? 0 : dx_begin, l > 0);
        }
        g = gin;
        gown = gin;
    }
}

template void mlp_init<float>(float*, const Mlp&, std::uint64_t);
template void mlp_init<double>(double*, const Mlp&, std::uint64_t);
template MlpCache<float> mlp_cache_create<float>(const Mlp&, int);
template MlpCache<double> mlp_cache_create<double>(const Mlp&, int);
template const float* mlp_forward<float>(MlpCache<float>&, const float*, const float*, const Mlp&, int,
                                         const float*);
template const double* mlp_forward<double>(MlpCache<double>&, const double*, const double*, const Mlp&, int,
                                           const double*);
template const float* mlp_forward_rest<float>(MlpCache<float>&, const float*, const Mlp&, int, const float*);
template const double* mlp_forward_rest<double>(MlpCache<double>&, const double*, const Mlp&, int,
                                                const double*);
template void mlp_pack<float>(float*, const float*, const Mlp&);
template void mlp_pack<double>(double*, const double*, const Mlp&);
template void mlp_backward<float>(float*, float*, MlpCache<float>&, const float*, const float*, const float*,
                                  const Mlp&, int, int);
template void mlp_backward<double>(double*, double*, MlpCache<double>&, const double*, const double*,
                                   const double*, const Mlp&, int, int);

}  // namespace hsac::nn
