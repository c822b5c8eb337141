// Peer baseline: RLtools' continuous SAC update (updates/s), used only through RLtools' headers.
//
// One "update" is exactly the training part of one step of RLtools' own SAC loop
// (include/rl_tools/rl/algorithms/sac/loop/core/operations_generic.h, step(), past the warm-up):
//   gather_batch (shared batch, SHARED_BATCH = true) + randn(critic action noise)
//   train_critic(critic 0), train_critic(critic 1)   -- each recomputes the target: target actor on
//                                                       s', both target critics, min + entropy bonus
//   update_critic_targets                            -- Polyak of both target critics
//   randn(actor action noise) + train_actor          -- actor through both critics, Adam on the actor
//                                                       and on log(alpha)
// on RLtools' own State (loop::core::Config with ConfigApproximatorsMLP), with the replay buffer
// filled once beforehand with random transitions (episodes of 200 steps). The environment step and
// the exploration-policy forward of the loop are not part of the update and are not run.
//
// Sizes are compile-time macros: OBS (9), ACT (3), HIDDEN (256), LAYERS (hidden layers, 2; RLtools'
// NUM_LAYERS counts input and output layers, so NUM_LAYERS = LAYERS + 1), BATCH (256, actor and
// critic batch), REPLAY (replay capacity, 100000). ReLU hidden activations, Adam (RLtools' TensorFlow
// defaults), fp32. Backend: RLtools' OpenBLAS device when compiled with
// -DRL_TOOLS_BACKEND_ENABLE_OPENBLAS (and -lopenblas), else its generic CPU device.
//
//   sac_update [--reps R (5)] [--updates N (default: about 0.5 s per repetition)] [--warmup-s S (0.5)]
//
// Prints the median and [min, max] updates/s over the repetitions and, as the last line, one JSON
// object. Build and run through perf/baselines/rltools/build_and_run.sh.
#ifndef OBS
#define OBS 9
#endif
#ifndef ACT
#define ACT 3
#endif
#ifndef HIDDEN
#define HIDDEN 256
#endif
#ifndef LAYERS
#define LAYERS 2
#endif
#ifndef BATCH
#define BATCH 256
#endif
#ifndef REPLAY
#define REPLAY 100000
#endif

// RLtools' headers use names like BATCH themselves: take the sizes into constants and drop the macros
// before including them
namespace bench {
constexpr int obs = OBS, act = ACT, hidden = HIDDEN, layers = LAYERS, batch = BATCH, replay = REPLAY;
}

#undef OBS
#undef ACT
#undef HIDDEN
#undef LAYERS
#undef BATCH
#undef REPLAY

#ifdef RL_TOOLS_BACKEND_ENABLE_OPENBLAS
#ifndef RL_TOOLS_BACKEND_ENABLE_BLAS
#define RL_TOOLS_BACKEND_ENABLE_BLAS
#endif
// as in RLtools' Pendulum SAC example (src/rl/environments/pendulum/sac/cpu/training.h)
#define RL_TOOLS_NN_DISABLE_GENERIC_FORWARD_BACKWARD
#endif

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

// RLtools' headers must come in its own order (the operations of a device before the layers that
// dispatch on it), as in its Pendulum example: clang-format must not sort them
// clang-format off
#include <rl_tools/operations/cpu_mux.h>
#include <rl_tools/nn/optimizers/adam/instance/operations_generic.h>
#include <rl_tools/nn/operations_cpu_mux.h>
#include <rl_tools/nn/layers/sample_and_squash/operations_generic.h>
#include <rl_tools/rl/environments/pendulum/operations_cpu.h>
#include <rl_tools/nn_models/mlp/operations_generic.h>
#include <rl_tools/nn_models/sequential/operations_generic.h>
#include <rl_tools/nn_models/random_uniform/operations_generic.h>
#include <rl_tools/nn/optimizers/adam/operations_generic.h>
#include <rl_tools/rl/algorithms/sac/loop/core/config.h>
#include <rl_tools/rl/algorithms/sac/loop/core/operations_generic.h>
// clang-format on

