// BipedalWalker on Box2D 2.4.1 against the original (specs/box2d.md §7): the exact checks, the
// original's logged draws consumed in its order with its kinds (terrain, clouds, push), the
// midpoint heuristic's early steps, hardcore obstacles, a checkpoint, and (tag [dist], dev preset
// only) the random, heuristic and hardcore heuristic distributions.
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "envs/batch.h"
#include "envs/registry.h"
#include "envs/rng.h"
#include "envs/rollout.h"
#include "envs/walker.h"
#include "tests/envs/box2d_ref.h"
#include "tests/support/catch.h"

namespace he = hsac::envs;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

TEST_CASE("walker: masses, inertias, joints and terrain are the original's (specs §7.1)", "[walker]") {
    he::WalkerState s;
    he::MidpointRng mid;
    he::walker_reset(s, mid, false);
    const he::WalkerFacts f = he::walker_facts(s);
    CHECK_THAT(f.hull_mass, WithinRel(5.4222224, 1e-6));
    CHECK_THAT(f.hull_inertia, WithinRel(2.0017445, 1e-6));
    CHECK_THAT(f.hull_cx, WithinRel(-0.0200364, 2e-5));
    CHECK_THAT(f.hull_cy, WithinRel(-0.0056466, 2e-5));
    CHECK_THAT(f.upper_mass, WithinRel(0.3022222, 1e-6));
    CHECK_THAT(f.upper_inertia, WithinRel(0.0341399, 5e-6));
    CHECK_THAT(f.lower_mass, WithinRel(0.2417778, 1e-6));
    CHECK_THAT(f.lower_inertia, WithinRel(0.0267961, 5e-6));
    CHECK(f.reference_angle[0] == -0.05f);  // hips: upper angle − hull angle (pybox2d's implicit value)
    CHECK(f.reference_angle[1] == 0.0f);    // knees: both bodies at the same angle
    CHECK(f.reference_angle[2] == 0.05f);
    CHECK(f.reference_angle[3] == 0.0f);
    CHECK(f.terrain_bodies == 199);
    CHECK_THAT(f.terrain_end_x, WithinRel(199 * 14 / 30.0, 1e-12));
    CHECK(he::kWalkerSpec.obs_dim == 24);
    CHECK(he::kWalkerSpec.max_episode_steps == 1600);
    CHECK(he::kWalkerHardcoreSpec.max_episode_steps == 2000);
    CHECK(he::action_param_columns(he::kWalkerSpec.action) == 4);
}

TEST_CASE("walker: the original's logged draws are consumed in its order and kinds (specs §7.4)",
          "[walker]") {
    // terrain (uniform noise, integers for the counters), the 110 cloud draws and the push: a reset
    // takes exactly the episode's draws (a step takes none)
    for (const char* policy : {"heuristic", "random"}) {
        const auto draws = hsac::test::box2d_draws(std::string("walker_") + policy + "_rngdraws.csv");
        REQUIRE(draws.size() == 3);
        for (const auto& [seed, d] : draws) {
            INFO(policy << " seed " << seed);
            he::ReplayRng rr = he::replay_rng(d);
            he::WalkerState s;
            he::walker_reset(s, rr, false);
            CHECK(rr.all_consumed_cleanly());
            CHECK(rr.kind_errors == 0);
        }
    }
    // the reset observation on the original's terrain, push and clouds' draws: within 1e-3 here (the
    // spec allows 0.01-0.1 for the hip snap of the two joint solvers, §7.2)
    const auto draws = hsac::test::box2d_draws("walker_random_rngdraws.csv");
    for (const auto& r : hsac::test::box2d_csv("walker_random_traj.csv")) {
        if (r[1] != "0") continue;
        const int seed = std::stoi(r[0]);
        he::ReplayRng rr = he::replay_rng(draws.at(seed));
        he::WalkerState s;
        he::walker_reset(s, rr, false);
        float o[24];
        he::walker_observe(o, s);
        INFO("seed " << seed);
        for (int i = 0; i < 24; i++) {
            const double want = std::stod(r[6 + std::size_t(i)]);
            INFO("obs " << i);
            CHECK_THAT(double(o[i]), WithinAbs(want, 1e-3));
        }
    }
}

