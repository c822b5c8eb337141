// drift-drive (specs/drive.md): the car model against §2.2's derived numbers, the generator against
// §3.1's measured statistics, the projection's window, and §5.3's reading that hairpins tighter than
// the steering lock's circle need the hand brake.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include "envs/drive.h"
#include "envs/registry.h"
#include "envs/rng.h"

using namespace hsac::envs;

namespace {

constexpr double kPi = 3.141592653589793;

DriveCar at_rest() {
    return {0, 0, 0, 0, 0, 0, 0, 0};
}

// seconds of full throttle from rest until u reaches v (or -1)
double time_to(double v) {
    DriveCar c = at_rest();
    const DriveCarParams p;
    for (int k = 1; k <= 20 * 60; k++) {
        drive_car_step(c, p, 1, 0, false);
        if (c.u >= v) return 0.05 * k;
    }
    return -1;
}

// a corner of §5.3: a 200 m straight, the arc, a 60 m straight; the car enters at 40 m/s
std::unique_ptr<DriveState> corner(double radius, double angle_deg) {
    auto s = std::make_unique<DriveState>();
    const DriveSegment segs[] = {{200, 0, 0}, {0, radius, angle_deg * kPi / 180}, {60, 0, 0}};
    REQUIRE(drive_path_from_segments(s->path, segs, 3, 0));
    s->mode = DriveMode::Evaluate;
    drive_start(*s, 0, 40);
    return s;
}

struct CornerRun {
    bool finished;
    double seconds;
    int hb_steps;
};

CornerRun drive_corner(double radius, double angle_deg, const DriveControllerParams& k) {
    auto s = corner(radius, angle_deg);
    for (;;) {
        const DriveCommand c = drive_controller(*s, k);
        const DriveStepResult r = drive_step(*s, c.accel, c.steer, c.hand_brake);
        if (r.outcome != DriveOutcome::Running)
            return {r.outcome == DriveOutcome::Finished, 0.05 * s->steps, s->hb_steps};
    }
}

DriveControllerParams sample_controller(StreamRng& r, bool hand_brake) {
    DriveControllerParams k;
    k.lookahead_s = r.uniform(0.2, 0.8);
    k.lookahead_min = r.uniform(2, 8);
    k.lat_acc = r.uniform(4, 10);
    k.brake_acc = r.uniform(3, 8);
    k.counter_steer = r.uniform(0, 1.5);
    k.hand_brake = hand_brake;
    k.hb_lookahead = r.uniform(3, 28);
    k.hb_on = r.uniform(0.2, 1.5);
    k.hb_off = r.uniform(0.05, k.hb_on);
    k.hb_min_speed = r.uniform(2, 10);
    return k;
}

}  // namespace

TEST_CASE("drive: the car's top speed, 0-100 km/h and braking distance are section 2.2's", "[envs][drive]") {
    // top speed: full throttle for two minutes
    DriveCar c = at_rest();
    const DriveCarParams p;
    for (int k = 0; k < 20 * 120; k++) drive_car_step(c, p, 1, 0, false);
    CHECK(c.u == Approx(58.0).epsilon(0.02));
    CHECK(time_to(100 / 3.6) == Approx(10.0).epsilon(0.02));
    // foot brake from 100 km/h to rest
    c = at_rest();
    c.u = 100 / 3.6;
    double x0 = c.x;
    for (int k = 0; k < 20 * 20 && c.u > 0.05; k++) drive_car_step(c, p, -1, 0, false);
    CHECK(c.u <= 0.05);
    CHECK(c.x - x0 == Approx(54.0).epsilon(0.03));
    // and a straight line keeps its heading exactly
    CHECK(c.psi == 0);
    CHECK(c.y == 0);
}

TEST_CASE("drive: at 3 m/s on full lock the centre of gravity circles at 8.5 m", "[envs][drive]") {
    DriveCar c = at_rest();
    c.u = 3;
    const DriveCarParams p;
    // a speed hold on the throttle; 30 s to settle
    for (int k = 0; k < 20 * 30; k++) drive_car_step(c, p, std::clamp(2.0 * (3 - c.u), 0.0, 1.0), 1, false);
    const double speed = std::hypot(c.u, c.v);
    CHECK(speed == Approx(3.0).epsilon(0.02));
    CHECK(speed / c.r == Approx(8.55).epsilon(0.02));
}

namespace {

// the car after 30 s at full lock, the throttle holding the forward speed near `speed`
DriveCar on_lock(const DriveCarParams& p, double speed) {
    DriveCar c = at_rest();
    c.u = speed;
    for (int k = 0; k < 20 * 30; k++)
        drive_car_step(c, p, std::clamp(2.0 * (speed - c.u), -1.0, 1.0), 1, false);
    REQUIRE(c.u == Approx(speed).epsilon(0.05));
    return c;
}

// the radius (m) of the centre of gravity's path there: |velocity| / yaw rate
double lock_circle(const DriveCarParams& p, double speed) {
    const DriveCar c = on_lock(p, speed);
    return std::hypot(c.u, c.v) / c.r;
}

}  // namespace

