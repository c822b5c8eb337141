#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "kernels/categorical.h"
#include "nn/critic.h"
#include "nn/policy.h"
#include "tests/support/action_space.h"
#include "tests/support/catch.h"
#include "tests/support/gradcheck.h"
#include "tests/support/numeric.h"

namespace hn = hsac::nn;
namespace ht = hsac::test;
using hsac::kernels::Act;
using Mode = hn::ContinuousMode;

namespace {

constexpr int kObs = 4;

using hsac::test::comp;

hn::PolicySpec tiny_policy(const hn::ActionSpace& space) {
    hn::PolicySpec ps;
    ps.obs = kObs;
    ps.hidden = {5, 4};
    ps.act = Act::Tanh;  // smooth: no kinks for the finite differences
    ps.space = space;
    ps.log_std_min = -2.0f;
    ps.log_std_max = 1.0f;
    ps.head_gain = 1.0f;  // large enough that every output depends visibly on every weight
    ps.flow_z0_std = 0.3f;
    return ps;
}

// moves every flow away from the identity (beta ≠ 0, both signs) so its parameters are exercised
template <class T>
void bend_flows(T* params, const hn::Policy& pol) {
    for (std::size_t h = 0; h < pol.lay.heads.size(); h++) {
        const auto& hd = pol.lay.heads[h];
        for (int t = 0; t < hd.flows; t++) {
            T* p = params + pol.flow_off[h] + std::size_t(t) * (hd.dims + 2);
            p[hd.dims] = T(t % 2 ? -0.3 : 0.2);
            p[hd.dims + 1] = T(t % 2 ? 0.4 : -0.5);
        }
    }
}

// the probe loss over every policy output and both critics at the policy's samples
struct Probe {
    std::vector<double> cp, cl, ch, cs, cell, cek, c1, c2;
};

void end_to_end(const char* name, const hn::ActionSpace& space, bool multipass, hn::CriticHeads heads,
                bool passthrough = false) {
    INFO(name);
    const int B = 3;
    hn::ParamLayout lay;
    hn::PolicySpec spec = tiny_policy(space);
    if (passthrough) {
        // MP-DQN's frozen passthrough: C × (obs + 1) values, small enough that no row is clamped
        const int C = hn::action_layout(space).C;
        const auto v = ht::random_vec<double>(std::size_t(C) * (kObs + 1), 13, -0.15, 0.15);
        spec.passthrough.assign(v.begin(), v.end());
    }
    const hn::Policy pol = hn::policy_layout(lay, spec);
    hn::CriticSpec cs;
    cs.obs = kObs;
    cs.hidden = {5};
    cs.act = Act::Tanh;
    cs.init = hn::Init::FanIn;
    cs.multipass = multipass;
    cs.heads = heads;
    const hn::Critic cr = hn::critic_layout(lay, cs, space);
    std::vector<double> params(lay.size, 0.0);
    hn::policy_init(params.data(), pol, 1);
    hn::critic_init(params.data(), cr, 2);
    bend_flows(params.data(), pol);
    const auto& L = pol.lay;
    auto obs = ht::random_vec<double>(std::size_t(B) * kObs, 3, -1.5, 1.5);
    const auto eps = ht::random_vec<double>(std::size_t(B) * L.C, 4, -1.5, 1.5);
    Probe c{ht::random_vec<double>(std::size_t(B) * L.n_logits, 5),
            ht::random_vec<double>(std::size_t(B) * L.n_logits, 6),
            ht::random_vec<double>(std::size_t(B) * L.D, 7),
            ht::random_vec<double>(std::size_t(B) * L.C, 8),
            ht::random_vec<double>(std::size_t(B) * L.heads.size(), 9),
            ht::random_vec<double>(std::size_t(B) * L.Kc, 10),
            ht::random_vec<double>(std::size_t(B) * cr.sel, 11),
            ht::random_vec<double>(std::size_t(B) * cr.sel, 12)};
    auto pc = hn::policy_cache_create<double>(pol, B);
    auto cc = hn::critic_cache_create<double>(cr, B);
    auto dot = [](const std::vector<double>& a, const double* b) {
        double s = 0;
        for (std::size_t k = 0; k < a.size(); k++) s += a[k] * b[k];
        return s;
    };
    auto forward = [&](bool with_critic) {
        hn::policy_forward(pc, obs.data(), eps.data(), params.data(), pol, B);
        double Lv = dot(c.cp, pc.p) + dot(c.cl, pc.logp) + dot(c.ch, pc.entropy) + dot(c.cs, pc.b) +
                    dot(c.cell, pc.ell) + dot(c.cek, pc.ellk);
        if (with_critic) {
            hn::critic_forward_actions(cc, obs.data(), pc.b, params.data(), cr, B);
            Lv += dot(c.c1, cc.qsel[0]) + dot(c.c2, cc.qsel[1]);
        }
        return Lv;
    };
    auto backward = [&](std::vector<double>& grads, std::vector<double>* dobs, bool with_critic) {
        forward(with_critic);
        std::vector<double> dsample = c.cs;
        if (with_critic)
            hn::critic_backward_actions<double>(dsample.data(), grads.data(), cc,
                                                ht::twins(c.c1.data(), c.c2.data()), params.data(), cr);
        hn::PolicyGrad<double> up;
        up.dp = c.cp.data();
        up.dlogp = c.cl.data();
        up.dentropy = c.ch.data();
        up.dsample = dsample.data();
        up.dell = c.cell.data();
        up.dellk = c.cek.data();
        hn::policy_backward(dobs ? dobs->data() : nullptr, grads.data(), pc, up, obs.data(), params.data(),
                            pol);
    };
    std::vector<double> grads(params.size(), 0.0);
    backward(grads, nullptr, true);
    auto full = [&] { return forward(true); };
    // policy parameters (torso, head, flows) and critic parameters, through the critic's input gradient
    const std::size_t np = pol.end - pol.begin, nc = cr.end - cr.begin;
    ht::require_fd(ht::fd_check(full, params.data() + pol.begin, grads.data() + pol.begin, np, 2000,
                                ht::kFdNetScaleFloor),
                   "policy params");
    ht::require_fd(
        ht::fd_check(full, params.data() + cr.begin, grads.data() + cr.begin, nc, 2000, ht::kFdNetScaleFloor),
        "critic params");
    for (std::size_t h = 0; h < L.heads.size(); h++) {
        const auto& hd = L.heads[h];
        if (!hd.flows) continue;
        const std::size_t off = pol.flow_off[h], n = std::size_t(hd.flows) * (hd.dims + 2);
        ht::require_fd(
            ht::fd_check(full, params.data() + off, grads.data() + off, n, 2000, ht::kFdNetScaleFloor),
            "flow params");
    }
    // observations through the policy alone (the critic's own obs path is the MLP's dx)
    std::vector<double> g2(params.size(), 0.0), dobs(obs.size(), 0.0);
    backward(g2, &dobs, false);
    auto pol_only = [&] { return forward(false); };
    ht::require_fd(ht::fd_check(pol_only, obs, dobs, 2000, ht::kFdNetScaleFloor), "obs");
    // backward adds
    std::vector<double> g3 = grads;
    backward(g3, nullptr, true);
    ht::require_doubled(grads, g3, "grads twice");
}

}  // namespace

