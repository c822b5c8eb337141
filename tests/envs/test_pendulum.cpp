#include <cmath>

#include "envs/batch.h"
#include "envs/pendulum.h"
#include "tests/support/catch.h"

namespace he = hsac::envs;
using Catch::Matchers::WithinRel;

TEST_CASE("pendulum: one step matches a hand-computed example", "[pendulum]") {
    // θ = 1, θ̇ = 0.5, u = 1.5: θ̇' = 0.5 + (15·sin 1 + 3·1.5)·0.05, θ' = 1 + θ̇'·0.05,
    // cost = 1² + 0.1·0.5² + 0.001·1.5² = 1.02725 (sin 1 = 0.8414709848078965)
    he::PendulumState s{1.0, 0.5};
    const he::PendulumStepResult r = he::pendulum_step(s, 1.5);
    CHECK_THAT(s.thdot, WithinRel(1.3561032386059224, 1e-14));
    CHECK_THAT(s.th, WithinRel(1.0678051619302961, 1e-14));
    CHECK_THAT(r.reward, WithinRel(-1.02725, 1e-14));
    float o[3];
    he::pendulum_observe(o, s);
    CHECK(o[0] == static_cast<float>(std::cos(s.th)));
    CHECK(o[1] == static_cast<float>(std::sin(s.th)));
    CHECK(o[2] == static_cast<float>(s.thdot));
}

TEST_CASE("pendulum: torque and speed clipping, angle normalisation", "[pendulum]") {
    // a torque of 5 acts as 2; from rest at θ = 0 the speed becomes 3·2·0.05 = 0.3
    he::PendulumState s{0.0, 0.0};
    const he::PendulumStepResult r = he::pendulum_step(s, 5.0);
    CHECK_THAT(s.thdot, WithinRel(0.3, 1e-14));
    CHECK_THAT(r.reward, WithinRel(-0.004, 1e-12));  // only 0.001·u² with u = 2
    // the speed is capped at 8
    he::PendulumState f{1.5, 7.99};
    he::pendulum_step(f, 2.0);
    CHECK(f.thdot == 8.0);
    // ((x + π) mod 2π) − π with a floored modulo
    const double pi = 3.141592653589793;
    CHECK_THAT(he::pendulum_angle_normalize(1.5 * pi), WithinRel(-0.5 * pi, 1e-14));
    CHECK_THAT(he::pendulum_angle_normalize(-1.5 * pi), WithinRel(0.5 * pi, 1e-14));
    CHECK(he::pendulum_angle_normalize(-pi) == -pi);
    CHECK_THAT(he::pendulum_angle_normalize(0.25), WithinRel(0.25, 1e-14));
}

TEST_CASE("pendulum: batch episodes last 200 steps and end truncated, never terminated",
          "[pendulum][batch]") {
    const int n = 3;
    auto b = he::env_batch_create<he::PendulumTask, he::StreamRng>(n, 11);
    auto buf = he::batch_buffers(he::kPendulumSpec, n);
    he::reset_range(b, 0, n, buf.obs.data());
    // reset draws θ ~ U(−π, π), θ̇ ~ U(−1, 1), and the first observation is (cos θ, sin θ, θ̇) of that
    // state (an angle recovered by atan2 from the observation would be within ±π whatever reset did)
    for (int i = 0; i < n; i++) {
        const he::PendulumState& s = b.state[i];
        CHECK(std::fabs(s.th) <= 3.141592653589793);
        CHECK(std::fabs(s.thdot) <= 1.0);
        CHECK(buf.obs[3 * i] == static_cast<float>(std::cos(s.th)));
        CHECK(buf.obs[3 * i + 1] == static_cast<float>(std::sin(s.th)));
        CHECK(buf.obs[3 * i + 2] == static_cast<float>(s.thdot));
    }
    CHECK(b.state[0].th != b.state[1].th);  // each env draws its own start
    const float params[n] = {0.5f, -1.0f, 1.0f};
    for (int t = 1; t <= 400; t++) {
        he::step_range(b, 0, n, {nullptr, params}, buf.view());
        for (int i = 0; i < n; i++) {
            REQUIRE_FALSE(buf.terminated[i]);
            REQUIRE(bool(buf.truncated[i]) == (t % 200 == 0));
            REQUIRE(buf.reward[i] <= 0.0f);
            REQUIRE(buf.reward[i] >= -(3.1416f * 3.1416f + 0.1f * 64 + 0.001f * 4));
            REQUIRE(std::fabs(buf.obs[3 * i + 2]) <= 8.0f);
        }
    }
}
