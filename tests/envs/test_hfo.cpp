// mini-HFO against the rules of ../shared/specs/hfo.md: the physics of one cycle against hand-computed
// values (§11), kick, dash and turn edge cases, the posts, stamina, the referee, the reward recomputed
// from the features (§7), the start distribution, feature ranges, and determinism through the batch.
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "envs/batch.h"
#include "envs/hfo.h"
#include "envs/registry.h"
#include "envs/rng.h"
#include "envs/rollout.h"
#include "tests/support/catch.h"

namespace he = hsac::envs;
using Catch::Matchers::WithinAbs;

namespace {

constexpr double kPi = 3.14159265358979323846;

// a deterministic state (HFO --deterministic): player at (x, y) facing `body` degrees, ball at rest at
// (bx, by), full stamina, no trial history
he::HfoState det_state(double x, double y, double body_deg, double bx, double by) {
    he::HfoState s{};
    s.opt.noise = false;
    s.px = x;
    s.py = y;
    s.body = body_deg * kPi / 180;
    s.bx = bx;
    s.by = by;
    s.stamina = 8000;
    s.effort = 1;
    s.recovery = 1;
    s.first_step = 1;
    return s;
}

he::HfoStepResult step(he::HfoState& s, int action, double power, double direction) {
    he::StreamRng rng = he::stream_rng(0, 0);
    return he::hfo_step(s, rng, {action, power, direction});
}

double deg(double rad) {
    return rad * 180 / kPi;
}

}  // namespace

TEST_CASE("hfo: a full-power dash from rest moves 0.6, 0.84, 0.936 ... toward 1.0 per cycle (§11)", "[hfo]") {
    he::HfoState s = det_state(10, 0, 0, 40, 20);
    const double expect[] = {0.6, 0.84, 0.936, 0.9744};
    for (double e : expect) {
        const double x0 = s.px;
        step(s, 0, 100, 0);
        CHECK_THAT(s.px - x0, WithinAbs(e, 1e-12));
        CHECK_THAT(s.py, WithinAbs(0, 1e-12));
    }
    for (int i = 0; i < 30; i++) step(s, 0, 100, 0);
    const double x0 = s.px;
    step(s, 0, 100, 0);
    CHECK_THAT(s.px - x0, WithinAbs(1.0, 1e-9));
    CHECK_THAT(s.pvx, WithinAbs(0.4, 1e-9));  // the stored, decayed speed
    CHECK(s.stamina == 8000 - 35 * 55);       // 100 per dash, 45 recovered per cycle
}

TEST_CASE("hfo: dash directions snap to multiples of 45 degrees, with the side and back rates (§3.1)",
          "[hfo]") {
    auto after = [](double dir) {
        he::HfoState s = det_state(20, 0, 0, 40, 20);
        step(s, 0, 100, dir);
        return s;
    };
    const he::HfoState d30 = after(30), d45 = after(45), d20 = after(20), d0 = after(0);
    CHECK(d30.px == d45.px);
    CHECK(d30.py == d45.py);
    CHECK(d20.px == d0.px);
    CHECK(d20.py == d0.py);
    // rate 0.7 at 45°, 0.4 at 90°, 0.5 at 135°, 0.6 at 180° (y points down: +45° is toward +y)
    CHECK_THAT(std::hypot(d45.px - 20, d45.py), WithinAbs(0.6 * 0.7, 1e-12));
    CHECK(d45.py > 0);
    CHECK_THAT(std::hypot(after(90).px - 20, after(90).py), WithinAbs(0.6 * 0.4, 1e-12));
    CHECK_THAT(std::hypot(after(135).px - 20, after(135).py), WithinAbs(0.6 * 0.5, 1e-12));
    CHECK_THAT(after(180).px - 20, WithinAbs(-0.6 * 0.6, 1e-12));
    CHECK_THAT(after(-180).px - 20, WithinAbs(-0.6 * 0.6, 1e-12));
    // 22.5 is half way: round half to even gives 0; 67.5 gives 90
    CHECK(after(22.5).py == d0.py);
    CHECK(after(67.5).py == after(90).py);
}

