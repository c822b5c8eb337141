#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "nn/critic.h"
#include "tests/support/catch.h"
#include "tests/support/gradcheck.h"
#include "tests/support/numeric.h"

namespace hn = hsac::nn;
namespace ht = hsac::test;
using hsac::kernels::Act;
using Mode = hn::ContinuousMode;

namespace {

constexpr int kObs = 3;

hn::CriticSpec tiny(bool multipass, hn::CriticHeads heads = hn::CriticHeads::Joint) {
    hn::CriticSpec cs;
    cs.obs = kObs;
    cs.hidden = {6, 5};
    cs.act = Act::Tanh;
    cs.init = hn::Init::FanIn;
    cs.multipass = multipass;
    cs.heads = heads;
    return cs;
}

hn::ContinuousComponent conditioned(int dims) {
    hn::ContinuousComponent c;
    c.dims = dims;
    c.mode = Mode::Conditioned;
    return c;
}

}  // namespace

TEST_CASE("critic input and parameter gradients on stored transitions match finite differences",
          "[nn][critic][fd]") {
    struct Case {
        const char* name;
        hn::ActionSpace space;
        bool multipass;
    };

    const Case cases[] = {
        {"P-DQN, parameters (2, 1, 1)", hn::action_space_parameterised({2, 1, 1}), false},
        {"MP-DQN, parameters (2, 1, 1)", hn::action_space_parameterised({2, 1, 1}), true},
        {"conditioned 2-D on 3 actions", {{3}, {conditioned(2)}}, true},
        {"independent continuous, no discrete", {{}, {hn::ContinuousComponent{}}}, false},
    };
    for (const Case& k : cases) {
        INFO(k.name);
        hn::ParamLayout lay;
        const hn::Critic cr = hn::critic_layout(lay, tiny(k.multipass), k.space);
        std::vector<double> params(lay.size, 0.0);
        hn::critic_init(params.data(), cr, 5);
        const int B = 4, A = cr.lay.critic_cont;
        const auto obs = ht::random_vec<double>(std::size_t(B) * kObs, 6);
        auto ac = ht::random_vec<double>(std::size_t(B) * A, 7);
        const std::vector<std::int32_t> pass = {0, 2, 1, 2};
        const auto c1 = ht::random_vec<double>(std::size_t(B) * cr.n_out, 8),
                   c2 = ht::random_vec<double>(std::size_t(B) * cr.n_out, 9);
        auto cache = hn::critic_cache_create<double>(cr, B);
        const std::int32_t* pp = cr.lay.D ? pass.data() : nullptr;
        auto loss = [&] {
            hn::critic_forward(cache, obs.data(), ac.data(), pp, params.data(), cr, B);
            double L = 0;
            for (std::size_t j = 0; j < c1.size(); j++) L += c1[j] * cache.q[0][j] + c2[j] * cache.q[1][j];
            return L;
        };
        loss();
        std::vector<double> grads(params.size(), 0.0), dac(ac.size(), 0.0);
        hn::critic_backward<double>(grads.data(), dac.data(), cache, ht::twins(c1.data(), c2.data()),
                                    params.data(), cr);
        ht::require_fd(ht::fd_check(loss, params, grads, 2000, ht::kFdNetScaleFloor), "critic params");
        ht::require_fd(ht::fd_check(loss, ac, dac, 2000, ht::kFdNetScaleFloor), "dQ/da^c");
        if (k.multipass && cr.lay.heads.size() == 3 && cr.lay.heads[0].copy < 0) {
            // MP-DQN: a row's loss sees only the taken action's parameter vector
            for (int r = 0; r < B; r++)
                for (const auto& h : cr.lay.heads)
                    if (h.action != pass[std::size_t(r)])
                        for (int d = 0; d < h.dims; d++) REQUIRE(dac[std::size_t(r) * A + h.slot + d] == 0.0);
        }
        // only one twin: the other's parameters receive nothing
        loss();
        std::vector<double> g1(params.size(), 0.0);
        hn::critic_backward<double>(g1.data(), nullptr, cache, ht::twins<double>(c1.data(), nullptr),
                                    params.data(), cr);
        for (std::size_t j = cr.q[1].begin; j < cr.q[1].end; j++) REQUIRE(g1[j] == 0.0);
        double s = 0;
        for (std::size_t j = cr.q[0].begin; j < cr.q[0].end; j++) s += std::fabs(g1[j]);
        REQUIRE(s > 0.0);
    }
}