TEST_CASE("drive: kinematic_low_speed keeps a crawling car on its turning circle",
          "[envs][drive][low_speed]") {
    const DriveCarParams spec;
    DriveCarParams kin;
    kin.kinematic_below = kin.u_eff_min;
    // the spec's model: below u_eff_min the slip angles see 2 m/s, so the yaw rate stays that of
    // 2 m/s and the circle shrinks with the speed (what the option is for)
    CHECK(lock_circle(spec, 2.0) == Approx(8.5).epsilon(0.02));
    CHECK(lock_circle(spec, 1.0) < 5.0);
    CHECK(lock_circle(spec, 0.3) < 2.5);
    // kinematic: v = b r and r = u tan δmax / L, a circle of sqrt((L / tan δmax)² + b²) = 8.52 m, at
    // any crawl and through the band up to 3 m/s
    const double L = kin.a + kin.b, circle = std::hypot(L / std::tan(kin.delta_max), kin.b);
    for (double v : {0.3, 0.5, 1.0, 1.5, 1.9}) {
        INFO("speed " << v);
        const DriveCar c = on_lock(kin, v);
        CHECK(c.r == Approx(c.u * std::tan(kin.delta_max) / L).epsilon(1e-9));
        CHECK(c.v == Approx(kin.b * c.r).epsilon(1e-9));
    }
    for (double v : {0.3, 1.0, 2.0, 2.5}) {
        INFO("speed " << v);
        CHECK(lock_circle(kin, v) == Approx(circle).epsilon(2e-3));
    }
    // near the band's top the dynamic model shows through: between the kinematic circle and §2's
    CHECK(lock_circle(kin, 2.9) > circle + 0.01);
    CHECK(lock_circle(kin, 2.9) < lock_circle(spec, 2.9));
    // from 3 m/s up the two models give the same bits: random driving with slides and the hand brake
    // down to 6 m/s, then braking in a straight line to 3 m/s (the band's edge)
    DriveCar a = at_rest(), b = at_rest();
    a.u = b.u = 25;
    StreamRng r = stream_rng(9, 0);
    int same = 0;
    for (; same < 300 && a.u > 6; same++) {  // a step loses well under 3 m/s
        const double acc = r.uniform(-0.5, 1), st = r.uniform(-1, 1);
        const bool hb = r.next_double() < 0.2;
        const DriveCarStep sa = drive_car_step(a, spec, acc, st, hb),
                           sb = drive_car_step(b, kin, acc, st, hb);
        REQUIRE(sa.alpha_r == sb.alpha_r);
        REQUIRE(std::memcmp(&a, &b, sizeof a) == 0);
    }
    CHECK(same > 40);
    a = b = at_rest();
    a.u = b.u = 25;
    int braking = 0;
    for (; std::hypot(a.u, a.v) > 3.2; braking++) {  // a step at this brake loses about 0.15 m/s
        drive_car_step(a, spec, -0.3, 0, false);
        drive_car_step(b, kin, -0.3, 0, false);
        REQUIRE(std::memcmp(&a, &b, sizeof a) == 0);
    }
    CHECK(braking > 100);
    // the speed decides, not u: a car sliding sideways at 8 m/s keeps its slide through a step
    DriveCar side = at_rest(), side_spec = at_rest();
    side.u = side_spec.u = 0.5;
    side.v = side_spec.v = 8;
    drive_car_step(side, kin, 0, 0, false);
    drive_car_step(side_spec, spec, 0, 0, false);
    CHECK(side.v == side_spec.v);
    CHECK(side.v > 6);
    // at a crawl they differ, and the env option is what selects the model
    auto on = std::make_unique<DriveState>(), off = std::make_unique<DriveState>();
    const DriveSegment segs[] = {{100, 0, 0}};
    REQUIRE(drive_path_from_segments(on->path, segs, 1, 0));
    off->path = on->path;
    on->mode = off->mode = DriveMode::Evaluate;
    drive_start(*on, 10, 0.5);
    drive_start(*off, 10, 0.5);
    const double opts[] = {1.0, 0.0, -10.0, 0.0, 1.0, 0.0, 1.0};
    DriveTask::set_options(*on, opts);
    CHECK(on->kinematic_low_speed == 1);
    CHECK(drive_state_valid(*on));
    on->kinematic_low_speed = 2;
    CHECK_FALSE(drive_state_valid(*on));  // a checkpoint's state byte is checked
    on->kinematic_low_speed = 1;
    for (int k = 0; k < 20; k++) {
        drive_step(*on, 0.05, 1, 0);
        drive_step(*off, 0.05, 1, 0);
    }
    CHECK(on->car.r < off->car.r);  // the spec's model turns a crawl faster than the kinematic one
    // a batch's checkpoint keeps the option: a batch loaded from it steps as the saved one does
    const EnvInfo& info = env_get("drive");
    const int n = 2, obs = info.spec->obs_dim;
    auto kb = info.create(n, 5), back = info.create(n, 5);
    kb->set_options(opts);
    std::vector<float> o(std::size_t(n * obs)), o2(o.size()), fo(o.size()), rw(n);
    std::vector<std::uint8_t> term(n), trunc(n);
    kb->reset_range(0, n, o.data());
    std::vector<std::int32_t> hb(n, 0);
    std::vector<float> params(std::size_t(n * 2), 0.0f);
    for (int i = 0; i < n; i++) params[std::size_t(i * 2)] = -1.0f;  // braking to a crawl
    const BatchActions act{hb.data(), params.data()};
    for (int t = 0; t < 40; t++)
        kb->step_range(0, n, act,
                       {o.data(), fo.data(), rw.data(), term.data(), trunc.data(), nullptr, nullptr});
    back->load(kb->save());
    for (int i = 0; i < n; i++) {  // then creeping on full lock
        params[std::size_t(i * 2)] = 0.1f;
        params[std::size_t(i * 2 + 1)] = 1.0f;
    }
    for (int t = 0; t < 20; t++) {
        kb->step_range(0, n, act,
                       {o.data(), fo.data(), rw.data(), term.data(), trunc.data(), nullptr, nullptr});
        back->step_range(0, n, act,
                         {o2.data(), fo.data(), rw.data(), term.data(), trunc.data(), nullptr, nullptr});
    }
    CHECK(o == o2);
}

TEST_CASE("drive: a crawling controller passes a 4 m hairpin without the hand brake only in the spec's model",
          "[envs][drive][low_speed]") {
    // §5.3's pure-pursuit family with a speed profile for a crawl (lateral acceleration 0.02-0.3
    // m/s², 0.3-1.1 m/s in a 4 m arc): the spec's car pivots round, the kinematic one cannot turn
    // inside its 8.5 m circle, and both crawl round a 10 m hairpin (measured at 93893e5: 25, 0 and 36 of 40)
    auto crawl = [](double radius, bool kinematic) {
        StreamRng r = stream_rng(3, 0);
        int finished = 0;
        for (int t = 0; t < 40; t++) {
            auto s = corner(radius, 180);
            s->kinematic_low_speed = kinematic;
            DriveControllerParams k = sample_controller(r, false);
            k.lookahead_min = r.uniform(1, 8);
            k.lat_acc = r.uniform(0.02, 0.3);
            for (;;) {
                const DriveCommand c = drive_controller(*s, k);
                const DriveStepResult res = drive_step(*s, c.accel, c.steer, 0);
                if (res.outcome == DriveOutcome::Running) continue;
                finished += res.outcome == DriveOutcome::Finished;
                break;
            }
        }
        return finished;
    };
    CHECK(crawl(4.0, false) >= 20);
    CHECK(crawl(4.0, true) == 0);
    CHECK(crawl(10.0, true) >= 30);
}

