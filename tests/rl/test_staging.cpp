// Per-episode staging (rl/staging.h): the n-step and Monte-Carlo soft returns of hand-computed
// episodes (terminated, truncated; entropy terms none / at collection / at the update), the targets
// the learner forms from them (losses.h staged_targets), and the checkpoint fields.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "nn/blob.h"
#include "rl/losses.h"
#include "rl/staging.h"

namespace hr = hsac::rl;

namespace {

// Episode of 3 steps, γ = 0.5, reward scale 2: rewards (1, 2, 4), logp_d (−0.1, −0.2, −0.4),
// logp_c (0.3, 0.5, −2), temperatures α_d = 0.5, α_c = 0.25 at collection; s_t = (t, 10 + t),
// s'_t = (t + 1, 11 + t). Every value below is dyadic, so float holds it exactly.
hr::Staging episode(hr::ReturnEntropy mode, int nstep) {
    hr::StagingSpec s;
    s.num_envs = 2;
    s.max_steps = 4;
    s.obs_dim = 2;
    s.n_discrete = 1;
    s.cont_dim = 1;
    s.nstep = nstep;
    s.gamma = 0.5;
    s.reward_scale = 2.0;
    s.entropy = mode;
    hr::Staging st = hr::staging_create(s);
    const float r[] = {1, 2, 4}, ld[] = {-0.1f, -0.2f, -0.4f}, lc[] = {0.3f, 0.5f, -2.0f};
    for (int t = 0; t < 3; t++) {
        const float obs[] = {float(t), 10.0f + float(t)}, next[] = {float(t + 1), 11.0f + float(t)};
        const std::int32_t ad = t % 2;
        const float ac = 0.25f * float(t);
        // env 1 runs its own episode beside it, to show rows stay per env
        hr::staging_push(st, 1, obs, next, &ad, &ac, 7.0f, 0.0f, 0.0f, 0.5, 0.25, 8);
        hr::staging_push(st, 0, obs, next, &ad, &ac, r[t], ld[t], lc[t], 0.5, 0.25, 3);
    }
    REQUIRE(hr::staging_rows(st) == 6);
    return st;
}

}  // namespace

TEST_CASE("the Monte-Carlo soft return of a terminated episode, with and without entropy terms",
          "[rl][staging]") {
    for (hr::ReturnEntropy mode :
         {hr::ReturnEntropy::Update, hr::ReturnEntropy::Collect, hr::ReturnEntropy::None}) {
        CAPTURE(int(mode));
        hr::Staging st = episode(mode, 1);
        const hr::TransitionView v = hr::staging_finish(st, 0, true, 123.0);  // the tail is ignored
        REQUIRE(v.rows == 3);
        CHECK(hr::staging_rows(st) == 3);  // env 1 still waits
        // G_2 = 2·4 = 8, G_1 = 2·2 + 0.5·8 = 8, G_0 = 2·1 + 0.5·8 = 6 (every first row has its G)
        CHECK(v.mc_return[0] == 6.0f);
        CHECK(v.mc_return[1] == 8.0f);
        CHECK(v.mc_return[2] == 8.0f);
        // penalties of the later steps only: P_0 = 0.5·p_1 + 0.25·p_2, P_1 = 0.5·p_2, P_2 = 0
        const float wd = mode == hr::ReturnEntropy::Collect ? 0.5f : 1.0f;
        const float wc = mode == hr::ReturnEntropy::Collect ? 0.25f : 1.0f;
        const float on = mode == hr::ReturnEntropy::None ? 0.0f : 1.0f;
        CHECK(v.mc_pen_d[0] == on * wd * (0.5f * -0.2f + 0.25f * -0.4f));
        CHECK(v.mc_pen_d[1] == on * wd * (0.5f * -0.4f));
        CHECK(v.mc_pen_d[2] == 0.0f);
        CHECK(v.mc_pen_c[0] == on * wc * (0.5f * 0.5f + 0.25f * -2.0f));
        CHECK(v.mc_pen_c[1] == on * wc * (0.5f * -2.0f));
        CHECK(v.mc_pen_c[2] == 0.0f);
        // one-step rows: the transition as it was, discount γ, no penalty
        for (std::size_t t = 0; t < 3; t++) {
            CHECK(v.obs[2 * t] == float(t));
            CHECK(v.next_obs[2 * t + 1] == 11.0f + float(t));
            CHECK(v.discount[t] == 0.5f);
            CHECK(v.pen_d[t] == 0.0f);
            CHECK(v.pen_c[t] == 0.0f);
            CHECK(v.terminated[t] == (t == 2 ? 1 : 0));
            CHECK(v.truncated[t] == 0);
            CHECK(v.episode[t] == 3);
            CHECK(v.action_d[t] == std::int32_t(t % 2));
        }
        CHECK(v.logp_d[1] == -0.2f);
        CHECK(v.reward[2] == 4.0f);
    }
}

