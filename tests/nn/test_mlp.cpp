#include <cmath>
#include <stdexcept>
#include <vector>

#include "nn/mlp.h"
#include "tests/support/catch.h"
#include "tests/support/gradcheck.h"
#include "tests/support/numeric.h"

namespace hn = hsac::nn;
namespace ht = hsac::test;
using hsac::kernels::Act;

namespace {

struct Net {
    hn::ParamLayout lay;
    hn::Mlp mlp;
};

Net make(const hn::MlpSpec& spec) {
    Net n;
    n.lay.size = 16;  // start mid-block so offsets are not all zero-based
    n.mlp = hn::mlp_layout(n.lay, spec);
    return n;
}

}  // namespace

TEST_CASE("MLP backward matches finite differences in double", "[nn][mlp][fd]") {
    for (bool ln : {false, true})
        for (Act act : {Act::Tanh, Act::LeakyRelu}) {
            for (const std::vector<int>& hidden :
                 {std::vector<int>{}, std::vector<int>{5}, std::vector<int>{6, 4}}) {
                CAPTURE(ln, static_cast<int>(act), hidden.size());
                hn::MlpSpec spec{3, hidden, 2, act, Act::Tanh, hn::Init::FanIn, 1.0f, ln};
                Net n = make(spec);
                const int B = 4;
                std::vector<double> params(n.lay.size, 0.0);
                hn::mlp_init(params.data(), n.mlp, 7);
                // layer norm: gains and biases away from their init, so their gradients are exercised
                if (ln)
                    for (int l = 0; l + 1 < n.mlp.layers(); l++)
                        for (int o = 0; o < hidden[std::size_t(l)]; o++) {
                            params[n.mlp.ln_g[std::size_t(l)] + std::size_t(o)] = 0.7 + 0.1 * o;
                            params[n.mlp.ln_b[std::size_t(l)] + std::size_t(o)] = 0.05 * (o - 2);
                        }
                auto x = ht::random_vec<double>(std::size_t(B) * 3, 8);
                const auto c = ht::random_vec<double>(std::size_t(B) * 2, 9);
                auto cache = hn::mlp_cache_create<double>(n.mlp, B);
                auto loss = [&] {
                    const double* y = hn::mlp_forward(cache, x.data(), params.data(), n.mlp, B);
                    double L = 0;
                    for (std::size_t k = 0; k < c.size(); k++) L += c[k] * y[k];
                    return L;
                };
                loss();
                // LeakyReLU: every pre-activation clear of the kink (outputs of hidden layers are far from 0)
                for (int l = 0; l + 1 < n.mlp.layers(); l++)
                    for (int k = 0; k < B * hidden[std::size_t(l)]; k++)
                        REQUIRE(std::fabs(cache.act[std::size_t(l)][k]) > 1e-5);
                std::vector<double> grads(params.size(), 0.0), dx(x.size(), 0.0);
                hn::mlp_backward(dx.data(), grads.data(), cache, c.data(), x.data(), params.data(), n.mlp, B);
                ht::require_fd(ht::fd_check(loss, params, grads, 2000, ht::kFdNetScaleFloor), "dparams");
                ht::require_fd(ht::fd_check(loss, x, dx, 2000, ht::kFdNetScaleFloor), "dx");
                loss();
                auto g2 = grads, dx2 = dx;
                hn::mlp_backward(dx2.data(), g2.data(), cache, c.data(), x.data(), params.data(), n.mlp, B);
                ht::require_doubled(grads, g2, "grads twice");
                ht::require_doubled(dx, dx2, "dx twice");
                // parameters outside the network's range are untouched
                for (std::size_t k = 0; k < n.mlp.begin; k++) REQUIRE(grads[k] == 0.0);
            }
        }
}