TEST_CASE("drive: steering the other way mirrors the trajectory", "[envs][drive]") {
    DriveCar a = at_rest(), b = at_rest();
    a.u = b.u = 20;
    const DriveCarParams p;
    StreamRng r = stream_rng(5, 0);
    for (int k = 0; k < 400; k++) {
        const double acc = r.uniform(-1, 1), st = r.uniform(-1, 1);
        const bool hb = r.next_double() < 0.2;
        drive_car_step(a, p, acc, st, hb);
        drive_car_step(b, p, acc, -st, hb);
        REQUIRE(a.x == Approx(b.x).margin(1e-9));
        REQUIRE(a.y == Approx(-b.y).margin(1e-9));
        REQUIRE(a.psi == Approx(-b.psi).margin(1e-9));
        REQUIRE(a.v == Approx(-b.v).margin(1e-9));
        REQUIRE(a.r == Approx(-b.r).margin(1e-9));
    }
}

TEST_CASE("drive: the registry's mirror symmetry maps the observations of a mirrored path and steering",
          "[envs][drive][mirror]") {
    // a path and its mirror image (every turn the other way), driven with the steering negated: the
    // declared columns change sign, the others stay, step for step, through corners, a hairpin and slides
    const EnvMirror* m = drive_env_info().mirror;
    REQUIRE(m != nullptr);
    REQUIRE(m->params.size() == 1);
    REQUIRE(m->params[0] == 1);  // the steering column (drive_unscale_params: accel, steer)
    std::vector<int> sign(kDriveObsDim, 1);
    for (int i : m->obs) {
        REQUIRE(i >= 0);
        REQUIRE(i < kDriveObsDim);
        REQUIRE(sign[std::size_t(i)] == 1);  // each column once
        sign[std::size_t(i)] = -1;
    }
    const DriveSegment left[] = {{60, 0, 0}, {0, 20, kPi / 2}, {40, 0, 0}, {0, 5, -2.8},
                                 {40, 0, 0}, {0, 80, 0.6},     {300, 0, 0}};
    DriveSegment right[7];
    for (int k = 0; k < 7; k++) right[k] = {left[k].length, left[k].radius, -left[k].angle};
    auto a = std::make_unique<DriveState>(), b = std::make_unique<DriveState>();
    REQUIRE(drive_path_from_segments(a->path, left, 7, 0));
    REQUIRE(drive_path_from_segments(b->path, right, 7, 0));
    a->mode = b->mode = DriveMode::Evaluate;
    a->straight_past_end = b->straight_past_end = 1;
    drive_start(*a, 0, 15);
    drive_start(*b, 0, 15);
    StreamRng r = stream_rng(9, 0);
    float oa[kDriveObsDim], ob[kDriveObsDim];
    int steps = 0, flipped = 0;
    for (int k = 0; k < 300; k++) {
        drive_observe(oa, *a);
        drive_observe(ob, *b);
        for (int i = 0; i < kDriveObsDim; i++) {
            INFO("step " << k << " column " << i);
            REQUIRE(ob[i] == Approx(sign[std::size_t(i)] * oa[i]).margin(2e-5));
            flipped += sign[std::size_t(i)] < 0 && std::fabs(oa[i]) > 1e-3;
        }
        const double acc = r.uniform(-0.3, 1), st = r.uniform(-1, 1);
        const int hb = r.next_double() < 0.1;
        const DriveStepResult ra = drive_step(*a, acc, st, hb), rb = drive_step(*b, acc, -st, hb);
        REQUIRE(ra.reward == Approx(rb.reward).margin(1e-6));
        REQUIRE(ra.outcome == rb.outcome);
        steps++;
        if (ra.outcome != DriveOutcome::Running) break;
    }
    INFO("steps " << steps);
    CHECK(steps > 20);
    CHECK(flipped > 100 * steps / 10);  // the sign changes were seen, not zeros
}

TEST_CASE("drive: the generator's rejections, lengths and corners are section 3.1's", "[envs][drive]") {
    auto p = std::make_unique<DrivePath>();
    int draws = 0, n = 1000;
    double length = 0, hairpins = 0, medium = 0, fast = 0, chicanes = 0;
    for (int seed = 0; seed < n; seed++) {
        drive_path_generate(*p, std::uint64_t(seed));
        REQUIRE_FALSE(drive_path_self_intersects(*p));
        draws += p->attempts;
        length += p->length();
        hairpins += p->counts[int(DrivePiece::Hairpin)];
        medium += p->counts[int(DrivePiece::Medium)];
        fast += p->counts[int(DrivePiece::FastBend)];
        chicanes += p->counts[int(DrivePiece::Chicane)];
        REQUIRE(p->length() >= 1600);
        REQUIRE(p->length() < 1850);
    }
    const double rejected = 1 - double(n) / draws;
    INFO("rejected " << rejected << " length " << length / n << " hairpins " << hairpins / n << " medium "
                     << medium / n << " fast " << fast / n);
    // the spec's 3000 draws: 34 % rejected; 1670 m, 1.1 hairpins, 4.4 medium and 2.0 fast corners
    CHECK(rejected == Approx(0.34).margin(0.05));
    CHECK(length / n == Approx(1670).margin(30));
    CHECK(hairpins / n == Approx(1.1).margin(0.15));
    CHECK(fast / n == Approx(2.0).margin(0.2));
    // the spec does not say whether its medium count takes a chicane as one corner or as two (both
    // are medium-radius arcs): 4.4 lies between the two readings
    CHECK(medium / n + chicanes / n < 4.4 + 0.3);
    CHECK(medium / n + 2 * chicanes / n > 4.4 - 0.3);
    // the same seed gives the same path; the test track does not cross itself
    auto q = std::make_unique<DrivePath>();
    drive_path_generate(*p, 77);
    drive_path_generate(*q, 77);
    CHECK(std::equal(p->x, p->x + p->n, q->x));
    drive_path_generate(*q, kDriveTestTrack);
    CHECK_FALSE(drive_path_self_intersects(*q));
    CHECK(q->length() > 900);
}

