#include <cmath>
#include <vector>

#include "kernels/categorical.h"
#include "rl/losses.h"
#include "tests/support/catch.h"
#include "tests/support/gradcheck.h"
#include "tests/support/numeric.h"

namespace hk = hsac::kernels;
namespace hr = hsac::rl;
namespace ht = hsac::test;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr int kB = 3, kK = 3;

struct ActorCase {
    std::vector<double> logits, ell, q1, q2, alpha_c;
    double alpha_d = 0.3;

    ActorCase() {
        logits = ht::random_vec<double>(kB * kK, 41, -2.0, 2.0);
        ell = ht::random_vec<double>(kB * kK, 42, -3.0, 1.0);
        q1 = ht::random_vec<double>(kB * kK, 43, -1.0, 2.0);
        q2 = ht::random_vec<double>(kB * kK, 44, -1.0, 2.0);
        alpha_c = {0.2, 0.35, 0.5};
        // keep the twins apart so the min has one branch under the finite difference
        for (int i = 0; i < kB * kK; i++)
            if (std::fabs(q1[i] - q2[i]) < 1e-3) q2[i] += 0.1;
    }
};

// the actor loss of the joint objective as a function of every input
double actor_objective(const ActorCase& c, bool with_ell) {
    std::vector<double> logp(kB * kK), p(kB * kK), H(kB), dp(kB * kK), dlogp(kB * kK), dell(kB * kK),
        dq1(kB * kK), dq2(kB * kK);
    hk::categorical_forward_ref(logp.data(), p.data(), H.data(), c.logits.data(), kB, kK);
    return hr::actor_loss(dp.data(), dlogp.data(), with_ell ? dell.data() : nullptr, dq1.data(), dq2.data(),
                          p.data(), logp.data(), with_ell ? c.ell.data() : nullptr, c.q1.data(), c.q2.data(),
                          c.alpha_d, c.alpha_c.data(), true, hr::ContWeightingConfig{}, kB, kK);
}

struct ActorGrads {
    std::vector<double> dlogits, dell, dq1, dq2;
};

ActorGrads actor_grads(const ActorCase& c, bool include_cont, const hr::ContWeightingConfig& cfg) {
    std::vector<double> logp(kB * kK), p(kB * kK), H(kB), dp(kB * kK), dlogp(kB * kK);
    ActorGrads g{std::vector<double>(kB * kK, 0.0), std::vector<double>(kB * kK),
                 std::vector<double>(kB * kK), std::vector<double>(kB * kK)};
    hk::categorical_forward_ref(logp.data(), p.data(), H.data(), c.logits.data(), kB, kK);
    hr::actor_loss(dp.data(), dlogp.data(), g.dell.data(), g.dq1.data(), g.dq2.data(), p.data(), logp.data(),
                   c.ell.data(), c.q1.data(), c.q2.data(), c.alpha_d, c.alpha_c.data(), include_cont, cfg, kB,
                   kK);
    hk::categorical_backward_ref(g.dlogits.data(), dp.data(), dlogp.data(),
                                 static_cast<const double*>(nullptr), p.data(), logp.data(), H.data(), kB,
                                 kK);
    return g;
}

}  // namespace

TEST_CASE("actor loss gradients are the gradient of the joint objective", "[losses][fd]") {
    ActorCase c;
    const auto g = actor_grads(c, true, hr::ContWeightingConfig{});
    auto J = [&] { return actor_objective(c, true); };
    ht::require_fd(ht::fd_check(J, c.logits, g.dlogits), "dJ/dlogits");
    ht::require_fd(ht::fd_check(J, c.ell, g.dell), "dJ/dell");
    ht::require_fd(ht::fd_check(J, c.q1, g.dq1), "dJ/dq1");
    ht::require_fd(ht::fd_check(J, c.q2, g.dq2), "dJ/dq2");
    // the min sends each entry's gradient to exactly one twin
    for (int i = 0; i < kB * kK; i++) REQUIRE(((g.dq1[i] == 0.0) != (g.dq2[i] == 0.0)));
}