TEST_CASE("critic gradients at the policy's samples match finite differences", "[nn][critic][fd]") {
    struct Case {
        const char* name;
        hn::ActionSpace space;
        bool multipass;
        hn::CriticHeads heads;
    };

    const Case cases[] = {
        {"P-DQN", hn::action_space_parameterised({2, 1, 1}), false, hn::CriticHeads::Joint},
        {"MP-DQN", hn::action_space_parameterised({1, 2, 1}), true, hn::CriticHeads::Joint},
        {"conditioned", {{3}, {conditioned(2)}}, true, hn::CriticHeads::Joint},
        {"mixed, factored", {{2, 3}, {hn::ContinuousComponent{}}}, false, hn::CriticHeads::Factored},
        {"mixed, joint", {{2, 3}, {hn::ContinuousComponent{}}}, false, hn::CriticHeads::Joint},
    };
    for (const Case& k : cases) {
        INFO(k.name);
        hn::ParamLayout lay;
        const hn::Critic cr = hn::critic_layout(lay, tiny(k.multipass, k.heads), k.space);
        std::vector<double> params(lay.size, 0.0);
        hn::critic_init(params.data(), cr, 15);
        const int B = 3;
        const auto obs = ht::random_vec<double>(std::size_t(B) * kObs, 16);
        auto sample = ht::random_vec<double>(std::size_t(B) * cr.lay.C, 17);
        const auto c1 = ht::random_vec<double>(std::size_t(B) * cr.sel, 18),
                   c2 = ht::random_vec<double>(std::size_t(B) * cr.sel, 19);
        auto cache = hn::critic_cache_create<double>(cr, B);
        auto loss = [&] {
            hn::critic_forward_actions(cache, obs.data(), sample.data(), params.data(), cr, B);
            double L = 0;
            for (std::size_t j = 0; j < c1.size(); j++)
                L += c1[j] * cache.qsel[0][j] + c2[j] * cache.qsel[1][j];
            return L;
        };
        loss();
        std::vector<double> grads(params.size(), 0.0), ds(sample.size(), 0.0);
        hn::critic_backward_actions<double>(ds.data(), grads.data(), cache, ht::twins(c1.data(), c2.data()),
                                            params.data(), cr);
        ht::require_fd(ht::fd_check(loss, sample, ds, 2000, ht::kFdNetScaleFloor), "dQ/dsample");
        ht::require_fd(ht::fd_check(loss, params, grads, 2000, ht::kFdNetScaleFloor), "critic params");
        // without a gradient block only the sample gradient is formed, and it is the same
        std::vector<double> ds2(sample.size(), 0.0);
        loss();
        hn::critic_backward_actions<double>(ds2.data(), nullptr, cache, ht::twins(c1.data(), c2.data()),
                                            params.data(), cr);
        for (std::size_t j = 0; j < ds.size(); j++) REQUIRE(ds2[j] == ds[j]);
    }
}