TEST_CASE("drive: a path's heading change is the sum of its arcs' angles", "[envs][drive]") {
    auto p = std::make_unique<DrivePath>();
    const DriveSegment segs[] = {{50, 0, 0}, {0, 20, kPi / 2}, {30, 0, 0}, {0, 4, -kPi}, {20, 0, 0}};
    REQUIRE(drive_path_from_segments(*p, segs, 5, 0));
    CHECK(p->heading[p->n - 1] == Approx(-kPi / 2).margin(2e-3));
    CHECK(p->length() == Approx(50 + 20 * kPi / 2 + 10 + 30 + 4 * kPi + 2 * kPi + 20).margin(0.6));
}

TEST_CASE("drive: the projection follows the car and never jumps across a hairpin", "[envs][drive]") {
    // the scripted hand-brake controller around the test track and a generated path, and random
    // actions: progress moves by at most 30 m a step and stays within the window
    for (std::uint64_t seed : {kDriveTestTrack, std::uint64_t(3)}) {
        auto s = std::make_unique<DriveState>();
        s->mode = DriveMode::Evaluate;
        s->eval_seed = seed;
        StreamRng r = stream_rng(1, 0);
        drive_reset(*s, r);
        DriveControllerParams k;
        k.hand_brake = true;
        int steps = 0;
        for (;;) {
            const double before = s->s;
            const DriveCommand c = drive_controller(*s, k);
            const DriveStepResult res = drive_step(*s, c.accel, c.steer, c.hand_brake);
            REQUIRE(std::fabs(s->s - before) <= 30);
            float obs[kDriveObsDim];
            drive_observe(obs, *s);
            for (float v : obs) REQUIRE(std::fabs(v) <= 3.0f);
            REQUIRE(drive_state_valid(*s));
            steps++;
            if (res.outcome != DriveOutcome::Running) break;
        }
        CHECK(steps > 100);
    }
}

TEST_CASE("drive: a 4 m hairpin needs the hand brake, a 30 m corner is faster without it (section 5.3)",
          "[envs][drive]") {
    // the same controller family with and without the hand brake, 300 sampled parameter sets each
    StreamRng r = stream_rng(53, 0);
    int hb_ok = 0, grip_ok = 0;
    double best_grip_30 = 1e9, best_hb_30 = 1e9;
    for (int i = 0; i < 300; i++) {
        const DriveControllerParams hb = sample_controller(r, true), grip = sample_controller(r, false);
        const CornerRun a = drive_corner(4.0, 180, hb), b = drive_corner(4.0, 180, grip);
        hb_ok += a.finished && a.hb_steps > 0;
        grip_ok += b.finished;
        const CornerRun c = drive_corner(30, 90, hb), d = drive_corner(30, 90, grip);
        if (c.finished && c.hb_steps > 0) best_hb_30 = std::min(best_hb_30, c.seconds);
        if (d.finished) best_grip_30 = std::min(best_grip_30, d.seconds);
    }
    INFO("4 m hairpin: " << hb_ok << " hand-brake and " << grip_ok
                         << " grip controllers of 300 finish; 30 m: best " << best_hb_30 << " s with, "
                         << best_grip_30 << " s without");
    CHECK(hb_ok > 0);
    CHECK(grip_ok == 0);
    CHECK(best_grip_30 < best_hb_30);
}

