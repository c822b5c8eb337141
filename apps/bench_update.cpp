// `hsac bench update`: learner updates per second (critic + actor + temperature steps + Polyak) on a
// fixed random minibatch, with the flop model of every dense layer the update runs, GFLOP/s and %
// of the measured single-core peak.
#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include <tbb/global_control.h>

#include "apps/bench.h"
#include "apps/cli.h"
#include "apps/train_config.h"
#include "nn/action_space.h"
#include "nn/mlp_bf16.h"
#include "perf/baselines/peak.h"
#include "perf/baselines/timing.h"
#include "rl/learner.h"
#include "run/sweep_pool.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

// 2·rows·Σ I·O for a forward; a backward adds 4·rows·Σ I·O, less the first layer's dx (2·rows·I·O)
// when the input is data
double mlp_flops(const nn::Mlp& net, double rows, bool fwd, bool bwd, bool first_dx) {
    double io = 0;
    for (int l = 0; l < net.layers(); l++)
        io += double(net.dims[std::size_t(l)]) * net.dims[std::size_t(l) + 1];
    const double first = double(net.dims[0]) * net.dims[1];
    double f = 0;
    if (fwd) f += 2 * rows * io;
    if (bwd) f += 4 * rows * io - (first_dx ? 0 : 2 * rows * first);
    return f;
}

// flops of one critic at the policy's samples, on every pass of b states: the forward, and the
// input gradients at the action columns (the actor step's backward: no weight gradients, and layer
// 0's dx only for the A action inputs). A multi-pass critic computes layer 0's observation part
// once per state where the kernels split it exactly (nn/critic.h; the learner's weights are packed).
// bf16: no fp32 pre-pack (the split then follows the per-call kernels), and the whole layer-0 input
// gradient where that layer's backward would run in bf16 (nn::bf16_backward_pays)
double critic_samples_flops(const nn::Critic& cr, double b, bool input_grads, bool bf16) {
    const nn::Mlp& q = cr.q[0];
    const double P = cr.passes, H = q.dims[1], A = cr.lay.critic_cont, O = cr.spec.obs;
    double rest = 0;
    for (int l = 1; l < q.layers(); l++) rest += double(q.dims[std::size_t(l)]) * q.dims[std::size_t(l) + 1];
    const bool split = nn::critic_shares_observation(cr, int(b), !bf16);
    double f = 2 * P * b * rest + (split ? 2 * b * O * H + 2 * P * b * A * H : 2 * P * b * (O + A) * H);
    const bool whole_dx = bf16 && nn::bf16_backward_pays(0, int(O + A), int(H));
    if (input_grads) f += 2 * P * b * (rest + (whole_dx ? O + A : A) * H);
    return f;
}

// flops of one learner update (critic step + actor step), from the layer shapes: the work the
// kernels do, not that of a naive evaluation
double learner_update_flops(const rl::Learner& L, int B) {
    const nn::Mlp& pol = L.policy().net;
    const nn::Critic& cr = L.critic();
    const nn::Mlp& q = cr.q[0];
    const double b = B;
    double f = 0;
    // critic step: actor at s', the target subset on every pass, every online critic fwd + bwd
    const double n = double(cr.q.size()), m = std::min(n, double(L.config().critic_subset));
    f += mlp_flops(pol, b, true, false, false);
    f += m * critic_samples_flops(cr, b, false, L.bf16());
    f += n * mlp_flops(q, b, true, true, false);
    // actor step: actor fwd + bwd; every critic fwd and input gradients on every pass (the critics
    // are held fixed: no weight gradients are formed)
    f += mlp_flops(pol, b, true, true, false);
    f += n * critic_samples_flops(cr, b, true, L.bf16());
    return f;
}

// the learner of one measurement: the action space (K parameterised actions, or one continuous
// component of params[0] dims when K = 0) and equal actor and critic torsos
rl::LearnerConfig update_learner_config(int obs, int K, const std::vector<int>& params,
                                        const std::vector<int>& hidden, int flows) {
    rl::LearnerConfig cfg;
    if (K > 0) {
        cfg.space = nn::action_space_parameterised(params, -1.0f, 1.0f, flows);
    } else {
        nn::ContinuousComponent c;
        c.dims = params.at(0);
        c.flows = flows;
        cfg.space.continuous.push_back(c);
    }
    cfg.obs_dim = obs;
    cfg.actor_hidden = hidden;
    cfg.critic_hidden = hidden;
    cfg.seed = 1;
    return cfg;
}

}  // namespace