TEST_CASE("hfo: dash power, backward dashes and stamina exhaustion (§3.1, §4.4)", "[hfo]") {
    // power is clipped to [-100, 100]; a backward dash spends twice its power and moves backwards
    he::HfoState s = det_state(20, 0, 0, 40, 20);
    step(s, 0, 250, 0);
    CHECK_THAT(s.px - 20, WithinAbs(0.6, 1e-12));
    s = det_state(20, 0, 0, 40, 20);
    step(s, 0, -100, 0);
    CHECK_THAT(s.px - 20, WithinAbs(-0.6, 1e-12));
    CHECK(s.stamina == 8000 - 200 + 45);
    // 30 stamina left: 30 + 50 extra can be spent, so the dash runs at power 80
    s = det_state(20, 0, 0, 40, 20);
    s.stamina = 30;
    step(s, 0, 100, 0);
    CHECK_THAT(s.px - 20, WithinAbs(0.48, 1e-12));
    CHECK(s.stamina == 0 + 0.998 * 45);  // at most 0.3 × 8000: recovery has dropped
    // constant full-power dashing: -55 per cycle; effort and recovery first drop on the cycle whose
    // stamina after the dash is at most 0.3 × 8000 (the 101st)
    s = det_state(-100, 0, 180, 40, 20);
    for (int i = 0; i < 100; i++) step(s, 0, 100, 0);
    CHECK(s.effort == 1.0);
    CHECK(s.recovery == 1.0);
    step(s, 0, 100, 0);
    CHECK_THAT(s.effort, WithinAbs(0.995, 1e-15));
    CHECK_THAT(s.recovery, WithinAbs(0.998, 1e-15));
    CHECK(s.stamina == 8000 - 100 * 55 - 100 + 0.998 * 45);
}

TEST_CASE("hfo: the client conserves dash power only when the speed cap would bind (§3.1.6)", "[hfo]") {
    he::HfoState a = det_state(20, 0, 0, 40, 20);
    a.pvx = 0.9;  // a stored speed above what dashing reaches: 0.9 + 0.6 would exceed 1.05
    a.stamina = 4000;
    he::HfoState b = a;
    b.opt.conserve_dash_power = false;
    step(a, 0, 100, 0);
    step(b, 0, 100, 0);
    CHECK(a.px == b.px);  // the same move (capped at 1.05 either way) ...
    CHECK_THAT(a.px - 20, WithinAbs(1.05, 1e-12));
    CHECK(a.stamina > b.stamina);  // ... for less stamina: power 25 instead of 100
    CHECK_THAT(4000 + 45 - a.stamina, WithinAbs(25, 1e-9));
}

TEST_CASE("hfo: a full kick of a ball dead ahead at gap 0 leaves at 2.7, then decays by 0.94 (§11)",
          "[hfo]") {
    he::HfoState s = det_state(10, 0, 0, 10.385, 0);
    step(s, 2, 100, 0);
    CHECK(s.kick_refused == 0);
    CHECK_THAT(s.bx - 10.385, WithinAbs(2.7, 1e-12));
    double v = 2.7;
    for (int i = 0; i < 5; i++) {
        const double x0 = s.bx;
        step(s, 1, 0, 0);
        v *= 0.94;
        CHECK_THAT(s.bx - x0, WithinAbs(v, 1e-12));
    }
    // rolled from rest it would go 2.7 / (1 − 0.94) = 45 m
    for (int i = 0; i < 1000; i++) step(s, 1, 0, 0);
    CHECK_THAT(s.bx - 10.385, WithinAbs(45, 1e-9));
}