TEST_CASE("drive: training episodes start on the road and end by the task's rules", "[envs][drive]") {
    auto s = std::make_unique<DriveState>();
    StreamRng r = stream_rng(9, 2);
    for (int ep = 0; ep < 5; ep++) {
        s->mode = DriveMode::Train;
        drive_reset(*s, r);
        REQUIRE(drive_state_valid(*s));
        CHECK(std::fabs(s->e_y) < 0.1);
        CHECK(s->s <= s->path.length() - 299);
        // full throttle, no steering: the first corner throws it off the road, a straight stalls nothing
        DriveStepResult res{};
        do res = drive_step(*s, 1, 0, 0);
        while (res.outcome == DriveOutcome::Running);
        CHECK((res.outcome == DriveOutcome::OffRoad || res.outcome == DriveOutcome::TimeLimit));
        if (res.outcome == DriveOutcome::OffRoad) CHECK(res.reward < -5);
        CHECK(s->steps <= kDriveTrainSteps);
    }
    // standing still stalls after 80 steps
    s->mode = DriveMode::Evaluate;
    s->eval_seed = 4;
    drive_reset(*s, r);
    DriveStepResult res{};
    do res = drive_step(*s, 0, 0, 0);
    while (res.outcome == DriveOutcome::Running);
    CHECK(res.outcome == DriveOutcome::Stalled);
    CHECK(s->steps == 80);
    CHECK(res.reward == 0);  // the spec's stall: no penalty
    // with the stall_penalty option the stall's step carries it, and only that step
    drive_reset(*s, r);
    s->stall_reward = -10;
    double before = 0;
    do {
        res = drive_step(*s, 0, 0, 0);
        if (res.outcome == DriveOutcome::Running) before += std::fabs(res.reward);
    } while (res.outcome == DriveOutcome::Running);
    CHECK(res.outcome == DriveOutcome::Stalled);
    CHECK(before == 0);
    CHECK(res.reward == -10);
    s->stall_reward = 1;  // a reward for stalling is out of the option's range: an invalid state
    CHECK_FALSE(drive_state_valid(*s));
    s->stall_reward = 0;
    // with the crash_penalty option leaving the road carries it instead of −10, and only that step
    {
        StreamRng ra = stream_rng(9, 2), rb = stream_rng(9, 2);
        auto a = std::make_unique<DriveState>(), b = std::make_unique<DriveState>();
        CHECK(a->crash_reward == kDriveCrashPenalty);
        a->mode = b->mode = DriveMode::Train;
        b->crash_reward = -100;
        bool crashed = false;
        for (int ep = 0; ep < 5 && !crashed; ep++) {
            drive_reset(*a, ra);
            drive_reset(*b, rb);
            DriveStepResult x{}, y{};
            do {
                x = drive_step(*a, 1, 0, 0);
                y = drive_step(*b, 1, 0, 0);
                REQUIRE(x.outcome == y.outcome);
                if (x.outcome == DriveOutcome::Running) CHECK(x.reward == y.reward);
            } while (x.outcome == DriveOutcome::Running);
            if (x.outcome != DriveOutcome::OffRoad) continue;
            crashed = true;
            CHECK(y.reward - x.reward == Approx(-90).margin(1e-9));
        }
        CHECK(crashed);
        REQUIRE(drive_state_valid(*b));
        b->crash_reward = 1;  // a reward for crashing is out of the option's range
        CHECK_FALSE(drive_state_valid(*b));
    }
    // near the finish the look-ahead points repeat the path's last point (spec §4.1), or with the
    // lookahead_past_end option continue it straight; nothing else of the observation changes
    {
        s->mode = DriveMode::Evaluate;
        s->eval_seed = 4;
        drive_reset(*s, r);
        drive_start(*s, s->path.length() - 10, 20);  // on the final 40 m straight
        float spec_obs[kDriveObsDim], past_obs[kDriveObsDim];
        drive_observe(spec_obs, *s);
        s->straight_past_end = 1;
        drive_observe(past_obs, *s);
        s->straight_past_end = 0;
        const int far = 14 + 3 * (kDriveLookahead - 1);  // the 250 m point: x / 100, y / 100, curvature
        CHECK(spec_obs[far] == Approx(0.10).margin(1e-3));
        CHECK(past_obs[far] == Approx(2.50).margin(1e-3));
        CHECK(past_obs[far + 1] == Approx(0).margin(1e-3));
        CHECK(past_obs[far + 2] == 0);
        for (int i = 0; i < 14 + 3 * 1; i++) CHECK(spec_obs[i] == past_obs[i]);  // the car and the 5 m point
    }
    // the ablation's car never applies the hand brake
    drive_start(*s, 0, 20);
    s->no_hand_brake = 1;
    drive_step(*s, 0, 1, 1);
    CHECK(s->hb_steps == 0);
    CHECK(s->prev_hb == 0);
}

namespace {

// a policy that ignores its observations: full throttle straight ahead, the hand brake as given
struct ConstantActor {
    int hand_brake;

    static void act(void* ctx, int n, const float*, std::int32_t* ad, float* p) {
        for (int i = 0; i < n; i++) {
            ad[i] = static_cast<const ConstantActor*>(ctx)->hand_brake;
            p[2 * i] = 1;
            p[2 * i + 1] = 0;
        }
    }
};

double summary_of(const EnvSuiteReport& r, const std::string& key) {
    for (const auto& [k, v] : r.summary)
        if (k == key) return v;
    FAIL("no summary key " << key);
    return 0;
}

// a training episode on this one straight, 20 m in at 15 m/s
std::unique_ptr<DriveState> training_on_straight(const DriveSegment& straight) {
    auto s = std::make_unique<DriveState>();
    REQUIRE(drive_path_from_segments(s->path, &straight, 1, 0));
    s->mode = DriveMode::Train;
    drive_start(*s, 20, 15);
    return s;
}

// a two-env batch with these options and one without, both reset, saved: the checkpoints differ and
// one with the options loads into a batch without them and saves the same bytes again
std::pair<std::string, std::string> saved_with_and_without(std::span<const double> options) {
    const EnvInfo& info = env_get("drive");
    auto b = info.create(2, 3), b0 = info.create(2, 3);
    b->set_options(options);
    std::vector<float> o(std::size_t(2 * info.spec->obs_dim));
    b->reset_range(0, 2, o.data());
    b0->reset_range(0, 2, o.data());
    std::string saved = b->save(), saved0 = b0->save();
    REQUIRE(saved.size() == saved0.size());
    REQUIRE(saved != saved0);
    auto back = info.create(2, 3);
    back->load(saved);
    CHECK(back->save() == saved);
    return {saved, saved0};
}

}  // namespace