TEST_CASE("the paper's discrete step fits softmax(Q/alpha_d): continuous entropy left out of the logits",
          "[losses][fd]") {
    ActorCase c;
    const auto g = actor_grads(c, false, hr::ContWeightingConfig{});
    // the logit gradient is that of the objective without the alpha_c·ell term
    auto J = [&] { return actor_objective(c, false); };
    ht::require_fd(ht::fd_check(J, c.logits, g.dlogits), "dJ_d/dlogits");
    // and it differs from the joint one (the option changes something)
    const auto joint = actor_grads(c, true, hr::ContWeightingConfig{});
    double diff = 0;
    for (int i = 0; i < kB * kK; i++) diff += std::fabs(joint.dlogits[i] - g.dlogits[i]);
    CHECK(diff > 1e-3);
}

TEST_CASE("the logit gradient vanishes at the soft-greedy policy", "[losses]") {
    // p = softmax(Qhat/alpha_d) minimises Σ p (alpha_d logp − Qhat): zero gradient (algorithm.md §6.5)
    ActorCase c;
    for (int i = 0; i < kB * kK; i++) c.logits[i] = std::min(c.q1[i], c.q2[i]) / c.alpha_d;
    const auto g = actor_grads(c, false, hr::ContWeightingConfig{});
    for (double e : g.dlogits) CHECK_THAT(e, WithinAbs(0.0, 1e-12));
}

TEST_CASE("continuous weighting variants weight the pathwise terms as documented", "[losses]") {
    ActorCase c;
    std::vector<double> logp(kB * kK), p(kB * kK), H(kB);
    hk::categorical_forward_ref(logp.data(), p.data(), H.data(), c.logits.data(), kB, kK);
    for (auto mode : {hr::ContWeighting::Paper, hr::ContWeighting::Floor, hr::ContWeighting::Mixture,
                      hr::ContWeighting::Uniform, hr::ContWeighting::PerActionAlpha}) {
        hr::ContWeightingConfig cfg;
        cfg.mode = mode;
        cfg.floor = 0.3;  // above some of the probabilities, so the floor is active
        CAPTURE(static_cast<int>(mode));
        const auto g = actor_grads(c, true, cfg);
        std::vector<double> we(kB * kK), wq(kB * kK);
        hr::cont_weights(we.data(), wq.data(), p.data(), cfg, kB, kK);
        for (int b = 0; b < kB; b++)
            for (int k = 0; k < kK; k++) {
                const int i = b * kK + k;
                double expect_e = p[i], expect_q = p[i];
                if (mode == hr::ContWeighting::Floor) expect_e = expect_q = std::max(p[i], 0.3);
                if (mode == hr::ContWeighting::Mixture) expect_e = expect_q = 0.8 * p[i] + 0.2 / kK;
                if (mode == hr::ContWeighting::Uniform) expect_e = 1.0 / kK;
                REQUIRE_THAT(we[i], WithinRel(expect_e, 1e-12));
                REQUIRE_THAT(wq[i], WithinRel(expect_q, 1e-12));
                REQUIRE_THAT(g.dell[i], WithinRel(c.alpha_c[k] * expect_e / kB, 1e-12));
                REQUIRE_THAT(g.dq1[i] + g.dq2[i], WithinRel(-expect_q / kB, 1e-12));
            }
    }
}

TEST_CASE("soft value obeys the soft-max identity", "[losses]") {
    // with p = softmax(Q/alpha_d) and no continuous part, V = alpha_d·logsumexp(Q/alpha_d)
    const double alpha_d = 0.7;
    auto q = ht::random_vec<double>(kB * kK, 51, -2.0, 3.0);
    std::vector<double> logits(kB * kK), logp(kB * kK), p(kB * kK), H(kB), v(kB);
    for (int i = 0; i < kB * kK; i++) logits[i] = q[i] / alpha_d;
    hk::categorical_forward_ref(logp.data(), p.data(), H.data(), logits.data(), kB, kK);
    const std::vector<double> alpha_c(kK, 0.0);
    hr::soft_value(v.data(), p.data(), logp.data(), q.data(), static_cast<const double*>(nullptr), alpha_d,
                   alpha_c.data(), kB, kK);
    for (int b = 0; b < kB; b++) {
        double m = -1e300, s = 0;
        for (int k = 0; k < kK; k++) m = std::max(m, logits[b * kK + k]);
        for (int k = 0; k < kK; k++) s += std::exp(logits[b * kK + k] - m);
        CHECK_THAT(v[b], WithinRel(alpha_d * (m + std::log(s)), 1e-12));
    }
    // with a continuous part each action's value drops by alpha_c·ell_k, weighted once by p_k
    const auto ell = ht::random_vec<double>(kB * kK, 52);
    const std::vector<double> ac = {0.1, 0.2, 0.3};
    std::vector<double> v2(kB);
    hr::soft_value(v2.data(), p.data(), logp.data(), q.data(), ell.data(), alpha_d, ac.data(), kB, kK);
    for (int b = 0; b < kB; b++) {
        double drop = 0;
        for (int k = 0; k < kK; k++) drop += p[b * kK + k] * ac[k] * ell[b * kK + k];
        CHECK_THAT(v2[b], WithinRel(v[b] - drop, 1e-12));
    }
}

