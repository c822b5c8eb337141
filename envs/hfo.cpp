// mini-HFO's physics, features and reward (envs/hfo.h; ../shared/specs/hfo.md, section numbers below)
#include "envs/hfo.h"

#include <cmath>
#include <cstring>

#include "envs/registry.h"

namespace hsac::envs {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// §2 geometry
constexpr double kBallSize = 0.085, kPlayerSize = 0.3, kKickableMargin = 0.7;
constexpr double kKickableArea = kPlayerSize + kBallSize + kKickableMargin;  // 1.085
constexpr double kClientKickable = kKickableArea - 0.055;                    // librcsc full state: 1.03
constexpr double kCollideDist = kPlayerSize + kBallSize;                     // 0.385
constexpr double kAreaX = 52.5, kAreaY = 34.0;
constexpr double kPostX = 52.44, kPostY = 7.07, kPostRadius = 0.06;
constexpr double kGoalLineX = kAreaX + kBallSize;  // 52.585
constexpr double kGoalMouthY = 7.01 + kPostRadius;

// §3, §4 server parameters
constexpr double kDashPowerRate = 0.006, kKickPowerRate = 0.027, kDashAngleStep = 45.0;
constexpr double kSideDashRate = 0.4, kBackDashRate = 0.6;
constexpr double kInertiaMoment = 5.0, kKickRand = 0.1;
constexpr double kPlayerAccelMax = 1.0, kPlayerSpeedMax = 1.05, kPlayerDecay = 0.4, kPlayerRand = 0.1;
constexpr double kBallAccelMax = 2.7, kBallSpeedMax = 3.0, kBallDecay = 0.94, kBallRand = 0.05;
constexpr double kStaminaMax = 8000, kStaminaIncMax = 45, kExtraStamina = 50;
constexpr double kEffortMin = 0.6, kEffortDecThr = 0.3, kEffortDec = 0.005, kEffortIncThr = 0.6,
                 kEffortInc = 0.01;
constexpr double kRecoverDecThr = 0.3, kRecoverDec = 0.002, kRecoverMin = 0.5;

// §6 feature scales
constexpr double kMaxHfoDist = 85.90838141105378;  // sqrt(52.5² + 68²)
constexpr double kSelfSpeedMax = 0.46, kBallSpeedNorm = 5.0;

double clip(double v, double lo, double hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

double finite_or_zero(double v) {
    return std::isfinite(v) ? v : 0.0;
}

// (−π, π]
double norm_angle(double a) {
    if (a > -kPi && a <= kPi) return a;
    a = std::remainder(a, 2 * kPi);
    return a <= -kPi ? a + 2 * kPi : a;
}

double proximity(double d, double scale) {
    return 1.0 - 2.0 * clip(d / scale, 0.0, 1.0);
}

double norm_range(double x, double lo, double hi) {
    return 2.0 * (clip(x, lo, hi) - lo) / (hi - lo) - 1.0;
}

double flag(bool b) {
    return b ? 1.0 : -1.0;
}

// a polar vector of length U[0, max_len] and direction U[−π, π] (rcssserver's noise), added to (x, y)
template <class Rng>
void add_polar_noise(double& x, double& y, Rng& rng, double max_len) {
    const double len = rng.uniform(0.0, max_len);
    const double dir = rng.uniform(-kPi, kPi);
    x += len * std::cos(dir);
    y += len * std::sin(dir);
}

void cap_length(double& x, double& y, double max_len) {
    const double n2 = x * x + y * y;
    if (n2 > max_len * max_len) {
        const double k = max_len / std::sqrt(n2);
        x *= k;
        y *= k;
    }
}

// §4.3: an object of radius r moves by (vx, vy) past the two right posts. An overlap is pushed out
// first (its inward radial velocity reflected); a move that enters a post's disc stops at the contact,
// mirrors the rest of the move and the velocity about the contact normal and goes on (at most four
// contacts, which no real move reaches). Returns whether a post was touched.
bool move_past_posts(double& x, double& y, double& vx, double& vy, double r) {
    const double R = kPostRadius + r;
    bool hit = false;
    for (int k = 0; k < 2; k++) {
        const double cy = k == 0 ? -kPostY : kPostY;
        const double dx = x - kPostX, dy = y - cy, d2 = dx * dx + dy * dy;
        if (d2 >= R * R) continue;
        const double d = std::sqrt(d2);
        const double nx = d > 0 ? dx / d : -1.0, ny = d > 0 ? dy / d : 0.0;
        x = kPostX + nx * R;
        y = cy + ny * R;
        const double vr = vx * nx + vy * ny;
        if (vr < 0) {
            vx -= 2 * vr * nx;
            vy -= 2 * vr * ny;
        }
        hit = true;
    }
    double mx = vx, my = vy;  // the move still to make
    for (int contact = 0; contact < 4; contact++) {
        double t_hit = 2.0, cy_hit = 0.0;
        const double a = mx * mx + my * my;
        if (a == 0) break;
        for (int k = 0; k < 2; k++) {
            const double cy = k == 0 ? -kPostY : kPostY;
            const double fx = x - kPostX, fy = y - cy;
            const double b = 2 * (fx * mx + fy * my), c = fx * fx + fy * fy - R * R;
            if (c <= 0 || b >= 0) continue;  // inside already (pushed out above) or moving away
            const double disc = b * b - 4 * a * c;
            if (disc < 0) continue;
            const double t = (-b - std::sqrt(disc)) / (2 * a);
            if (t >= 0 && t <= 1 && t < t_hit) {
                t_hit = t;
                cy_hit = cy;
            }
        }
        if (t_hit > 1) break;
        x += t_hit * mx;
        y += t_hit * my;
        const double nx = (x - kPostX) / R, ny = (y - cy_hit) / R;
        const double rx = (1 - t_hit) * mx, ry = (1 - t_hit) * my;
        const double rn = rx * nx + ry * ny, vn = vx * nx + vy * ny;
        mx = rx - 2 * rn * nx;
        my = ry - 2 * rn * ny;
        vx -= 2 * vn * nx;
        vy -= 2 * vn * ny;
        hit = true;
    }
    x += mx;
    y += my;
    return hit;
}

// §4.1 for one object: accelerate (capped), cap the speed, add noise, move (posts), decay
template <class Rng>
bool move_object(double& x, double& y, double& vx, double& vy, double ax, double ay, double accel_max,
                 double speed_max, double decay, double rand, double radius, bool noise, Rng& rng) {
    if (ax != 0 || ay != 0) {
        cap_length(ax, ay, accel_max);
        vx += ax;
        vy += ay;
        cap_length(vx, vy, speed_max);
    }
    if (noise) add_polar_noise(vx, vy, rng, rand * std::sqrt(vx * vx + vy * vy));
    const bool hit = move_past_posts(x, y, vx, vy, radius);
    vx *= decay;
    vy *= decay;
    return hit;
}

// §3.1: the dash's acceleration of the player (stamina spent here)
void dash(HfoState& s, double power, double direction, double& ax, double& ay) {
    double p = clip(finite_or_zero(power), -100, 100);
    double d = clip(finite_or_zero(direction), -180, 180);
    d = kDashAngleStep * std::nearbyint(d / kDashAngleStep);  // round half to even: 8 directions
    const double ad = std::fabs(d);
    const double rate =
        clip(ad <= 90 ? kSideDashRate + (1 - kSideDashRate) * (1 - ad / 90)
                      : kBackDashRate - (kBackDashRate - kSideDashRate) * (1 - (ad - 90) / 90),
             0.0, 1.0);
    const double dir = s.body + d * kDeg + (p < 0 ? kPi : 0.0);
    const double ux = std::cos(dir), uy = std::sin(dir);
    if (s.opt.conserve_dash_power && p != 0) {
        // the client lowers the power so that |v + a| stays within player_speed_max
        const double a_full = std::fabs(s.effort * p * rate * kDashPowerRate);
        const double nx = s.pvx + a_full * ux, ny = s.pvy + a_full * uy;
        if (nx * nx + ny * ny > kPlayerSpeedMax * kPlayerSpeedMax) {
            const double vu = s.pvx * ux + s.pvy * uy, v2 = s.pvx * s.pvx + s.pvy * s.pvy;
            const double a_max =
                -vu + std::sqrt(std::max(0.0, vu * vu - v2 + kPlayerSpeedMax * kPlayerSpeedMax));
            if (a_max < a_full) p *= std::max(a_max, 0.0) / a_full;
        }
    }
    double consumed = p < 0 ? -2 * p : p;
    if (consumed > s.stamina + kExtraStamina) {
        consumed = s.stamina + kExtraStamina;
        p = p < 0 ? -consumed / 2 : consumed;
    }
    s.stamina = std::max(0.0, s.stamina - consumed);
    const double a = std::fabs(s.effort * p * rate * kDashPowerRate);
    ax += a * ux;
    ay += a * uy;
}

// §3.2
template <class Rng>
void turn(HfoState& s, Rng& rng, double moment) {
    const double m = clip(finite_or_zero(moment), -180, 180) * kDeg;
    const double u = s.opt.noise ? rng.uniform(-kPlayerRand, kPlayerRand) : 0.0;
    const double speed = std::sqrt(s.pvx * s.pvx + s.pvy * s.pvy);
    s.body = norm_angle(s.body + m * (1 + u) / (1 + kInertiaMoment * speed));
}

// §3.3: the ball's acceleration from a kick; false when the client does not send it (not kickable)
template <class Rng>
bool kick(HfoState& s, Rng& rng, double power, double direction, double& ax, double& ay) {
    const double dx = s.bx - s.px, dy = s.by - s.py;
    const double dist = std::sqrt(dx * dx + dy * dy);
    if (!(dist <= kClientKickable)) return false;
    const double p = clip(finite_or_zero(power), 0, 100);
    const double d = clip(finite_or_zero(direction), -180, 180);
    const double dir_diff = std::fabs(norm_angle(std::atan2(dy, dx) - s.body));
    const double gap = dist - kPlayerSize - kBallSize;
    const double eff = p * kKickPowerRate * (1 - 0.25 * dir_diff / kPi - 0.25 * gap / kKickableMargin);
    const double dir = s.body + d * kDeg;
    double kx = eff * std::cos(dir), ky = eff * std::sin(dir);
    if (s.opt.noise) {
        const double pos_rate = 0.5 + 0.25 * (dir_diff / kPi + gap / kKickableMargin);
        const double speed_rate =
            0.5 + 0.5 * std::sqrt(s.bvx * s.bvx + s.bvy * s.bvy) / (kBallSpeedMax * kBallDecay);
        add_polar_noise(kx, ky, rng, kKickRand * (p / 100) * (pos_rate + speed_rate));
    }
    ax += kx;
    ay += ky;
    return true;
}

// the relative direction (sin, cos) of a point from the player against its body (§6's angle feature)
void relative_direction(double& sn, double& cs, double& dist, const HfoState& s, double lx, double ly,
                        double sb, double cb) {
    const double dx = lx - s.px, dy = ly - s.py;
    dist = std::sqrt(dx * dx + dy * dy);
    const double c = dist > 0 ? dx / dist : 1.0, n = dist > 0 ? dy / dist : 0.0;
    sn = n * cb - c * sb;
    cs = c * cb + n * sb;
}

// the features §7's reward reads: ball proximity (53), goal proximity (15), kickable (12) and the
// ball-to-goal distance in feature units through the two relative angles (law of cosines)
struct RewardFeatures {
    double ball_prox, kickable, ball_dist_goal;
};

RewardFeatures reward_features(const HfoState& s) {
    const double sb = std::sin(s.body), cb = std::cos(s.body);
    double bs, bc, bd, gs, gc, gd;
    relative_direction(bs, bc, bd, s, s.bx, s.by, sb, cb);
    relative_direction(gs, gc, gd, s, 52.5, 0.0, sb, cb);
    const double ball_prox = proximity(bd, kMaxHfoDist), goal_prox = proximity(gd, kMaxHfoDist);
    // gym-soccer: each angle as acos(cos), signed by the sine; alpha = max − min
    double ball_ang = std::acos(clip(bc, -1, 1)), goal_ang = std::acos(clip(gc, -1, 1));
    if (bs < 0) ball_ang = -ball_ang;
    if (gs < 0) goal_ang = -goal_ang;
    const double alpha = std::fabs(ball_ang - goal_ang);
    const double b = 1 - ball_prox, g = 1 - goal_prox;
    const double bdg = std::sqrt(std::max(0.0, b * b + g * g - 2 * b * g * std::cos(alpha)));
    return {ball_prox, flag(bd <= kClientKickable), bdg};
}

}  // namespace

void hfo_unscale_params(double* params, const float* scaled) {
    params[0] = 50.0 * (static_cast<double>(scaled[0]) + 1.0);
    params[1] = 180.0 * static_cast<double>(scaled[1]);
    params[2] = 180.0 * static_cast<double>(scaled[2]);
    params[3] = 50.0 * (static_cast<double>(scaled[3]) + 1.0);
    params[4] = 180.0 * static_cast<double>(scaled[4]);
}

template <class Rng>
void hfo_reset(HfoState& s, Rng& rng) {
    // §5.1: HFORef's ball box, then one of ten offsets (the lone player takes the first entry of the
    // shuffled list: a uniform pick)
    static constexpr int kOffsets[10][2] = {{-1, -1}, {-1, 1},  {1, 1},  {1, -1}, {0, 2},
                                            {0, -2},  {-2, -2}, {-2, 2}, {2, 2},  {2, -2}};
    s.bx = rng.uniform(0.0, 0.2 * kAreaX);
    s.by = rng.uniform(-0.8 * kAreaY, 0.8 * kAreaY);
    s.bvx = s.bvy = 0;
    const int k = static_cast<int>(rng.integers(0, 10));
    const double u1 = rng.uniform(0.0, 1.0), u2 = rng.uniform(0.0, 1.0);
    s.px = clip(s.bx + 0.2 * kAreaX * (u1 + kOffsets[k][0]), -0.1, kAreaX);
    s.py = clip(s.by + 0.2 * kAreaX * (u2 + kOffsets[k][1]), -0.8 * kAreaY, 0.8 * kAreaY);
    s.pvx = s.pvy = 0;
    // the server keeps the body angle across trials (a fresh batch starts at 0)
    s.body = s.opt.random_body_angle ? norm_angle(rng.uniform(-kPi, kPi)) : norm_angle(s.body);
    s.stamina = kStaminaMax;
    s.effort = 1.0;
    s.recovery = 1.0;
    s.old_ball_prox = s.old_kickable = s.old_ball_dist_goal = 0;
    s.cycle = 0;
    s.untouched = 0;
    s.holder = 0;
    s.col_ball = s.col_post = 0;
    s.kick_refused = 0;
    s.first_step = 1;
    s.got_kickable = 0;
    s.status = HfoStatus::InGame;
}

template <class Rng>
HfoStepResult hfo_step(HfoState& s, Rng& rng, const HfoCommand& c) {
    // §3: one command
    double pax = 0, pay = 0, bax = 0, bay = 0;
    s.kick_refused = 0;
    if (c.action == 0) {
        dash(s, c.power, c.direction, pax, pay);
    } else if (c.action == 1) {
        turn(s, rng, c.direction);
    } else if (c.action == 2) {
        s.kick_refused = !kick(s, rng, c.power, c.direction, bax, bay);
    }

    // §4.1–4.3: move the ball, then the player (the order is immaterial with one player)
    const double bx0 = s.bx, by0 = s.by;
    const bool noise = s.opt.noise;
    move_object(s.bx, s.by, s.bvx, s.bvy, bax, bay, kBallAccelMax, kBallSpeedMax, kBallDecay, kBallRand,
                kBallSize, noise, rng);
    // feature 11 is the player's own post collision
    s.col_post = move_object(s.px, s.py, s.pvx, s.pvy, pax, pay, kPlayerAccelMax, kPlayerSpeedMax,
                             kPlayerDecay, kPlayerRand, kPlayerSize, noise, rng);
    s.col_ball = 0;
    {
        double dx = s.bx - s.px, dy = s.by - s.py;
        const double d2 = dx * dx + dy * dy;
        if (d2 < kCollideDist * kCollideDist) {
            double d = std::sqrt(d2);
            if (d == 0) {
                const double a = rng.uniform(-kPi, kPi);
                dx = std::cos(a);
                dy = std::sin(a);
                d = 1;
            }
            const double mx = 0.5 * (s.bx + s.px), my = 0.5 * (s.by + s.py);
            const double half = 0.5 * (kCollideDist + 1e-10) / d;
            s.bx = mx + dx * half;
            s.by = my + dy * half;
            s.px = mx - dx * half;
            s.py = my - dy * half;
            s.bvx *= -0.1;
            s.bvy *= -0.1;
            s.pvx *= -0.1;
            s.pvy *= -0.1;
            s.col_ball = 1;
        }
    }

    // §5.2: the referee
    s.cycle++;
    const double dbx = s.bx - s.px, dby = s.by - s.py;
    if (dbx * dbx + dby * dby < kKickableArea * kKickableArea) {
        s.untouched = 0;
        s.holder = 1;
    } else {
        s.untouched++;
    }
    HfoStepResult r{0.0, HfoStatus::InGame, false};
    if (s.bx > kGoalLineX && bx0 <= kGoalLineX) {
        const double y = by0 + (kGoalLineX - bx0) * (s.by - by0) / (s.bx - bx0);
        if (std::fabs(y) <= kGoalMouthY) r.status = HfoStatus::Goal;
    }
    if (r.status == HfoStatus::InGame) {
        const double ox = s.opt.oob_lag ? bx0 : s.bx, oy = s.opt.oob_lag ? by0 : s.by;
        if (ox < 0 || ox > kAreaX || std::fabs(oy) > kAreaY) r.status = HfoStatus::OutOfBounds;
    }
    if (r.status == HfoStatus::InGame && s.untouched > kHfoUntouchedLimit) r.status = HfoStatus::OutOfTime;
    if (r.status == HfoStatus::InGame && s.cycle >= kHfoTrialCycles) {
        r.status = HfoStatus::OutOfTime;
        r.trial_over = true;
    }
    s.status = r.status;

    // §4.4: stamina, effort, recovery
    if (s.stamina <= kRecoverDecThr * kStaminaMax)
        s.recovery = std::max(kRecoverMin, s.recovery - kRecoverDec);
    if (s.stamina <= kEffortDecThr * kStaminaMax) s.effort = std::max(kEffortMin, s.effort - kEffortDec);
    if (s.stamina >= kEffortIncThr * kStaminaMax) s.effort = std::min(1.0, s.effort + kEffortInc);
    s.stamina = std::min(kStaminaMax, s.stamina + s.recovery * kStaminaIncMax);

    // §7: gym-soccer's reward from this cycle's features
    const RewardFeatures f = reward_features(s);
    if (s.first_step) {
        s.first_step = 0;
    } else {
        const bool zero = s.opt.zero_terminal_deltas && r.status != HfoStatus::InGame;
        const double d_ball = zero ? 0.0 : f.ball_prox - s.old_ball_prox;
        const double d_kick = zero ? 0.0 : f.kickable - s.old_kickable;
        const double d_goal = zero ? 0.0 : f.ball_dist_goal - s.old_ball_dist_goal;
        r.reward = d_ball;  // move to ball: the holder is none or the agent in 1v0
        if (d_kick >= 1 && !s.got_kickable) {
            r.reward += 1.0;
            s.got_kickable = 1;
        }
        if (s.holder) r.reward += 3.0 * -d_goal;  // kick to goal
        if (r.status == HfoStatus::Goal) r.reward += 5.0;
    }
    s.old_ball_prox = f.ball_prox;
    s.old_kickable = f.kickable;
    s.old_ball_dist_goal = f.ball_dist_goal;
    return r;
}

void hfo_features(double* f, const HfoState& s) {
    const double sb = std::sin(s.body), cb = std::cos(s.body);
    f[0] = 1;
    f[1] = 1;
    const double v = std::sqrt(s.pvx * s.pvx + s.pvy * s.pvy);
    if (v > 0) {
        // sin, cos of (body − direction of the velocity)
        const double vc = s.pvx / v, vs = s.pvy / v;
        f[2] = sb * vc - cb * vs;
        f[3] = cb * vc + sb * vs;
    } else {
        f[2] = sb;
        f[3] = cb;
    }
    f[4] = norm_range(v, 0, kSelfSpeedMax);
    f[5] = sb;
    f[6] = cb;
    f[7] = norm_range(s.stamina, 0, kStaminaMax);
    f[8] = -1;  // frozen
    f[9] = flag(s.col_ball);
    f[10] = -1;  // colliding with a player
    f[11] = flag(s.col_post);
    const double bdx = s.bx - s.px, bdy = s.by - s.py;
    f[12] = flag(std::sqrt(bdx * bdx + bdy * bdy) <= kClientKickable);
    static constexpr double kLandmarks[11][2] = {{52.5, 0},      {52.5, -7.01}, {52.5, 7.01}, {36.0, 0},
                                                 {36.0, -20.16}, {36.0, 20.16}, {0, 0},       {0, -34},
                                                 {52.5, -34},    {52.5, 34},    {0, 34}};
    for (int i = 0; i < 11; i++) {
        double sn, cs, d;
        relative_direction(sn, cs, d, s, kLandmarks[i][0], kLandmarks[i][1], sb, cb);
        f[13 + 3 * i] = sn;
        f[14 + 3 * i] = cs;
        f[15 + 3 * i] = proximity(d, kMaxHfoDist);
    }
    f[46] = proximity(s.px, 1.1 * kAreaX);
    f[47] = proximity(kAreaX - s.px, 1.1 * kAreaX);
    f[48] = proximity(kAreaY + s.py, 1.05 * 2 * kAreaY);
    f[49] = proximity(kAreaY - s.py, 1.05 * 2 * kAreaY);
    f[50] = 1;
    {
        double sn, cs, d;
        relative_direction(sn, cs, d, s, s.bx, s.by, sb, cb);
        f[51] = sn;
        f[52] = cs;
        f[53] = proximity(d, kMaxHfoDist);
    }
    f[54] = 1;
    const double bv = std::sqrt(s.bvx * s.bvx + s.bvy * s.bvy);
    f[55] = norm_range(bv, 0, kBallSpeedNorm);
    f[56] = bv > 0 ? s.bvy / bv : 0.0;
    f[57] = bv > 0 ? s.bvx / bv : 1.0;
    f[58] = flag(!s.kick_refused);
}

bool hfo_state_valid(const HfoState& s) {
    // a checkpoint's bytes need not hold 0 or 1 in a flag: read each as the byte it is
    auto byte_of = [](const void* p) {
        unsigned char u;
        std::memcpy(&u, p, 1);
        return u;
    };
    const void* flags[] = {&s.holder,
                           &s.col_ball,
                           &s.col_post,
                           &s.kick_refused,
                           &s.first_step,
                           &s.got_kickable,
                           &s.opt.noise,
                           &s.opt.conserve_dash_power,
                           &s.opt.oob_lag,
                           &s.opt.random_body_angle,
                           &s.opt.zero_terminal_deltas};
    for (const void* f : flags)
        if (byte_of(f) > 1) return false;
    if (byte_of(&s.status) > static_cast<unsigned char>(HfoStatus::OutOfTime)) return false;
    return within(s.bx, -10, kAreaX + 10) && within(s.by, -kAreaY - 10, kAreaY + 10) &&
           within(s.bvx, -3.2, 3.2) && within(s.bvy, -3.2, 3.2) && within(s.px, -1000, 1000) &&
           within(s.py, -1000, 1000) && within(s.pvx, -1.2, 1.2) && within(s.pvy, -1.2, 1.2) &&
           within(s.body, -kPi, kPi) && within(s.stamina, 0, kStaminaMax) &&
           within(s.effort, kEffortMin, 1) && within(s.recovery, kRecoverMin, 1) &&
           within(s.old_ball_prox, -1, 1) && within(s.old_kickable, -1, 1) &&
           within(s.old_ball_dist_goal, 0, 4) && s.cycle >= 0 && s.cycle < kHfoTrialCycles &&
           s.untouched >= 0 && s.untouched <= kHfoUntouchedLimit + 1;
}

void hfo_heuristic(std::int32_t* action, float* params, const float* obs) {
    for (int j = 0; j < 5; j++) params[j] = 0;
    params[0] = params[3] = -1;  // zero power unless set
    if (obs[12] > 0) {
        // kickable: full power at the goal centre
        action[0] = 2;
        params[3] = 1;
        params[4] =
            static_cast<float>(std::atan2(static_cast<double>(obs[13]), static_cast<double>(obs[14])) / kPi);
        return;
    }
    const double ball = std::atan2(static_cast<double>(obs[51]), static_cast<double>(obs[52])) / kDeg;
    if (std::fabs(ball) > 10) {
        // face the ball: the moment that turns by `ball` at the current speed
        const double speed = 0.5 * (static_cast<double>(obs[4]) + 1) * kSelfSpeedMax;
        action[0] = 1;
        params[2] = static_cast<float>(clip(ball * (1 + kInertiaMoment * speed) / 180, -1, 1));
        return;
    }
    action[0] = 0;
    params[0] = 1;  // full power straight ahead
}

#define HSAC_HFO_INSTANTIATE(R)                \
    template void hfo_reset<R>(HfoState&, R&); \
    template HfoStepResult hfo_step<R>(HfoState&, R&, const HfoCommand&);
HSAC_HFO_INSTANTIATE(StreamRng)
HSAC_HFO_INSTANTIATE(MidpointRng)
#undef HSAC_HFO_INSTANTIATE

HSAC_ENV_BATCH_INSTANTIATE(HfoTask, StreamRng)

namespace {

void hfo_heuristic_act(void*, std::int32_t* discrete, float* params, const float* obs) {
    hfo_heuristic(discrete, params, obs);
}

constexpr EnvHeuristic kHfoHeuristic = {[](void*) {}, &hfo_heuristic_act};

// the critic learns from 10x the shaped reward: at 1x the approach term (0.023 per metre) is lost
// under the entropy bonus and no agent reached the ball in 150,000 env steps (docs/RESULTS.md, HFO)
constexpr double kHfoRewardScale = 10.0;

// MP-DQN's HFO settings where they carry over (specs/algorithm.md §9.2: γ 0.99, Monte-Carlo mixing
// β 0.2); "paper" is the Hybrid SAC re-implementation's (its H̄_d 0.2549 is ε-greedy's entropy at
// ε ≈ 0.084, its H̄_c −0.5 is 0.3 × the mean 5/3 parameter dims)
constexpr EnvPreset kHfoPresets[] = {
    {"default",
     "1x128 networks, batch 32, 8 envs, 0.5 updates per env step, 3-step returns mixed with "
     "Monte-Carlo soft returns (beta 0.2), both networks redrawn after 50,000, 100,000 and 150,000 updates, "
     "the learning rates falling to a tenth between updates 600,000 and 1,400,000; "
     "MP-DQN's 20,000 episodes (at most 4M env steps)",
     "gamma=0.99 buffer=200000 batch=32 actor_hidden=128 critic_hidden=128 lr_actor=0.0003 lr_critic=0.0003 "
     "lr_alpha=0.0003 tau=0.005 num_envs=8 utd=0.5 total_episodes=20000 total_env_steps=4000000 "
     "warmup_steps=5000 "
     "learning_starts=2000 eval_every=100000 eval_episodes=100 final_eval_episodes=1000 nstep=3 mc_beta=0.2 "
     "return_entropy=collect target_entropy_d_eps=0.1 reset_every=50000 reset_count=3 reset_layers=2 "
     "lr_decay_start=600000 lr_decay_updates=800000 lr_final=0.1"},
    {"paper",
     "the Hybrid SAC re-implementation's HFO settings without Monte-Carlo mixing: 256-128-64 networks, "
     "batch 32, one env (rewards x10 as in every HFO preset)",
     "gamma=0.99 buffer=200000 batch=32 actor_hidden=256,128,64 critic_hidden=256,128,64 lr_actor=0.0003 "
     "lr_critic=0.0001 lr_alpha=0.0001 tau=0.005 target_entropy_d_eps=0.084 target_entropy_c=0.3 "
     "grad_clip=0.5 "
     "log_std_min=-3 log_std_max=0 num_envs=1 "
     "total_env_steps=1000000 warmup_steps=257 learning_starts=257 eval_every=50000 eval_episodes=100 "
     "final_eval_episodes=1000"},
};

// the paper's Table 1 (mean and 95% CI over seeds)
constexpr PublishedResult kHfoPublished[] = {{"MP-DQN with MC mixing (Bester et al. 2019)", 0.913, 0.070},
                                             {"MP-DQN without MC mixing", 0.509, 0.110},
                                             {"Hybrid SAC (paper)", 0.639, 0.141}};

}  // namespace

const EnvInfo& hfo_env_info() {
    static const EnvInfo info = {
        "hfo",
        "mini-HFO 1v0 (Half Field Offense, specs/hfo.md): dash, turn and kick to score "
        "on an empty goal",
        &kHfoSpec,
        kHfoRewardScale,
        "P(goal)",
        kHfoPresets,
        std::nullopt,
        kHfoPublished,
        &any_batch_create<HfoTask>,
        &kHfoHeuristic};
    return info;
}

}  // namespace hsac::envs