TEST_CASE("drive: the held-out suite drives each path once and counts what the spec asks", "[envs][drive]") {
    ConstantActor grip{0}, braked{1};
    // straight ahead at full throttle leaves the test track at its first hairpin
    const EnvSuiteReport t = drive_run_suite("track", EnvActor{&grip, &ConstantActor::act});
    REQUIRE(t.rows.size() == 1);
    CHECK(t.item_names[0] == "track");
    CHECK(t.rows[0][0] == 0);  // not finished
    CHECK(t.rows[0][3] == double(int(DriveOutcome::OffRoad)));
    CHECK(t.rows[0][8] > 50);  // steps on the 200 m straight
    CHECK(summary_of(t, "test_track_finished") == 0);
    // the first hairpin reached without the hand brake; nothing to measure is NaN, not a number that
    // could be averaged: the track's time when it is not finished
    CHECK(summary_of(t, "hairpin_hand_brake_rate") == 0);
    CHECK(std::isnan(summary_of(t, "test_track_time_s")));
    CHECK(summary_of(t, "straight_hand_brake_rate") == 0);
    // the hand brake held all along: every straight step is a hand-brake step, and the car crawls
    const EnvSuiteReport b = drive_run_suite("0-2", EnvActor{&braked, &ConstantActor::act});
    REQUIRE(b.rows.size() == 3);
    CHECK(b.item_names[2] == "2");
    CHECK(summary_of(b, "straight_hand_brake_rate") == 1);
    CHECK(summary_of(b, "completion_rate") == 0);
    CHECK(std::isnan(summary_of(b, "mean_completion_time_s")));
    for (const auto& row : b.rows) CHECK(row[5] == row[4]);  // hb_steps == steps
    // the traces: the start and one point per step, flagged where the hand brake was on, on a
    // course that is the path's centre line from its start to its end
    REQUIRE(b.traces.size() == 3);
    REQUIRE(b.outcomes.size() == 3);
    for (std::size_t i = 0; i < 3; i++) {
        const EnvSuiteTrace& tr = b.traces[i];
        const std::size_t steps = std::size_t(b.rows[i][4]);
        REQUIRE(tr.x.size() == steps + 1);
        CHECK(tr.y.size() == steps + 1);
        CHECK(tr.value.size() == steps + 1);
        CHECK(tr.flag[0] == 0);
        CHECK(std::count(tr.flag.begin(), tr.flag.end(), 1) == std::ptrdiff_t(steps));
        CHECK(tr.course_half_width == kDriveHalfWidth);
        auto p = std::make_unique<DrivePath>();
        drive_path_generate(*p, i);  // "0-2" names the generated paths of seeds 0, 1, 2
        CHECK(tr.course_x.front() == p->x[0]);
        CHECK(tr.course_y.back() == p->y[p->n - 1]);
        CHECK(tr.x[0] == Approx(p->x[0]).margin(1e-4));
        CHECK(b.outcomes[i] == drive_outcome_name(DriveOutcome(int(b.rows[i][3]))));
    }
    // the ablation (env option hand_brake = 0): the same actor never gets its hand brake
    const double off[] = {0.0, 0.0, -10.0, 0.0, 0.0, 0.0, 1.0};
    const EnvSuiteReport nb = drive_run_suite("0-2", EnvActor{&braked, &ConstantActor::act}, off);
    for (const auto& row : nb.rows) CHECK(row[5] == 0);
    CHECK(summary_of(nb, "straight_hand_brake_rate") == 0);
    for (const auto& tr : nb.traces) CHECK(std::count(tr.flag.begin(), tr.flag.end(), 1) == 0);
    const double bad_count[] = {0.0, 1.0, -10.0, 0.0, 0.0, 0.0, 1.0, 0.0};
    CHECK_THROWS_AS(drive_run_suite("0", EnvActor{&braked, &ConstantActor::act}, bad_count),
                    std::invalid_argument);
    // the selectors
    const EnvSuiteReport all = drive_run_suite("test", EnvActor{&grip, &ConstantActor::act});
    CHECK(all.rows.size() == kDriveTestPaths + 1);
    CHECK(all.item_names[0] == std::to_string(kDriveTestSeed0));
    CHECK(all.item_names.back() == "track");
    for (const char* bad : {"", "x", "5-2", "0-20000", "1-", "-3", "2-3-4"})
        CHECK_THROWS_AS(drive_run_suite(bad, EnvActor{&grip, &ConstantActor::act}), std::invalid_argument);
}

TEST_CASE("drive: the options reach every env of a batch and survive its checkpoint", "[envs][drive]") {
    const EnvInfo& info = env_get("drive");
    REQUIRE(env_option_index(info, "hand_brake") == 0);
    REQUIRE(env_option_index(info, "stall_penalty") == 1);
    CHECK(env_option_index(info, "x") == -1);
    REQUIRE(env_option_index(info, "crash_penalty") == 2);
    REQUIRE(env_option_index(info, "lookahead_past_end") == 3);
    REQUIRE(env_option_index(info, "kinematic_low_speed") == 4);
    CHECK(env_option_names(info) ==
          "hand_brake, stall_penalty, crash_penalty, lookahead_past_end, kinematic_low_speed, train_margin, "
          "train_mu_min");
    CHECK(env_option_names(env_get("platform")) == "none");
    const int n = 3;
    auto on = info.create(n, 7), off = info.create(n, 7), grip = info.create(n, 7);
    const double zero[] = {0.0, 0.0, -10.0, 0.0, 0.0, 0.0, 1.0};
    off->set_options(zero);
    const double one_value[] = {0.0};
    CHECK_THROWS_AS(off->set_options(one_value), std::invalid_argument);
    const double one[] = {1.0};
    CHECK_THROWS_AS(env_get("platform").create(1, 0)->set_options(one), std::invalid_argument);
    const int obs = info.spec->obs_dim;
    std::vector<float> o(std::size_t(n * obs)), no(o.size()), fo(o.size()), r(n), rn(n);
    std::vector<std::uint8_t> term(n), trunc(n);
    std::vector<float> go(o.size());
    on->reset_range(0, n, o.data());
    off->reset_range(0, n, o.data());
    grip->reset_range(0, n, o.data());
    std::vector<std::int32_t> no_hb(n, 0);
    // full throttle with the hand brake held: the ablation's cars go on, the others slide
    std::vector<std::int32_t> hb(n, 1);
    std::vector<float> params(std::size_t(n * 2), 0.0f);
    for (int i = 0; i < n; i++) params[std::size_t(i * 2)] = 1.0f;
    const BatchActions a{hb.data(), params.data()};
    for (int t = 0; t < 20; t++) {
        on->step_range(0, n, a, {o.data(), fo.data(), r.data(), term.data(), trunc.data(), nullptr, nullptr});
        off->step_range(0, n, a,
                        {no.data(), fo.data(), rn.data(), term.data(), trunc.data(), nullptr, nullptr});
        grip->step_range(0, n, {no_hb.data(), params.data()},
                         {go.data(), fo.data(), rn.data(), term.data(), trunc.data(), nullptr, nullptr});
    }
    CHECK(o != no);
    CHECK(no == go);  // forced off is exactly the hand brake never pulled
    // a checkpoint of the ablation's batch restores it as the ablation: same steps, same bits
    const std::string saved = off->save();
    auto back = info.create(n, 7);
    back->load(saved);
    std::vector<float> b1(o.size()), b2(o.size());
    off->step_range(0, n, a, {b1.data(), fo.data(), r.data(), term.data(), trunc.data(), nullptr, nullptr});
    back->step_range(0, n, a, {b2.data(), fo.data(), r.data(), term.data(), trunc.data(), nullptr, nullptr});
    CHECK(b1 == b2);
}

