#include <algorithm>
#include <cstring>
#include <string>

#include "envs/platform.h"
#include "envs/reference.h"
#include "envs/rng.h"
#include "tests/support/catch.h"

namespace he = hsac::envs;

namespace {

const std::string kRef = HSAC_REFERENCE_DIR;

he::Reference platform_reference() {
    return he::load_reference(he::RefEnv::Platform, kRef + "/platform_traj.csv",
                              kRef + "/platform_episodes.csv");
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

TEST_CASE("platform: every reference step matches bit for bit replaying the recorded draws", "[platform]") {
    const he::Reference ref = platform_reference();
    const he::ReplayReport r = he::replay_reference(ref, he::ReplaySource::Draws);
    CHECK(r.episodes == 15);
    CHECK(r.steps == 65);
    require_clean(r);
}

TEST_CASE("platform: every reference step matches bit for bit from the episode's mt_key", "[platform]") {
    const he::Reference ref = platform_reference();
    const he::ReplayReport r = he::replay_reference(ref, he::ReplaySource::MtKey);
    CHECK(r.steps == 65);
    require_clean(r);
}

TEST_CASE("platform: every physics frame matches platform_frames.csv", "[platform][frames]") {
    const he::Reference ref = platform_reference();
    const he::CsvTable frames = he::read_csv(kRef + "/platform_frames.csv");
    const char* const names[] = {"player_x", "player_y",  "player_vx", "player_vy",
                                 "enemy1_x", "enemy1_dx", "enemy2_x",  "enemy2_dx"};
    std::size_t row = 0;
    long compared = 0;
    for (const auto& e : ref.episodes) {
        he::PlatformState s;
        he::platform_reset(s);
        for (std::size_t k = 1; k < e.steps.size(); k++) {
            const he::RefStep& st = e.steps[k];
            const double p = std::clamp(st.params[st.action], double(he::kPlatformSpec.action.low[st.action]),
                                        double(he::kPlatformSpec.action.high[st.action]));
            const double x_start = s.px;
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
                he::platform_frame(s, rng, st.action, p, x_start);
                CHECK(rng.all_consumed_cleanly());
                used += nd;
                const double got[8] = {s.px, s.py, s.vx, s.vy, s.ex[0], s.edx[0], s.ex[1], s.edx[1]};
                for (int i = 0; i < 8; i++) {
                    INFO("episode " << e.episode << " step " << st.step << " frame " << f << " " << names[i]);
                    REQUIRE(got[i] == std::stod(fr[frames.col(names[i])]));
                }
                compared++;
            }
            CHECK(used == st.draws.size());
        }
    }
    CHECK(row == frames.rows.size());
    CHECK(compared == 5196);
}

TEST_CASE("platform: reset observation, RUN length and the MP-DQN scalings", "[platform]") {
    he::PlatformState s;
    he::platform_reset(s);
    double o[9];
    he::platform_observe(o, s);
    const double expect[9] = {20.0 / 1055, 0, 230.0 / 1035, 0, 250.0 / 275, 1, 225.0 / 235, 0, 0};
    for (int i = 0; i < 9; i++) CHECK(o[i] == expect[i]);
    float m[9];
    he::platform_observe_mpdqn(m, s);
    for (int i = 0; i < 9; i++) CHECK(m[i] == static_cast<float>(2 * expect[i] - 1));
    // RUN at full power: 20 frames, no termination, speed capped at 70·0.99 after the move
    he::StreamRng rng = he::stream_rng(3, 0);
    const double params[3] = {30, 0, 0};
    const he::PlatformStepResult r = he::platform_step(s, rng, 0, params);
    CHECK(r.frames == 20);
    CHECK_FALSE(r.terminal);
    CHECK(s.vx <= 70 * 0.99);
    CHECK(r.reward == (s.px - 0) / 1035);
    // parameters: −1 → low, 1 → high, 0 → mid-range, all in float32
    const float lo[3] = {-1, -1, -1}, hi[3] = {1, 1, 1}, mid[3] = {0, 0, 0};
    double p[3];
    he::platform_unscale_params(p, lo);
    CHECK((p[0] == 0 && p[1] == 0 && p[2] == 0));
    he::platform_unscale_params(p, hi);
    CHECK((p[0] == 30 && p[1] == 720 && p[2] == 430));
    he::platform_unscale_params(p, mid);
    CHECK((p[0] == 15 && p[1] == 360 && p[2] == 215));
}