TEST_CASE("a truncated episode's Monte-Carlo return bootstraps its tail", "[rl][staging]") {
    hr::Staging st = episode(hr::ReturnEntropy::Update, 1);
    const hr::TransitionView v = hr::staging_finish(st, 0, false, 10.0);
    // G_3 = V̄ = 10: G_2 = 8 + 5 = 13, G_1 = 4 + 6.5 = 10.5, G_0 = 2 + 5.25 = 7.25
    CHECK(v.mc_return[2] == 13.0f);
    CHECK(v.mc_return[1] == 10.5f);
    CHECK(v.mc_return[0] == 7.25f);
    CHECK(v.terminated[2] == 0);
    CHECK(v.truncated[2] == 1);
    CHECK(v.truncated[1] == 0);
}

TEST_CASE("n-step soft returns stop at the episode's end", "[rl][staging]") {
    for (bool terminated : {true, false}) {
        CAPTURE(terminated);
        hr::Staging st = episode(hr::ReturnEntropy::Update, 2);
        const hr::TransitionView v = hr::staging_finish(st, 0, terminated, 0.0);
        // row 0: r_0 + γ r_1, penalty γ p_1, bootstrap from s'_1 with γ²
        CHECK(v.reward[0] == 2.0f);
        CHECK(v.pen_d[0] == 0.5f * -0.2f);
        CHECK(v.pen_c[0] == 0.5f * 0.5f);
        CHECK(v.discount[0] == 0.25f);
        CHECK(v.next_obs[0] == 2.0f);
        CHECK(v.terminated[0] == 0);
        CHECK(v.truncated[0] == 0);
        // row 1 reaches the end: r_1 + γ r_2, bootstraps from s'_2 only if the episode was cut
        CHECK(v.reward[1] == 4.0f);
        CHECK(v.pen_d[1] == 0.5f * -0.4f);
        CHECK(v.discount[1] == 0.25f);
        CHECK(v.next_obs[2] == 3.0f);
        CHECK(v.terminated[1] == (terminated ? 1 : 0));
        CHECK(v.truncated[1] == (terminated ? 0 : 1));
        // row 2: one step left
        CHECK(v.reward[2] == 4.0f);
        CHECK(v.pen_d[2] == 0.0f);
        CHECK(v.discount[2] == 0.5f);
        CHECK(v.terminated[2] == (terminated ? 1 : 0));
    }
}