TEST_CASE("hfo: kick power falls with the ball's angle and gap; the client refuses past 1.03 m (§3.3)",
          "[hfo]") {
    // ball behind (dir_diff = π) at gap 0.35: factor 1 − 0.25 − 0.25·0.35/0.7 = 0.625
    he::HfoState s = det_state(10, 0, 0, 10 - 0.385 - 0.35, 0);
    step(s, 2, 100, 180);
    CHECK_THAT(s.bx - (10 - 0.735), WithinAbs(-2.7 * 0.625, 1e-12));
    // gap 0.7 (the server's kickable limit, factor 0.5): the client's world model already says not
    // kickable, so nothing is sent and feature 58 reports the failure
    s = det_state(10, 0, 0, 10 - 1.085, 0);
    step(s, 2, 100, 180);
    CHECK(s.kick_refused == 1);
    CHECK(s.bx == 10 - 1.085);
    double f[he::kHfoObsDim];
    he::hfo_features(f, s);
    CHECK(f[58] == -1);
    CHECK(f[12] == -1);
    step(s, 1, 0, 0);
    he::hfo_features(f, s);
    CHECK(f[58] == 1);
    // a kick adds to the ball's velocity: kicking a rolling ball forward adds 2.7 (capped at 3.0)
    s = det_state(10, 0, 0, 10.385, 0);
    s.bvx = 1.0;
    step(s, 2, 100, 0);
    CHECK_THAT(s.bx - 10.385, WithinAbs(3.0, 1e-12));
}

TEST_CASE("hfo: a turn of 180 at speed 0.4 turns the body by 60 degrees; standing, by 180 (§11)", "[hfo]") {
    he::HfoState s = det_state(10, 0, 0, 40, 20);
    s.pvx = 0.4;
    step(s, 1, 0, 180);
    CHECK_THAT(deg(s.body), WithinAbs(60, 1e-12));
    s = det_state(10, 0, 0, 40, 20);
    step(s, 1, 0, 170);
    step(s, 1, 0, 20);
    CHECK_THAT(deg(s.body), WithinAbs(-170, 1e-12));  // normalised to (−180, 180]
    // with noise, a standing turn of 90 lands within ±10 %
    he::StreamRng rng = he::stream_rng(3, 0);
    for (int i = 0; i < 200; i++) {
        he::HfoState n = det_state(10, 0, 0, 40, 20);
        n.opt.noise = true;
        he::hfo_step(n, rng, {1, 0, 90});
        CHECK(deg(n.body) >= 81 - 1e-9);
        CHECK(deg(n.body) <= 99 + 1e-9);
    }
}

TEST_CASE("hfo: goal-line crossings inside and outside the mouth, and the one-cycle OOB lag (§11)", "[hfo]") {
    // (52.4, 3.0) → (53.0, 3.2) crosses x = 52.585 at y ≈ 3.06: a goal
    he::HfoState s = det_state(30, 0, 0, 52.4, 3.0);
    s.bvx = 0.6;
    s.bvy = 0.2;
    he::HfoStepResult r = step(s, 1, 0, 0);
    CHECK(r.status == he::HfoStatus::Goal);
    CHECK_THAT(s.bx, WithinAbs(53.0, 1e-12));
    // (52.4, 8.0) → (53.0, 8.0): crossing at |y| = 8 > 7.07, no goal; the next cycle is OOB
    s = det_state(30, 0, 0, 52.4, 8.0);
    s.bvx = 0.6;
    r = step(s, 1, 0, 0);
    CHECK(r.status == he::HfoStatus::InGame);
    r = step(s, 1, 0, 0);
    CHECK(r.status == he::HfoStatus::OutOfBounds);
    // without the lag the first cycle already ends it
    s = det_state(30, 0, 0, 52.4, 8.0);
    s.bvx = 0.6;
    s.opt.oob_lag = false;
    CHECK(step(s, 1, 0, 0).status == he::HfoStatus::OutOfBounds);
    // the side line: y > 34
    s = det_state(30, 0, 0, 20, 33.9);
    s.bvy = 0.5;
    CHECK(step(s, 1, 0, 0).status == he::HfoStatus::InGame);
    CHECK(step(s, 1, 0, 0).status == he::HfoStatus::OutOfBounds);
}