int bench_update(int argc, char** argv, int first) {
    Args args(
        "bench update",
        {{"env", "E",
          "the learner of env E's preset instead (its observation, action space, networks, "
          "batch, critic and precision; --batch, --threads, --shards and --precision still apply)",
          ""},
         {"preset", "P", "with --env: the preset", "default"},
         {"obs", "N", "observation size", "9"},
         {"discrete", "K", "discrete actions (0: continuous only)", "3"},
         {"params", "LIST", "parameter dims per discrete action, e.g. 1,1,1 (K = 0: one entry)", "1,1,1"},
         {"hidden", "LIST", "hidden widths of actor and critics", "256,256"},
         {"batch", "B", "minibatch rows", "256"},
         {"threads", "T",
          "threads; T > 1 splits the batch into T shards run in parallel (update_shards; with --env: the "
          "preset's)",
          "1"},
         {"shards", "S", "row shards of the update (default: T)", "T"},
         {"flows", "N", "radial flows per parameter head", "0"},
         {"single-pass", "", "P-DQN critic (all parameters in one pass) instead of multi-pass"},
         {"precision", "P", "fp32, or bf16 (bf16 products, fp32 sums; AVX512-BF16)", "fp32"},
         {"reps", "N", "timed repetitions (median reported)", "5"},
         {"rep-seconds", "S", "length of one repetition", "0.5"},
         {"json", "", "print one JSON object as the last line"}},
        argc, argv, first);
    if (args.help()) {
        std::printf("%s",
                    args.usage("Times Learner::update (critic, actor, temperatures, Polyak) on one fixed\n"
                               "random minibatch. GFLOP/s count every dense layer's forward and backward.")
                        .c_str());
        return 0;
    }
    const int obs = static_cast<int>(args.integer("obs", 9, 1, 4096));
    const int K = static_cast<int>(args.integer("discrete", 3, 0, 64));
    const std::vector<int> params = args.int_list("params", "1,1,1");
    const std::vector<int> hidden = args.int_list("hidden", "256,256");
    int B = static_cast<int>(args.integer("batch", 256, 1, 8192));
    int T = static_cast<int>(args.integer("threads", 1, 1, 256));
    const int flows = static_cast<int>(args.integer("flows", 0, 0, 16));
    int shards = args.has("shards") ? static_cast<int>(args.integer("shards", T, 1, 64)) : T;
    bool per = false;  // the preset's prioritised replay: the update's row weights and |δ| output
    const int reps = static_cast<int>(args.integer("reps", 5, 1, 1000));
    const double rep_s = args.real("rep-seconds", 0.5, 1e-3, 60.0);

    rl::LearnerConfig cfg;
    std::string what;  // the shape's name in the first line
    if (args.has("env")) {
        for (const char* own : {"obs", "discrete", "params", "hidden", "single-pass", "flows"})
            if (args.has(own))
                throw UsageError(std::string("bench update --") + own +
                                 ": not with --env (the preset sets it; --set keys are for hsac train)");
        RunConfig rc = preset_config(args.str("env", ""), args.str("preset", "default"));
        config_finalise(rc);
        cfg = rc.learner;
        if (!args.has("batch")) B = rc.trainer.batch;
        // the preset's update shards, each on a thread, as its trainer runs them (the trainer's other
        // threads step the envs)
        if (!args.has("shards")) shards = args.has("threads") ? T : rc.learner.update_shards;
        if (!args.has("threads")) T = shards;
        per = rc.trainer.per_alpha > 0;
        what = rc.env + " preset " + rc.preset + ", ";
    } else {
        if (args.has("preset")) throw UsageError("bench update --preset: only with --env");
        if (K == 0 && params.size() != 1)
            throw UsageError("bench update --params: " + std::to_string(params.size()) +
                             " entries; with --discrete 0 it takes one (the continuous action's dims)");
        if (K > 0 && int(params.size()) != K)
            throw UsageError("bench update --params: " + std::to_string(params.size()) + " entries for " +
                             std::to_string(K) + " discrete actions");
        cfg = update_learner_config(obs, K, params, hidden, flows);
        cfg.multipass = !args.flag("single-pass");
    }
    cfg.max_batch = B;
    cfg.update_shards = shards;
    if (args.has("precision") || !args.has("env")) {
        const std::string precision = args.str("precision", "fp32");
        if (precision != "fp32" && precision != "bf16")
            throw UsageError("bench update --precision: '" + precision.substr(0, 40) +
                             "' is not fp32 or bf16");
        cfg.precision = precision == "bf16" ? rl::Precision::Bf16 : rl::Precision::Fp32;
    }
    try {  // e.g. --threads past the 64 update shards: a usage error (exit 2), not a crash
        rl::learner_config_validate(cfg);
    } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("bench update: ") + e.what());
    }
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(T));
    rl::Learner L(cfg);
    if (!L.precision_note().empty()) std::fprintf(stderr, "bench update: %s\n", L.precision_note().c_str());
    const nn::ActionLayout& lay = L.layout();
    const int C = std::max(lay.C, 1), D = std::max(lay.D, 1);

    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    const std::size_t nb = static_cast<std::size_t>(B);
    std::vector<float> s(nb * std::size_t(cfg.obs_dim)), s2(s.size()), ac(nb * C), r(nb);
    std::vector<std::int32_t> ad(nb * std::size_t(D));  // (B, D): every discrete component's choice
    std::vector<std::uint8_t> term(nb);
    std::vector<float> weight(per ? nb : 0, 1.0f), td(weight.size());
    for (auto* v : {&s, &s2, &ac, &r})
        for (auto& e : *v) e = u(rng);
    for (int b = 0; b < B; b++) {
        for (int d = 0; d < lay.D; d++) ad[std::size_t(b * D + d)] = b % lay.K[std::size_t(d)];
        term[std::size_t(b)] = b % 17 == 0;
    }
    rl::LearnerBatch<float> batch{s.data(), s2.data(), ad.data(), ac.data(), r.data(), term.data()};
    if (per) {
        batch.weight = weight.data();
        batch.td = td.data();
    }
    auto update = [&] { L.update(batch, B); };
    const double peak_before = perf::measure_peak_gflops();
    const perf::TimingStats st = perf::time_calls(update, reps, rep_s);
    // the peak of the cores T threads can use: min(T, usable cores) × the measured one-core FMA peak
    const int cores = std::min(T, run::default_jobs());
    const double peak = cores * std::max(peak_before, perf::measure_peak_gflops());
    const double flops = learner_update_flops(L, B);
    const double ups = 1.0 / st.median_s, gflops = flops / st.median_s * 1e-9;
    std::printf("update: %s%s, hidden", what.c_str(), nn::action_space_describe(cfg.space).c_str());
    for (int h : cfg.actor_hidden) std::printf(" %d", h);
    if (cfg.critic_hidden != cfg.actor_hidden) {
        std::printf(" (critics");
        for (int h : cfg.critic_hidden) std::printf(" %d", h);
        std::printf(")");
    }
    std::printf(", batch %d, %s critic, %d thread%s, %s\n", B,
                L.critic().spec.multipass ? "multi-pass" : "single-pass", T, T > 1 ? "s" : "",
                L.bf16() ? "bf16 products" : "fp32");
    std::printf("  %.1f updates/s [%.1f, %.1f] (median of %d), %.3f ms each\n", ups, 1.0 / st.max_s,
                1.0 / st.min_s, reps, st.median_s * 1e3);
    std::printf(
        "  %.2f MFLOP per update, %.1f GFLOP/s, %.1f%% of the measured %.1f GFLOP/s peak (%d core%s this "
        "process may use)\n",
        flops * 1e-6, gflops, 100 * gflops / peak, peak, cores, cores > 1 ? "s" : "");
    // with bf16 products the ceiling is the bf16 peak (vdpbf16ps, twice the fp32 rate); the update's
    // thin layers and elementwise work stay fp32, so the truth lies between the two percentages
    const double peak_bf16 = L.bf16() ? cores * perf::measure_bf16_peak_gflops() : 0.0;
    if (peak_bf16 > 0)
        std::printf("  %.1f%% of the measured %.1f GFLOP/s bf16 peak\n", 100 * gflops / peak_bf16, peak_bf16);
    if (args.flag("json")) {
        nlohmann::json j = {{"updates_per_s", ups},
                            {"updates_per_s_range", {1.0 / st.max_s, 1.0 / st.min_s}},
                            {"ms_per_update", st.median_s * 1e3},
                            {"gflops", gflops},
                            {"gflop_per_update", flops * 1e-9},
                            {"pct_of_peak", 100 * gflops / peak},
                            {"peak_gflops", peak},
                            {"batch", B},
                            {"threads", T},
                            {"cores", cores},
                            {"reps", reps},
                            {"precision", L.bf16() ? "bf16" : "fp32"}};
        if (peak_bf16 > 0) {
            j["bf16_peak_gflops"] = peak_bf16;
            j["pct_of_bf16_peak"] = 100 * gflops / peak_bf16;
        }
        std::printf("%s\n", j.dump().c_str());
    }
    return 0;
}

}  // namespace hsac::apps
