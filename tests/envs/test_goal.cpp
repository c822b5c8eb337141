#include <string>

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