TEST_CASE("hfo: the goal posts reflect the ball and the player elastically (§4.3)", "[hfo]") {
    // ball at (51.5, 7.07) rolling +x at 1.0 meets the post's disc (0.06 + 0.085) at x = 52.295
    // after 0.795 of the move and comes back the remaining 0.205
    he::HfoState s = det_state(30, 0, 0, 51.5, 7.07);
    s.bvx = 1.0;
    step(s, 1, 0, 0);
    CHECK_THAT(s.bx, WithinAbs(52.295 - 0.205, 1e-12));
    CHECK_THAT(s.by, WithinAbs(7.07, 1e-12));
    CHECK_THAT(s.bvx, WithinAbs(-0.94, 1e-12));
    CHECK(s.col_post == 0);  // the flag is the player's (feature 11)
    // an oblique hit keeps the speed; the velocity turns away from the post
    s = det_state(30, 0, 0, 51.5, 7.0);
    s.bvx = 1.0;
    s.bvy = 0.0;
    step(s, 1, 0, 0);
    CHECK_THAT(std::hypot(s.bvx, s.bvy), WithinAbs(0.94, 1e-12));
    CHECK(s.bvx < 0);
    CHECK(s.bvy < 0);
    CHECK(std::hypot(s.bx - 52.44, s.by - 7.07) >= 0.145 - 1e-12);
    // the player running into a post stops at its disc (0.06 + 0.3) and the flag is set
    s = det_state(51.9, -7.07, 0, 30, 20);
    step(s, 0, 100, 0);
    CHECK(s.col_post == 1);
    CHECK(std::hypot(s.px - 52.44, s.py + 7.07) >= 0.36 - 1e-12);
    double f[he::kHfoObsDim];
    he::hfo_features(f, s);
    CHECK(f[11] == 1);
    // a player already overlapping is pushed out first
    s = det_state(52.3, 7.07, 0, 30, 20);
    step(s, 1, 0, 0);
    CHECK(std::hypot(s.px - 52.44, s.py - 7.07) >= 0.36 - 1e-12);
}

TEST_CASE("hfo: running into the ball separates both to 0.385 and reverses them times 0.1 (§4.2)", "[hfo]") {
    he::HfoState s = det_state(10, 0, 0, 10.9, 0);
    step(s, 0, 100, 0);  // the player moves 0.6 to 10.6, inside 0.385 of the ball
    CHECK(s.col_ball == 1);
    CHECK_THAT(s.bx - s.px, WithinAbs(0.385, 1e-9));
    CHECK_THAT(0.5 * (s.bx + s.px), WithinAbs(0.5 * (10.9 + 10.6), 1e-12));
    CHECK_THAT(s.pvx, WithinAbs(0.6 * 0.4 * -0.1, 1e-12));
    CHECK(s.bvx == 0);
    double f[he::kHfoObsDim];
    he::hfo_features(f, s);
    CHECK(f[9] == 1);
    CHECK(f[12] == 1);  // kickable
}

TEST_CASE("hfo: an untouched ball ends the trial after 101 cycles, the trial after 500 (§5.2)", "[hfo]") {
    he::HfoState s = det_state(10, 0, 0, 30, 0);
    int cycles = 0;
    he::HfoStepResult r{};
    do {
        r = step(s, 1, 0, 0);
        cycles++;
    } while (r.status == he::HfoStatus::InGame && cycles < 1000);
    CHECK(r.status == he::HfoStatus::OutOfTime);
    CHECK(!r.trial_over);
    CHECK(cycles >= 101);
    CHECK(cycles <= 102);
    // touching the ball resets the counter: a player next to it reaches the 500-cycle limit instead
    s = det_state(10, 0, 0, 10.5, 0);
    cycles = 0;
    do {
        r = step(s, 1, 0, 0);
        cycles++;
    } while (r.status == he::HfoStatus::InGame && cycles < 1000);
    CHECK(r.status == he::HfoStatus::OutOfTime);
    CHECK(r.trial_over);
    CHECK(cycles == he::kHfoTrialCycles);
}