#ifdef __FAST_MATH__
static const char* FAST_MATH = "true";
#else
static const char* FAST_MATH = "false";
#endif
#ifdef RL_TOOLS_BACKEND_ENABLE_OPENBLAS
extern "C" char* openblas_get_corename(void);
static const char* BACKEND = "CPU_OPENBLAS";
#else
static const char* BACKEND = "CPU (generic)";
#endif

namespace rlt = rl_tools;

using DEVICE = rlt::devices::DEVICE_FACTORY<>;
using RNG = DEVICE::SPEC::RANDOM::ENGINE<>;
using T = float;
using TI = typename DEVICE::index_t;
using TYPE_POLICY = rlt::numeric_types::Policy<T>;

// Only the environment's dimensions matter to the update: Pendulum's types (its State, Parameters and
// operations, which the State's malloc/init touch) with OBS observations and ACT actions.
using PENDULUM_SPEC =
    rlt::rl::environments::pendulum::Specification<T, TI,
                                                   rlt::rl::environments::pendulum::DefaultParameters<T>>;

struct BenchEnvironment : rlt::rl::environments::Pendulum<PENDULUM_SPEC> {
    struct Observation {
        static constexpr TI DIM = bench::obs;
    };

    using ObservationPrivileged = Observation;
    static constexpr TI ACTION_DIM = bench::act;
};

using ENVIRONMENT = BenchEnvironment;

struct LOOP_CORE_PARAMETERS
    : rlt::rl::algorithms::sac::loop::core::DefaultParameters<TYPE_POLICY, TI, ENVIRONMENT> {
    struct SAC_PARAMETERS
        : rlt::rl::algorithms::sac::DefaultParameters<TYPE_POLICY, TI, ENVIRONMENT::ACTION_DIM> {
        static constexpr TI ACTOR_BATCH_SIZE = bench::batch;
        static constexpr TI CRITIC_BATCH_SIZE = bench::batch;
    };

    static constexpr TI N_WARMUP_STEPS =
        bench::batch;  // RLtools wants N_WARMUP_STEPS >= ACTOR_BATCH_SIZE; here only the logger step
    static constexpr TI STEP_LIMIT = bench::replay;
    static constexpr TI REPLAY_BUFFER_CAP = bench::replay;
    static constexpr TI ACTOR_NUM_LAYERS = bench::layers + 1;
    static constexpr TI ACTOR_HIDDEN_DIM = bench::hidden;
    static constexpr auto ACTOR_ACTIVATION_FUNCTION = rlt::nn::activation_functions::ActivationFunction::RELU;
    static constexpr TI CRITIC_NUM_LAYERS = bench::layers + 1;
    static constexpr TI CRITIC_HIDDEN_DIM = bench::hidden;
    static constexpr auto CRITIC_ACTIVATION_FUNCTION =
        rlt::nn::activation_functions::ActivationFunction::RELU;
};

using LOOP_CORE_CONFIG = rlt::rl::algorithms::sac::loop::core::Config<
    TYPE_POLICY, TI, RNG, ENVIRONMENT, LOOP_CORE_PARAMETERS,
    rlt::rl::algorithms::sac::loop::core::ConfigApproximatorsMLP>;
using LOOP_STATE = LOOP_CORE_CONFIG::State<LOOP_CORE_CONFIG>;
using CORE = LOOP_CORE_CONFIG::CORE_PARAMETERS;
static_assert(CORE::SHARED_BATCH, "the update below follows the loop's SHARED_BATCH branch");
static_assert(CORE::SAC_PARAMETERS::CRITIC_TRAINING_INTERVAL == 1 &&
                  CORE::SAC_PARAMETERS::ACTOR_TRAINING_INTERVAL == 1 &&
                  CORE::SAC_PARAMETERS::CRITIC_TARGET_UPDATE_INTERVAL == 1,
              "with the default intervals of 1 every loop step trains both critics and the actor and updates "
              "the targets");