TEST_CASE("drive: stall_penalty reaches every env of a batch and survives its checkpoint", "[envs][drive]") {
    const EnvInfo& info = env_get("drive");
    const int n = 8;
    auto plain = info.create(n, 11), priced = info.create(n, 11);
    const double opts[] = {1.0, -10.0, -10.0, 0.0, 0.0, 0.0, 1.0};
    priced->set_options(opts);
    const int obs = info.spec->obs_dim;
    std::vector<float> o(std::size_t(n * obs)), fo(o.size()), r0(n), r1(n), r2(n);
    std::vector<std::uint8_t> t0(n), t1(n), t2(n), tr(n);
    plain->reset_range(0, n, o.data());
    priced->reset_range(0, n, o.data());
    // the foot brake held, no steering: cars that stop on the road stall 80 steps later, the others
    // leave it; the two batches stay in step (same streams), so their rewards differ only at stalls
    std::vector<std::int32_t> hb(n, 0);
    std::vector<float> params(std::size_t(n * 2), 0.0f);
    for (int i = 0; i < n; i++) params[std::size_t(i * 2)] = -1.0f;
    const BatchActions a{hb.data(), params.data()};
    std::unique_ptr<AnyBatch> back;
    int stalls = 0, ends = 0;
    for (int t = 0; t < 400; t++) {
        if (t == 20) {  // a checkpoint of the priced batch keeps its price
            back = info.create(n, 11);
            back->load(priced->save());
        }
        plain->step_range(0, n, a, {o.data(), fo.data(), r0.data(), t0.data(), tr.data(), nullptr, nullptr});
        priced->step_range(0, n, a, {o.data(), fo.data(), r1.data(), t1.data(), tr.data(), nullptr, nullptr});
        if (back) {
            back->step_range(0, n, a,
                             {o.data(), fo.data(), r2.data(), t2.data(), tr.data(), nullptr, nullptr});
            CHECK(r2 == r1);
        }
        CHECK(t0 == t1);
        for (int i = 0; i < n; i++) {
            ends += t1[std::size_t(i)];
            if (r1[std::size_t(i)] == r0[std::size_t(i)]) continue;
            CHECK(r1[std::size_t(i)] - r0[std::size_t(i)] == Approx(-10).margin(1e-3));
            CHECK(t1[std::size_t(i)] == 1);
            stalls++;
        }
    }
    INFO(stalls << " stalls of " << ends << " episode ends");
    CHECK(stalls > 0);
    CHECK(stalls < ends);  // leaving the road costs the same in both
}

TEST_CASE("drive: train_margin ends training episodes inside the road's edge and leaves evaluation at it",
          "[envs][drive]") {
    // a straight road, the car aligned at 15 m/s with a little steering: it drifts to the left edge
    const DriveSegment segs[] = {{400, 0, 0}};
    auto drift = [&](DriveMode mode, double margin, double* e_y_end) {
        auto s = std::make_unique<DriveState>();
        REQUIRE(drive_path_from_segments(s->path, segs, 1, 0));
        s->mode = mode;
        const double opts[] = {1.0, 0.0, -10.0, 0.0, 0.0, margin, 1.0};
        DriveTask::set_options(*s, opts);
        drive_start(*s, 20, 15);
        double last = 0;
        int steps = 0;
        DriveStepResult res{};
        do {
            last = s->e_y;
            res = drive_step(*s, 0, 0.05, 0);
            steps++;
        } while (res.outcome == DriveOutcome::Running && steps < 1000);
        CHECK(res.outcome == DriveOutcome::OffRoad);
        CHECK(res.reward < -9);
        // the step before was still on the road
        CHECK(std::fabs(last) <= (mode == DriveMode::Train ? kDriveHalfWidth - margin : kDriveHalfWidth));
        *e_y_end = s->e_y;
        return steps;
    };
    double spec_end = 0, margin_end = 0, eval_end = 0, eval_spec_end = 0;
    const int spec = drift(DriveMode::Train, 0, &spec_end);
    const int margin = drift(DriveMode::Train, 0.5, &margin_end);
    const int eval = drift(DriveMode::Evaluate, 0.5, &eval_end);
    const int eval_spec = drift(DriveMode::Evaluate, 0, &eval_spec_end);
    CHECK(spec_end > kDriveHalfWidth);
    CHECK(margin_end > kDriveHalfWidth - 0.5);
    CHECK(margin_end <= kDriveHalfWidth);
    CHECK(margin < spec);  // the same drift, ended earlier
    // evaluation keeps the edge: the same steps and the same place as with no margin
    CHECK(eval == eval_spec);
    CHECK(eval_end == eval_spec_end);
    CHECK(eval_end > kDriveHalfWidth);
    // the option is stored to the centimetre, range-checked, validated in a checkpoint's state
    auto st = std::make_unique<DriveState>();
    const double half[] = {1.0, 0.0, -10.0, 0.0, 0.0, 0.5, 1.0},
                 over[] = {1.0, 0.0, -10.0, 0.0, 0.0, 2.5, 1.0};
    DriveTask::set_options(*st, half);
    CHECK(st->train_margin_cm == 50);
    CHECK_THROWS_AS(DriveTask::set_options(*st, over), std::invalid_argument);
    const EnvInfo& info = env_get("drive");
    REQUIRE(env_option_index(info, "train_margin") == 5);
    CHECK(info.options[5].lo == 0);
    CHECK(info.options[5].hi == 2);
    // a batch's checkpoint keeps it: loaded into a batch without it, the batch saves it again
    const auto [saved, saved0] = saved_with_and_without(half);
    // the first byte that differs is env 0's margin: out of range, the load is refused
    std::size_t at = 0;
    while (saved[at] == saved0[at]) at++;
    CHECK(std::uint8_t(saved[at]) == 50);
    std::string broken = saved;
    broken[at] = char(201);
    CHECK_THROWS(info.create(2, 3)->load(broken));
    // a checkpoint's state byte is checked
    auto v = training_on_straight(segs[0]);
    v->train_margin_cm = 200;
    CHECK(drive_state_valid(*v));
    v->train_margin_cm = 201;
    CHECK_FALSE(drive_state_valid(*v));
}

