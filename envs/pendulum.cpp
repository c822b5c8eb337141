#include "envs/pendulum.h"

#include <cmath>

#include "envs/registry.h"
#include "envs/rng.h"

namespace hsac::envs {

namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kG = 10.0, kM = 1.0, kL = 1.0, kDt = 0.05;

inline double clip(double v, double lo, double hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

}  // namespace

double pendulum_angle_normalize(double x) {
    const double m = 2 * kPi;
    double r = std::fmod(x + kPi, m);
    if (r != 0 && r < 0) r += m;  // Python's % takes the sign of the divisor
    return r - kPi;
}

template <class Rng>
void pendulum_reset(PendulumState& s, Rng& rng) {
    s.th = rng.uniform(-kPi, kPi);
    s.thdot = rng.uniform(-1.0, 1.0);
}

PendulumStepResult pendulum_step(PendulumState& s, double u) {
    u = clip(u, -kPendulumMaxTorque, kPendulumMaxTorque);
    const double an = pendulum_angle_normalize(s.th);
    const double costs = an * an + 0.1 * (s.thdot * s.thdot) + 0.001 * (u * u);
    double thdot = s.thdot + (3 * kG / (2 * kL) * std::sin(s.th) + 3.0 / (kM * kL * kL) * u) * kDt;
    thdot = clip(thdot, -kPendulumMaxSpeed, kPendulumMaxSpeed);
    s.th = s.th + thdot * kDt;
    s.thdot = thdot;
    return {-costs};
}

void pendulum_observe(float* obs, const PendulumState& s) {
    obs[0] = static_cast<float>(std::cos(s.th));
    obs[1] = static_cast<float>(std::sin(s.th));
    obs[2] = static_cast<float>(s.thdot);
}

void pendulum_unscale_params(double* params, const float* scaled) {
    const float range = 2 * static_cast<float>(kPendulumMaxTorque),
                low = -static_cast<float>(kPendulumMaxTorque);
    params[0] = static_cast<double>(range * (scaled[0] + 1.0f) / 2.0f + low);
}

template void pendulum_reset<NumpyRng>(PendulumState&, NumpyRng&);
template void pendulum_reset<StreamRng>(PendulumState&, StreamRng&);
template void pendulum_reset<ReplayRng>(PendulumState&, ReplayRng&);

HSAC_ENV_BATCH_INSTANTIATE(PendulumTask, StreamRng)

namespace {

// "rltools" mirrors RLtools' SAC example: 10,000 steps, 100 random warm-up steps, one update per
// step, 2x64 networks, batch 100, on one core as the example runs. Its updates are too small for two
// row shards to pay (1.29 s a run against 1.25 s on one), and its 64-wide layers run in bf16 (0.88 s
// at 634fa86, the same median return over seeds 0-9; docs/PERF.md), or in FP32 where the CPU lacks
// AVX512-BF16.
constexpr EnvPreset kPendulumPresets[] = {
    {"default", "2x64 networks, 20,000 env steps",
     "gamma=0.99 grad_clip=0 multipass=false actor_hidden=64,64 critic_hidden=64,64 lr_actor=0.001 "
     "lr_critic=0.001 lr_alpha=0.001 init_alpha_c=1 num_envs=1 total_env_steps=20000 warmup_steps=100 "
     "learning_starts=100 batch=100 buffer=20000 eval_every=1000 eval_episodes=10 final_eval_episodes=10 "
     "eval_envs=10"},
    {"rltools", "RLtools' SAC example: 10,000 env steps, 2x64 networks, batch 100, one core, bf16 products",
     "gamma=0.99 grad_clip=0 multipass=false actor_hidden=64,64 critic_hidden=64,64 lr_actor=0.001 "
     "lr_critic=0.001 lr_alpha=0.001 init_alpha_c=1 num_envs=1 total_env_steps=10000 threads=1 "
     "precision=bf16 "
     "warmup_steps=100 learning_starts=100 batch=100 buffer=20000 eval_every=0 eval_episodes=10 "
     "final_eval_episodes=10 eval_envs=10"},
};

}  // namespace

const EnvInfo& pendulum_env_info() {
    static const EnvInfo info = {"pendulum",
                                 "Pendulum-v1 (gymnasium dynamics): swing up and hold, continuous torque",
                                 &kPendulumSpec,
                                 1.0,
                                 nullptr,
                                 kPendulumPresets,
                                 std::nullopt,
                                 {},
                                 &any_batch_create<PendulumTask>};
    return info;
}

}  // namespace hsac::envs