TEST_CASE("hfo: start states follow HFORef's distribution (§5.1)", "[hfo]") {
    he::StreamRng rng = he::stream_rng(7, 0);
    he::HfoState s{};
    s.body = 1.25;
    double min_bx = 1e9, max_bx = -1e9, min_by = 1e9, max_by = -1e9;
    for (int i = 0; i < 2000; i++) {
        he::hfo_reset(s, rng);
        CHECK(s.bx >= 0);
        CHECK(s.bx <= 10.5);
        CHECK(std::fabs(s.by) <= 0.8 * 34);
        CHECK(s.px >= -0.1);
        CHECK(s.px <= 52.5);
        CHECK(std::fabs(s.py) <= 0.8 * 34);
        CHECK(s.body == 1.25);  // carried over
        CHECK(s.stamina == 8000);
        CHECK(s.bvx == 0);
        min_bx = std::min(min_bx, s.bx);
        max_bx = std::max(max_bx, s.bx);
        min_by = std::min(min_by, s.by);
        max_by = std::max(max_by, s.by);
    }
    CHECK(min_bx < 0.1);
    CHECK(max_bx > 10.4);
    CHECK(min_by < -27);
    CHECK(max_by > 27);
    // the midpoint draw picks offset (−1, −1): player at ball + 10.5 (0.5 − 1, 0.5 − 1)
    he::MidpointRng mid;
    he::hfo_reset(s, mid);
    CHECK(s.bx == 5.25);
    CHECK(s.by == 0);
    CHECK(s.px == 0);
    CHECK(s.py == -5.25);
    s.opt.random_body_angle = true;
    he::hfo_reset(s, rng);
    CHECK(s.body != 1.25);
}

namespace {

// §7 recomputed from the float features alone, the way gym-soccer reads them
struct FeatureReward {
    bool first = true, got_kickable = false;
    double prox = 0, kick = 0, bdg = 0;

    double operator()(const double* f, bool holder, bool goal) {
        const double ball_dist = 1 - f[53], goal_dist = 1 - f[15];
        double ba = std::acos(f[52]), ga = std::acos(f[14]);
        if (f[51] < 0) ba = -ba;
        if (f[13] < 0) ga = -ga;
        const double alpha = std::max(ba, ga) - std::min(ba, ga);
        const double d = std::sqrt(ball_dist * ball_dist + goal_dist * goal_dist -
                                   2 * ball_dist * goal_dist * std::cos(alpha));
        double r = 0;
        if (!first) {
            r = f[53] - prox;
            if (f[12] - kick >= 1 && !got_kickable) {
                r += 1;
                got_kickable = true;
            }
            if (holder) r += 3 * (bdg - d);
            if (goal) r += 5;
        }
        first = false;
        prox = f[53];
        kick = f[12];
        bdg = d;
        return r;
    }
};

}  // namespace

TEST_CASE("hfo: the scripted walk, dribble and shoot episode earns the reward of §7, step by step", "[hfo]") {
    // deterministic physics; the agent walks to a ball 20 m away, dribbles it with small kicks, then shoots
    he::HfoState s = det_state(20, 5, 0, 30, 0);
    he::StreamRng rng = he::stream_rng(0, 0);
    FeatureReward expect;
    double total = 0, total_expect = 0;
    int dribbles = 0, steps = 0;
    he::HfoStepResult r{};
    bool touched = false;
    do {
        double f[he::kHfoObsDim];
        he::hfo_features(f, s);
        std::int32_t a = 0;
        float p[5];
        float obs[he::kHfoObsDim];
        for (int i = 0; i < he::kHfoObsDim; i++) obs[i] = static_cast<float>(f[i]);
        he::hfo_heuristic(&a, p, obs);
        double params[5];
        he::hfo_unscale_params(params, p);
        he::HfoCommand c = he::hfo_command(a, params);
        if (a == 2 && s.bx < 40) c.power = 20, dribbles++;  // dribble until 12.5 m out
        r = he::hfo_step(s, rng, c);
        touched |= s.holder != 0;
        he::hfo_features(f, s);
        const double e = expect(f, s.holder != 0, r.status == he::HfoStatus::Goal);
        CHECK_THAT(r.reward, WithinAbs(e, 1e-9));
        total += r.reward;
        total_expect += e;
        steps++;
    } while (r.status == he::HfoStatus::InGame && steps < 500);
    CHECK(r.status == he::HfoStatus::Goal);
    CHECK(touched);
    CHECK(dribbles >= 3);
    CHECK_THAT(total, WithinAbs(total_expect, 1e-9));
    // the sum telescopes: (prox_T − prox_1) + 1 + 3 (ball-goal distance before the first touch − at the
    // end) + 5 ≈ 9 for a walk of about 9 m and a ball about 22 m from the goal
    CHECK(total > 7);
    CHECK(total < 11);
}

