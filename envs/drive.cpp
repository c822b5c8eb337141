#include "envs/drive.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "envs/registry.h"
#include "envs/rng.h"

namespace hsac::envs {

namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kDeg = kPi / 180;
constexpr double kVRef = 40.0, kStepS = 0.05;  // the reward's reference speed and the agent step
constexpr double kFinishBonus = 10;
constexpr int kSpinSteps = 20, kStallSteps = 80;
constexpr double kStallMetres = 2.0;
constexpr double kStallPenaltyMin = -100;   // the stall_penalty option's range: [kStallPenaltyMin, 0]
constexpr double kCrashPenaltyMin = -1000;  // the crash_penalty option's range: [kCrashPenaltyMin, 0]
// train_mu_min's range in DriveState's units: 1 − kDriveTrainMuMin
constexpr int kMuDropMax = static_cast<int>((1 - kDriveTrainMuMin) / kDriveMuDropUnit + 0.5);
constexpr int kWindowBack = 20, kWindowAhead = 60;  // §3.2's [s − 10 m, s + 30 m] in samples
constexpr int kMaxAttempts = 64;                    // path draws before the last one is kept
constexpr double kMinGap = 2 * kDriveHalfWidth + 0.5;
constexpr int kMinGapSamples = 40;  // 20 m of arc length

inline double clip(double v, double lo, double hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

// NaN → 0, then clipped to [−1, 1]
inline double action_clip(double v) {
    return std::isfinite(v) ? clip(v, -1.0, 1.0) : 0.0;
}

inline double sq(double v) {
    return v * v;
}

// (−π, π]
inline double wrap(double a) {
    a = std::remainder(a, 2 * kPi);
    return a <= -kPi ? a + 2 * kPi : a;
}

// wrap for an angle within one turn of (−π, π] (a heading after one sub-step)
inline double wrap_near(double a) {
    if (a > kPi) return a - 2 * kPi;
    if (a <= -kPi) return a + 2 * kPi;
    return a;
}

const DriveCarParams kCar{};
// the option kinematic_low_speed: kinematic below the slip angles' regulariser speed
constexpr DriveCarParams kCarKinematic = [] {
    DriveCarParams p{};
    p.kinematic_below = p.u_eff_min;
    return p;
}();

}  // namespace

// ---- the car ----

DriveCarStep drive_car_step(DriveCar& c, const DriveCarParams& p, double a, double s, bool h) {
    a = action_clip(a);
    s = action_clip(s);
    const double L = p.a + p.b;
    const double fzf0 = p.m * p.g * p.b / L, fzr0 = p.m * p.g * p.a / L;
    const double bf = p.c_f / (p.shape * p.mu * fzf0), br = p.c_r / (p.shape * p.mu * fzr0);
    const double target = s * p.delta_max, dmax = p.steer_rate * p.dt;
    double alpha_r = 0;
    double delta_trig = NAN, cd = 1, sd = 0;  // cos δ and sin δ, recomputed only when δ moves
    for (int k = 0; k < p.substeps; k++) {
        // 1. steering towards its target at the steering rate
        c.delta += clip(target - c.delta, -dmax, dmax);
        if (c.delta != delta_trig) {
            cd = std::cos(c.delta);
            sd = std::sin(c.delta);
            delta_trig = c.delta;
        }
        // 2. axle loads with longitudinal load transfer, floored at 20 % of static
        const double transfer = p.m * c.ax * p.h / L;
        const double fzf = std::max(fzf0 - transfer, 0.2 * fzf0), fzr = std::max(fzr0 + transfer, 0.2 * fzr0);
        // 3. longitudinal demands (forward positive): rear drive (the clutch is open under the hand
        //    brake), or the foot brake split 60/40 and faded out below 0.3 m/s
        double dem_f = 0, dem_r = 0;
        if (a >= 0) {
            if (!h) dem_r = std::min(p.drive_force, p.drive_power / std::max(c.u, 1.0)) * a;
        } else {
            const double fb = p.m * p.g * -a * clip(c.u / 0.3, 0.0, 1.0);
            dem_f = -p.brake_front * fb;
            dem_r = -(1 - p.brake_front) * fb;
        }
        const double u_eff = std::max(std::fabs(c.u), p.u_eff_min);
        // 4. front axle: ABS cap, friction circle, saturating tyre curve
        const double lim_f = p.k_abs_f * p.mu * fzf;
        const double fxf = clip(dem_f, -lim_f, lim_f);
        const double dyf = std::sqrt(std::max(0.0, sq(p.mu * fzf) - sq(fxf)));
        const double alpha_f = std::atan2(c.v + p.a * c.r, u_eff) - c.delta;
        const double fyf = -dyf * std::sin(p.shape * std::atan(bf * alpha_f));
        // 5./6. rear axle: traction control or EBD caps with grip, or the locked wheels sliding
        alpha_r = std::atan2(c.v - p.b * c.r, u_eff);
        double fxr, fyr;
        if (!h) {
            const double lim_r = (dem_r >= 0 ? p.k_tc : p.k_abs_r) * p.mu * fzr;
            fxr = clip(dem_r, -lim_r, lim_r);
            const double dyr = std::sqrt(std::max(0.0, sq(p.mu * fzr) - sq(fxr)));
            fyr = -dyr * std::sin(p.shape * std::atan(br * alpha_r));
        } else {
            const double wx = c.u, wy = c.v - p.b * c.r;
            const double f = p.mu_slide * p.mu * fzr / std::max(std::sqrt(wx * wx + wy * wy), 0.5);
            fxr = -f * wx;
            fyr = -f * wy;
        }
        // 7. the front force in the body frame; drag and rolling resistance
        const double fx_front = fxf * cd - fyf * sd, fy_front = fxf * sd + fyf * cd;
        // tanh(x) rounds to exactly 1 for x > 19.1: skip the call at speed (same bits)
        const double roll = c.u > 10 ? 1.0 : std::tanh(c.u / 0.5);
        const double res = p.c_d * c.u * std::fabs(c.u) + p.c_rr * p.m * p.g * roll;
        const double fx = fx_front + fxr - res, fy = fy_front + fyr;
        // 8. semi-implicit Euler: velocities, then heading, then position with the new velocity
        const double du = fx / p.m + c.v * c.r, dv = fy / p.m - c.u * c.r;
        const double dr = (p.a * fy_front - p.b * fyr) / p.iz;
        if (p.kinematic_below > 0 && c.u * c.u + c.v * c.v < sq(p.kinematic_below + 1)) {
            // the kinematic single-track model, weighted 1 − w in each sub-step over the 1 m/s of speed
            // above kinematic_below: the rear axle moves along the body and the front along its wheels, so
            // r = u tan δ / L and v = b r, and only the tyres' longitudinal forces drive u (the lateral
            // forces of the slip angles u_eff makes up would brake a crawling car). The speed, not u,
            // decides: a car sliding sideways keeps its slide until it has slowed. A locked rear
            // slides only in the dynamic part, so a crawling car cannot spin
            const double w = clip(std::sqrt(c.u * c.u + c.v * c.v) - p.kinematic_below, 0.0, 1.0);
            const double ax_kin = (fxf * cd + fxr - res) / p.m;
            c.ax = w * fx / p.m + (1 - w) * ax_kin;
            c.u += (w * du + (1 - w) * ax_kin) * p.dt;
            if (a <= 0 && c.u < 0) c.u = 0;
            const double r_kin = c.u * sd / (cd * L);
            c.v = w * (c.v + dv * p.dt) + (1 - w) * p.b * r_kin;
            c.r = w * (c.r + dr * p.dt) + (1 - w) * r_kin;
        } else {
            c.ax = fx / p.m;
            c.u += du * p.dt;
            c.v += dv * p.dt;
            c.r += dr * p.dt;
            if (a <= 0 && c.u < 0) c.u = 0;
        }
        c.psi = wrap_near(c.psi + c.r * p.dt);
        const double cp = std::cos(c.psi), sp = std::sin(c.psi);
        c.x += (c.u * cp - c.v * sp) * p.dt;
        c.y += (c.u * sp + c.v * cp) * p.dt;
    }
    // past the tyre curve's peak: C atan(B α) = π/2
    return {alpha_r, h || std::fabs(br * alpha_r) > std::tan(kPi / (2 * p.shape))};
}

// ---- paths ----

namespace {

// curvature samples appended piece by piece: a piece of `len` metres whose curvature goes linearly
// from k0 to k1 fills the samples whose arc length falls inside it
struct CurvatureBuilder {
    DrivePath& p;
    double end = 0;      // arc length built so far
    double heading = 0;  // accumulated heading change (rad)
    bool full = false;

