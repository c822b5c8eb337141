// BipedalWalker-v3 and BipedalWalkerHardcore-v3 (Gymnasium 1.4.0) on Box2D 2.4.1: walk a hull on
// two jointed legs to the end of a rough course (hardcore: stumps, stairs and pits). A port of
// specs/box2d.md §3, judged behaviourally like the lander (envs/lunar.h).
//
//   observation  24 floats: hull angle, angular velocity, vx, vy; per leg hip angle and speed, knee
//                angle + 1 and speed, lower-leg ground contact; 10 lidar fractions (closest hit)
//   action       4 independent columns in [−1, 1]: hip and knee motor of leg −1, then of leg +1
//                (speed = SPEED·sign(a), torque = 80·clip(|a|, 0, 1))
//   reward       130·Δx/SCALE − 5·Δ|angle| − 0.028·Σ clip(|a|, 0, 1); −100 replaces it when the
//                hull touches the ground or x < 0; the episode also ends past x = 88.67 m (finished)
//   reset        a fresh world: terrain (its draws), the 110 draws of the render-only clouds, the
//                walker with its push (1 draw), then one internal step with the zero action
//   time limit   1600 steps (hardcore 2000), truncated
// A step draws nothing. A reset allocates (Box2D's bodies), a step does not.
#pragma once

#include <cstdint>
#include <memory>

#include "envs/batch.h"
#include "envs/spec.h"

namespace hsac::envs {

struct WalkerWorld;  // one env's Box2D world, terrain, walker and contact flags (walker.cpp)

struct WalkerState {
    std::unique_ptr<WalkerWorld> w;

    WalkerState();
    ~WalkerState();
    WalkerState(WalkerState&&) noexcept;
    WalkerState& operator=(WalkerState&&) noexcept;
};

inline constexpr int kWalkerObsDim = 24;

#define HSAC_WALKER_ACTION                                                     \
    {                                                                          \
        0, {}, 1, {{4, ParamMode::Independent, 0, -1}}, 4, {-1, -1, -1, -1}, { \
            1, 1, 1, 1                                                         \
        }                                                                      \
    }
inline constexpr EnvSpec kWalkerSpec = {"walker", kWalkerObsDim, HSAC_WALKER_ACTION, 1600};
inline constexpr EnvSpec kWalkerHardcoreSpec = {"walker_hardcore", kWalkerObsDim, HSAC_WALKER_ACTION, 2000};
#undef HSAC_WALKER_ACTION

struct WalkerStepResult {
    double reward;
    bool terminated;
    bool finished;  // past the end of the course
};

template <class Rng>
void walker_reset(WalkerState& s, Rng& rng, bool hardcore);

// one step with the 4 motor actions (no draws)
WalkerStepResult walker_step(WalkerState& s, const double* action);

void walker_observe_double(double* obs, const WalkerState& s);
void walker_observe(float* obs, const WalkerState& s);

// Gymnasium's BipedalWalkerHeuristics: a gait state machine, fresh per episode
struct WalkerHeuristic {
    int state = 1;  // STAY_ON_ONE_LEG 1, PUT_OTHER_DOWN 2, PUSH_OFF 3
    int moving_leg = 0, supporting_leg = 1;
    double ska = 0.1;  // supporting knee angle
};

void walker_heuristic(WalkerHeuristic& h, double* action, const float* obs);

// specs/box2d.md §7.1's exact checks, read back after a reset
struct WalkerFacts {
    double hull_mass, hull_inertia, hull_cx, hull_cy;
    double upper_mass, upper_inertia, lower_mass, lower_inertia;
    double reference_angle[4];  // hip −1, knee −1, hip +1, knee +1
    int terrain_bodies;         // static bodies (edges and obstacles)
    double terrain_end_x;
};

WalkerFacts walker_facts(const WalkerState& s);

// the task of EnvBatch (envs/batch.h), normal or hardcore
template <bool Hardcore>
struct WalkerTaskT {
    using State = WalkerState;
    static constexpr const EnvSpec& spec = Hardcore ? kWalkerHardcoreSpec : kWalkerSpec;

    template <class Rng>
    static void on_seed(State&, Rng&) {}

    template <class Rng>
    static void reset(State& s, Rng& rng) {
        walker_reset(s, rng, Hardcore);
    }

    template <class Rng>
    static TaskStep step(State& s, Rng&, const std::int32_t*, const double* params) {
        const WalkerStepResult r = walker_step(s, params);
        return {r.reward, r.terminated, false, 1, r.finished};
    }

    static void observe(float* obs, const State& s) { walker_observe(obs, s); }

    // never read: a heap state is rebuilt from its stream and actions, not loaded
    static bool valid(const State& s) { return s.w != nullptr; }

    // bounds [−1, 1]: the identity (see LunarTask::unscale)
    static void unscale(double* params, const float* scaled) {
        for (int j = 0; j < 4; j++) params[j] = static_cast<double>(scaled[j]);
    }
};

using WalkerTask = WalkerTaskT<false>;
using WalkerHardcoreTask = WalkerTaskT<true>;

HSAC_ENV_BATCH_EXTERN(WalkerTask, StreamRng)
HSAC_ENV_BATCH_EXTERN(WalkerHardcoreTask, StreamRng)

// the registry rows (envs/registry.h)
struct EnvInfo;
const EnvInfo& walker_env_info();
const EnvInfo& walker_hardcore_env_info();

}  // namespace hsac::envs