// The training part of rl_tools::step(device, loop::core::State&) for a step past all warm-ups, with
// the default intervals (all 1) and SHARED_BATCH = true: the same calls in the same order.
static void sac_update(DEVICE& device, LOOP_STATE& ts) {
    rlt::set_step(device, device.logger, ts.step);
    rlt::gather_batch(device, ts.off_policy_runner, ts.critic_batch, ts.rng);
    rlt::randn(device, ts.action_noise_critic, ts.rng);
    for (int critic_i = 0; critic_i < 2; critic_i++) {
        rlt::train_critic(device, ts.actor_critic, ts.actor_critic.critics[critic_i], ts.critic_batch,
                          ts.actor_critic.critic_optimizers[critic_i], ts.actor_target_buffers[critic_i],
                          ts.critic_buffers[critic_i], ts.critic_target_buffers[critic_i],
                          ts.critic_training_buffers[critic_i], ts.action_noise_critic, ts.rng);
    }
    rlt::update_critic_targets(device, ts.actor_critic);
    rlt::randn(device, ts.action_noise_actor, ts.rng);
    rlt::train_actor(device, ts.actor_critic, ts.critic_batch, ts.actor_critic.actor_optimizer,
                     ts.actor_buffers[0], ts.critic_buffers[0], ts.actor_training_buffers,
                     ts.action_noise_actor, ts.rng);
    ts.step++;
}

// Fills the (only) replay buffer with random transitions through RLtools' replay-buffer add(): uniform
// observations and actions in [-1, 1], rewards in [-1, 0], no terminations, a truncation every 200 steps.
static void fill_replay_buffer(DEVICE& device, LOOP_STATE& ts) {
    auto& rb = rlt::get(ts.off_policy_runner.replay_buffers, 0, 0);
    rlt::Matrix<rlt::matrix::Specification<T, TI, 1, bench::obs>> obs, next_obs;
    rlt::Matrix<rlt::matrix::Specification<T, TI, 1, bench::act>> action;
    rlt::malloc(device, obs);
    rlt::malloc(device, next_obs);
    rlt::malloc(device, action);
    ENVIRONMENT::State state{}, next_state{};
    for (TI i = 0; i < bench::replay; i++) {
        for (TI j = 0; j < bench::obs; j++) {
            rlt::set(obs, 0, j, rlt::random::uniform_real_distribution(device.random, (T)-1, (T)1, ts.rng));
            rlt::set(next_obs, 0, j,
                     rlt::random::uniform_real_distribution(device.random, (T)-1, (T)1, ts.rng));
        }
        for (TI j = 0; j < bench::act; j++) {
            rlt::set(action, 0, j,
                     rlt::random::uniform_real_distribution(device.random, (T)-1, (T)1, ts.rng));
        }
        T reward = -rlt::random::uniform_real_distribution(device.random, (T)0, (T)1, ts.rng);
        bool truncated = (i + 1) % ENVIRONMENT::EPISODE_STEP_LIMIT == 0;
        rlt::add(device, rb, state, obs, obs, action, reward, next_state, next_obs, next_obs, false,
                 truncated);
    }
    rlt::free(device, obs);
    rlt::free(device, next_obs);
    rlt::free(device, action);
}