    void piece(double len, double k0, double k1) {
        const double start = end;
        end += len;
        int i = p.n;
        for (; i < kDriveMaxSamples && kDriveDs * i < end; i++)
            p.curvature[i] = static_cast<float>(k0 + (k1 - k0) * (kDriveDs * i - start) / len);
        if (i == kDriveMaxSamples && kDriveDs * i < end) full = true;
        p.n = i;
    }

    void straight(double len) { piece(len, 0, 0); }

    // an arc of radius R turning by `angle` (signed, radians) with ramps of min(10 m, R|angle|/2)
    void arc(double radius, double angle) {
        const double k = (angle >= 0 ? 1 : -1) / radius, arc_len = radius * std::fabs(angle);
        const double l = std::min(10.0, arc_len / 2);
        piece(l, 0, k);
        piece(arc_len - l, k, k);
        piece(l, k, 0);
        heading += angle;
    }

    // the last sample at the path's end, then heading and position integrated (trapezoids)
    void finish() {
        if (p.n < kDriveMaxSamples) p.curvature[p.n++] = 0;
        double h = 0, x = 0, y = 0;
        p.heading[0] = 0;
        p.x[0] = p.y[0] = 0;
        for (int i = 1; i < p.n; i++) {
            const double h1 = h + 0.5 * (double(p.curvature[i - 1]) + double(p.curvature[i])) * kDriveDs;
            const double hm = 0.5 * (h + h1);
            x += kDriveDs * std::cos(hm);
            y += kDriveDs * std::sin(hm);
            h = h1;
            p.heading[i] = static_cast<float>(h);
            p.x[i] = static_cast<float>(x);
            p.y[i] = static_cast<float>(y);
        }
    }
};

// one draw of §3.1 from stream r; the draw order is: the piece's kind (unless a straight is
// forced), its lengths, radii and angles in the table's order, then the turn direction
void draw_path(DrivePath& p, StreamRng& r) {
    p.n = 0;
    std::fill(std::begin(p.counts), std::end(p.counts), 0);
    CurvatureBuilder b{p};
    b.straight(60);
    bool force_straight = false;
    while (b.end < 60 + 1500 && !b.full) {  // 1500 m of pieces after the start (§3.1's 1670 m mean)
        const double u = force_straight ? 0.0 : r.next_double();
        force_straight = false;
        auto direction = [&] {
            double d = r.next_double() < 0.5 ? 1.0 : -1.0;
            if (b.heading > kPi) d = -1;
            if (b.heading < -kPi) d = 1;
            return d;
        };
        if (u < 0.30) {
            b.straight(r.uniform(40, 200));
            p.counts[int(DrivePiece::Straight)]++;
        } else if (u < 0.50) {
            const double R = r.uniform(60, 200), ang = r.uniform(15, 60) * kDeg;
            b.arc(R, direction() * ang);
            p.counts[int(DrivePiece::FastBend)]++;
        } else if (u < 0.75) {
            const double R = r.uniform(15, 40), ang = r.uniform(45, 120) * kDeg;
            b.arc(R, direction() * ang);
            p.counts[int(DrivePiece::Medium)]++;
            force_straight = true;
        } else if (u < 0.90) {
            const double L = r.uniform(80, 200), R = r.uniform(4.0, 6.0), ang = r.uniform(150, 180) * kDeg;
            b.straight(L);
            b.arc(R, direction() * ang);
            p.counts[int(DrivePiece::Hairpin)]++;
            force_straight = true;
        } else {
            const double R1 = r.uniform(15, 30), a1 = r.uniform(30, 60) * kDeg, L = r.uniform(10, 20);
            const double R2 = r.uniform(15, 30), a2 = r.uniform(30, 60) * kDeg;
            const double d = direction();
            b.arc(R1, d * a1);
            b.straight(L);
            b.arc(R2, -d * a2);
            p.counts[int(DrivePiece::Chicane)]++;
            force_straight = true;
        }
    }
    b.straight(40);
    b.finish();
}

// §3.3's hand-written test track (directions chosen so that it does not cross itself)
constexpr DriveSegment kTestTrack[] =
    {
        {200, 0, 0},         {0, 4.0, 180 * kDeg}, {150, 0, 0}, {0, 20, -90 * kDeg},
        {0, 20, 45 * kDeg},  // the chicane: R 20 m / 45°, 15 m, R 20 m / −45°
        {15, 0, 0},          {0, 20, -45 * kDeg},  {250, 0, 0}, {0, 5.0, -160 * kDeg},
        {0, 100, 45 * kDeg}, {100, 0, 0},
};

}  // namespace

bool drive_path_from_segments(DrivePath& p, const DriveSegment* segs, int count, std::uint64_t seed) {
    p.n = 0;
    p.seed = seed;
    p.attempts = 1;
    std::fill(std::begin(p.counts), std::end(p.counts), 0);
    CurvatureBuilder b{p};
    for (int i = 0; i < count; i++) {
        if (segs[i].radius > 0)
            b.arc(segs[i].radius, segs[i].angle);
        else
            b.straight(segs[i].length);
    }
    if (b.full) return false;
    b.finish();
    return p.n >= 2;
}

bool drive_path_self_intersects(const DrivePath& p) {
    // a uniform grid of kMinGap cells: a pair closer than kMinGap lies in neighbouring cells
    constexpr int kBuckets = 8192;
    int head[kBuckets], next[kDriveMaxSamples];
    std::fill(std::begin(head), std::end(head), -1);
    auto cell = [](float v) { return static_cast<int>(std::floor(double(v) / kMinGap)); };
    auto bucket = [](int cx, int cy) {
        const std::uint32_t h = std::uint32_t(cx) * 73856093u ^ std::uint32_t(cy) * 19349663u;
        return static_cast<int>(h & (kBuckets - 1));
    };
    for (int i = 0; i < p.n; i++) {
        const int cx = cell(p.x[i]), cy = cell(p.y[i]);
        for (int dx = -1; dx <= 1; dx++)
            for (int dy = -1; dy <= 1; dy++)
                for (int j = head[bucket(cx + dx, cy + dy)]; j >= 0; j = next[j]) {
                    if (i - j <= kMinGapSamples) continue;
                    const double ex = double(p.x[i]) - double(p.x[j]), ey = double(p.y[i]) - double(p.y[j]);
                    if (ex * ex + ey * ey < kMinGap * kMinGap) return true;
                }
        const int k = bucket(cx, cy);
        next[i] = head[k];
        head[k] = i;
    }
    return false;
}

void drive_path_generate(DrivePath& p, std::uint64_t seed) {
    if (seed == kDriveTestTrack) {
        drive_path_from_segments(p, kTestTrack, int(std::size(kTestTrack)), seed);
        return;
    }
    for (int attempt = 0; attempt < kMaxAttempts; attempt++) {
        StreamRng r = stream_rng(0xD21F7u ^ seed, std::uint64_t(attempt));
        draw_path(p, r);
        p.seed = seed;
        p.attempts = attempt + 1;
        if (!drive_path_self_intersects(p)) return;
    }
}

namespace {

// the path at arc length s (clamped to the path): position, heading and curvature interpolated
struct PathPoint {
    double x, y, heading, curvature;
};

PathPoint path_at(const DrivePath& p, double s) {
    const double f = clip(s / kDriveDs, 0.0, double(p.n - 1));
    const int i = std::min(static_cast<int>(f), p.n - 2);
    const double t = f - i;
    auto lerp = [&](const float* v) { return double(v[i]) + t * (double(v[i + 1]) - double(v[i])); };
    return {lerp(p.x), lerp(p.y), lerp(p.heading), lerp(p.curvature)};
}

}  // namespace

DriveProjection drive_project(const DrivePath& p, int index, double x, double y, double psi) {
    const int lo = std::max(0, index - kWindowBack), hi = std::min(p.n - 1, index + kWindowAhead);
    // squared distances of the window (a loop the compiler vectorises), then the first minimum
    double dist[kWindowBack + kWindowAhead + 1];
    const int w = hi - lo + 1;
    for (int i = 0; i < w; i++) dist[i] = sq(x - double(p.x[lo + i])) + sq(y - double(p.y[lo + i]));
    int best = std::clamp(index, 0, p.n - 1);
    double bd = 1e300;
    for (int i = 0; i < w; i++)
        if (dist[i] < bd) {
            bd = dist[i];
            best = lo + i;
        }
    // refine on the segments either side of the closest sample
    double s = kDriveDs * best, e2 = bd;
    for (int j = std::max(0, best - 1); j <= std::min(best, p.n - 2); j++) {
        const double ax = p.x[j], ay = p.y[j], bx = double(p.x[j + 1]) - ax, by = double(p.y[j + 1]) - ay;
        const double len2 = bx * bx + by * by;
        if (len2 <= 0) continue;
        const double t = clip(((x - ax) * bx + (y - ay) * by) / len2, 0.0, 1.0);
        const double d = sq(x - ax - t * bx) + sq(y - ay - t * by);
        if (d < e2) {
            e2 = d;
            s = kDriveDs * (j + t);
        }
    }
    const PathPoint q = path_at(p, s);
    const double e_y = -std::sin(q.heading) * (x - q.x) + std::cos(q.heading) * (y - q.y);
    return {best, s, e_y, wrap(psi - q.heading)};
}

// ---- the task ----

void drive_start(DriveState& s, double s0, double speed) {
    const PathPoint q = path_at(s.path, s0);
    s.car = {q.x, q.y, wrap(q.heading), speed, 0, 0, 0, 0};
    s.index = static_cast<int>(std::lround(clip(s0 / kDriveDs, 0.0, double(s.path.n - 1))));
    const DriveProjection pr = drive_project(s.path, s.index, s.car.x, s.car.y, s.car.psi);
    s.index = pr.index;
    s.s = pr.s;
    s.e_y = pr.e_y;
    s.e_psi = pr.e_psi;
    s.prev_a = s.prev_steer = 0;
    s.prev_hb = s.rear_sliding = 0;
    s.outcome = DriveOutcome::Running;
    s.steps = s.wrong_way = s.hb_steps = 0;
    s.mu_drop = 0;
    std::fill(std::begin(s.s_hist), std::end(s.s_hist), s.s);
}

namespace {

// the training pool, generated once per process (a path costs about 1 ms to draw and check, a step
// about 2 us): each path's samples packed back to back
struct PoolPath {
    std::size_t offset;  // into TrainPool::samples
    int n, attempts;
    std::uint64_t seed;
    int counts[5];
};

struct TrainPool {
    std::vector<float> samples;  // per path: x[n], y[n], heading[n], curvature[n]
    std::vector<PoolPath> paths;
};

const TrainPool& train_pool() {
    static const TrainPool pool = [] {
        TrainPool t;
        auto p = std::make_unique<DrivePath>();
        for (int i = 0; i < kDriveTrainPaths; i++) {
            drive_path_generate(*p, std::uint64_t(i));
            PoolPath h{t.samples.size(), p->n, p->attempts, p->seed, {}};
            std::copy(std::begin(p->counts), std::end(p->counts), h.counts);
            t.paths.push_back(h);
            for (const float* v : {p->x, p->y, p->heading, p->curvature})
                t.samples.insert(t.samples.end(), v, v + p->n);
        }
        return t;
    }();
    return pool;
}

}  // namespace

void drive_train_path(DrivePath& p, int i) {
    const TrainPool& t = train_pool();
    const PoolPath& h = t.paths[std::size_t(i)];
    p.n = h.n;
    p.seed = h.seed;
    p.attempts = h.attempts;
    std::copy(std::begin(h.counts), std::end(h.counts), p.counts);
    const float* src = t.samples.data() + h.offset;
    for (float* dst : {p.x, p.y, p.heading, p.curvature}) {
        std::copy(src, src + h.n, dst);
        src += h.n;
    }
}

void drive_train_pool_build() {
    train_pool();
}

template <class Rng>
void drive_reset(DriveState& s, Rng& rng) {
    if (s.mode == DriveMode::Evaluate) {
        drive_path_generate(s.path, s.eval_seed);
        drive_start(s, 0, 0);
        return;
    }
    drive_train_path(s.path, static_cast<int>(rng.integers(0, kDriveTrainPaths)));
    const double s0 = rng.uniform(0, std::max(0.0, s.path.length() - 300));
    const double speed = rng.uniform(0, 30);
    drive_start(s, s0, speed);
    // the option's draw comes last, and only with the option on: the spec's streams are unchanged.
    // Rounded from a continuous draw, so 0 and train_mu_drop have half the weight of the steps
    // between (1/3000 each at train_mu_min = 0.85)
    if (s.train_mu_drop > 0)
        s.mu_drop = static_cast<std::uint16_t>(std::lround(rng.uniform(0, double(s.train_mu_drop))));
}

DriveStepResult drive_step(DriveState& s, double accel, double steer, int hand_brake) {
    const bool hb = hand_brake != 0 && !s.no_hand_brake;
    accel = action_clip(accel);
    steer = action_clip(steer);
    const DriveCarParams& car = s.kinematic_low_speed ? kCarKinematic : kCar;
    DriveCarStep cs;
    if (s.mu_drop == 0) {
        cs = drive_car_step(s.car, car, accel, steer, hb);
    } else {  // this Train episode's road (train_mu_min)
        DriveCarParams road = car;
        road.mu = car.mu * (1 - s.mu_drop * kDriveMuDropUnit);
        cs = drive_car_step(s.car, road, accel, steer, hb);
    }
    const DriveProjection pr = drive_project(s.path, s.index, s.car.x, s.car.y, s.car.psi);
    double reward = (pr.s - s.s) / (kVRef * kStepS);
    s.index = pr.index;
    s.s = pr.s;
    s.e_y = pr.e_y;
    s.e_psi = pr.e_psi;
    s.prev_a = accel;
    s.prev_steer = steer;
    s.prev_hb = hb;
    s.rear_sliding = cs.rear_sliding;
    s.hb_steps += hb;
    s.steps++;
    s.wrong_way = std::cos(s.e_psi) < -0.5 ? s.wrong_way + 1 : 0;
    double& s_back = s.s_hist[s.steps % kStallSteps];
    const bool stalled = s.steps >= kStallSteps && s.s - s_back < kStallMetres;
    s_back = s.s;
    DriveOutcome o = DriveOutcome::Running;
    if (s.s >= s.path.length() - kDriveDs) {
        o = DriveOutcome::Finished;
        reward += kFinishBonus;
    } else if (std::fabs(s.e_y) >
               (s.mode == DriveMode::Train ? kDriveHalfWidth - s.train_margin_cm / 100.0 : kDriveHalfWidth)) {
        o = DriveOutcome::OffRoad;
        reward += s.crash_reward;
    } else if (s.wrong_way >= kSpinSteps) {
        o = DriveOutcome::Spun;
        reward += s.crash_reward;
    } else if (stalled) {
        o = DriveOutcome::Stalled;
        reward += s.stall_reward;
    } else if (s.steps >= (s.mode == DriveMode::Evaluate ? kDriveEvalSteps : kDriveTrainSteps)) {
        o = DriveOutcome::TimeLimit;
    }
    s.outcome = o;
    return {reward, o};
}

void drive_observe(float* obs, const DriveState& s) {
    const DriveCar& c = s.car;
    const double beta = std::atan2(c.v, std::max(c.u, 1.0));
    double o[kDriveObsDim];
    o[0] = c.u / 30;
    o[1] = c.v / 10;
    o[2] = c.r / 2;
    o[3] = std::sin(beta);
    o[4] = std::cos(beta);
    o[5] = c.delta / kCar.delta_max;
    o[6] = c.ax / 10;
    o[7] = s.prev_a;
    o[8] = s.prev_steer;
    o[9] = s.prev_hb ? 1 : -1;
    o[10] = s.rear_sliding ? 1 : -1;
    o[11] = s.e_y / kDriveHalfWidth;
    o[12] = std::sin(s.e_psi);
    o[13] = std::cos(s.e_psi);
    const double cp = std::cos(c.psi), sp = std::sin(c.psi);
    for (int k = 0; k < kDriveLookahead; k++) {
        const double at = s.s + kDriveLookaheadM[k], past = at - s.path.length();
        PathPoint q = path_at(s.path, at);
        if (s.straight_past_end && past > 0) {
            // the finish is a line, not a wall: the road goes on straight beyond it
            q.x += past * std::cos(q.heading);
            q.y += past * std::sin(q.heading);
            q.curvature = 0;
        }
        const double dx = q.x - c.x, dy = q.y - c.y;
        o[14 + 3 * k] = (cp * dx + sp * dy) / 100;
        o[15 + 3 * k] = (-sp * dx + cp * dy) / 100;
        o[16 + 3 * k] = clip(4 * q.curvature, -1.0, 1.0);
    }
    for (int i = 0; i < kDriveObsDim; i++) obs[i] = static_cast<float>(o[i]);
}

bool drive_state_valid(const DriveState& s) {
    const DrivePath& p = s.path;
    if (p.n < 2 || p.n > kDriveMaxSamples) return false;
    for (int i = 0; i < p.n; i++)
        if (!within(p.x[i], -1e4, 1e4) || !within(p.y[i], -1e4, 1e4) || !within(p.heading[i], -1e3, 1e3) ||
            !within(p.curvature[i], -1, 1))
            return false;
    const DriveCar& c = s.car;
    const bool car_ok = within(c.x, -2e4, 2e4) && within(c.y, -2e4, 2e4) && within(c.psi, -kPi, kPi) &&
                        within(c.u, 0 - 100, 100) && within(c.v, -100, 100) && within(c.r, -100, 100) &&
                        within(c.delta, -kCar.delta_max, kCar.delta_max) && within(c.ax, -1e3, 1e3);
    bool hist_ok = true;
    for (double h : s.s_hist) hist_ok = hist_ok && within(h, 0, p.length());
    return car_ok && hist_ok && s.index >= 0 && s.index < p.n && within(s.s, 0, p.length()) &&
           within(s.e_y, -1e4, 1e4) && within(s.e_psi, -kPi, kPi) && within(s.prev_a, -1, 1) &&
           within(s.prev_steer, -1, 1) && s.prev_hb <= 1 && s.rear_sliding <= 1 && s.no_hand_brake <= 1 &&
           s.straight_past_end <= 1 && s.kinematic_low_speed <= 1 &&
           s.train_margin_cm <= 100 * kDriveTrainMarginMax && s.train_mu_drop <= kMuDropMax &&
           s.mu_drop <= kMuDropMax && (s.mode == DriveMode::Train || s.mu_drop == 0) &&
           within(s.stall_reward, kStallPenaltyMin, 0) && within(s.crash_reward, kCrashPenaltyMin, 0) &&
           std::uint8_t(s.mode) <= 1 && std::uint8_t(s.outcome) <= std::uint8_t(DriveOutcome::TimeLimit) &&
           s.steps >= 0 && s.steps <= kDriveEvalSteps && s.wrong_way >= 0 && s.wrong_way <= kSpinSteps &&
           s.hb_steps >= 0 && s.hb_steps <= s.steps;
}

// ---- the scripted controller ----

DriveCommand drive_controller(const DriveState& s, const DriveControllerParams& k) {
    const DriveCar& c = s.car;
    const double L = kCar.a + kCar.b;
    const double cp = std::cos(c.psi), sp = std::sin(c.psi);
    // pure pursuit on the point a speed-dependent distance ahead, with counter-steer on the slip
    const double ld = std::max(k.lookahead_min, k.lookahead_s * c.u);
    const PathPoint q = path_at(s.path, s.s + ld);
    const double dx = q.x - c.x, dy = q.y - c.y;
    const double lx = cp * dx + sp * dy, ly = -sp * dx + cp * dy;
    const double alpha = std::atan2(ly, lx);
    const double beta = std::atan2(c.v, std::max(c.u, 1.0));
    double delta = std::atan(L * 2 * std::sin(alpha) / ld) + k.counter_steer * beta;
    // the speed profile: the slowest of the corner speeds ahead, reached by braking at brake_acc
    double v_target = 100;
    for (double d = 0; d <= 250; d += 2) {
        const double kap = std::fabs(path_at(s.path, s.s + d).curvature);
        const double vc = kap > 1e-6 ? std::sqrt(k.lat_acc / kap) : 100.0;
        v_target = std::min(v_target, std::sqrt(vc * vc + 2 * k.brake_acc * d));
    }
    double accel = clip(0.5 * (v_target - c.u), -1.0, 1.0);
    int hb = 0;
    if (k.hand_brake) {
        // the heading difference to the path hb_lookahead ahead
        const double e = wrap(path_at(s.path, s.s + k.hb_lookahead).heading - c.psi);
        const bool held = s.prev_hb != 0;
        if (c.u > k.hb_min_speed && (std::fabs(e) > k.hb_on || (held && std::fabs(e) > k.hb_off))) {
            hb = 1;
            accel = 0;
            delta = e > 0 ? kCar.delta_max : -kCar.delta_max;
        }
    }
    return {accel, clip(delta / kCar.delta_max, -1.0, 1.0), hb};
}

const char* drive_outcome_name(DriveOutcome o) {
    switch (o) {
        case DriveOutcome::Finished:
            return "finished";
        case DriveOutcome::OffRoad:
            return "off_road";
        case DriveOutcome::Spun:
            return "spun";
        case DriveOutcome::Stalled:
            return "stalled";
        case DriveOutcome::TimeLimit:
            return "time_limit";
        default:
            return "running";
    }
}

namespace {

constexpr double kHairpinCurvature = 1 / 5.0 - 1e-9;  // R ≤ 5 m
constexpr double kStraightCurvature = 1 / 500.0;
constexpr double kHairpinLeadM = 25;

// the paths of a selector, as seeds (kDriveTestTrack for the track)
std::vector<std::uint64_t> suite_seeds(std::string_view which) {
    std::vector<std::uint64_t> seeds;
    if (which == "test") {
        for (int i = 0; i < kDriveTestPaths; i++) seeds.push_back(kDriveTestSeed0 + std::uint64_t(i));
        seeds.push_back(kDriveTestTrack);
        return seeds;
    }
    if (which == "track") return {kDriveTestTrack};
    const std::size_t dash = which.find('-');
    auto number = [](std::string_view t, std::uint64_t& v) {
        if (t.empty() || t.size() > 12) return false;
        v = 0;
        for (char ch : t) {
            if (ch < '0' || ch > '9') return false;
            v = v * 10 + std::uint64_t(ch - '0');
        }
        return true;
    };
    std::uint64_t a = 0, b = 0;
    if (dash == std::string_view::npos || !number(which.substr(0, dash), a) ||
        !number(which.substr(dash + 1), b) || b < a || b - a >= 10000)
        throw std::invalid_argument("drive paths: '" + std::string(which.substr(0, 40)) +
                                    "' is not test, track or a range A-B of at most 10,000 generated paths");
    for (std::uint64_t v = a; v <= b; v++) seeds.push_back(v);
    return seeds;
}

// the samples of hairpins (R ≤ 5 m) as [first, last] runs, and a per-sample straight flag
struct PathMarks {
    std::vector<std::pair<int, int>> hairpins;
    std::vector<std::uint8_t> straight;
};

PathMarks path_marks(const DrivePath& p) {
    PathMarks m;
    for (int i = 0; i < p.n; i++) {
        if (std::fabs(double(p.curvature[i])) < kHairpinCurvature) continue;
        if (!m.hairpins.empty() && m.hairpins.back().second == i - 1)
            m.hairpins.back().second = i;
        else
            m.hairpins.push_back({i, i});
    }
    // straight at i: every sample from 10 m behind to 50 m ahead below 1/500 (a running count)
    std::vector<int> curved(std::size_t(p.n) + 1, 0);
    for (int i = 0; i < p.n; i++)
        curved[std::size_t(i) + 1] =
            curved[std::size_t(i)] + (std::fabs(double(p.curvature[i])) >= kStraightCurvature ? 1 : 0);
    m.straight.resize(std::size_t(p.n));
    for (int i = 0; i < p.n; i++) {
        const int lo = std::max(0, i - 20), hi = std::min(p.n - 1, i + 100);
        m.straight[std::size_t(i)] = curved[std::size_t(hi) + 1] - curved[std::size_t(lo)] == 0;
    }
    return m;
}

// what one path's drive counted beyond its state
struct PathTally {
    double progress = 0;
    int straight_steps = 0, straight_hb = 0;
    std::vector<std::uint8_t> reached, with_hb;  // per hairpin
};

}  // namespace

namespace {

// one driven point: position, speed and whether the hand brake was on for the step that ended there
void trace_step(EnvSuiteTrace& t, const DriveState& s) {
    t.x.push_back(float(s.car.x));
    t.y.push_back(float(s.car.y));
    t.value.push_back(float(std::hypot(s.car.u, s.car.v)));
    t.flag.push_back(s.prev_hb);
}

// a trace's course: the path's centre line every 2 m (and its last sample), the road's half-width
void trace_course(EnvSuiteTrace& t, const DriveState& s) {
    const int every = 4;  // samples are 0.5 m apart
    for (int k = 0; k < s.path.n; k += every) {
        t.course_x.push_back(s.path.x[k]);
        t.course_y.push_back(s.path.y[k]);
    }
    if ((s.path.n - 1) % every != 0) {
        t.course_x.push_back(s.path.x[s.path.n - 1]);
        t.course_y.push_back(s.path.y[s.path.n - 1]);
    }
    t.course_half_width = kDriveHalfWidth;
    trace_step(t, s);  // the start
}

}  // namespace

// a summary value with nothing to measure (no path finished, no hairpin reached): NaN, JSON null
constexpr double kUndefined = std::numeric_limits<double>::quiet_NaN();

EnvSuiteReport drive_run_suite(std::string_view which, const EnvActor& actor,
                               std::span<const double> options) {
    const std::vector<std::uint64_t> seeds = suite_seeds(which);
    const std::size_t n = seeds.size();
    std::vector<DriveState> st(n);
    std::vector<PathMarks> marks(n);
    std::vector<PathTally> tally(n);
    StreamRng unused = stream_rng(0, 0);  // an Evaluate reset draws nothing
    for (std::size_t i = 0; i < n; i++) {
        st[i].mode = DriveMode::Evaluate;
        st[i].eval_seed = seeds[i];
        if (!options.empty()) DriveTask::set_options(st[i], options);
        drive_reset(st[i], unused);
        marks[i] = path_marks(st[i].path);
        tally[i].reached.assign(marks[i].hairpins.size(), 0);
        tally[i].with_hb.assign(marks[i].hairpins.size(), 0);
    }
    std::vector<float> obs(n * kDriveObsDim), params(n * 2);
    std::vector<std::int32_t> ad(n);
    std::vector<EnvSuiteTrace> traces(n);
    for (std::size_t i = 0; i < n; i++) trace_course(traces[i], st[i]);
    std::size_t running = n;
    while (running > 0) {
        for (std::size_t i = 0; i < n; i++) drive_observe(obs.data() + i * kDriveObsDim, st[i]);
        actor.act(actor.ctx, static_cast<int>(n), obs.data(), ad.data(), params.data());
        for (std::size_t i = 0; i < n; i++) {
            DriveState& s = st[i];
            if (s.outcome != DriveOutcome::Running) continue;
            PathTally& t = tally[i];
            const double s0 = s.s;
            const bool straight = marks[i].straight[std::size_t(s.index)] != 0;
            const DriveStepResult r = drive_step(s, params[i * 2], params[i * 2 + 1], ad[i]);
            t.progress += s.s - s0;
            t.straight_steps += straight ? 1 : 0;
            t.straight_hb += straight && s.prev_hb ? 1 : 0;
            const auto& hps = marks[i].hairpins;
            for (std::size_t h = 0; h < hps.size(); h++) {
                const double first = kDriveDs * hps[h].first, last = kDriveDs * hps[h].second;
                if (s.s >= first) t.reached[h] = 1;
                if (s.prev_hb && s.s >= first - kHairpinLeadM && s.s <= last) t.with_hb[h] = 1;
            }
            trace_step(traces[i], s);
            if (r.outcome != DriveOutcome::Running) running--;
        }
    }
    EnvSuiteReport rep;
    rep.traces = std::move(traces);
    rep.value_label = "speed (m/s)";
    rep.flag_label = "hand brake on";
    rep.columns = {"finished", "time_s",   "mean_speed",  "outcome",        "steps",
                   "hb_steps", "hairpins", "hairpins_hb", "straight_steps", "straight_hb_steps"};
    int generated = 0, done = 0, hairpins = 0, hairpins_hb = 0, straights = 0, straights_hb = 0;
    double time_sum = 0;
    for (std::size_t i = 0; i < n; i++) {
        const DriveState& s = st[i];
        const PathTally& t = tally[i];
        const bool fin = s.outcome == DriveOutcome::Finished;
        const double secs = kStepS * s.steps;
        int hr = 0, hh = 0;
        for (std::size_t h = 0; h < t.reached.size(); h++) {
            hr += t.reached[h];
            hh += t.reached[h] && t.with_hb[h] ? 1 : 0;
        }
        const bool track = seeds[i] == kDriveTestTrack;
        rep.item_names.push_back(track ? "track" : std::to_string(seeds[i]));
        rep.outcomes.push_back(drive_outcome_name(s.outcome));
        rep.rows.push_back({fin ? 1.0 : 0.0, fin ? secs : 0.0, secs > 0 ? t.progress / secs : 0.0,
                            double(int(s.outcome)), double(s.steps), double(s.hb_steps), double(hr),
                            double(hh), double(t.straight_steps), double(t.straight_hb)});
        hairpins += hr;
        hairpins_hb += hh;
        straights += t.straight_steps;
        straights_hb += t.straight_hb;
        if (track) {
            rep.summary.push_back({"test_track_finished", fin ? 1.0 : 0.0});
            rep.summary.push_back({"test_track_time_s", fin ? secs : kUndefined});
            continue;
        }
        generated++;
        if (fin) {
            done++;
            time_sum += secs;
        }
    }
    if (generated > 0) {
        rep.summary.insert(rep.summary.begin(),
                           {"mean_completion_time_s", done > 0 ? time_sum / done : kUndefined});
        rep.summary.insert(rep.summary.begin(), {"completion_rate", double(done) / generated});
    }
    rep.summary.push_back(
        {"hairpin_hand_brake_rate", hairpins > 0 ? double(hairpins_hb) / hairpins : kUndefined});
    rep.summary.push_back(
        {"straight_hand_brake_rate", straights > 0 ? double(straights_hb) / straights : kUndefined});
    rep.summary.push_back({"hairpins", double(hairpins)});
    return rep;
}

void drive_unscale_params(double* params, const float* scaled) {
    params[0] = scaled[0];
    params[1] = scaled[1];
}

template void drive_reset<StreamRng>(DriveState&, StreamRng&);

HSAC_ENV_BATCH_INSTANTIATE(DriveTask, StreamRng)

namespace {

// sized for the 15 minutes a seed on the 2 cores (1.5M updates of 2x128 networks at batch 128);
// chosen on generated paths 100-139, not the test paths: 3-step returns and the learning rates falling
// to a tenth over the last 1M updates took seed 0 from 20 % of them to 78 % (docs/RESULTS.md, "Driving
// with a hand brake"). Prioritised replay with two update shards was the default for one sweep
// (df812df) and lost on 4 of its 5 seeds' test paths. The updates run in bf16 with two row shards
// (both cores when the run has two threads): alone on the machine a seed took 542-722 s, against an
// estimated 15-18 min in fp32 with one shard, and the 5 seeds finished 77 % of the test paths against
// the fp32 default's 69 %, no difference shown (docs/RESULTS.md). Without AVX512-BF16 the learner
// runs fp32 and says so. Since the ninth session the run's policy is the one that finished the most
// of 100 validation paths (1,000,000 .. 1,000,099) at an evaluation from 500,000 steps on, and the
// look-ahead points continue the path straight past its end (lookahead_past_end): the spec's
// repeated last point had the agent pull the hand brake on the finish straight (docs/RESULTS.md).
// Since the tenth session the 1.5M updates learn from twice the driving, one update per two env steps
// (utd 0.5, 3M env steps, a replay of 1M rows so that it spans the same 500k updates): acting costs
// little beside the updates, and over 5 seeds the selected policies finished 87 % of the test paths
// against 84 %, the test track on 4 seeds against 1, with the hand brake on 2.4 % of the straight
// steps against 5.7 % (docs/RESULTS.md). Evaluations and selection stay at the same updates.
// Since the twelfth session every second row of each batch is reflected left to right (mirror) and
// the target critics move at tau 0.002: over 5 seeds, paired with the tenth session's trainings, the
// best validation score rose on every seed (95-98 % against 90-94 %), and the selected policies
// finished 96 % of the test paths against 87 %, four seeds at 95 % or more against one, the track on
// 3 seeds against 4 (docs/RESULTS.md). Each change alone had given 91 % and 86 %.
// Since the thirteenth session training episodes leave the road 1 m inside its edge (env.train_margin;
// the suites and selection keep the edge): over 5 seeds the selected policies finished 99 % of the
// test paths, every seed 95 % or more, the track on 4 seeds; a margin of 0.5 m gave 98 % and 4 seeds
// (docs/RESULTS.md).
// Since the fourteenth session each training episode also draws its road's friction from [0.85, 1]
// (env.train_mu_min; the suites and selection drive on mu = 1): the policies had taken R 20 m corners
// past their grip speed and lost the track where one runs into the chicane without a straight, a
// junction no generated path has; over 5 seeds the selected policies finished 99 % of the test paths
// and the track on all 5, and the final weights 100 % and all 5 (docs/RESULTS.md).
constexpr EnvPreset kDrivePresets[] = {
    {"default",
     "2x128 networks, 8 envs, 3,000,000 env steps at 0.5 updates each (1,500,000 updates), gamma 0.99 "
     "(20 Hz: a 5 s horizon), 3-step returns, the learning rates falling to a tenth between updates "
     "500,000 and 1,500,000, bf16 products, two threads with two update shards, the policy selected on "
     "100 validation paths from 1,000,000 steps, the look-ahead continued straight past a path's end, "
     "half of each batch mirrored left to right, target critics at tau 0.002, training episodes leaving "
     "the road 1 m inside its edge, each on a road of friction drawn from [0.85, 1]",
     "gamma=0.99 buffer=1000000 batch=128 actor_hidden=128,128 critic_hidden=128,128 lr_actor=0.0003 "
     "lr_critic=0.0003 lr_alpha=0.0003 tau=0.002 num_envs=8 total_env_steps=3000000 utd=0.5 mirror=1 "
     "warmup_steps=5000 learning_starts=5000 eval_every=50000 eval_episodes=16 final_eval_episodes=64 "
     "nstep=3 lr_decay_start=500000 lr_decay_updates=1000000 lr_final=0.1 precision=bf16 threads=2 "
     "update_shards=2 select_paths=100 select_first=1000000 select_from=1000000 env.lookahead_past_end=1 "
     "env.train_margin=1 env.train_mu_min=0.85"},
};

constexpr EnvOption kDriveOptions[] = {
    {"hand_brake", "1: the agent's hand brake acts; 0: it never does (the ablation of specs/drive.md §5)", 0,
     1, 1},
    {"stall_penalty",
     "reward when the stall rule ends an episode (specs/drive.md §4.2: 0, no penalty; -10 prices a stall "
     "like leaving the road)",
     kStallPenaltyMin, 0, 0},
    {"crash_penalty",
     "reward when leaving the road or spinning ends an episode (specs/drive.md §4.2: -10; lower prices a "
     "crash against the time a faster corner saves)",
     kCrashPenaltyMin, 0, kDriveCrashPenalty},
    {"lookahead_past_end",
     "look-ahead points past the path's end: 0 repeat its last point (specs/drive.md §4.1), 1 continue it "
     "straight (the finish is a line, not a wall)",
     0, 1, 0},
    {"kinematic_low_speed",
     "1: below 2 m/s the car follows the kinematic single-track model, and from 3 m/s the dynamic one "
     "(between, each sub-step pulls it towards the kinematic one); 0: the spec's slip-angle regulariser "
     "alone, under which a crawling car at full lock pivots far inside its 8.5 m turning radius",
     0, 1, 0},
    {"train_margin",
     "metres inside the road's edge at which an episode of a batch leaves the road (to the cm; 0: the edge, "
     "specs/drive.md §4.2): training, the trainer's evaluations and `hsac eval` without --paths; the "
     "held-out suites (--paths) and model selection keep the edge, so a policy learns to keep this much "
     "road in hand",
     0, kDriveTrainMarginMax, 0},
    {"train_mu_min",
     "the least road friction of an episode of a batch (× the car's mu = 1.0, to 1e-4; 1: the spec's road): "
     "each draws its mu uniformly from [train_mu_min, 1], hidden from the policy; training, the trainer's "
     "evaluations and `hsac eval` without --paths; the held-out suites (--paths) and model selection keep "
     "mu = 1, so a policy learns to keep grip in hand",
     kDriveTrainMuMin, 1, 1}};

// left and right (specs/drive.md §6's mirror test): lateral velocity, yaw rate, the slip angle's sine,
// the steering angle and the last steering action, the lateral offset, the heading error's sine, and
// every look-ahead point's lateral coordinate and curvature; the steering column of the actions
constexpr auto kDriveMirrorObs = [] {
    std::array<int, 7 + 2 * kDriveLookahead> m{1, 2, 3, 5, 8, 11, 12};
    for (int k = 0; k < kDriveLookahead; k++) {
        m[std::size_t(7 + 2 * k)] = 15 + 3 * k;
        m[std::size_t(8 + 2 * k)] = 16 + 3 * k;
    }
    return m;
}();
constexpr int kDriveMirrorParams[] = {1};
constexpr EnvMirror kDriveMirror = {kDriveMirrorObs, kDriveMirrorParams};

// validation sets for model selection lie past the training pool and below the test stream (2^31 + i)
constexpr EnvSuite kDriveSuite = {
    "test (the 20 held-out paths and the test track), track, or A-B (generated paths A..B)",
    &drive_run_suite,
    "test",
    "completion_rate",
    std::uint64_t(kDriveTrainPaths),
    kDriveTestSeed0};

}  // namespace

const EnvInfo& drive_env_info() {
    static const EnvInfo info = {
        "drive",
        "drift-drive (specs/drive.md): follow a generated path fast, throttle/brake, "
        "steering and a hand brake",
        &kDriveSpec,
        1.0,
        nullptr,
        kDrivePresets,
        std::nullopt,
        {},
        &any_batch_create<DriveTask>,
        nullptr,
        &kDriveSuite,
        kDriveOptions,
        &kDriveMirror};
    return info;
}

}  // namespace hsac::envs
