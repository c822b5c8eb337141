#include "envs/goal.h"

#include <cmath>
#include <limits>

#include "envs/registry.h"
#include "envs/rng.h"

namespace hsac::envs {

namespace {

constexpr double kPi = 3.141592653589793, kTwoPi = 6.283185307179586;
constexpr double kHalfLength = 40.0 / 2;  // the half pitch: x ∈ [0, 20]
constexpr double kHalfWidth = 30.0 / 2;   // y ∈ [−15, 15]
constexpr double kGoalHalf = 14.02 / 2;   // the goal mouth |y| ≤ 7.01
constexpr double kGoalDepth = 2.44;
constexpr double kGoalAreaLength = 5.5, kGoalAreaHalf = 18.32 / 2;
constexpr double kKickable = 0.9 + 0.7;
constexpr double kCatchable = 2.0, kCatchProbability = 1.0;
constexpr double kInertia = 5.0;
constexpr double kMinPower = -100, kMaxPower = 100;

// per-entity configuration (§1)
struct BodyConfig {
    double power_rate, size, rand, accel_max, speed_max, decay;
};

constexpr BodyConfig kPlayerCfg = {0.006, 0.9, 0.1, 1.0, 1.0, 0.4};
constexpr BodyConfig kBallCfg = {0.027, 0.4, 0.05, 2.7, 2.7, 0.94};

inline double bound(double v, double lo, double hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

inline double norm2(double x, double y) {
    return std::sqrt(x * x + y * y);
}

inline double dist(const GoalBody& a, const GoalBody& b) {
    return norm2(a.x - b.x, a.y - b.y);
}

inline double dist_sq(const GoalBody& a, const GoalBody& b) {
    const double x = a.x - b.x, y = a.y - b.y;
    return x * x + y * y;
}

// sqrt(q) < c and sqrt(q) <= c, skipping the square root when q is clearly away from c²: the margin
// (1e-9 relative) dwarfs every rounding involved, so the answer is always the exact comparison's
inline bool sqrt_less(double q, double c) {
    const double c2 = c * c;
    if (q < c2 * (1 - 1e-9)) return true;
    if (q > c2 * (1 + 1e-9)) return false;
    return std::sqrt(q) < c;
}

inline bool sqrt_less_equal(double q, double c) {
    const double c2 = c * c;
    if (q < c2 * (1 - 1e-9)) return true;
    if (q > c2 * (1 + 1e-9)) return false;
    return std::sqrt(q) <= c;
}

inline double ang(const GoalBody& a, double bx, double by) {
    return std::atan2(by - a.y, bx - a.x);
}

inline double norm_angle(double t) {
    while (t > kPi) t -= kTwoPi;
    while (t < -kPi) t += kTwoPi;
    return t;
}

inline bool close(double a, double b) {
    return std::fabs(norm_angle(a - b)) < kPi / 8;
}

// §6.1: multiplicative angle noise, velocity-proportional acceleration noise, per-component clips
template <class Rng>
inline void accelerate(GoalBody& e, const BodyConfig& c, Rng& rng, double power, double theta) {
    const double rr = rng.uniform(-c.rand, c.rand);
    theta = (1 + rr) * theta;
    const double rmax = c.rand * norm2(e.vx, e.vy);
    const double n0 = rng.uniform(-rmax, rmax);
    const double n1 = rng.uniform(-rmax, rmax);
    const double rate = power * c.power_rate;
    double ax = rate * std::cos(theta) + n0, ay = rate * std::sin(theta) + n1;
    ax = bound(ax, -c.accel_max, c.accel_max);
    ay = bound(ay, -c.accel_max, c.accel_max);
    e.vx = e.vx + ax;
    e.vy = e.vy + ay;
    e.vx = bound(e.vx, -c.speed_max, c.speed_max);
    e.vy = bound(e.vy, -c.speed_max, c.speed_max);
}

inline bool can_kick(const GoalState& s) {
    return sqrt_less_equal(dist_sq(s.p, s.b), kKickable);
}

// kick_power given the player-ball distance d (the original recomputes it; the value is the same)
inline double kick_power(const GoalState& s, double d) {
    const double a = ang(s.p, s.b.x, s.b.y);
    const double dd = std::fabs(norm_angle(a - s.p.o));
    return 1 - (0.25 * dd) / kPi - (0.25 * d) / kKickable;
}

// cos and sin of the player's orientation, kept across the frames of a step (o changes only on turns)
struct Facing {
    double o = std::numeric_limits<double>::quiet_NaN();
    double c = 0, s = 0;
};

constexpr double kTanPi8 = 0.41421356237309503;  // tan(π/8) = √2 − 1

// true only when the ball direction (dx, dy) is within π/8 of orientation o by a margin (about 4e-9
// rad) far larger than the rounding of close()'s atan2 and norm_angle path (below 1e-10 for |o| < 1000),
// so close() would certainly say true; false means "unknown, ask close()"
inline bool surely_close(Facing& f, double o, double dx, double dy) {
    if (!(std::fabs(o) < 1000)) return false;
    if (!(f.o == o)) {
        f.o = o;
        f.c = std::cos(o);
        f.s = std::sin(o);
    }
    const double dot = f.c * dx + f.s * dy, cross = f.c * dy - f.s * dx;
    return dot > 0 && std::fabs(cross) < (kTanPi8 * (1 - 1e-8)) * dot;
}

// §6.2 to_ball: turn towards the ball, or dash when facing it but out of reach. Facing the ball, the
// angle to it is only compared, so the atan2 is skipped when the comparison is certain
template <class Rng>
inline void to_ball(GoalState& s, Rng& rng, Facing& facing) {
    if (surely_close(facing, s.p.o, s.b.x - s.p.x, s.b.y - s.p.y)) {
        if (!can_kick(s)) accelerate(s.p, kPlayerCfg, rng, 10, s.p.o);
        return;
    }
    const double a = ang(s.p, s.b.x, s.b.y);
    if (!close(s.p.o, a)) {
        const double m = norm_angle(a - s.p.o);
        const double sp = norm2(s.p.vx, s.p.vy);
        s.p.o = s.p.o + m / (1 + kInertia * sp);
    } else if (!can_kick(s)) {
        accelerate(s.p, kPlayerCfg, rng, 10, s.p.o);
    }
}

// §6.3 kick_to(target): the offset is measured from the player, the kick angle is o_P + (θ − o_P)
template <class Rng>
inline void kick_to(GoalState& s, Rng& rng, Facing& facing, double tx, double ty) {
    // can_kick and kick_power are pure functions of the unchanged state: evaluated once each, where the
    // original evaluates them twice (before the kick and again inside it) with the same results
    if (!can_kick(s)) {
        to_ball(s, rng, facing);
        return;
    }
    const double kp = kick_power(s, dist(s.p, s.b));
    const double c = 1 - kBallCfg.decay;
    const double ax = c * (tx - s.p.x) - s.b.vx, ay = c * (ty - s.p.y) - s.b.vy;
    double power = norm2(ax, ay) / (kp * kBallCfg.power_rate);
    const double theta = std::atan2(ay, ax);
    const double direction = theta - s.p.o;
    power = bound(power, kMinPower, kMaxPower);
    power = power * kp;
    accelerate(s.b, kBallCfg, rng, power, s.p.o + direction);
}

// §6.4: intercept a ball heading for the goal, otherwise chase its predicted stop point
template <class Rng>
inline void goalie_move(GoalState& s, Rng& rng) {
    const double c = 1 - kBallCfg.decay;
    const double ex = s.b.x + s.b.vx / c, ey = s.b.y + s.b.vy / c;
    const double dx = ex - s.b.x, dy = ey - s.b.y;
    const double grad = dx != 0 ? dy / dx : 0.0;
    const double yint = s.b.y - grad * s.b.x;
    const double gy = (grad * 40) / 2 + yint;
    if (ex > kHalfLength && -9.01 <= gy && gy <= 9.01 && grad != 0) {
        const double g2 = -1 / grad;
        const double yint2 = s.g.y - g2 * s.g.x;
        const double bx = (yint2 - yint) / (grad - g2);
        const double by = grad * bx + yint;
        const double a = ang(s.g, bx, by);
        accelerate(s.g, kPlayerCfg, rng, 20, a);
        s.g.o = a;
    } else {
        const double a = ang(s.g, ex, ey);
        s.g.o = a;
        accelerate(s.g, kPlayerCfg, rng, 8, a);
    }
}

inline void integrate(GoalBody& e, double decay) {
    e.x = e.x + e.vx;
    e.y = e.y + e.vy;
    e.vx = e.vx * decay;
    e.vy = e.vy * decay;
}

inline void collide(GoalBody& e1, double s1, GoalBody& e2, double s2) {
    if (!sqrt_less(dist_sq(e1, e2), s1 + s2)) return;
    const double d = dist(e1, e2);
    const double overlap = (s1 + s2 - d) / 2;
    const double t1 = ang(e1, e2.x, e2.y), t2 = ang(e2, e1.x, e1.y);
    e1.x = e1.x + overlap * std::cos(t2);
    e1.y = e1.y + overlap * std::sin(t2);
    e2.x = e2.x + overlap * std::cos(t1);
    e2.y = e2.y + overlap * std::sin(t1);
    e1.vx = -e1.vx;
    e1.vy = -e1.vy;
    e2.vx = -e2.vx;
    e2.vy = -e2.vy;
}

inline bool in_net(const GoalBody& b) {
    return kHalfLength <= b.x && b.x <= kHalfLength + kGoalDepth && -kGoalHalf <= b.y && b.y <= kGoalHalf;
}

inline bool in_field(const GoalBody& b) {
    return 0 <= b.x && b.x <= kHalfLength && -kHalfWidth <= b.y && b.y <= kHalfWidth;
}

// the keeper's target for ball position (bx, by) (§2 step 4)
inline void keeper_target(double& xv, double& yv, double bx, double by) {
    const double grad = -by / (kHalfLength - bx);
    const double yint = by - grad * bx;
    const double x_lo = kHalfLength - kGoalAreaLength;
    if (bx < x_lo)
        xv = bx;
    else if (by < -kGoalAreaHalf)
        xv = (-kGoalAreaHalf - yint) / grad;
    else
        xv = (kGoalAreaHalf - yint) / grad;
    xv = bound(xv, x_lo, kHalfLength);
    yv = bound(grad * xv + yint, -kGoalAreaHalf, kGoalAreaHalf);
}

}  // namespace

void goal_reset_at(GoalState& s, double y0) {
    s.p = {0.0, y0, 0.0, 0.0, std::atan2(0 - y0, kHalfLength - 0)};
    const double r = kKickable - 1e-12;
    s.b = {s.p.x + r * std::cos(s.p.o), s.p.y + r * std::sin(s.p.o), 0.0, 0.0, 0.0};
    double gx, gy;
    keeper_target(gx, gy, s.b.x, s.b.y);
    s.g = {gx, gy, 0.0, 0.0, 0.0};
    s.g.o = ang(s.g, s.b.x, s.b.y);
    s.time = 0;
}

template <class Rng>
void goal_reset(GoalState& s, Rng& rng) {
    goal_reset_at(s, rng.uniform(-kHalfWidth, kHalfWidth));
}

double goal_distance(const GoalState& s) {
    const double x = s.b.x, y = s.b.y;
    if (x < kHalfLength) {
        if (y < -kGoalHalf) return norm2(x - kHalfLength, y + kGoalHalf);
        if (y > kGoalHalf) return norm2(x - kHalfLength, y - kGoalHalf);
        return kHalfLength - x;
    }
    if (y < -kGoalHalf) return kGoalHalf - y;  // the original's sign bug: over-counts by 14.02
    if (y > kGoalHalf) return y - kGoalHalf;
    return 0;
}

namespace {

// one frame, forced inline into the step loop so the state stays in registers
template <class Rng>
[[gnu::always_inline]] inline GoalFrame frame_impl(GoalState& s, Rng& rng, Facing& facing, int k,
                                                   double kick_x, double shoot_y) {
    // 1 player: KICK_TO aims at (x, x) (the original's bug); a shot aims just past the goal line
    if (k == 0)
        kick_to(s, rng, facing, kick_x, kick_x);
    else
        kick_to(s, rng, facing, kHalfLength + kBallCfg.size, bound(shoot_y, -kGoalHalf, kGoalHalf));
    // 2 keeper, 3 integrate, 4 one collision pass in a fixed pair order
    goalie_move(s, rng);
    integrate(s.p, kPlayerCfg.decay);
    integrate(s.g, kPlayerCfg.decay);
    integrate(s.b, kBallCfg.decay);
    collide(s.p, kPlayerCfg.size, s.g, kPlayerCfg.size);
    collide(s.p, kPlayerCfg.size, s.b, kBallCfg.size);
    collide(s.g, kPlayerCfg.size, s.b, kBallCfg.size);
    // 5 terminal test: the catch draw happens whenever the ball is not in the net
    if (in_net(s.b)) return {50.0, true};
    const double u = rng.random_sample();
    const bool caught = u <= kCatchProbability && sqrt_less(dist_sq(s.g, s.b), kCatchable);
    if (caught || !in_field(s.b)) return {goal_penalty(s), true};
    return {0.0, false};
}

}  // namespace

double goal_penalty(const GoalState& s) {
    // the original negates the distance, which is the integer 0 in the goal mouth past the line: the
    // reward is then +0, never −0.0 (0.0 − d equals −d bit for bit for every d > 0)
    return 0.0 - goal_distance(s);
}

template <class Rng>
GoalFrame goal_frame(GoalState& s, Rng& rng, int k, double kick_x, double shoot_y) {
    Facing facing;
    return frame_impl(s, rng, facing, k, kick_x, shoot_y);
}

template <class Rng>
GoalStepResult goal_step(GoalState& state, Rng& rng, int k, const double* params) {
    state.time = state.time + 1;
    if (state.time == kGoalTimeLimit) return {goal_penalty(state), true, true, 0};
    // a local copy the compiler can keep in registers across libm calls
    GoalState s = state;
    const double kick_x = bound(params[0], 0.0, 40.0);
    const double shoot_y = bound(params[k == 2 ? 3 : 2], -kGoalHalf, kGoalHalf);
    GoalStepResult r{0.0, false, false, 0};
    Facing facing;
    for (;;) {
        r.frames++;
        const GoalFrame f = frame_impl(s, rng, facing, k, kick_x, shoot_y);
        r.reward = f.reward;
        r.terminal = f.end;
        if (f.end) break;
        if (r.frames >= kGoalMaxFrames) {
            r.reward = goal_penalty(s);
            r.terminal = true;
            break;
        }
        // KICK_TO ends once the ball has (nearly) stopped within reach; a shot runs to the episode's end
        if (k == 0 && sqrt_less_equal(s.b.vx * s.b.vx + s.b.vy * s.b.vy, 0.1) && can_kick(s)) break;
    }
    state = s;
    return r;
}

bool goal_surely_close(double o, double dx, double dy) {
    Facing f;
    return surely_close(f, o, dx, dy);
}

bool goal_close(double o, double dx, double dy) {
    return close(o, std::atan2(dy, dx));
}

void goal_observe(double* obs, const GoalState& s) {
    const double v[kGoalRawObsDim] = {s.p.x,  s.p.y,  s.p.vx, s.p.vy, s.p.o, s.g.x,  s.g.y,
                                      s.g.vx, s.g.vy, s.g.o,  s.b.x,  s.b.y, s.b.vx, s.b.vy};
    for (int i = 0; i < kGoalRawObsDim; i++) obs[i] = v[i];
}

void goal_observe_mpdqn(double* obs, const GoalState& s) {
    double raw[kGoalObsDim];
    goal_observe(raw, s);
    // GoalObservationWrapper: unit vector keeper→ball, keeper's projection on the goal line
    const double dx = s.b.x - s.g.x, dy = s.b.y - s.g.y;
    // numpy.linalg.norm is sqrt(dot(v, v)); its BLAS ddot accumulates with a fused multiply-add
    const double n = std::sqrt(std::fma(dy, dy, dx * dx));
    raw[14] = dx / n;
    raw[15] = dy / n;
    if (s.g.x == s.b.x) {
        raw[16] = s.g.y < s.b.y ? -kGoalHalf : kGoalHalf;
    } else {
        const double grad = (s.g.y - s.b.y) / (s.g.x - s.b.x);
        const double y_int = s.b.y - grad * s.b.x;
        raw[16] = bound((grad * 40) / 2 + y_int, -kGoalHalf, 14.02);
    }
    // ScaledStateWrapper: float32 bounds, float32 range, double arithmetic
    constexpr float kPiF = static_cast<float>(kPi);
    static constexpr float kLow[kGoalObsDim] = {0,     -15, -1,  -1, -kPiF, 0,  -15, -1,    -1,
                                                -kPiF, 0,   -15, -3, -3,    -1, -1,  -7.01f};
    static constexpr float kHigh[kGoalObsDim] = {20,   15, 1,  1, kPiF, 20, 15, 1,     1,
                                                 kPiF, 20, 15, 3, 3,    1,  1,  14.02f};
    for (int i = 0; i < kGoalObsDim; i++) {
        const float range = kHigh[i] - kLow[i];
        obs[i] = 2.0 * (raw[i] - static_cast<double>(kLow[i])) / static_cast<double>(range) - 1.0;
    }
}

void goal_observe_mpdqn(float* obs, const GoalState& s) {
    double o[kGoalObsDim];
    goal_observe_mpdqn(o, s);
    for (int i = 0; i < kGoalObsDim; i++) obs[i] = static_cast<float>(o[i]);
}

void goal_unscale_params(double* params, const float* scaled) {
    static constexpr float kLow[4] = {0, -15, -7.01f, -7.01f}, kHigh[4] = {40, 15, 7.01f, 7.01f};
    for (int i = 0; i < 4; i++) {
        const float range = kHigh[i] - kLow[i];
        params[i] = static_cast<double>(range * (scaled[i] + 1.0f) / 2.0f + kLow[i]);
    }
}

#define HSAC_GOAL_INSTANTIATE(R)                                           \
    template void goal_reset<R>(GoalState&, R&);                           \
    template GoalFrame goal_frame<R>(GoalState&, R&, int, double, double); \
    template GoalStepResult goal_step<R>(GoalState&, R&, int, const double*);
HSAC_GOAL_INSTANTIATE(NumpyRng)
HSAC_GOAL_INSTANTIATE(StreamRng)
HSAC_GOAL_INSTANTIATE(ReplayRng)
#undef HSAC_GOAL_INSTANTIATE

HSAC_ENV_BATCH_INSTANTIATE(GoalTask, StreamRng)
HSAC_ENV_BATCH_INSTANTIATE(GoalTask, NumpyRng)

namespace {

constexpr EnvPreset kGoalPresets[] = {
    // issue 14: batch 256 and a discrete target annealed from the entropy of eps-greedy 0.5 to 0.1
    // over the first 20,000 updates; 0.805 +- 0.011 over 30 seeds under MP-DQN's protocol, chosen
    // among the variants of docs/RESULTS.md on seeds 0-9
    {"default",
     "1x256 networks, batch 256, 8 envs, per-action temperatures, the discrete target annealed (eps 0.5 to "
     "0.1 over 20,000 updates)",
     "gamma=0.95 buffer=20000 batch=256 actor_hidden=256 critic_hidden=256 lr_actor=0.001 lr_critic=0.001 "
     "lr_alpha=0.001 tau=0.01 weighting=per_action_alpha target_entropy_d_eps_start=0.5 "
     "entropy_anneal_updates=20000 num_envs=8 total_env_steps=150000 warmup_steps=2000 "
     "learning_starts=1000 eval_every=7500 eval_episodes=100 final_eval_episodes=1000"},
    // the default before issue 14's Goal study: per-action temperatures, the best of five weightings
    // on 6 seeds under MP-DQN's protocol (docs/RESULTS.md, the collapse study)
    {"peralpha", "the default before issue 14: 1x256 networks, batch 128, 8 envs, per-action temperatures",
     "gamma=0.95 buffer=20000 batch=128 actor_hidden=256 critic_hidden=256 lr_actor=0.001 lr_critic=0.001 "
     "lr_alpha=0.001 tau=0.01 weighting=per_action_alpha num_envs=8 total_env_steps=150000 warmup_steps=2000 "
     "learning_starts=1000 eval_every=7500 eval_episodes=100 final_eval_episodes=1000"},
    {"paper", "MP-DQN-matched: 2x256 networks, one env, 400,000 env steps",
     "gamma=0.95 buffer=20000 batch=128 actor_hidden=256,256 critic_hidden=256,256 num_envs=1 "
     "total_env_steps=400000 warmup_steps=1000 learning_starts=128 eval_every=20000 eval_episodes=100 "
     "final_eval_episodes=1000"},
};

// the paper's Table 1 (mean and 95% CI over seeds)
constexpr PublishedResult kGoalPublished[] = {{"MP-DQN (Bester et al. 2019)", 0.789, 0.070},
                                              {"Hybrid SAC (paper)", 0.728, 0.047}};

}  // namespace

const EnvInfo& goal_env_info() {
    static const EnvInfo info = {"goal",
                                 "Goal-v0 robot soccer (bit-exact port): kick and shoot past the keeper",
                                 &kGoalSpec,
                                 kGoalRewardScale,
                                 "P(goal)",
                                 kGoalPresets,
                                 RefEnv::Goal,
                                 kGoalPublished,
                                 &any_batch_create<GoalTask>};
    return info;
}

}  // namespace hsac::envs