TEST_CASE("each action representation is differentiated correctly end to end", "[nn][policy][fd]") {
    end_to_end("case 1: one discrete component", {{4}, {}}, false, hn::CriticHeads::Joint);
    end_to_end("case 2: independent 1-D continuous",
               {{}, {comp(1), comp(1, Mode::Independent, -1, 0, 0.0f, 3.0f), comp(1)}}, false,
               hn::CriticHeads::Joint);
    end_to_end("case 3: correlated 3-D continuous with 3 radial flows",
               {{}, {comp(3, Mode::Independent, -1, 3)}}, false, hn::CriticHeads::Joint);
    end_to_end("case 4: 2-D continuous conditioned on 3 actions", {{3}, {comp(2, Mode::Conditioned, -1, 1)}},
               true, hn::CriticHeads::Joint);
    end_to_end("case 5: parameterised (2, 1, 1), P-DQN critic", hn::action_space_parameterised({2, 1, 1}),
               false, hn::CriticHeads::Joint);
    end_to_end("case 5: parameterised (2, 1, 1) with a passthrough, P-DQN critic",
               hn::action_space_parameterised({2, 1, 1}), false, hn::CriticHeads::Joint, true);
    end_to_end("case 5: parameterised (2, 0, 1) with flows, MP-DQN critic",
               hn::action_space_parameterised({2, 0, 1}, -1.0f, 1.0f, 2), true, hn::CriticHeads::Joint);
    end_to_end("case 6: three discrete components, joint critic", {{2, 3, 2}, {}}, false,
               hn::CriticHeads::Joint);
    end_to_end("case 6: three discrete components, factored critic", {{2, 3, 2}, {}}, false,
               hn::CriticHeads::Factored);
    end_to_end("mixed: two discrete components + 2-D continuous with flows",
               {{3, 2}, {comp(2, Mode::Independent, -1, 2)}}, false, hn::CriticHeads::Factored);
}