TEST_CASE("critic loss and TD targets", "[losses][fd]") {
    auto q = ht::random_vec<double>(kB * kK, 61);
    const std::vector<std::int32_t> a = {2, 0, 1};
    const std::vector<double> r = {1.0, -0.5, 0.25}, vbar = {2.0, 3.0, -1.0};
    const std::vector<std::uint8_t> term = {0, 1, 0};
    std::vector<double> y(kB), dq(kB * kK);
    hr::td_targets(y.data(), r.data(), term.data(), vbar.data(), 0.9, 0.5, kB);
    CHECK(y[0] == 0.5 * 1.0 + 0.9 * 2.0);
    CHECK(y[1] == 0.5 * -0.5);  // terminal: no bootstrap
    CHECK(y[2] == 0.5 * 0.25 + 0.9 * -1.0);
    auto L = [&] {
        std::vector<double> scratch(kB * kK);
        return hr::critic_loss(scratch.data(), q.data(), a.data(), y.data(), kB, kK);
    };
    hr::critic_loss(dq.data(), q.data(), a.data(), y.data(), kB, kK);
    ht::require_fd(ht::fd_check(L, q, dq), "dL/dq");
    for (int b = 0; b < kB; b++)
        for (int k = 0; k < kK; k++)
            if (k != a[b]) REQUIRE(dq[b * kK + k] == 0.0);
}

TEST_CASE("temperature gradients and the epsilon-greedy target", "[losses]") {
    CHECK_THAT(hr::epsgreedy_entropy(3, 0.1), WithinAbs(0.291, 5e-4));
    CHECK_THAT(hr::epsgreedy_entropy(2, 0.05), WithinAbs(0.117, 5e-4));
    CHECK_THAT(hr::epsgreedy_entropy(10, 0.2), WithinAbs(0.867, 5e-4));
    CHECK(hr::epsgreedy_entropy(1, 0.1) == 0.0);
    const std::vector<double> H = {0.5, 0.7, 0.9};
    // entropy above target: positive gradient, so descent on log alpha lowers alpha
    CHECK_THAT(hr::alpha_d_grad(H.data(), 0.2, 3), WithinRel(0.5, 1e-12));
    CHECK(hr::alpha_d_grad(H.data(), 1.0, 3) < 0);

    std::vector<double> logits = ht::random_vec<double>(kB * kK, 71), logp(kB * kK), p(kB * kK), Hd(kB);
    hk::categorical_forward_ref(logp.data(), p.data(), Hd.data(), logits.data(), kB, kK);
    const auto ell = ht::random_vec<double>(kB * kK, 72);
    double g[kK];
    const double target[kK] = {-1.0, -0.5, -0.25};
    hr::alpha_c_grad(g, p.data(), ell.data(), target, hr::ContWeightingConfig{}, kB, kK);
    double expect = 0;
    for (int i = 0; i < kB * kK; i++) expect -= p[i] * ell[i];
    CHECK_THAT(g[0], WithinRel(expect / kB + 1.0, 1e-12));
    hr::ContWeightingConfig per;
    per.mode = hr::ContWeighting::PerActionAlpha;
    hr::alpha_c_grad(g, p.data(), ell.data(), target, per, kB, kK);
    for (int k = 0; k < kK; k++) {
        double e = 0;
        for (int b = 0; b < kB; b++) e -= ell[b * kK + k];
        CHECK_THAT(g[k], WithinRel(e / kB - target[k], 1e-12));
    }
}