TEST_CASE("float MLP (SIMD kernels) agrees with the double MLP", "[nn][mlp][simd]") {
    for (bool ln : {false, true})
        for (int B : {1, 17, 256}) {
            CAPTURE(ln, B);
            hn::MlpSpec spec{9, {37, 16}, 5, Act::Relu, Act::Identity, hn::Init::Orthogonal, 1.0f, ln};
            Net n = make(spec);
            std::vector<double> pd(n.lay.size, 0.0);
            hn::mlp_init(pd.data(), n.mlp, 3);
            std::vector<float> pf(pd.begin(), pd.end());
            const auto xf = ht::random_vec<float>(std::size_t(B) * 9, 4);
            const auto dyf = ht::random_vec<float>(std::size_t(B) * 5, 5);
            const auto xd = ht::to_double(xf), dyd = ht::to_double(dyf);
            auto cf = hn::mlp_cache_create<float>(n.mlp, B);
            auto cd = hn::mlp_cache_create<double>(n.mlp, B);
            const float* yf = hn::mlp_forward(cf, xf.data(), pf.data(), n.mlp, B);
            const double* yd = hn::mlp_forward(cd, xd.data(), pd.data(), n.mlp, B);
            REQUIRE(ht::max_scaled_error(yf, yd, std::size_t(B) * 5, ht::kNetFloatTol, ht::kNetFloatTol) <=
                    1.0);
            std::vector<float> gf(pf.size(), 0.0f), dxf(xf.size(), 0.0f);
            std::vector<double> gd(pd.size(), 0.0), dxd(xd.size(), 0.0);
            hn::mlp_backward(dxf.data(), gf.data(), cf, dyf.data(), xf.data(), pf.data(), n.mlp, B);
            hn::mlp_backward(dxd.data(), gd.data(), cd, dyd.data(), xd.data(), pd.data(), n.mlp, B);
            REQUIRE(ht::max_scaled_error(dxf.data(), dxd.data(), dxd.size(), ht::kNetFloatTol,
                                         ht::kNetFloatTol) <= 1.0);
            REQUIRE(ht::max_scaled_error(gf.data(), gd.data(), gd.size(), ht::kNetFloatTol * B,
                                         ht::kNetFloatTol) <= 1.0);
        }
}

TEST_CASE("orthogonal init gives orthonormal rows or columns times the gain, seeded", "[nn][mlp]") {
    hn::MlpSpec spec{6, {16}, 3, Act::Relu, Act::Identity, hn::Init::Orthogonal, 0.5f};
    Net n = make(spec);
    std::vector<double> p(n.lay.size, 0.0), q(n.lay.size, 0.0), r(n.lay.size, 0.0);
    hn::mlp_init(p.data(), n.mlp, 11);
    hn::mlp_init(q.data(), n.mlp, 11);
    hn::mlp_init(r.data(), n.mlp, 12);
    REQUIRE(p == q);
    REQUIRE(p != r);
    // layer 0: W (16, 6) has orthonormal columns times sqrt 2; layer 1: W (3, 16) orthonormal rows times 0.5
    const double* w0 = p.data() + n.mlp.w[0];
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            double s = 0;
            for (int o = 0; o < 16; o++) s += w0[o * 6 + i] * w0[o * 6 + j];
            REQUIRE(std::fabs(s - (i == j ? 2.0 : 0.0)) < 1e-12);
        }
    const double* w1 = p.data() + n.mlp.w[1];
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) {
            double s = 0;
            for (int i = 0; i < 16; i++) s += w1[a * 16 + i] * w1[b * 16 + i];
            REQUIRE(std::fabs(s - (a == b ? 0.25 : 0.0)) < 1e-12);
        }
    for (int o = 0; o < 16; o++) REQUIRE(p[n.mlp.b[0] + o] == 0.0);

    // fan-in: every weight and bias within ±1/sqrt(fan-in), not all equal
    spec.init = hn::Init::FanIn;
    Net f = make(spec);
    std::vector<float> pf(f.lay.size, 0.0f);
    hn::mlp_init(pf.data(), f.mlp, 5);
    for (int k = 0; k < 16 * 6; k++) REQUIRE(std::fabs(pf[f.mlp.w[0] + k]) <= 1.0f / std::sqrt(6.0f));
    REQUIRE(pf[f.mlp.w[0]] != pf[f.mlp.w[0] + 1]);
}

