// The bf16 MLP (nn/mlp_bf16.h) against the fp32 one: outputs, weight and input gradients within
// bf16's rounding compounded over the layers, and never the fp32 bits where a layer runs in bf16 (the
// bf16 path really runs); exactly the fp32 bits where every layer is routed to fp32.
#include <cmath>
#include <stdexcept>
#include <vector>

#include "nn/mlp_bf16.h"
#include "tests/support/catch.h"
#include "tests/support/numeric.h"

namespace hn = hsac::nn;
namespace ht = hsac::test;
using hsac::kernels::Act;

namespace {

double rel_l2(const float* a, const float* b, std::size_t n) {
    double d = 0, s = 0;
    for (std::size_t k = 0; k < n; k++) {
        d += (double(a[k]) - b[k]) * (double(a[k]) - b[k]);
        s += double(b[k]) * b[k];
    }
    return std::sqrt(d / std::max(s, 1e-300));
}

}  // namespace

TEST_CASE("bf16 MLP: forward and backward within bf16 rounding of the fp32 network", "[nn][bf16]") {
    struct Case {
        int in;
        std::vector<int> hidden;
        int out, B;
        Act act;
    };

    const Case cases[] = {{9, {256, 256}, 4, 64, Act::Relu},
                          {17, {40, 33}, 5, 7, Act::Tanh},
                          {3, {16}, 1, 1, Act::LeakyRelu},
                          {59, {128}, 13, 37, Act::Relu},
                          {59, {128, 64}, 13, 37, Act::Relu}};
    for (const Case& c : cases) {
        CAPTURE(c.in, c.out, c.B);
        hn::ParamLayout lay;
        hn::MlpSpec spec;
        spec.in = c.in;
        spec.hidden = c.hidden;
        spec.out = c.out;
        spec.act = c.act;
        const hn::Mlp net = hn::mlp_layout(lay, spec);
        std::vector<float> params(lay.size);
        hn::mlp_init(params.data(), net, 3);
        auto pack = hn::mlp_bf16_create(net);
        hn::mlp_bf16_pack(pack, params.data(), net);
        std::vector<hsac::kernels::bf16> scratch(hn::mlp_bf16_scratch_size(net, c.B));
        const auto x = ht::random_vec<float>(std::size_t(c.B) * c.in, 4);
        const auto dy = ht::random_vec<float>(std::size_t(c.B) * c.out, 5);
        auto c16 = hn::mlp_cache_create<float>(net, c.B), c32 = hn::mlp_cache_create<float>(net, c.B);
        const float* y16 = hn::mlp_forward_bf16(c16, x.data(), params.data(), net, c.B, pack, scratch.data());
        const float* y32 = hn::mlp_forward(c32, x.data(), params.data(), net, c.B);
        const std::size_t ny = std::size_t(c.B) * c.out;
        const double ey = rel_l2(y16, y32, ny);
        INFO("forward relative error " << ey);
        // where no layer runs in bf16 (nn::bf16_forward_pays), the routed fp32 layers give the fp32
        // network's bits; otherwise bf16 products really ran
        bool any_bf16 = false;
        for (int l = 0; l < net.layers(); l++)
            any_bf16 =
                any_bf16 || hn::bf16_forward_pays(l, net.dims[std::size_t(l)], net.dims[std::size_t(l) + 1]);
        CHECK(ey < 0.02);
        if (any_bf16)
            CHECK(ey > 0.0);
        else
            CHECK(ey == 0.0);
        std::vector<float> g16(lay.size, 0.0f), g32(lay.size, 0.0f), dx16(x.size(), 0.0f),
            dx32(x.size(), 0.0f);
        hn::mlp_backward_bf16(dx16.data(), g16.data(), c16, dy.data(), x.data(), params.data(), net, c.B,
                              pack, scratch.data());
        hn::mlp_backward(dx32.data(), g32.data(), c32, dy.data(), x.data(), params.data(), net, c.B);
        const double eg = rel_l2(g16.data(), g32.data(), g16.size()),
                     ex = rel_l2(dx16.data(), dx32.data(), x.size());
        INFO("weight gradient relative error " << eg << ", input gradient " << ex);
        // a gradient is a sum over a layer's width with cancellation: |Σ| ≈ |terms|·√width / width,
        // so bf16's 2^-9 per term grows to a few percent of the result at width 256 (a wrong pack or
        // index gives errors of order 1)
        CHECK(eg < 0.1);
        CHECK(ex < 0.1);
        if (any_bf16)
            CHECK(eg > 0.0);
        else
            CHECK(eg == 0.0);
        // input gradients only: the same dx, no weight gradients formed
        std::vector<float> dxo(x.size(), 0.0f);
        hn::mlp_forward_bf16(c16, x.data(), params.data(), net, c.B, pack, scratch.data());
        hn::mlp_backward_bf16(dxo.data(), nullptr, c16, dy.data(), x.data(), params.data(), net, c.B, pack,
                              scratch.data());
        CHECK(dxo == dx16);
        // a forward-only pack (a target critic's): the same forward bits; a backward through it is
        // refused where a layer's backward runs in bf16 (it would read Wᵀ never packed)
        auto fwd_only = hn::mlp_bf16_create(net, true);
        CHECK_THROWS_WITH(hn::mlp_bf16_pack(fwd_only, params.data(), net),
                          Catch::Matchers::Contains("forward-only"));
        hn::mlp_bf16_pack(fwd_only, params.data(), net, false);
        auto cf = hn::mlp_cache_create<float>(net, c.B);
        const float* yf =
            hn::mlp_forward_bf16(cf, x.data(), params.data(), net, c.B, fwd_only, scratch.data());
        CHECK(std::vector<float>(yf, yf + ny) == std::vector<float>(y16, y16 + ny));
        bool any_bf16_backward = false;
        for (int l = 0; l < net.layers(); l++)
            any_bf16_backward = any_bf16_backward || hn::bf16_backward_pays(l, net.dims[std::size_t(l)],
                                                                            net.dims[std::size_t(l) + 1]);
        if (any_bf16_backward)
            CHECK_THROWS_WITH(hn::mlp_backward_bf16(dxo.data(), nullptr, cf, dy.data(), x.data(),
                                                    params.data(), net, c.B, fwd_only, scratch.data()),
                              Catch::Matchers::Contains("forward-only"));
    }
    hn::ParamLayout lay;
    hn::MlpSpec spec;
    spec.in = 3;
    spec.hidden = {4};
    spec.out = 2;
    spec.layer_norm = true;
    const hn::Mlp ln = hn::mlp_layout(lay, spec);
    REQUIRE_THROWS_WITH(hn::mlp_bf16_create(ln), Catch::Matchers::Contains("layer norm"));
}