TEST_CASE("flows at initialisation leave the policy unchanged", "[nn][policy][flow]") {
    hn::ParamLayout la, lb;
    const hn::Policy with =
        hn::policy_layout(la, tiny_policy(hn::action_space_parameterised({2, 1, 1}, -1, 1, 3)));
    const hn::Policy without =
        hn::policy_layout(lb, tiny_policy(hn::action_space_parameterised({2, 1, 1}, -1, 1, 0)));
    REQUIRE(with.net.w == without.net.w);  // the flows sit after the network: same offsets
    std::vector<float> pa(la.size), pb(lb.size);
    hn::policy_init(pa.data(), with, 9);
    hn::policy_init(pb.data(), without, 9);
    const int B = 17;
    const auto obs = ht::random_vec<float>(std::size_t(B) * kObs, 1);
    const auto eps = ht::random_vec<float>(std::size_t(B) * with.lay.C, 2, -2, 2);
    auto ca = hn::policy_cache_create<float>(with, B);
    auto cb = hn::policy_cache_create<float>(without, B);
    hn::policy_forward(ca, obs.data(), eps.data(), pa.data(), with, B);
    hn::policy_forward(cb, obs.data(), eps.data(), pb.data(), without, B);
    for (int k = 0; k < B * with.lay.C; k++) {
        REQUIRE(ca.b[k] == cb.b[k]);
        REQUIRE(ca.z[k] == ca.u[k]);
    }
    for (int k = 0; k < B * 3; k++) REQUIRE(ca.ellk[k] == cb.ellk[k]);
    for (std::size_t h = 0; h < 3; h++)
        for (int r = 0; r < B; r++) REQUIRE(ca.logdet[h][r] == 0.0f);
}

TEST_CASE("float policy (SIMD kernels) agrees with the double policy", "[nn][policy][simd]") {
    for (int B : {1, 16, 37}) {
        CAPTURE(B);
        hn::ParamLayout lay;
        auto spec = tiny_policy(
            {{3, 2}, {comp(2, Mode::Conditioned, -1, 3), comp(1, Mode::Independent, -1, 0, 0, 5)}});
        spec.hidden = {33, 17};
        spec.act = Act::Relu;
        spec.space.continuous[0].discrete = 1;
        const hn::Policy pol = hn::policy_layout(lay, spec);
        std::vector<double> pd(lay.size);
        hn::policy_init(pd.data(), pol, 4);
        bend_flows(pd.data(), pol);
        std::vector<float> pf(pd.begin(), pd.end());
        const auto of = ht::random_vec<float>(std::size_t(B) * kObs, 5),
                   ef = ht::random_vec<float>(std::size_t(B) * pol.lay.C, 6);
        const auto od = ht::to_double(of), ed = ht::to_double(ef);
        auto cf = hn::policy_cache_create<float>(pol, B);
        auto cd = hn::policy_cache_create<double>(pol, B);
        hn::policy_forward(cf, of.data(), ef.data(), pf.data(), pol, B);
        hn::policy_forward(cd, od.data(), ed.data(), pd.data(), pol, B);
        const double t = ht::kNetFloatTol;
        const std::size_t nl = std::size_t(B) * pol.lay.n_logits, nc = std::size_t(B) * pol.lay.C;
        REQUIRE(ht::max_scaled_error(cf.logp, cd.logp, nl, t, t) <= 1.0);
        REQUIRE(ht::max_scaled_error(cf.entropy, cd.entropy, std::size_t(B) * 2, t, t) <= 1.0);
        REQUIRE(ht::max_scaled_error(cf.b, cd.b, nc, t, t) <= 1.0);
        REQUIRE(ht::max_scaled_error(cf.a_env, cd.a_env, nc, t, t) <= 1.0);
        REQUIRE(ht::max_scaled_error(cf.ell, cd.ell, std::size_t(B) * pol.lay.heads.size(), t, t) <= 1.0);
        REQUIRE(ht::max_scaled_error(cf.ellk, cd.ellk, std::size_t(B) * pol.lay.Kc, t, t) <= 1.0);
        const auto ds = ht::random_vec<float>(nc, 7),
                   dk = ht::random_vec<float>(std::size_t(B) * pol.lay.Kc, 8),
                   dp = ht::random_vec<float>(nl, 9);
        const auto dsd = ht::to_double(ds), dkd = ht::to_double(dk), dpd = ht::to_double(dp);
        hn::PolicyGrad<float> uf;
        uf.dsample = ds.data();
        uf.dellk = dk.data();
        uf.dp = dp.data();
        hn::PolicyGrad<double> ud;
        ud.dsample = dsd.data();
        ud.dellk = dkd.data();
        ud.dp = dpd.data();
        std::vector<float> gf(pf.size(), 0.0f);
        std::vector<double> gd(pd.size(), 0.0);
        hn::policy_backward(static_cast<float*>(nullptr), gf.data(), cf, uf, of.data(), pf.data(), pol);
        hn::policy_backward(static_cast<double*>(nullptr), gd.data(), cd, ud, od.data(), pd.data(), pol);
        REQUIRE(ht::max_scaled_error(gf.data(), gd.data(), gd.size(), t * B, t) <= 1.0);
    }
}