TEST_CASE(
    "drive: train_mu_min draws each training episode's road friction and leaves evaluation on the spec's",
    "[envs][drive]") {
    const double spec_opts[] = {1.0, 0.0, -10.0, 0.0, 0.0, 0.0, 1.0};
    const double low_opts[] = {1.0, 0.0, -10.0, 0.0, 0.0, 0.0, 0.8};
    // the option: stored in units of 1e-4 below 1, range-checked
    auto st = std::make_unique<DriveState>();
    DriveTask::set_options(*st, low_opts);
    CHECK(st->train_mu_drop == 2000);
    for (double bad : {0.49, 1.01}) {
        const double o[] = {1.0, 0.0, -10.0, 0.0, 0.0, 0.0, bad};
        CHECK_THROWS_AS(DriveTask::set_options(*st, o), std::invalid_argument);
    }
    const EnvInfo& info = env_get("drive");
    REQUIRE(env_option_index(info, "train_mu_min") == 6);
    CHECK(info.options[6].lo == kDriveTrainMuMin);
    CHECK(info.options[6].hi == 1);
    CHECK(info.options[6].def == 1);
    // Train resets draw μ from [0.8, 1], after the path and the start: the same paths and starts as
    // without the option; with it off nothing is drawn
    auto a = std::make_unique<DriveState>(), b = std::make_unique<DriveState>();
    DriveTask::set_options(*a, low_opts);
    DriveTask::set_options(*b, spec_opts);
    a->mode = b->mode = DriveMode::Train;
    StreamRng ra = stream_rng(11, 0), rb = stream_rng(11, 0);
    int lo_half = 0, hi_half = 0;
    for (int ep = 0; ep < 200; ep++) {
        drive_reset(*a, ra);
        drive_reset(*b, rb);
        REQUIRE(drive_state_valid(*a));
        CHECK(b->mu_drop == 0);
        CHECK(a->mu_drop <= 2000);
        (a->mu_drop < 1000 ? lo_half : hi_half)++;
        CHECK(a->car.x == b->car.x);
        CHECK(a->car.u == b->car.u);
        CHECK(a->path.seed == b->path.seed);
        rb.next_u64();  // a's draw
    }
    CHECK(lo_half > 60);
    CHECK(hi_half > 60);
    // Evaluate episodes keep the spec's road whatever the option
    a->mode = DriveMode::Evaluate;
    a->eval_seed = kDriveTestTrack;
    drive_reset(*a, ra);
    CHECK(a->mu_drop == 0);
    // the friction acts: a full foot-brake stop from 25 m/s on a straight takes longer on the slippery
    // road (ABS and EBD cap the brake forces at shares of μ F_z)
    const DriveSegment segs[] = {{400, 0, 0}};
    auto stop = [&](int drop) {
        auto s = std::make_unique<DriveState>();
        REQUIRE(drive_path_from_segments(s->path, segs, 1, 0));
        s->mode = DriveMode::Train;
        DriveTask::set_options(*s, spec_opts);
        drive_start(*s, 20, 25);
        s->mu_drop = static_cast<std::uint16_t>(drop);
        const double s0 = s->s;
        for (int t = 0; t < 200 && s->car.u > 0.01; t++) drive_step(*s, -1, 0, 0);
        return s->s - s0;
    };
    const double d_spec = stop(0), d_low = stop(2000);
    INFO("stopping distance from 25 m/s: mu 1.0 " << d_spec << " m, mu 0.8 " << d_low << " m");
    CHECK(d_spec > 25);
    CHECK(d_low > 1.15 * d_spec);
    CHECK(d_low < 1.35 * d_spec);
    // the held-out suite drives on the spec's road whatever the option: the same rows and lines (full
    // throttle is traction-limited, so a slippery road would reach the first corner later)
    ConstantActor full{0};
    const EnvSuiteReport su = drive_run_suite("0-2", EnvActor{&full, &ConstantActor::act}, low_opts);
    const EnvSuiteReport su1 = drive_run_suite("0-2", EnvActor{&full, &ConstantActor::act}, spec_opts);
    CHECK(su.rows == su1.rows);
    for (std::size_t i = 0; i < su.traces.size(); i++) CHECK(su.traces[i].x == su1.traces[i].x);
    // a batch's envs get the option and draw their roads; its checkpoint keeps both fields
    const auto [saved, saved0] = saved_with_and_without(low_opts);
    // env 0's train_mu_drop (2000, little-endian) among the bytes that differ, then its mu_drop: past
    // 5000 either is refused
    std::size_t at = 0;
    while (at + 1 < saved.size() && !(saved[at] != saved0[at] && std::uint8_t(saved[at]) == 0xD0 &&
                                      std::uint8_t(saved[at + 1]) == 0x07))
        at++;
    REQUIRE(at + 3 < saved.size());
    CHECK(std::uint8_t(saved0[at]) == 0);
    for (std::size_t k : {at, at + 2}) {
        std::string broken = saved;
        broken[k] = char(0x89);  // 5001 = 0x1389
        broken[k + 1] = char(0x13);
        CHECK_THROWS(info.create(2, 3)->load(broken));
    }
    // a checkpoint's state fields are checked
    auto v = training_on_straight(segs[0]);
    v->train_mu_drop = 5000;
    v->mu_drop = 5000;
    CHECK(drive_state_valid(*v));
    v->mu_drop = 5001;
    CHECK_FALSE(drive_state_valid(*v));
    v->mu_drop = 1;
    v->mode = DriveMode::Evaluate;
    CHECK_FALSE(drive_state_valid(*v));
    v->mode = DriveMode::Train;
    v->train_mu_drop = 5001;
    CHECK_FALSE(drive_state_valid(*v));
}