TEST_CASE("multi-pass Q_k ignores other actions' parameters, single-pass does not", "[nn][critic]") {
    const auto space = hn::action_space_parameterised({1, 1, 1});
    for (bool mp : {true, false}) {
        hn::ParamLayout lay;
        const hn::Critic cr = hn::critic_layout(lay, tiny(mp), space);
        std::vector<float> params(lay.size);
        hn::critic_init(params.data(), cr, 1);
        const auto obs = ht::random_vec<float>(kObs, 2);
        auto sample = ht::random_vec<float>(3, 3);
        auto cache = hn::critic_cache_create<float>(cr, 1);
        hn::critic_forward_actions(cache, obs.data(), sample.data(), params.data(), cr, 1);
        const std::vector<float> before(cache.qsel[0], cache.qsel[0] + 3);
        sample[1] += 0.5f;  // action 1's parameter
        hn::critic_forward_actions(cache, obs.data(), sample.data(), params.data(), cr, 1);
        if (mp) {
            REQUIRE(cache.qsel[0][0] == before[0]);
            REQUIRE(cache.qsel[0][2] == before[2]);
        } else {
            REQUIRE(cache.qsel[0][0] != before[0]);  // P-DQN cross-talk (algorithm.md §3.5)
        }
        REQUIRE(cache.qsel[0][1] != before[1]);
    }
}

TEST_CASE("critic outputs: joint and factored heads, validation", "[nn][critic]") {
    hn::ParamLayout lay;
    const hn::Critic joint = hn::critic_layout(lay, tiny(false), {{2, 3, 4}, {}});
    REQUIRE(joint.n_out == 24);
    const std::int32_t a[] = {1, 2, 3};
    REQUIRE(hn::critic_joint_index(joint, a) == 1 * 12 + 2 * 4 + 3);
    const hn::Critic fact = hn::critic_layout(lay, tiny(false, hn::CriticHeads::Factored), {{2, 3, 4}, {}});
    REQUIRE(fact.n_out == 9);
    REQUIRE(hn::critic_layout(lay, tiny(false), {{}, {hn::ContinuousComponent{}}}).n_out == 1);
    const hn::Critic mp = hn::critic_layout(lay, tiny(true), hn::action_space_parameterised({2, 1, 1}));
    REQUIRE(mp.passes == 3);
    REQUIRE(mp.sel == 3);
    REQUIRE(mp.in == kObs + 4);
    using Catch::Contains;
    REQUIRE_THROWS_WITH(hn::critic_layout(lay, tiny(false), {{3}, {conditioned(2)}}),
                        Contains("multi-pass critic"));
    REQUIRE_THROWS_WITH(hn::critic_layout(lay, tiny(true), {{3}, {hn::ContinuousComponent{}}}),
                        Contains("depend on the discrete action"));
    REQUIRE_THROWS_WITH(hn::critic_layout(lay, tiny(true), {{3, 2}, {}}),
                        Contains("exactly one discrete component"));
    REQUIRE_THROWS_WITH(hn::critic_layout(lay, tiny(false), {{64, 64, 64}, {}}), Contains("factored"));
}

TEST_CASE("float critic (SIMD kernels) agrees with the double critic", "[nn][critic][simd]") {
    const auto space = hn::action_space_parameterised({2, 1, 1});
    for (bool mp : {false, true}) {
        hn::ParamLayout lay;
        auto spec = tiny(mp);
        spec.hidden = {64, 33};
        spec.act = Act::Relu;
        const hn::Critic cr = hn::critic_layout(lay, spec, space);
        std::vector<double> pd(lay.size);
        hn::critic_init(pd.data(), cr, 21);
        std::vector<float> pf(pd.begin(), pd.end());
        const int B = 37;
        const auto of = ht::random_vec<float>(std::size_t(B) * kObs, 22),
                   sf = ht::random_vec<float>(std::size_t(B) * 4, 23),
                   cf = ht::random_vec<float>(std::size_t(B) * 3, 24);
        const auto od = ht::to_double(of), sd = ht::to_double(sf), cd = ht::to_double(cf);
        auto kf = hn::critic_cache_create<float>(cr, B);
        auto kd = hn::critic_cache_create<double>(cr, B);
        hn::critic_forward_actions(kf, of.data(), sf.data(), pf.data(), cr, B);
        hn::critic_forward_actions(kd, od.data(), sd.data(), pd.data(), cr, B);
        const double t = ht::kNetFloatTol;
        REQUIRE(ht::max_scaled_error(kf.qsel[1], kd.qsel[1], std::size_t(B) * 3, t, t) <= 1.0);
        std::vector<float> dsf(sf.size(), 0.0f), gf(pf.size(), 0.0f);
        std::vector<double> dsd(sd.size(), 0.0), gd(pd.size(), 0.0);
        hn::critic_backward_actions<float>(dsf.data(), gf.data(), kf, ht::twins(cf.data(), cf.data()),
                                           pf.data(), cr);
        hn::critic_backward_actions<double>(dsd.data(), gd.data(), kd, ht::twins(cd.data(), cd.data()),
                                            pd.data(), cr);
        REQUIRE(ht::max_scaled_error(dsf.data(), dsd.data(), dsd.size(), t, t) <= 1.0);
        REQUIRE(ht::max_scaled_error(gf.data(), gd.data(), gd.size(), t * B, t) <= 1.0);
    }
}