TEST_CASE("hfo: gym-soccer pays the terminal step's deltas, dqn-hfo's option zeroes them (§7)", "[hfo]") {
    auto last_reward = [](bool zero) {
        he::HfoState s = det_state(52.0, 3.0, 0, 52.4, 3.0);
        s.opt.zero_terminal_deltas = zero;
        s.holder = 1;
        step(s, 1, 0, 0);  // the first step stores the features
        s.bvx = 0.6;
        return step(s, 1, 0, 0).reward;
    };
    const double gym = last_reward(false), dqn = last_reward(true);
    CHECK(dqn == 5.0);
    // the ball moved 0.6 m away from the agent and from the goal centre (52.5, 0): 5 less both deltas
    const double away = 2 * 0.6 / 85.90838141105378;
    CHECK(gym < 5.0 - away);
    CHECK(gym > 5.0 - away - 3 * 2 * 0.6 / 85.90838141105378);
}

namespace {

// n envs of the registered hfo, reset from `seed`, with their outputs and one action row each
struct HfoBatch {
    const he::EnvInfo& env = he::env_get("hfo");
    int n;
    std::unique_ptr<he::AnyBatch> b;
    he::BatchBuffers buf;
    std::vector<std::int32_t> d;
    std::vector<float> p;

    HfoBatch(int envs, std::uint64_t seed)
        : n(envs),
          b(env.create(envs, seed)),
          buf(he::batch_buffers(*env.spec, envs)),
          d(std::size_t(envs)),
          p(std::size_t(envs) * 5) {
        b->reset_range(0, n, buf.obs.data());
    }
};

}  // namespace

TEST_CASE("hfo: all 59 features stay in [-1, 1] over random rollouts; 58 drops the last (§6)", "[hfo]") {
    HfoBatch h(16, 11);
    CHECK(h.env.spec->obs_dim == 59);
    CHECK(h.env.spec->action.num_params == 5);
    const int n = h.n;
    auto& d = h.d;
    auto& buf = h.buf;
    auto& p = h.p;
    he::StreamRng rng = he::stream_rng(11, 99);
    long ends = 0, nonfinite = 0;
    float lo = 0, hi = 0;
    for (int t = 0; t < 3000; t++) {
        for (int i = 0; i < n; i++) {
            d[std::size_t(i)] = static_cast<std::int32_t>(rng.integers(0, 3));
            for (int j = 0; j < 5; j++) p[std::size_t(i * 5 + j)] = static_cast<float>(rng.uniform(-1, 1));
        }
        h.b->step_range(0, n, {d.data(), p.data()}, buf.view());
        for (float v : buf.obs) {
            lo = std::min(lo, v);
            hi = std::max(hi, v);
            nonfinite += !std::isfinite(v);
        }
        for (int i = 0; i < n; i++) ends += buf.terminated[std::size_t(i)] + buf.truncated[std::size_t(i)];
    }
    CHECK(nonfinite == 0);
    CHECK(lo >= -1.0f);
    CHECK(hi <= 1.0f);
    CHECK(ends > 100);
    he::HfoState s = det_state(10, 0, 30, 20, 5);
    float o59[59], o58[59] = {};
    he::HfoTaskT<59>::observe(o59, s);
    he::HfoTaskT<58>::observe(o58, s);
    CHECK(std::memcmp(o59, o58, 58 * sizeof(float)) == 0);
    CHECK(he::HfoTaskT<58>::spec.obs_dim == 58);
}

