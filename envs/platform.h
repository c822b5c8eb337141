// Platform-v0 (cycraig/gym-platform e932987, as used by MP-DQN and Hybrid SAC): a faithful double
// precision port of ../shared/specs/platform.md, quirks included. It reproduces the Python
// environment bit for bit given the same random draws (tests/envs/test_platform.cpp).
//
// Conventions for the learner (MP-DQN's wrappers, specs/evaluation.md §1):
//   observation  the environment's 9 features (each already (raw + shift)/scale, about [0, 1]),
//                mapped by ScaledStateWrapper to 2·obs − 1, so about [−1, 1]; cast to float
//   actions      K = 3 discrete actions, each with one parameter: RUN power [0, 30], HOP distance
//                [0, 720], LEAP distance [0, 430]. The learner's parameters live in [−1, 1] and map to
//                range·(p + 1)/2 + low in float32 (ScaledParameterisedActionWrapper); the environment
//                then clips in double. Only the chosen action's parameter is read.
//   reward       the step's normalised displacement (last frame's reward, §5); an episode's return of
//                1 means the goal was reached. No reward scaling.
//   time limit   gym's TimeLimit(200): the batch sets `truncated` after the 200th step of an episode
//                unless that step terminated the episode itself.
#pragma once

#include <cstdint>

#include "envs/batch.h"
#include "envs/spec.h"

namespace hsac::envs {

// full internal state (the reference files' player_* and enemy* columns)
struct PlatformState {
    double px, py, vx, vy;  // player lower-left corner and velocity
    double ex[2], edx[2];   // enemy 1 (on P1) and enemy 2 (on P2): x and horizontal speed
};                          // 64 B

inline constexpr int kPlatformObsDim = 9;
inline constexpr int kPlatformMaxFrames = 100000;

inline constexpr float kPlatformParamLow[] = {0, 0, 0}, kPlatformParamHigh[] = {30, 720, 430};
inline constexpr int kPlatformParamDims[] = {1, 1, 1};

// RUN, HOP, LEAP, each with one parameter; gym's TimeLimit(200)
inline constexpr EnvSpec kPlatformSpec = {
    "platform", kPlatformObsDim,
    action_parameterised(kPlatformParamDims, kPlatformParamLow, kPlatformParamHigh), 200};

// what one physics frame returns (§6.10)
struct PlatformFrame {
    double reward;
    bool terminal;
};

// what one step returns (§5): the last frame's reward and terminal flag, and the frames run
struct PlatformStepResult {
    double reward;
    bool terminal;
    int frames;
};

// the deterministic reset of §3 (consumes no random numbers)
void platform_reset(PlatformState& s);

// the environment's own observation (§7): obs[0..9) = (raw + shift)/scale, double
void platform_observe(double* obs, const PlatformState& s);

// the learner's observation: obs[0..9) = float(2·o − 1) with o from platform_observe
void platform_observe_mpdqn(float* obs, const PlatformState& s);

// learner parameters in [−1, 1] → environment units, MP-DQN's float32 formula range·(p + 1)/2 + low;
// params[0..3) =, scaled[0..3) read. The environment clips afterwards.
void platform_unscale_params(double* params, const float* scaled);

// one physics frame (§6) of action k with clipped parameter p, measured from x_start (the step's
// starting px); draws from rng in the order of §9
template <class Rng>
PlatformFrame platform_frame(PlatformState& s, Rng& rng, int k, double p, double x_start);

// one step (§5): clips params[k] (params holds all three, only the chosen one is read) and runs
// frames until the action completes or the episode ends. k must be 0, 1 or 2. A step that has not
// ended after kPlatformMaxFrames frames (a non-finite parameter or state: a valid step ends within a
// few hundred) ends the episode there (terminal), so no input can keep the loop running.
template <class Rng>
PlatformStepResult platform_step(PlatformState& s, Rng& rng, int k, const double* params);

// the task of EnvBatch (envs/batch.h): MP-DQN's observation and parameter conventions
struct PlatformTask {
    using State = PlatformState;
    static constexpr const EnvSpec& spec = kPlatformSpec;

    template <class Rng>
    static void on_seed(State&, Rng&) {}

    template <class Rng>
    static void reset(State& s, Rng&) {
        platform_reset(s);
    }

    template <class Rng>
    static TaskStep step(State& s, Rng& rng, const std::int32_t* ad, const double* params) {
        const PlatformStepResult r = platform_step(s, rng, ad[0], params);
        return {r.reward, r.terminal, false, r.frames, false};
    }

    static void observe(float* obs, const State& s) { platform_observe_mpdqn(obs, s); }

    // every value finite and within the range the frame's clips keep it in (px, vx, vy, edx); py and
    // the enemies' x loosely bounded (a bounded height bounds the frames of a fall)
    static bool valid(const State& s) {
        return within(s.px, 0, 1035) && within(s.py, -1e4, 1e4) && within(s.vx, 0, 100) &&
               within(s.vy, -200, 200) && within(s.ex[0], -1e4, 1e4) && within(s.ex[1], -1e4, 1e4) &&
               within(s.edx[0], -30, 30) && within(s.edx[1], -30, 30);
    }

    static void unscale(double* params, const float* scaled) { platform_unscale_params(params, scaled); }
};

HSAC_ENV_BATCH_EXTERN(PlatformTask, StreamRng)

// the registry row (envs/registry.h)
struct EnvInfo;
const EnvInfo& platform_env_info();
HSAC_ENV_BATCH_EXTERN(PlatformTask, NumpyRng)

}  // namespace hsac::envs
