#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "envs/goal.h"
#include "envs/reference.h"
#include "envs/rng.h"
#include "tests/support/catch.h"

namespace he = hsac::envs;

namespace {

const std::string kRef = HSAC_REFERENCE_DIR;

he::Reference goal_reference() {
    return he::load_reference(he::RefEnv::Goal, kRef + "/goal_traj.csv", kRef + "/goal_episodes.csv");
}

void require_clean(const he::ReplayReport& r) {
    if (r.any)
        FAIL_CHECK("first mismatch: episode " << r.first.episode << " step " << r.first.step << " column "
                                              << r.first.column << " expected " << r.first.expected << " got "
                                              << r.first.got);
    CHECK(r.mismatches == 0);
    CHECK(r.max_abs_diff == 0.0);
}

}  // namespace

TEST_CASE("goal: every reference step matches bit for bit replaying the recorded draws", "[goal]") {
    const he::ReplayReport r = he::replay_reference(goal_reference(), he::ReplaySource::Draws);
    CHECK(r.episodes == 15);
    CHECK(r.steps == 37);
    require_clean(r);
}

TEST_CASE("goal: every reference step matches bit for bit from the episode's mt_key", "[goal]") {
    const he::ReplayReport r = he::replay_reference(goal_reference(), he::ReplaySource::MtKey);
    require_clean(r);
}

TEST_CASE("goal: every physics frame matches goal_frames.csv", "[goal][frames]") {
    const he::Reference ref = goal_reference();
    const he::CsvTable frames = he::read_csv(kRef + "/goal_frames.csv");
    const char* const names[] = {"player_x", "player_y", "player_vx", "player_vy", "player_orient",
                                 "goalie_x", "goalie_y", "goalie_vx", "goalie_vy", "goalie_orient",
                                 "ball_x",   "ball_y",   "ball_vx",   "ball_vy"};
    std::size_t row = 0;
    long compared = 0;
    for (const auto& e : ref.episodes) {
        he::GoalState s;
        he::goal_reset_at(s, e.reset_draw);
        for (std::size_t k = 1; k < e.steps.size(); k++) {
            const he::RefStep& st = e.steps[k];
            const double kick_x = std::clamp(st.params[0], 0.0, 40.0);
            const double shoot_y = std::clamp(st.params[st.action == 2 ? 3 : 2], -7.01, 7.01);
            std::size_t used = 0;
            for (int f = 1; f <= st.frames; f++, row++) {
                REQUIRE(row < frames.rows.size());
                const auto& fr = frames.rows[row];
                REQUIRE(std::stoi(fr[frames.col("episode")]) == e.episode);
                REQUIRE(std::stoi(fr[frames.col("step")]) == st.step);
                REQUIRE(std::stoi(fr[frames.col("frame")]) == f);
                const std::size_t nd = std::stoul(fr[frames.col("n_draws")]);
                REQUIRE(used + nd <= st.draws.size());
                he::ReplayRng rng{st.draws.data() + used, nd};
                he::goal_frame(s, rng, st.action, kick_x, shoot_y);
                CHECK(rng.all_consumed_cleanly());
                used += nd;
                double got[14];
                he::goal_observe(got, s);
                for (int i = 0; i < 14; i++) {
                    INFO("episode " << e.episode << " step " << st.step << " frame " << f << " " << names[i]);
                    REQUIRE(got[i] == std::stod(fr[frames.col(names[i])]));
                }
                compared++;
            }
            CHECK(used == st.draws.size());
        }
    }
    CHECK(row == frames.rows.size());
    CHECK(compared == 1326);
}

TEST_CASE("goal: the seeding quirk, the time-limit step and the parameter scaling", "[goal]") {
    // env.seed(0) resets once: the first episode's y is the second uniform of gym's stream for seed 0
    const he::Reference ref = goal_reference();
    he::NumpyRng rng = he::numpy_rng_from_seed(0);
    he::GoalState s;
    he::goal_reset(s, rng);
    CHECK(s.p.y == ref.episodes[0].seed_reset_draw);
    he::goal_reset(s, rng);
    CHECK(s.p.y == ref.episodes[0].reset_draw);
    // the 100th step simulates nothing, draws nothing and ends with −goal_distance
    s.time = 99;
    const he::GoalState before = s;
    const std::uint64_t draws = rng.draws;
    const double params[4] = {20, 0, 0, 0};
    const he::GoalStepResult r = he::goal_step(s, rng, 0, params);
    CHECK(r.terminal);
    CHECK(r.time_limit);
    CHECK(r.frames == 0);
    CHECK(r.reward == -he::goal_distance(s));
    CHECK(rng.draws == draws);
    CHECK(s.b.x == before.b.x);
    // goal_distance quirk: past the goal line below the mouth it over-counts by 14.02
    s.b.x = 21;
    s.b.y = -8;
    CHECK(he::goal_distance(s) == 7.01 - -8.0);
    // parameters map [−1, 1] onto the float32 bounds
    const float lo[4] = {-1, -1, -1, -1}, hi[4] = {1, 1, 1, 1};
    double p[4];
    he::goal_unscale_params(p, lo);
    CHECK((p[0] == 0 && p[1] == -15 && p[2] == double(-7.01f) && p[3] == double(-7.01f)));
    he::goal_unscale_params(p, hi);
    CHECK((p[0] == 40 && p[1] == 15 && p[2] == double(7.01f) && p[3] == double(7.01f)));
}

TEST_CASE("goal: the atan2-free facing test never contradicts close()", "[goal]") {
    // directions concentrated around the ±π/8 boundary, orientations up to |o| = 1000 (never wrapped)
    std::mt19937_64 g(12);
    std::uniform_real_distribution<double> u(-1, 1);
    long sure = 0, agree_close = 0;
    for (int i = 0; i < 400000; i++) {
        const double o = i % 4 == 0 ? 1000 * u(g) : 4 * u(g);
        const double off = (i % 2 ? 3.141592653589793 / 8 : -3.141592653589793 / 8) + 1e-6 * u(g) * (i % 3);
        const double r = 0.01 + 20 * std::fabs(u(g));
        const double dx = r * std::cos(o + off), dy = r * std::sin(o + off);
        const bool exact = he::goal_close(o, dx, dy);
        if (he::goal_surely_close(o, dx, dy)) {
            sure++;
            REQUIRE(exact);
        }
        agree_close += exact;
    }
    CHECK(sure > 10000);  // the shortcut does fire, also near the boundary
    CHECK(agree_close > sure);
}

TEST_CASE("goal: a ball past the net inside the mouth ends the episode with reward +0, not -0", "[goal]") {
    // the original's goal_distance is the integer 0 there, so −goal_distance is 0 (its files write "0")
    he::GoalState s;
    he::goal_reset_at(s, 0.0);
    s.b = {22.6, 1.0, 0.0, 0.0, 0.0};  // beyond the 2.44-deep net, |y| ≤ 7.01: out of the field
    // facing the ball but out of reach: a dash (3 uniforms), the keeper's move (3), the catch draw
    const std::vector<he::Draw> d = {{'U', 0.0}, {'U', 0.0}, {'U', 0.0}, {'U', 0.0},
                                     {'U', 0.0}, {'U', 0.0}, {'R', 0.5}};
    he::ReplayRng rng = he::replay_rng(d);
    const he::GoalFrame f = he::goal_frame(s, rng, 1, 0.0, 0.0);
    CHECK(f.end);
    CHECK(f.reward == 0.0);
    CHECK_FALSE(std::signbit(f.reward));
    CHECK(rng.all_consumed_cleanly());
    CHECK(he::goal_penalty(s) == -he::goal_distance(s));
}
