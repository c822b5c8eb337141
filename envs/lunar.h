// LunarLanderContinuous-v3 (Gymnasium 1.4.0) on Box2D 2.4.1: land between the flags with a main
// engine and two side engines. A port of specs/box2d.md §2; the original runs pybox2d's Box2D 2.3, so
// the port is judged behaviourally (§0, §7), not bit for bit.
//
//   observation  8 floats: x, y (normalised to the pad), vx, vy, angle (raw), angular velocity, and
//                the two legs' ground contacts; computed in double, cast at the end; nothing clipped
//   action       2 independent columns in [−1, 1]: main engine (fires above 0, power (a + 1)/2),
//                side engines (fire for |a| > 0.5, direction sign(a), power clip(|a|, 0.5, 1))
//   reward       shaping difference − fuel (0.3·main power, 0.03·side power); −100 replaces it on a
//                hull contact or |x| ≥ 1, +100 when the lander's body falls asleep (landed)
//   reset        a fresh world: 12 terrain draws, the initial push (2 draws), then one internal step
//                with the zero action (its 2 dispersion draws), whose reward is not reported
//   time limit   1000 steps (Gymnasium's TimeLimit), truncated
// Each step draws its two dispersion values whether or not an engine fires. The world is rebuilt on
// every reset (as in Gymnasium v3), so an episode is a function of its stream alone: a reset
// allocates (Box2D's bodies), a step does not.
#pragma once

#include <cstdint>
#include <memory>

#include "envs/batch.h"
#include "envs/spec.h"

namespace hsac::envs {

struct LunarWorld;  // one env's Box2D world, bodies and contact flags (lunar.cpp)

// the task state of one env: its world on the heap (not trivially copyable, so a checkpoint stores
// the episode's stream and actions, envs/batch.h)
struct LunarState {
    std::unique_ptr<LunarWorld> w;

    LunarState();
    ~LunarState();
    LunarState(LunarState&&) noexcept;
    LunarState& operator=(LunarState&&) noexcept;
};

inline constexpr int kLunarObsDim = 8;

// two independent columns (main, lateral) in [−1, 1]; TimeLimit 1000
inline constexpr EnvSpec kLunarSpec = {
    "lunar", kLunarObsDim, {0, {}, 1, {{2, ParamMode::Independent, 0, -1}}, 2, {-1, -1}, {1, 1}}, 1000};

struct LunarStepResult {
    double reward;
    bool terminated;
    bool landed;  // terminated because the lander came to rest (+100)
    double m_power, s_power;
};

// a new episode (world, terrain, push, legs, the internal zero-action step)
template <class Rng>
void lunar_reset(LunarState& s, Rng& rng);

// one step with action (main, lateral), clipped to [−1, 1] here
template <class Rng>
LunarStepResult lunar_step(LunarState& s, Rng& rng, const double* action);

// the observation in double (before the float cast) and as the env returns it
void lunar_observe_double(double* obs, const LunarState& s);
void lunar_observe(float* obs, const LunarState& s);

// Gymnasium's heuristic(env, s) for the continuous env, from the float observation
void lunar_heuristic(double* action, const float* obs);

// what specs/box2d.md §7.1 checks exactly, read back from the world after a reset
struct LunarFacts {
    double lander_mass, lander_inertia, lander_cx, lander_cy;  // inertia about the body origin
    double leg_mass[2], leg_inertia[2];
    double reference_angle[2], lower[2], upper[2];  // the leg joints
    int moon_fixtures;
    bool lander_awake;
};

LunarFacts lunar_facts(const LunarState& s);

// the task of EnvBatch (envs/batch.h)
struct LunarTask {
    using State = LunarState;
    static constexpr const EnvSpec& spec = kLunarSpec;

    template <class Rng>
    static void on_seed(State&, Rng&) {}

    template <class Rng>
    static void reset(State& s, Rng& rng) {
        lunar_reset(s, rng);
    }

    template <class Rng>
    static TaskStep step(State& s, Rng& rng, const std::int32_t*, const double* params) {
        const LunarStepResult r = lunar_step(s, rng, params);
        return {r.reward, r.terminated, false, 1, r.landed};
    }

    static void observe(float* obs, const State& s) { lunar_observe(obs, s); }

    // never read: a heap state is rebuilt from its stream and actions, not loaded
    static bool valid(const State& s) { return s.w != nullptr; }

    // the bounds are [−1, 1], so the map is the identity (computed as such: range·(p + 1)/2 + low
    // in float would round small actions to 0, and the main engine fires for any a > 0)
    static void unscale(double* params, const float* scaled) {
        params[0] = static_cast<double>(scaled[0]);
        params[1] = static_cast<double>(scaled[1]);
    }
};

HSAC_ENV_BATCH_EXTERN(LunarTask, StreamRng)

// the registry row (envs/registry.h)
struct EnvInfo;
const EnvInfo& lunar_env_info();

}  // namespace hsac::envs