TEST_CASE("multi-pass critic: the shared observation part gives the bits of whole rows",
          "[nn][critic][simd]") {
    // whole rows: mlp_forward of every pass's assembled input (cache.in) through the same twins.
    // Shapes: HFO's (59 obs, parameters 2, 1, 2, one hidden layer of 128), deeper, an observation
    // shorter than a vector, batches below and above the dot path's 4 rows, odd hidden widths.
    struct Shape {
        int obs;
        std::vector<int> params, hidden;
        int B;
        Act act;
    };

    const Shape shapes[] = {{59, {2, 1, 2}, {128}, 32, Act::Relu},
                            {59, {2, 1, 2}, {128}, 3, Act::Relu},
                            {9, {1, 1, 1}, {256, 256}, 7, Act::Relu},
                            {3, {2, 3}, {33, 17}, 13, Act::Tanh},
                            {40, {4, 1, 1, 2}, {100}, 64, Act::LeakyRelu}};
    for (const Shape& sh : shapes) {
        CAPTURE(sh.obs, sh.B);
        hn::ParamLayout lay;
        hn::CriticSpec spec;
        spec.obs = sh.obs;
        spec.hidden = sh.hidden;
        spec.act = sh.act;
        spec.multipass = true;
        const hn::Critic cr = hn::critic_layout(lay, spec, hn::action_space_parameterised(sh.params));
        std::vector<float> params(lay.size);
        hn::critic_init(params.data(), cr, 5);
        std::vector<float> packed(hn::critic_packed_size(cr));
        hn::critic_pack(packed.data(), params.data(), cr);
        const int B = sh.B, P = cr.passes, C = cr.lay.C;
        const auto obs = ht::random_vec<float>(std::size_t(B) * sh.obs, 6);
        const auto sample = ht::random_vec<float>(std::size_t(B) * C, 7);
        for (const float* pk :
             {static_cast<const float*>(nullptr), static_cast<const float*>(packed.data())}) {
            auto cache = hn::critic_cache_create<float>(cr, B);
            hn::critic_forward_actions(cache, obs.data(), sample.data(), params.data(), cr, B, pk);
            for (int i = 0; i < 2; i++) {
                auto whole = hn::mlp_cache_create<float>(cr.q[i], B * P);
                const float* q =
                    hn::mlp_forward(whole, cache.in, params.data(), cr.q[i], B * P,
                                    pk ? pk + std::size_t(i) * hn::mlp_packed_size(cr.q[0]) : nullptr);
                for (std::size_t k = 0; k < std::size_t(B) * P * cr.n_out; k++)
                    REQUIRE(cache.q[i][k] == q[k]);
            }
        }
    }
}