static double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int main(int argc, char** argv) {
    int reps = 5;
    long updates = 0;
    double warmup_s = 0.5;
    for (int i = 1; i < argc; i++) {
        auto need = [&](const char* name) {
            if (i + 1 >= argc) {
                std::fprintf(stderr, "sac_update: %s needs a value\n", name);
                std::exit(2);
            }
            return argv[++i];
        };
        if (!std::strcmp(argv[i], "--reps"))
            reps = std::atoi(need("--reps"));
        else if (!std::strcmp(argv[i], "--updates"))
            updates = std::atol(need("--updates"));
        else if (!std::strcmp(argv[i], "--warmup-s"))
            warmup_s = std::atof(need("--warmup-s"));
        else if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
            std::printf(
                "usage: sac_update [--reps R (5)] [--updates N (about 0.5 s per repetition)] [--warmup-s S "
                "(0.5)]\n");
            return 0;
        } else {
            std::fprintf(stderr, "sac_update: unknown option %s\n", argv[i]);
            return 2;
        }
    }
    if (reps < 1 || updates < 0) {
        std::fprintf(stderr, "sac_update: --reps must be >= 1 and --updates >= 0\n");
        return 2;
    }

    DEVICE device;
    rlt::init(device);
    auto* ts = new LOOP_STATE;  // large: keep it off the stack
    rlt::malloc(device, *ts);
    rlt::init(device, *ts, 0);
    fill_replay_buffer(device, *ts);
    ts->step = CORE::N_WARMUP_STEPS;  // past the loop's warm-ups (only the logger sees the step)

    // warm-up, which also measures the update time to size the repetitions
    long warm = 0;
    double t0 = now_s(), t1 = t0;
    while (warm < 3 || t1 - t0 < warmup_s) {
        sac_update(device, *ts);
        warm++;
        t1 = now_s();
    }
    if (updates == 0) {
        updates = std::max(1L, (long)(0.5 * warm / (t1 - t0)));
    }

    std::vector<double> ups;
    for (int r = 0; r < reps; r++) {
        double a = now_s();
        for (long u = 0; u < updates; u++) {
            sac_update(device, *ts);
        }
        double b = now_s();
        ups.push_back(updates / (b - a));
        std::printf("rep %d: %ld updates in %.3f s: %.1f updates/s\n", r, updates, b - a, ups.back());
    }
    // the networks must stay finite (the update is a real one)
    bool nan = rlt::is_nan(device, ts->actor_critic.actor) ||
               rlt::is_nan(device, ts->actor_critic.critics[0]) ||
               rlt::is_nan(device, ts->actor_critic.critics[1]);
    std::vector<double> sorted = ups;
    std::sort(sorted.begin(), sorted.end());
    double median = sorted.size() % 2 ? sorted[sorted.size() / 2]
                                      : 0.5 * (sorted[sorted.size() / 2 - 1] + sorted[sorted.size() / 2]);
#ifdef RL_TOOLS_BACKEND_ENABLE_OPENBLAS
    std::string core = openblas_get_corename();
#else
    std::string core = "none";
#endif
    std::printf(
        "RLtools SAC update, backend %s, OpenBLAS core %s: obs %d, act %d, %d x %d ReLU, batch %d (actor and "
        "critic), replay %d; "
        "median of %d reps of %ld updates: %.1f [%.1f, %.1f] updates/s%s\n",
        BACKEND, core.c_str(), bench::obs, bench::act, bench::layers, bench::hidden, bench::batch,
        bench::replay, reps, updates, median, sorted.front(), sorted.back(),
        nan ? " (WARNING: NaN in the networks)" : "");
    std::printf(
        "{\"impl\":\"rltools\",\"updates_per_s\":%.3f,\"updates_per_s_range\":[%.3f,%.3f],\"obs\":%d,\"act\":"
        "%d,\"hidden\":%d,\"layers\":%d,\"batch\":%d,"
        "\"updates_per_rep\":%ld,\"reps\":%d,\"replay\":%d,\"fast_math\":%s,\"backend\":\"%s\",\"openblas_"
        "core\":\"%s\"}\n",
        median, sorted.front(), sorted.back(), bench::obs, bench::act, bench::hidden, bench::layers,
        bench::batch, updates, reps, bench::replay, FAST_MATH, BACKEND, core.c_str());
    rlt::free(device, *ts);
    delete ts;
    return 0;
}