TEST_CASE("MLP layout rejects empty widths and counts parameters", "[nn][mlp]") {
    hn::ParamLayout lay;
    REQUIRE_THROWS_AS(hn::mlp_layout(lay, hn::MlpSpec{0, {4}, 2}), std::invalid_argument);
    REQUIRE_THROWS_WITH(hn::mlp_layout(lay, hn::MlpSpec{3, {4, 0}, 2}), Catch::Contains("hidden widths"));
    REQUIRE_THROWS_WITH(hn::mlp_layout(lay, hn::MlpSpec{3, {4}, 0}), Catch::Contains("output width"));
    REQUIRE(hn::mlp_param_count(hn::MlpSpec{9, {256, 256}, 9}) ==
            9 * 256 + 256 + 256 * 256 + 256 + 256 * 9 + 9);
    // layer norm adds a gain and a bias per hidden unit, and the layout reserves exactly that
    hn::MlpSpec ln{9, {256, 256}, 9};
    ln.layer_norm = true;
    REQUIRE(hn::mlp_param_count(ln) == 9 * 256 + 256 + 256 * 256 + 256 + 256 * 9 + 9 + 4 * 256);
    hn::ParamLayout lay2;
    const hn::Mlp m = hn::mlp_layout(lay2, ln);
    REQUIRE(m.end - m.begin >= hn::mlp_param_count(ln));
}

TEST_CASE("MLP forward from pre-packed weights equals the plain forward", "[nn][mlp][simd]") {
    // widths above and below the thin-head limit, batches on and off the dot path
    for (const std::vector<int>& hidden :
         {std::vector<int>{40}, std::vector<int>{33, 9}, std::vector<int>{64, 64}}) {
        for (int B : {1, 5, 13, 100}) {
            CAPTURE(hidden.size(), B);
            hn::MlpSpec spec{7, hidden, 3, Act::Relu, Act::Identity, hn::Init::FanIn, 1.0f};
            Net n = make(spec);
            auto pf = ht::random_vec<float>(n.lay.size, 4);
            auto pd = ht::random_vec<double>(n.lay.size, 4);
            const auto xf = ht::random_vec<float>(std::size_t(B) * 7, 5);
            const auto xd = ht::random_vec<double>(std::size_t(B) * 7, 5);
            std::vector<float> kf(hn::mlp_packed_size(n.mlp));
            std::vector<double> kd(kf.size());
            hn::mlp_pack(kf.data(), pf.data(), n.mlp);
            hn::mlp_pack(kd.data(), pd.data(), n.mlp);
            auto cf = hn::mlp_cache_create<float>(n.mlp, B), cf2 = hn::mlp_cache_create<float>(n.mlp, B);
            auto cd = hn::mlp_cache_create<double>(n.mlp, B), cd2 = hn::mlp_cache_create<double>(n.mlp, B);
            const float* yf = hn::mlp_forward(cf, xf.data(), pf.data(), n.mlp, B);
            const float* yf2 = hn::mlp_forward(cf2, xf.data(), pf.data(), n.mlp, B, kf.data());
            const double* yd = hn::mlp_forward(cd, xd.data(), pd.data(), n.mlp, B);
            const double* yd2 = hn::mlp_forward(cd2, xd.data(), pd.data(), n.mlp, B, kd.data());
            for (int k = 0; k < B * 3; k++) {
                REQUIRE(yd2[k] == Approx(yd[k]).epsilon(1e-12).margin(1e-12));
                REQUIRE(yf2[k] == Approx(yf[k]).epsilon(1e-5).margin(1e-5));
            }
        }
    }
}