TEST_CASE("acting: argmax and tanh(mean) when deterministic, CDF sampling otherwise, within bounds",
          "[nn][policy]") {
    hn::ParamLayout lay;
    auto spec = tiny_policy(hn::action_space_parameterised({1, 1, 1}, 0.0f, 10.0f));
    const hn::Policy pol = hn::policy_layout(lay, spec);
    std::vector<float> p(lay.size);
    hn::policy_init(p.data(), pol, 3);
    const int B = 5;
    const auto obs = ht::random_vec<float>(std::size_t(B) * kObs, 4);
    auto c = hn::policy_cache_create<float>(pol, B);
    std::vector<std::int32_t> ad(B, -1);
    std::vector<float> ac(std::size_t(B) * 3, -1.0f);
    hn::policy_act(ad.data(), ac.data(), c, obs.data(), nullptr, nullptr, p.data(), pol, B);
    for (int r = 0; r < B; r++) {
        const float* pr = c.p + r * 3;
        int best = 0;
        for (int k = 1; k < 3; k++)
            if (pr[k] > pr[best]) best = k;
        REQUIRE(ad[std::size_t(r)] == best);
        for (int j = 0; j < 3; j++) {
            const float m = c.mean[r * 3 + j];
            REQUIRE(ac[std::size_t(r) * 3 + j] == Approx(5.0f + 5.0f * std::tanh(m)).margin(1e-5));
        }
    }
    const auto u = ht::random_vec<float>(std::size_t(B), 5, 0, 1);
    const auto eps = ht::random_vec<float>(std::size_t(B) * 3, 6, -3, 3);
    hn::policy_act(ad.data(), ac.data(), c, obs.data(), eps.data(), u.data(), p.data(), pol, B);
    std::vector<std::int32_t> want(B);
    hsac::kernels::categorical_sample_ref(want.data(), c.p, u.data(), B, 3);
    REQUIRE(ad == want);
    for (float a : ac) {
        REQUIRE(a >= 0.0f);
        REQUIRE(a <= 10.0f);
    }
    for (int k = 0; k < B * 3; k++) {
        REQUIRE(c.rho[k] >= spec.log_std_min);
        REQUIRE(c.rho[k] <= spec.log_std_max);
    }
}

TEST_CASE("policy layout rejects bad specs", "[nn][policy]") {
    hn::ParamLayout lay;
    auto spec = tiny_policy({{3}, {}});
    spec.obs = 0;
    REQUIRE_THROWS_WITH(hn::policy_layout(lay, spec), Catch::Contains("observation size"));
    spec.obs = 3;
    spec.log_std_min = 2.0f;
    REQUIRE_THROWS_WITH(hn::policy_layout(lay, spec), Catch::Contains("log-std range"));
    spec.log_std_min = -5.0f;
    spec.space.discrete = {0};
    REQUIRE_THROWS_WITH(hn::policy_layout(lay, spec), Catch::Contains("0 actions"));
}