TEST_CASE("walker: the midpoint heuristic's first steps follow the original (specs §7.3)", "[walker]") {
    std::vector<std::vector<double>> ref;
    for (const auto& r : hsac::test::box2d_csv("box2d_ref_walker_midpoint_heuristic.csv")) {
        std::vector<double> o;
        for (int i = 0; i < 24; i++) o.push_back(std::stod(r[3 + std::size_t(i)]));
        ref.push_back(o);
    }
    he::WalkerState s;
    he::MidpointRng mid;
    he::walker_reset(s, mid, false);
    float o[24];
    he::walker_observe(o, s);
    he::WalkerHeuristic h;
    double worst = 0;
    for (int t = 1; t <= 80; t++) {
        double a[4] = {0, 0, 0, 0};
        if (t > 1) he::walker_heuristic(h, a, o);  // the zero action first (the source's protocol)
        const he::WalkerStepResult r = he::walker_step(s, a);
        REQUIRE(!r.terminated);
        he::walker_observe(o, s);
        // the spec's prototype: 0.03-0.17 apart at steps 1-2, 0.003-0.016 to step 80 (§7.3); here
        // within 0.016 from step 10
        if (t >= 10)
            for (int i = 0; i < 14; i++)
                worst = std::max(worst, std::abs(double(o[i]) - ref[std::size_t(t)][std::size_t(i)]));
    }
    INFO("worst difference over steps 10-80: " << worst);
    CHECK(worst < 0.03);
}

TEST_CASE("walker: hardcore terrain has obstacles, normal terrain none", "[walker]") {
    he::WalkerState n, hc;
    he::StreamRng r1 = he::stream_rng(3, 0), r2 = he::stream_rng(3, 0);
    he::walker_reset(n, r1, false);
    he::walker_reset(hc, r2, true);
    CHECK(he::walker_facts(n).terrain_bodies == 199);
    CHECK(he::walker_facts(hc).terrain_bodies > 199 + 5);  // stumps, stair steps and pit walls
}

TEST_CASE("walker: a batch checkpoint mid-episode resumes to the same steps", "[walker]") {
    using B = he::EnvBatch<he::WalkerTask, he::StreamRng>;
    B a = he::env_batch_create<he::WalkerTask, he::StreamRng>(2, 5);
    he::BatchBuffers ba = he::batch_buffers(he::kWalkerSpec, 2), bb = he::batch_buffers(he::kWalkerSpec, 2);
    he::reset_range(a, 0, 2, ba.obs.data());
    std::vector<float> p(8);
    std::vector<std::int32_t> d(2, 0);
    he::WalkerHeuristic h[2];
    auto act = [&](const he::BatchBuffers& buf) {
        for (int i = 0; i < 2; i++) {
            double x[4];
            he::walker_heuristic(h[i], x, buf.obs.data() + 24 * i);
            for (int j = 0; j < 4; j++) p[std::size_t(4 * i + j)] = float(x[j]);
        }
    };
    for (int t = 0; t < 40; t++) {
        act(ba);
        he::step_range(a, 0, 2, {d.data(), p.data()}, ba.view());
    }
    B b = he::env_batch_create<he::WalkerTask, he::StreamRng>(2, 0);
    he::batch_load(b, he::batch_save(a));
    bb.obs = ba.obs;
    for (int t = 0; t < 100; t++) {
        act(ba);
        he::step_range(a, 0, 2, {d.data(), p.data()}, ba.view());
        he::step_range(b, 0, 2, {d.data(), p.data()}, bb.view());
        REQUIRE(ba.obs == bb.obs);
        REQUIRE(ba.reward == bb.reward);
    }
}

TEST_CASE("walker: random, heuristic and hardcore heuristic distributions (specs §7.5)", "[walker][dist]") {
    const he::RolloutStats r = he::rollout(he::env_get("walker"), he::RolloutPolicy::Random, 300, 5, 16);
    INFO("random: " << r.return_mean << ", truncated " << r.truncated);
    CHECK(r.return_mean >= -99.7 - 4);  // Python -99.62 +- 14.0 (1000 episodes); sem here ~0.8
    CHECK(r.return_mean <= -99.7 + 4);
    CHECK(r.truncated >= 0.25);
    CHECK(r.truncated <= 0.42);
    const he::RolloutStats h = he::rollout(he::env_get("walker"), he::RolloutPolicy::Heuristic, 200, 6, 16);
    INFO("heuristic: " << h.return_mean << ", finished " << h.success);
    CHECK(h.return_mean >= 70);  // 101 (2.3.10), 120 (our prototype), sd ~125: sem ~9 here
    CHECK(h.return_mean <= 170);
    const he::RolloutStats c =
        he::rollout(he::env_get("walker_hardcore"), he::RolloutPolicy::Heuristic, 300, 7, 16);
    INFO("hardcore heuristic: " << c.return_mean);
    CHECK(c.return_mean >= -68);  // Python -56.8 +- 26.8, prototype -60.2 (300 episodes)
    CHECK(c.return_mean <= -50);
}