TEST_CASE("hfo: a batch replays bit for bit from its seed, at any slicing, and through a checkpoint",
          "[hfo]") {
    const int n = 6, steps = 700;
    auto run = [&](int slices, bool reload, std::vector<float>& obs_log, std::vector<float>& rew_log) {
        HfoBatch h(n, 5);
        const he::EnvInfo& env = h.env;
        auto& b = h.b;
        auto& buf = h.buf;
        auto& d = h.d;
        auto& p = h.p;
        he::StreamRng rng = he::stream_rng(5, 1000);
        for (int t = 0; t < steps; t++) {
            if (reload && t == steps / 2) {
                // mid-episode: a fresh batch from the saved bytes goes on with the same steps
                const std::string bytes = b->save();
                auto fresh = env.create(n, 99);
                fresh->load(bytes);
                b = std::move(fresh);
            }
            for (int i = 0; i < n; i++) {
                // the scripted policy with random interruptions: episodes that score and that fail
                he::hfo_heuristic(&d[std::size_t(i)], &p[std::size_t(i) * 5],
                                  &buf.obs[std::size_t(i) * std::size_t(env.spec->obs_dim)]);
                if (rng.uniform(0, 1) < 0.3)
                    d[std::size_t(i)] = static_cast<std::int32_t>(rng.integers(0, 3));
            }
            const int per = (n + slices - 1) / slices;
            for (int lo = 0; lo < n; lo += per)
                b->step_range(lo, std::min(n, lo + per), {d.data(), p.data()}, buf.view());
            obs_log.insert(obs_log.end(), buf.obs.begin(), buf.obs.end());
            rew_log.insert(rew_log.end(), buf.reward.begin(), buf.reward.end());
        }
    };
    std::vector<float> o1, r1, o2, r2, o3, r3;
    run(1, false, o1, r1);
    run(3, false, o2, r2);
    run(2, true, o3, r3);
    REQUIRE(o1.size() == o2.size());
    REQUIRE(o1.size() == o3.size());
    CHECK(std::memcmp(o1.data(), o2.data(), o1.size() * sizeof(float)) == 0);
    CHECK(std::memcmp(r1.data(), r2.data(), r1.size() * sizeof(float)) == 0);
    CHECK(std::memcmp(o1.data(), o3.data(), o1.size() * sizeof(float)) == 0);
    CHECK(std::memcmp(r1.data(), r3.data(), r1.size() * sizeof(float)) == 0);
    double goals = 0;
    for (float v : r1) goals += v > 4.0f;
    CHECK(goals > 0);
}

TEST_CASE("hfo: a checkpointed state that is not physical is refused", "[hfo]") {
    he::HfoState s = det_state(10, 0, 0, 20, 5);
    CHECK(he::HfoTask::valid(s));
    he::HfoState bad = s;
    bad.bvx = std::nan("");
    CHECK(!he::HfoTask::valid(bad));
    bad = s;
    bad.stamina = 9000;
    CHECK(!he::HfoTask::valid(bad));
    bad = s;
    bad.cycle = 500;
    CHECK(!he::HfoTask::valid(bad));
    bad = s;
    const unsigned char two = 2;
    std::memcpy(&bad.holder, &two, 1);
    CHECK(!he::HfoTask::valid(bad));
}

TEST_CASE("hfo: the scripted baseline scores on most trials (P(goal) over 500 episodes)", "[hfo][dist]") {
    const he::RolloutStats st = he::rollout(he::env_get("hfo"), he::RolloutPolicy::Heuristic, 500, 0, 8);
    WARN("hfo heuristic: P(goal) " << st.success << ", return " << st.return_mean << ", length "
                                   << st.length_mean);
    CHECK(st.success > 0.5);
    const he::RolloutStats rnd = he::rollout(he::env_get("hfo"), he::RolloutPolicy::Random, 500, 0, 8);
    CHECK(rnd.success < 0.05);
}
