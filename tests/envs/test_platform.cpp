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