TEST_CASE("critic ensembles: adjacent members, the twins' draws, a subset forward, upstream counts",
          "[nn][critic][ensemble]") {
    const auto space = hn::action_space_parameterised({2, 1, 1});
    hn::ParamLayout l2, l5;
    hn::CriticSpec s2 = tiny(true), s5 = s2;
    s5.ensemble = 5;
    const hn::Critic twins = hn::critic_layout(l2, s2, space), five = hn::critic_layout(l5, s5, space);
    REQUIRE(twins.q.size() == 2);
    REQUIRE(five.q.size() == 5);
    REQUIRE(l5.size == l2.size / 2 * 5);
    for (std::size_t i = 1; i < five.q.size(); i++) REQUIRE(five.q[i].begin == five.q[i - 1].end);
    // members 0 and 1 are the twins' draws; the others differ from both and from each other
    std::vector<double> p2(l2.size), p5(l5.size);
    hn::critic_init(p2.data(), twins, 3);
    hn::critic_init(p5.data(), five, 3);
    for (std::size_t j = 0; j < l2.size; j++) REQUIRE(p5[j] == p2[j]);
    const std::size_t n = five.q[0].end - five.q[0].begin;
    for (std::size_t i = 2; i < 5; i++)
        for (std::size_t k = 0; k < i; k++)
            REQUIRE(!std::equal(p5.begin() + std::ptrdiff_t(five.q[i].begin),
                                p5.begin() + std::ptrdiff_t(five.q[i].begin + n),
                                p5.begin() + std::ptrdiff_t(five.q[k].begin)));
    // a forward of members {1, 3} gives their outputs of the whole forward and leaves the others
    const int B = 3;
    const auto obs = ht::random_vec<double>(std::size_t(B) * kObs, 4);
    const auto sample = ht::random_vec<double>(std::size_t(B) * five.lay.C, 5);
    auto whole = hn::critic_cache_create<double>(five, B), part = hn::critic_cache_create<double>(five, B);
    hn::critic_forward_actions(whole, obs.data(), sample.data(), p5.data(), five, B);
    for (double* q : part.qsel) std::fill(q, q + std::size_t(B) * five.sel, -7.0);
    const int which[] = {1, 3};
    hn::critic_forward_actions<double>(part, obs.data(), sample.data(), p5.data(), five, B, nullptr,
                                       std::span<const int>(which));
    for (std::size_t i = 0; i < 5; i++)
        for (int k = 0; k < B * five.sel; k++)
            REQUIRE(part.qsel[i][k] == (i == 1 || i == 3 ? whole.qsel[i][k] : -7.0));
    // a subset's indices are checked, and a member the forward left out has no backward
    const int bad[] = {1, 1}, outside[] = {5};
    REQUIRE_THROWS_WITH(hn::critic_forward_actions<double>(part, obs.data(), sample.data(), p5.data(), five,
                                                           B, nullptr, std::span<const int>(bad)),
                        Catch::Matchers::Contains("out of range or repeated"));
    REQUIRE_THROWS_WITH(hn::critic_forward_actions<double>(part, obs.data(), sample.data(), p5.data(), five,
                                                           B, nullptr, std::span<const int>(outside)),
                        Catch::Matchers::Contains("out of range or repeated"));
    {
        hn::critic_forward_actions<double>(part, obs.data(), sample.data(), p5.data(), five, B, nullptr,
                                           std::span<const int>(which));
        std::vector<double> up(std::size_t(B) * five.sel, 1.0), gg(l5.size), dss(std::size_t(B) * five.lay.C);
        std::vector<const double*> ups(5, nullptr);
        ups[1] = ups[3] = up.data();
        CHECK_NOTHROW(hn::critic_backward_actions<double>(dss.data(), gg.data(), part, ups, p5.data(), five));
        ups[2] = up.data();
        REQUIRE_THROWS_WITH(
            hn::critic_backward_actions<double>(dss.data(), gg.data(), part, ups, p5.data(), five),
            Catch::Matchers::Contains("member 2 was not computed"));
    }
    // an upstream per member, or the call is refused
    std::vector<double> g(l5.size), ds(std::size_t(B) * five.lay.C);
    REQUIRE_THROWS_WITH(hn::critic_backward_actions<double>(
                            ds.data(), g.data(), whole, ht::twins<double>(nullptr, nullptr), p5.data(), five),
                        Catch::Matchers::Contains("2 upstreams for 5 critics"));
    s5.ensemble = 0;
    hn::ParamLayout l0;
    REQUIRE_THROWS_WITH(hn::critic_layout(l0, s5, space), Catch::Matchers::Contains("ensemble"));
}