TEST_CASE("acting with grouped flow heads gives what the training forward gives", "[nn][policy][flow]") {
    hn::ParamLayout lay;
    auto spec = tiny_policy(hn::action_space_parameterised({1, 2, 1}, -1.0f, 1.0f, 3));
    spec.space.continuous.push_back(comp(2, Mode::Independent, -1, 2));  // a second shape
    const hn::Policy pol = hn::policy_layout(lay, spec);
    std::vector<float> p(lay.size);
    hn::policy_init(p.data(), pol, 5);
    bend_flows(p.data(), pol);
    for (int B : {1, 6}) {
        const auto obs = ht::random_vec<float>(std::size_t(B) * kObs, 6);
        const auto eps = ht::random_vec<float>(std::size_t(B) * pol.lay.C, 7, -2, 2);
        auto ca = hn::policy_cache_create<float>(pol, B);
        auto cf = hn::policy_cache_create<float>(pol, B);
        REQUIRE(ca.group_begin.size() == 4);  // (1, 3) × 2 heads, (2, 3), (2, 2)
        std::vector<std::int32_t> ad(static_cast<std::size_t>(B));
        std::vector<float> ac(std::size_t(B) * pol.lay.C);
        hn::policy_act(ad.data(), ac.data(), ca, obs.data(), eps.data(), nullptr, p.data(), pol, B);
        hn::policy_forward(cf, obs.data(), eps.data(), p.data(), pol, B);
        std::vector<double> zf(cf.z, cf.z + B * pol.lay.C), ef(cf.ellk, cf.ellk + B * pol.lay.Kc);
        REQUIRE(ht::max_scaled_error(ca.z, zf.data(), zf.size(), ht::kSimdAbsTol, ht::kSimdRelTol) <= 1.0);
        REQUIRE(ht::max_scaled_error(ca.ellk, ef.data(), ef.size(), ht::kSimdAbsTol, ht::kSimdRelTol) <= 1.0);
        for (int k = 0; k < B * pol.lay.C; k++) REQUIRE(ca.z[k] != ca.u[k]);  // the flows did act
    }
}

TEST_CASE("a passthrough is MP-DQN's initial parameter policy: zero mean outputs act W obs + b",
          "[nn][policy][passthrough]") {
    hn::PolicySpec spec = tiny_policy(hn::action_space_parameterised({2, 1}));
    const int C = 3, B = 5;
    spec.passthrough.assign(std::size_t(C) * (kObs + 1), 0.0f);
    spec.passthrough[0] = 0.5f;                      // column 0 follows obs 0
    spec.passthrough[kObs] = -0.25f;                 // ... with a bias
    spec.passthrough[(kObs + 1) + kObs] = 0.75f;     // column 1: a constant
    spec.passthrough[2 * (kObs + 1) + kObs] = 5.0f;  // column 2: clamped at 0.999
    hn::ParamLayout lay;
    const hn::Policy pol = hn::policy_layout(lay, spec);
    std::vector<float> params(lay.size, 0.0f);
    hn::policy_init(params.data(), pol, 3);
    // zero the head's mean rows (weights and biases): the mean is the passthrough's alone
    const hn::Mlp& net = pol.net;
    const int last = net.layers() - 1, in = net.dims[std::size_t(last)];
    for (int j = 0; j < C; j++) {
        const std::size_t o = std::size_t(pol.lay.n_logits + j);
        for (int i = 0; i < in; i++)
            params[net.w[std::size_t(last)] + o * std::size_t(in) + std::size_t(i)] = 0.0f;
        params[net.b[std::size_t(last)] + o] = 0.0f;
    }
    const auto obs = ht::random_vec<float>(std::size_t(B) * kObs, 4, -1, 1);
    auto pc = hn::policy_cache_create<float>(pol, B);
    hn::policy_forward(pc, obs.data(), static_cast<const float*>(nullptr), params.data(), pol, B);
    for (int r = 0; r < B; r++) {
        CHECK(pc.b[std::size_t(r) * C + 0] == Approx(0.5f * obs[std::size_t(r) * kObs] - 0.25f).margin(1e-6));
        CHECK(pc.b[std::size_t(r) * C + 1] == Approx(0.75f).margin(1e-6));
        CHECK(pc.b[std::size_t(r) * C + 2] == Approx(0.999f).margin(1e-6));
    }
    // a passthrough of the wrong size, or with a non-finite value, is refused
    hn::PolicySpec bad = spec;
    bad.passthrough.pop_back();
    hn::ParamLayout l2;
    REQUIRE_THROWS_WITH(hn::policy_layout(l2, bad), Catch::Matchers::Contains("passthrough has"));
    bad = spec;
    bad.passthrough[1] = std::nanf("");
    REQUIRE_THROWS_WITH(hn::policy_layout(l2, bad), Catch::Matchers::Contains("not finite"));
}

