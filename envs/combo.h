// Combo: a small contextual task with two discrete components and one independent continuous
// action (DESIGN.md §3 "several discrete components", mixed with an aim), for plumbing and
// learning tests of the several-component path end to end. Not from the paper.
//
//   each step    targets drawn from the env's stream: a ∈ {0, 1, 2}, b ∈ {0, 1}, x ∈ [−1, 1]
//   observation  (a − 1, 2b − 1, x, t/10)
//   actions      component 0: K = 3, component 1: K = 2, aim c ∈ [−1, 1]
//   reward       a hit (both choices right and |c − x| < 0.25) pays 1 and ends the episode in
//                success; otherwise 0.1 per right choice − 0.1·|c − x|
//   time limit   10 steps (truncated)
#pragma once

#include <cstdint>

#include "envs/batch.h"
#include "envs/spec.h"

namespace hsac::envs {

struct ComboState {
    int a, b, t;
    double x;
};

inline constexpr EnvSpec kComboSpec = {
    "combo", 4, {2, {3, 2}, 1, {{1, ParamMode::Independent, 0, -1}}, 1, {-1}, {1}}, 10};

struct ComboTask {
    using State = ComboState;
    static constexpr const EnvSpec& spec = kComboSpec;

    template <class Rng>
    static void on_seed(State&, Rng&) {}

    // new targets; the step counter is the episode's
    template <class Rng>
    static void draw(State& s, Rng& rng) {
        s.a = static_cast<int>(rng.uniform(0.0, 3.0));
        s.b = static_cast<int>(rng.uniform(0.0, 2.0));
        s.x = rng.uniform(-1.0, 1.0);
    }

    template <class Rng>
    static void reset(State& s, Rng& rng) {
        s.t = 0;
        draw(s, rng);
    }

    template <class Rng>
    static TaskStep step(State& s, Rng& rng, const std::int32_t* ad, const double* params) {
        const bool ra = ad[0] == s.a, rb = ad[1] == s.b;
        const double miss = params[0] > s.x ? params[0] - s.x : s.x - params[0];
        s.t++;
        if (ra && rb && miss < 0.25) return {1.0, true, false, 1, true};
        const double r = 0.1 * (ra ? 1 : 0) + 0.1 * (rb ? 1 : 0) - 0.1 * miss;
        draw(s, rng);
        return {r, false, false, 1, false};
    }

    static void observe(float* obs, const State& s) {
        obs[0] = static_cast<float>(s.a - 1);
        obs[1] = static_cast<float>(2 * s.b - 1);
        obs[2] = static_cast<float>(s.x);
        obs[3] = static_cast<float>(s.t) / 10.0f;
    }

    static void unscale(double* params, const float* scaled) { params[0] = scaled[0]; }

    // the targets are choices (a < 3, b < 2), x in [−1, 1], the step counter within the episode
    static bool valid(const State& s) {
        return s.a >= 0 && s.a < 3 && s.b >= 0 && s.b < 2 && s.t >= 0 && s.t < kComboSpec.max_episode_steps &&
               within(s.x, -1, 1);
    }
};

HSAC_ENV_BATCH_EXTERN(ComboTask, StreamRng)

// the registry row (envs/registry.h)
struct EnvInfo;
const EnvInfo& combo_env_info();

}  // namespace hsac::envs
