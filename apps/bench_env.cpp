// `hsac bench env`: environment steps per second with uniformly random actions, for one env or a
// batch, on one thread or sliced across TBB workers (the envs never thread themselves).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <time.h>
#include <vector>

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>

#include "apps/bench.h"
#include "apps/cli.h"
#include "apps/env_adapter.h"
#include "envs/registry.h"
#include "perf/baselines/timing.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

struct EnvBenchConfig {
    int n, threads, reps, pool;
    double rep_s;
    std::uint64_t seed;
};

double process_cpu_s() {
    timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// a pool of uniformly random action sets, cycled through while timing (drawn outside the timed loop)
struct ActionPool {
    std::vector<std::int32_t> d;
    std::vector<float> p;
};

ActionPool make_pool(const envs::EnvSpec& spec, int n, int sets, std::uint64_t seed) {
    std::mt19937_64 g(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    const envs::ActionDesc& ad = spec.action;
    const int dw = envs::action_discrete_width(ad);
    ActionPool a;
    a.d.resize(std::size_t(sets) * n * dw);
    a.p.resize(std::size_t(sets) * n * ad.num_params);
    for (std::size_t j = 0; j < a.d.size(); j++)
        a.d[j] = ad.num_discrete > 0 ? std::int32_t(g() % std::uint64_t(ad.choices[j % std::size_t(dw)])) : 0;
    for (auto& x : a.p) x = u(g);
    return a;
}

// steps the whole batch once, serially or over TBB slices (one virtual call per slice)
void step_all(envs::AnyBatch& b, const envs::BatchActions& a, const envs::BatchOutputs& out, int threads,
              int grain) {
    if (threads == 1) return b.step_range(0, b.num_envs(), a, out);
    tbb::parallel_for(tbb::blocked_range<int>(0, b.num_envs(), grain),
                      [&](const tbb::blocked_range<int>& r) { b.step_range(r.begin(), r.end(), a, out); });
}

int run_bench(const envs::EnvInfo& env, const EnvBenchConfig& c, bool json) {
    const envs::EnvSpec& spec = *env.spec;
    const int dw = envs::action_discrete_width(spec.action), np = spec.action.num_params;
    const int n = c.n;
    const int grain = std::max(1, n / (4 * c.threads));
    const ActionPool pool = make_pool(spec, n, c.pool, c.seed + 1);
    auto actions = [&](long call) {
        const std::size_t s = std::size_t(call % c.pool);
        return envs::BatchActions{pool.d.data() + s * n * dw, pool.p.data() + s * n * np};
    };

    // validate first: the sliced parallel batch gives the same bits as the serial one, observations finite
    {
        auto serial = env.create(n, c.seed), parallel = env.create(n, c.seed);
        auto bs = envs::batch_buffers(spec, n), bp = envs::batch_buffers(spec, n);
        serial->reset_range(0, n, bs.obs.data());
        parallel->reset_range(0, n, bp.obs.data());
        for (long k = 0; k < 200; k++) {
            step_all(*serial, actions(k), bs.view(), 1, grain);
            step_all(*parallel, actions(k), bp.view(), c.threads, grain);
            if (bs.obs != bp.obs || bs.reward != bp.reward || bs.terminated != bp.terminated ||
                bs.truncated != bp.truncated)
                throw std::runtime_error("validation failed: sliced batch differs from the serial batch");
            for (float o : bs.obs)
                if (!std::isfinite(o)) throw std::runtime_error("validation failed: non-finite observation");
        }
    }

    auto b = env.create(n, c.seed);
    auto buf = envs::batch_buffers(spec, n);
    b->reset_range(0, n, buf.obs.data());
    const envs::BatchOutputs out = buf.view();
    long call = 0, frames = 0, steps = 0, episodes = 0;
    auto fn = [&] { step_all(*b, actions(call++), out, c.threads, grain); };
    const perf::TimingStats t = perf::time_calls(fn, c.reps, c.rep_s);
    // the same number of calls again, timed in process CPU seconds: on a shared machine this is the
    // throughput per core actually used, which time-sharing with other processes does not dilute
    const long cpu_calls = t.calls_per_rep * c.reps;
    const double cpu0 = process_cpu_s();
    const auto w0 = std::chrono::steady_clock::now();
    for (long k = 0; k < cpu_calls; k++) fn();
    const double cpu_s = process_cpu_s() - cpu0;
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    const double cpu_sps = double(cpu_calls) * n / cpu_s;
    // frames and episode ends per step, from an untimed run of the same batch
    for (int k = 0; k < 2000; k++) {
        step_all(*b, actions(call++), out, c.threads, grain);
        for (int i = 0; i < n; i++) {
            frames += buf.frames[i];
            episodes += buf.terminated[i] || buf.truncated[i];
        }
        steps += n;
    }
    const double sps = n / t.median_s, lo = n / t.max_s, hi = n / t.min_s;
    std::printf(
        "env %s, %d envs, %d threads: %.0f steps/s [%.0f, %.0f] (median of %d), %.1f frames/step, "
        "%.2f steps/episode, %.3f us per batch step\n",
        spec.name, n, c.threads, sps, lo, hi, c.reps, double(frames) / double(steps),
        double(steps) / double(std::max(1L, episodes)), t.median_s * 1e6);
    std::printf(
        "  per CPU-second of this process: %.0f steps/s (%.2f CPU-s per wall-s over %ld batch steps)\n",
        cpu_sps, cpu_s / wall_s, cpu_calls);
    if (json) {
        nlohmann::json j = {{"env", spec.name},
                            {"envs", n},
                            {"threads", c.threads},
                            {"reps", c.reps},
                            {"steps_per_s", sps},
                            {"steps_per_s_range", {lo, hi}},
                            {"frames_per_step", double(frames) / double(steps)},
                            {"steps_per_episode", double(steps) / double(std::max(1L, episodes))},
                            {"batch_step_us", t.median_s * 1e6},
                            {"steps_per_cpu_s", cpu_sps},
                            {"cpu_per_wall", cpu_s / wall_s}};
        std::printf("%s\n", j.dump().c_str());
    }
    return 0;
}

}  // namespace

int bench_env(int argc, char** argv, int first) {
    Args args("bench env",
              {{"env", "NAME", envs::env_names(), envs::env_default().name},
               {"envs", "N", "environments in the batch", "1"},
               {"threads", "T", "TBB threads stepping slices of the batch", "1"},
               {"reps", "N", "timed repetitions (median and range reported)", "5"},
               {"rep-seconds", "S", "length of one repetition", "0.2"},
               {"seed", "S", "environment and action seed", "1"},
               {"json", "", "print one JSON object as the last line"}},
              argc, argv, first);
    if (args.help()) {
        std::printf("%s",
                    args.usage("Environment steps per second (one step = one decision; a step runs many\n"
                               "physics frames) with uniformly random actions drawn beforehand, on the\n"
                               "training random stream. Validates first that the threaded batch gives\n"
                               "the same bits as the serial one.")
                        .c_str());
        return 0;
    }
    const envs::EnvInfo& env = env_info(args.str("env", envs::env_default().name));
    EnvBenchConfig c;
    c.n = int(args.integer("envs", 1, 1, 1 << 20));
    c.threads = int(args.integer("threads", 1, 1, 256));
    c.reps = int(args.integer("reps", 5, 1, 1000));
    c.rep_s = args.real("rep-seconds", 0.2, 1e-3, 60.0);
    c.seed = std::uint64_t(args.integer("seed", 1, 0, 1LL << 62));
    c.pool = std::max(16, 4096 / c.n);
    const bool json = args.flag("json");
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(c.threads));
    return run_bench(env, c, json);
}

}  // namespace hsac::apps
