// Pendulum-v1 (gymnasium classic control): swing a pendulum up and hold it. The smallest
// continuous-only task (K = 0, one torque in [−2, 2]); the one RLtools' SAC example trains on.
//
//   dynamics     θ̇' = clip(θ̇ + (3g/(2l)·sin θ + 3/(m l²)·u)·dt, −8, 8), θ' = θ + θ̇'·dt, with
//                g = 10, m = 1, l = 1, dt = 0.05, u = clip(torque, −2, 2)
//   reward       −(angle_normalize(θ)² + 0.1·θ̇² + 0.001·u²), from the state before the step
//   reset        θ ~ U(−π, π), θ̇ ~ U(−1, 1)
//   observation  (cos θ, sin θ, θ̇), float; never terminates, truncated after 200 steps
//   action       the learner's parameter p ∈ [−1, 1] maps to the torque 2·p (the same
//                range·(p + 1)/2 + low map as Platform and Goal)
// gymnasium draws its reset from numpy's PCG64 Generator: this port uses the batch's own stream,
// so it matches gymnasium's dynamics and reward, not its random episodes.
#pragma once

#include "envs/batch.h"
#include "envs/spec.h"

namespace hsac::envs {

struct PendulumState {
    double th, thdot;
};

inline constexpr int kPendulumObsDim = 3;
inline constexpr double kPendulumMaxTorque = 2.0;
inline constexpr double kPendulumMaxSpeed = 8.0;

// one independent torque in [−2, 2]; gymnasium's TimeLimit(200)
inline constexpr EnvSpec kPendulumSpec = {
    "pendulum", kPendulumObsDim, {0, {}, 1, {{1, ParamMode::Independent, 0, -1}}, 1, {-2}, {2}}, 200};

struct PendulumStepResult {
    double reward;
};

// ((x + π) mod 2π) − π with Python's floored modulo
double pendulum_angle_normalize(double x);

template <class Rng>
void pendulum_reset(PendulumState& s, Rng& rng);

// one step with torque u (clipped to [−2, 2] here)
PendulumStepResult pendulum_step(PendulumState& s, double u);

// obs[0..3) = (cos θ, sin θ, θ̇)
void pendulum_observe(float* obs, const PendulumState& s);

// the learner's parameter in [−1, 1] → torque: params[0] =
void pendulum_unscale_params(double* params, const float* scaled);

// the task of EnvBatch (envs/batch.h); never terminates
struct PendulumTask {
    using State = PendulumState;
    static constexpr const EnvSpec& spec = kPendulumSpec;

    template <class Rng>
    static void on_seed(State&, Rng&) {}

    template <class Rng>
    static void reset(State& s, Rng& rng) {
        pendulum_reset(s, rng);
    }

    template <class Rng>
    static TaskStep step(State& s, Rng&, const std::int32_t*, const double* params) {
        return {pendulum_step(s, params[0]).reward, false, false, 1, false};
    }

    static void observe(float* obs, const State& s) { pendulum_observe(obs, s); }

    // finite, the speed within its clip; the angle is not wrapped (it moves at most 80 rad an
    // episode from [−π, π]), so loosely bounded
    static bool valid(const State& s) {
        return within(s.th, -1e3, 1e3) && within(s.thdot, -kPendulumMaxSpeed, kPendulumMaxSpeed);
    }

    static void unscale(double* params, const float* scaled) { pendulum_unscale_params(params, scaled); }
};

HSAC_ENV_BATCH_EXTERN(PendulumTask, StreamRng)

// the registry row (envs/registry.h)
struct EnvInfo;
const EnvInfo& pendulum_env_info();

}  // namespace hsac::envs
