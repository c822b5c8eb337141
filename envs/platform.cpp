#include "envs/platform.h"

#include <algorithm>
#include <cmath>

#include "envs/registry.h"
#include "envs/rng.h"

namespace hsac::envs {

namespace {

// §2 constants; the derived ones are computed as the original computes them
constexpr double kDt = 0.05;
constexpr double kMaxDx = 100, kMaxDy = 200, kMaxDxOn = 70;
constexpr double kMaxDdx = (kMaxDx - kMaxDxOn) / kDt, kMaxDdy = kMaxDy / kDt;
constexpr double kGravity = 9.8;
constexpr double kDecay = 0.99;
constexpr double kEnemySpeed = 30;
constexpr double kNoiseSigma = 0.5 * kDt;  // ENEMY_NOISE·DT and PLAYER_NOISE·DT
constexpr double kJumpDev = 1.0;           // HOP_DEV and LEAP_DEV
constexpr double kHopDy0 = 35.0, kLeapDy0 = 25.0;
constexpr double kRight = 1035;
constexpr double kPlayerW = 20, kPlayerH = 30, kEnemyW = 20, kEnemyH = 30;
constexpr double kPlatTop = 40;  // every platform: bottom 0, height 40
constexpr double kPlatL[3] = {0, 475, 985}, kPlatW[3] = {250, 275, 50};
constexpr double kEnemyL[2] = {0, 475}, kEnemyR[2] = {0 + 250 - 20, 475 + 275 - 20};
constexpr double kParamLow[3] = {0, 0, 0}, kParamHigh[3] = {30, 720, 430};

inline double clip(double v, double lo, double hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

// §6.9: strict overlap of the player with the rectangle (ox, oy, w, h)
inline bool overlaps(const PlatformState& s, double ox, double oy, double w, double h) {
    return ox - kPlayerW < s.px && s.px < ox + w && oy - kPlayerH < s.py && s.py < oy + h;
}

// §6.8: exact equality on the platform top
inline bool on_platform(const PlatformState& s, int j) {
    const double dx = s.px - kPlatL[j];
    return -kPlayerW <= dx && dx <= kPlatW[j] && s.py - 0.0 == kPlatTop;
}

inline bool on_any_platform(const PlatformState& s) {
    return on_platform(s, 0) || on_platform(s, 1) || on_platform(s, 2);
}

// §6.7
template <class Rng>
inline void accelerate(PlatformState& s, Rng& rng, double ax, double ay) {
    ax = clip(ax, -kMaxDdx, kMaxDdx);
    ay = clip(ay, -kMaxDdy, kMaxDdy);
    s.vx = s.vx + ax * kDt;
    s.vy = s.vy + ay * kDt;
    s.vx = s.vx - std::fabs(rng.normal(kNoiseSigma));
    s.vx = clip(s.vx, -kMaxDx, kMaxDx);
    s.vy = clip(s.vy, -kMaxDy, kMaxDy);
    s.vx = std::max(s.vx, 0.0);
}

// §6.1 jump_to
template <class Rng>
inline void jump_to(PlatformState& s, Rng& rng, double diffx, double dy0) {
    const double t = ((2.0 * dy0) / kGravity) + 1.0;
    double d = diffx / t - s.vx;
    d = clip(d, -kMaxDdx, kMaxDy - dy0);
    const double nx = -std::fabs(rng.normal(kJumpDev));
    const double ny = -std::fabs(rng.normal(kJumpDev));
    accelerate(s, rng, (d + nx) / kDt, (dy0 + ny) / kDt);
}

// §6.6 decollide against platform j
inline void decollide(PlatformState& s, int j) {
    const double l = kPlatL[j], w = kPlatW[j];
    double nx = s.px, ny = s.py;
    if (s.px < l)
        nx = l - kPlayerW;
    else if (s.px > l + w - kPlayerW)
        nx = l + w;
    if (s.py < 0)
        ny = -kPlayerH;
    else if (s.py > kPlatTop - kPlayerH)
        ny = kPlatTop;
    if (nx == s.px) {
        s.vy = 0;
        s.py = ny;
    } else if (ny == s.py) {
        s.vx = 0;
        s.px = nx;
    } else if (std::fabs(s.px - nx) < std::fabs(s.py - ny)) {
        s.vx = 0;
        s.px = nx;
    } else {
        s.vy = 0;
        s.py = ny;
    }
}

}  // namespace

void platform_reset(PlatformState& s) {
    s.px = 0;
    s.py = kPlatTop;
    s.vx = 0;
    s.vy = 0;
    s.ex[0] = kEnemyR[0];
    s.ex[1] = kEnemyR[1];
    s.edx[0] = -kEnemySpeed;
    s.edx[1] = -kEnemySpeed;
}

void platform_observe(double* obs, const PlatformState& s) {
    const int e = s.px > 475 ? 1 : 0;
    double wd1, wd2, gap, pos;
    if (s.px < 475) {
        wd1 = 250, wd2 = 275, gap = 225, pos = 0;
    } else if (s.px < 985) {
        wd1 = 275, wd2 = 50, gap = 235, pos = 475;
    } else {
        wd1 = 50, wd2 = 0, gap = 0, pos = 985;
    }
    obs[0] = (s.px + 20) / 1055;
    obs[1] = (s.vx + 0) / 100;
    obs[2] = (s.ex[e] + 0) / 1035;
    obs[3] = (s.edx[e] + 30) / 60;
    obs[4] = (wd1 + 0) / 275;
    obs[5] = (wd2 + 0) / 275;
    obs[6] = (gap + 0) / 235;
    obs[7] = (pos + 0) / 1035;
    obs[8] = (0.0 + 0) / 1.0;
}

void platform_observe_mpdqn(float* obs, const PlatformState& s) {
    double o[kPlatformObsDim];
    platform_observe(o, s);
    // ScaledStateWrapper with float32 bounds low 0, high 1: 2·(o − 0)/(1 − 0) − 1
    for (int i = 0; i < kPlatformObsDim; i++) obs[i] = static_cast<float>(2.0 * o[i] - 1.0);
}

void platform_unscale_params(double* params, const float* scaled) {
    for (int i = 0; i < 3; i++) {
        const float range = static_cast<float>(kParamHigh[i] - kParamLow[i]);
        const float low = static_cast<float>(kParamLow[i]);
        params[i] = static_cast<double>(range * (scaled[i] + 1.0f) / 2.0f + low);
    }
}

namespace {

// one frame, forced inline into the step loop so the state stays in registers
template <class Rng>
[[gnu::always_inline]] inline PlatformFrame frame_impl(PlatformState& s, Rng& rng, int k, double p,
                                                       double x_start) {
    // 6.1 the action, or gravity in the air
    if (on_any_platform(s)) {
        if (k == 0)
            accelerate(s, rng, p / kDt, 0.0);
        else
            jump_to(s, rng, p, k == 1 ? kHopDy0 : kLeapDy0);
    } else {
        accelerate(s, rng, 0.0, -kGravity);
    }
    // 6.2 ground speed bound, tested after the action
    if (on_any_platform(s)) s.vx = clip(s.vx, 0.0, kMaxDxOn);
    // 6.3 the active enemy, from px before the move
    const int e = s.px > kPlatL[1] ? 1 : 0;
    // 6.4 move the player
    s.px = s.px + s.vx * kDt;
    s.py = s.py + s.vy * kDt;
    s.px = clip(s.px, 0.0, kRight);
    s.vx = s.vx * kDecay;
    // 6.5 move the active enemy only
    if (!(kEnemyL[e] < s.ex[e] && s.ex[e] < kEnemyR[e])) s.edx[e] = -s.edx[e];
    s.edx[e] = s.edx[e] + rng.normal(kNoiseSigma);
    s.edx[e] = clip(s.edx[e], -kEnemySpeed, kEnemySpeed);
    s.ex[e] = s.ex[e] + s.edx[e] * kDt;
    s.ex[e] = clip(s.ex[e], kEnemyL[e], kEnemyR[e]);
    // 6.6 platform collisions: any contact kills horizontal speed
    for (int j = 0; j < 3; j++) {
        if (overlaps(s, kPlatL[j], 0.0, kPlatW[j], kPlatTop)) {
            decollide(s, j);
            s.vx = 0;
        }
    }
    // 6.10 reward and terminal
    PlatformFrame f;
    f.reward = (s.px - x_start) / kRight;
    f.terminal = s.py < 0.0 + kPlatTop;
    if (overlaps(s, s.ex[0], kPlatTop, kEnemyW, kEnemyH) || overlaps(s, s.ex[1], kPlatTop, kEnemyW, kEnemyH))
        f.terminal = true;
    if (s.px >= kRight) {
        f.reward = (kRight - x_start) / kRight;
        f.terminal = true;
    }
    return f;
}

}  // namespace

template <class Rng>
PlatformFrame platform_frame(PlatformState& s, Rng& rng, int k, double p, double x_start) {
    return frame_impl(s, rng, k, p, x_start);
}

template <class Rng>
PlatformStepResult platform_step(PlatformState& state, Rng& rng, int k, const double* params) {
    const double p = clip(params[k], kParamLow[k], kParamHigh[k]);
    // a local copy the compiler can keep in registers across the frames
    PlatformState s = state;
    const double x_start = s.px;
    PlatformStepResult r{0.0, false, 0};
    double t_left = 1.0;
    for (;;) {
        const PlatformFrame f = frame_impl(s, rng, k, p, x_start);
        r.frames++;
        r.reward = f.reward;
        r.terminal = f.terminal;
        if (f.terminal) break;
        if (r.frames >= kPlatformMaxFrames) {
            r.terminal = true;
            break;
        }
        if (k == 0) {
            // a float countdown: 20 subtractions of 0.05 leave −3.2e−16, so RUN lasts 20 frames
            t_left = t_left - kDt;
            if (!(t_left > 0)) break;
        } else if (on_any_platform(s)) {
            break;
        }
    }
    state = s;
    return r;
}

#define HSAC_PLATFORM_INSTANTIATE(R)                                                   \
    template PlatformFrame platform_frame<R>(PlatformState&, R&, int, double, double); \
    template PlatformStepResult platform_step<R>(PlatformState&, R&, int, const double*);
HSAC_PLATFORM_INSTANTIATE(NumpyRng)
HSAC_PLATFORM_INSTANTIATE(StreamRng)
HSAC_PLATFORM_INSTANTIATE(ReplayRng)
#undef HSAC_PLATFORM_INSTANTIATE

HSAC_ENV_BATCH_INSTANTIATE(PlatformTask, StreamRng)
HSAC_ENV_BATCH_INSTANTIATE(PlatformTask, NumpyRng)

namespace {

// MP-DQN's task settings (specs/evaluation.md, algorithm.md §9.2) in both presets
constexpr EnvPreset kPlatformPresets[] = {
    {"default",
     "fastest known to reach the returns: 1x128 networks, 8 envs, 20,000 env steps, 3-step returns mixed "
     "with Monte-Carlo soft returns (beta 0.2), discrete target entropy of eps-greedy 0.3, both networks "
     "redrawn after 5000, 10,000 and 15,000 updates (docs/RESULTS.md)",
     "gamma=0.9 buffer=10000 batch=128 actor_hidden=128 critic_hidden=128 lr_actor=0.001 lr_critic=0.001 "
     "lr_alpha=0.001 tau=0.01 num_envs=8 total_env_steps=20000 warmup_steps=2000 learning_starts=1000 "
     "eval_every=2500 eval_episodes=100 final_eval_episodes=1000 target_entropy_d_eps=0.3 nstep=3 "
     "mc_beta=0.2 return_entropy=collect reset_every=5000 reset_layers=2 reset_count=3"},
    {"paper", "MP-DQN-matched: 2x256 networks, one env, 200,000 env steps",
     "gamma=0.9 buffer=10000 batch=128 actor_hidden=256,256 critic_hidden=256,256 num_envs=1 "
     "total_env_steps=200000 warmup_steps=1000 learning_starts=500 eval_every=10000 eval_episodes=100 "
     "final_eval_episodes=1000"},
};

// the paper's Table 1 (mean and 95% CI over seeds)
constexpr PublishedResult kPlatformPublished[] = {{"MP-DQN (Bester et al. 2019)", 0.987, 0.039},
                                                  {"Hybrid SAC (paper)", 0.981, 0.013}};

}  // namespace

const EnvInfo& platform_env_info() {
    static const EnvInfo info = {"platform",
                                 "Platform-v0 (bit-exact port): run, hop and leap over enemies and gaps",
                                 &kPlatformSpec,
                                 1.0,
                                 nullptr,
                                 kPlatformPresets,
                                 RefEnv::Platform,
                                 kPlatformPublished,
                                 &any_batch_create<PlatformTask>};
    return info;
}

}  // namespace hsac::envs