TEST_CASE("acting on pre-packed weights is batch invariant: each row gets the bits it gets alone",
          "[nn][policy][batch]") {
    // a Platform-sized torso (wide enough for the packed path), and every kind of head: parameterised
    // actions with flows of two shapes, two discrete components with an independent one, conditioned
    struct Case {
        hn::ActionSpace space;
        bool flows;
    };

    std::vector<Case> cases;
    cases.push_back({hn::action_space_parameterised({1, 1, 1}, 0.0f, 10.0f), false});
    Case f{hn::action_space_parameterised({2, 1, 1}, -1.0f, 1.0f, 3), true};
    f.space.continuous.push_back(comp(2, Mode::Independent, -1, 2));
    cases.push_back(f);
    cases.push_back({{{3, 2}, {comp(2)}}, false});
    hn::ContinuousComponent cond = comp(2, Mode::Conditioned);
    cases.push_back({{{4}, {cond}}, false});
    for (const Case& c : cases) {
        CAPTURE(hn::action_space_describe(c.space));
        hn::ParamLayout lay;
        hn::PolicySpec spec = tiny_policy(c.space);
        spec.obs = 9;
        spec.hidden = {64, 48};
        spec.act = Act::Relu;
        const hn::Policy pol = hn::policy_layout(lay, spec);
        std::vector<float> p(lay.size);
        hn::policy_init(p.data(), pol, 11);
        if (c.flows) bend_flows(p.data(), pol);
        std::vector<float> packed(hn::mlp_packed_size(pol.net));
        hn::mlp_pack(packed.data(), p.data(), pol.net);
        const int Bmax = 19, C = pol.lay.C, D = pol.lay.D;
        const auto obs = ht::random_vec<float>(std::size_t(Bmax) * 9, 12, -3, 3);
        const auto eps = ht::random_vec<float>(std::size_t(Bmax) * C, 13, -2, 2);
        const auto uni = ht::random_vec<float>(std::size_t(Bmax) * D, 14, 0, 1);  // (D, Bmax)
        for (bool stochastic : {false, true}) {
            CAPTURE(stochastic);
            // alone: one row at a time, B = 1
            auto c1 = hn::policy_cache_create<float>(pol, 1);
            std::vector<std::int32_t> ad1(std::size_t(Bmax) * D);
            std::vector<float> ac1(std::size_t(Bmax) * C);
            for (int r = 0; r < Bmax; r++) {
                std::vector<float> u(static_cast<std::size_t>(D));
                for (int i = 0; i < D; i++) u[std::size_t(i)] = uni[std::size_t(i) * Bmax + r];
                hn::policy_act(ad1.data() + std::size_t(r) * D, ac1.data() + std::size_t(r) * C, c1,
                               obs.data() + std::size_t(r) * 9,
                               stochastic ? eps.data() + std::size_t(r) * C : nullptr,
                               stochastic ? u.data() : nullptr, p.data(), pol, 1, packed.data());
            }
            for (int B : {2, 3, 4, 5, 12, 13, 16, 19}) {
                CAPTURE(B);
                auto cb = hn::policy_cache_create<float>(pol, B);
                std::vector<float> u(std::size_t(D) * B);
                for (int i = 0; i < D; i++)
                    for (int r = 0; r < B; r++) u[std::size_t(i) * B + r] = uni[std::size_t(i) * Bmax + r];
                std::vector<std::int32_t> ad(std::size_t(B) * D);
                std::vector<float> ac(std::size_t(B) * C);
                hn::policy_act(ad.data(), ac.data(), cb, obs.data(), stochastic ? eps.data() : nullptr,
                               stochastic ? u.data() : nullptr, p.data(), pol, B, packed.data());
                REQUIRE(std::equal(ad.begin(), ad.end(), ad1.begin()));
                REQUIRE(std::equal(ac.begin(), ac.end(), ac1.begin()));
            }
        }
    }
}