TEST_CASE("staged targets mix the Monte-Carlo and n-step parts with the penalty weights",
          "[rl][staging][losses]") {
    // two rows; weights α_d = 0.5, α_c = 0.25, β = 0.25, scale 2
    const double r[] = {1.0, 3.0}, v[] = {4.0, 100.0}, disc[] = {0.25, 0.5}, pd[] = {-0.1, 0.0},
                 pc[] = {0.25, 0.0};
    const double G[] = {6.0, 8.0}, Pd[] = {-0.2, -0.2}, Pc[] = {-0.25, -1.0};
    const std::uint8_t term[] = {0, 1};
    const hr::StagedReturns<double> sr{disc, pd, pc, G, Pd, Pc};
    double y[2];
    hr::staged_targets(y, r, term, v, sr, 2.0, 0.5, 0.25, 0.25, 2);
    const double y1_0 = 2.0 * 1.0 - 0.5 * -0.1 - 0.25 * 0.25 + 0.25 * 4.0;
    const double g_0 = 6.0 - 0.5 * -0.2 - 0.25 * -0.25;
    CHECK(y[0] == Approx(0.25 * g_0 + 0.75 * y1_0).epsilon(1e-15));
    const double y1_1 = 2.0 * 3.0;  // terminal: no bootstrap
    const double g_1 = 8.0 - 0.5 * -0.2 - 0.25 * -1.0;
    CHECK(y[1] == Approx(0.25 * g_1 + 0.75 * y1_1).epsilon(1e-15));
    // β = 0 with one-step rows is the plain TD target, bit for bit
    const double one[] = {0.9, 0.9}, zero[] = {0.0, 0.0};
    const hr::StagedReturns<double> td{one, zero, zero, nullptr, nullptr, nullptr};
    double y_td[2], y_st[2];
    hr::td_targets(y_td, r, term, v, 0.9, 2.0, 2);
    hr::staged_targets(y_st, r, term, v, td, 2.0, 0.5, 0.25, 0.0, 2);
    CHECK(y_st[0] == y_td[0]);
    CHECK(y_st[1] == y_td[1]);
}

TEST_CASE("staged episodes round-trip through a checkpoint, and bad ones are refused",
          "[rl][staging][resume]") {
    hr::Staging st = episode(hr::ReturnEntropy::Update, 2);
    hr::staging_finish(st, 0, true, 0.0);
    const auto save = [](const hr::Staging& s) {
        hsac::nn::BlobWriter w("staging-test", 1);
        hr::staging_write(w, s);
        return w.finish();
    };
    const std::string blob = save(st);
    const int bounds[] = {2};
    const std::int64_t ids[] = {4, 8};
    const auto load = [&](const std::string& b, std::span<const std::int64_t> id) {
        hsac::nn::BlobReader rd(b, "staging-test", 1, "test");
        return hr::staging_read(rd, st.spec, bounds, id);
    };
    hr::Staging back = load(blob, ids);
    CHECK(back.len == st.len);
    CHECK(save(back) == blob);
    // finishing the reloaded episode gives the rows the original gives
    const hr::TransitionView a = hr::staging_finish(st, 1, false, 1.0),
                             b = hr::staging_finish(back, 1, false, 1.0);
    REQUIRE(a.rows == b.rows);
    for (std::size_t t = 0; t < a.rows; t++) CHECK(a.mc_return[t] == b.mc_return[t]);
    // env 1's rows belong to episode 8; a run whose env 1 runs episode 9 refuses them
    const std::int64_t other[] = {4, 9};
    REQUIRE_THROWS_WITH(load(blob, other), Catch::Matchers::Contains("mixes episode ids"));
    // an action outside the bounds
    const int narrow[] = {1};
    hsac::nn::BlobReader rd(blob, "staging-test", 1, "test");
    REQUIRE_THROWS_WITH(hr::staging_read(rd, st.spec, narrow, ids),
                        Catch::Matchers::Contains("out of range"));
    // an episode longer than the limit is refused at push
    hr::Staging full = episode(hr::ReturnEntropy::None, 1);
    const float o[] = {0, 0};
    const std::int32_t ad = 0;
    const float ac = 0;
    hr::staging_push(full, 0, o, o, &ad, &ac, 0, 0, 0, 0, 0, 3);
    REQUIRE_THROWS_AS(hr::staging_push(full, 0, o, o, &ad, &ac, 0, 0, 0, 0, 0, 3), std::logic_error);
    // no episode limit: staging is refused with the reason
    hr::StagingSpec none = st.spec;
    none.max_steps = 0;
    REQUIRE_THROWS_WITH(hr::staging_create(none), Catch::Matchers::Contains("episode limit"));
}
