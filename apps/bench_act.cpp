// `hsac bench act`: action selection through the C API (the in-game use): one state per call,
// deterministic and stochastic, and a batch of agents per call.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/bench.h"
#include "apps/cli.h"
#include "nn/arena.h"
#include "nn/policy.h"
#include "nn/policy_file.h"
#include "run/files.h"

#include "hsac/policy.h"
#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

struct Latency {
    double median_us = 0, p99_us = 0, mean_us = 0;
    double rep_median_lo_us = 0, rep_median_hi_us = 0;  // range of the per-repetition medians
};

double quantile(std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * double(v.size() - 1) + 0.5));
    return v[k];
}

// times every call on its own (one steady_clock read per call, ~20 ns, included), reps repetitions
template <class F>
Latency time_each(F&& call, int reps, int calls) {
    using clock = std::chrono::steady_clock;
    for (int k = 0; k < calls; k++) call(k);  // warm-up: caches, branch predictors, frequency
    std::vector<double> all, medians;
    all.reserve(std::size_t(reps) * calls);
    std::vector<double> rep(static_cast<std::size_t>(calls));
    for (int r = 0; r < reps; r++) {
        auto t0 = clock::now();
        for (int k = 0; k < calls; k++) {
            call(k);
            const auto t1 = clock::now();
            rep[std::size_t(k)] = std::chrono::duration<double, std::micro>(t1 - t0).count();
            t0 = t1;
        }
        medians.push_back(quantile(rep, 0.5));
        all.insert(all.end(), rep.begin(), rep.end());
    }
    Latency L;
    L.median_us = quantile(all, 0.5);
    L.p99_us = quantile(all, 0.99);
    double s = 0;
    for (double x : all) s += x;
    L.mean_us = s / double(all.size());
    L.rep_median_lo_us = *std::min_element(medians.begin(), medians.end());
    L.rep_median_hi_us = *std::max_element(medians.begin(), medians.end());
    return L;
}

nlohmann::json to_json(const Latency& L) {
    return {{"median_us", L.median_us},
            {"p99_us", L.p99_us},
            {"mean_us", L.mean_us},
            {"rep_median_range_us", {L.rep_median_lo_us, L.rep_median_hi_us}}};
}

// the options of one measurement
struct ActOptions {
    std::vector<int> hidden, params;
    int obs = 0, K = 0, flows = 0, reps = 0, calls = 0, batch = 64;
    std::uint64_t seed = 0;
};

ActOptions act_options(const Args& args) {
    ActOptions o;
    o.hidden = args.int_list("hidden", "256,256");
    o.obs = static_cast<int>(args.integer("obs", 9, 1, 1 << 16));
    o.K = static_cast<int>(args.integer("discrete", 3, 0, 1 << 12));
    o.params = args.int_list("params", "1,1,1");
    o.flows = static_cast<int>(args.integer("flows", 0, 0, 16));
    o.reps = static_cast<int>(args.integer("reps", 7, 5, 1000));
    o.calls = static_cast<int>(args.integer("calls", 20000, 100, 10000000));
    o.seed = static_cast<std::uint64_t>(args.integer("seed", 1, 0, 1LL << 62));
    o.batch = static_cast<int>(args.integer("batch", 64, 1, 1024));
    if (o.K > 0 && o.params.size() != std::size_t(o.K))
        throw UsageError("bench act: --params needs one entry per discrete action (" + std::to_string(o.K) +
                         "), got " + std::to_string(o.params.size()));
    return o;
}

nn::PolicySpec act_policy_spec(const ActOptions& o) {
    nn::PolicySpec spec;
    spec.obs = o.obs;
    spec.hidden = o.hidden;
    if (o.K > 0) {
        spec.space = nn::action_space_parameterised(o.params, -1.0f, 1.0f, o.flows);
    } else {
        for (int m : o.params) {
            nn::ContinuousComponent c;
            c.dims = m;
            c.flows = o.flows;
            spec.space.continuous.push_back(c);
        }
    }
    return spec;
}

// flows away from the identity, so their arithmetic is what gets timed
void flows_perturb(float* params, const nn::Policy& pol) {
    for (std::size_t h = 0; h < pol.lay.heads.size(); h++) {
        const auto& hd = pol.lay.heads[h];
        for (int t = 0; t < hd.flows; t++) {
            float* p = params + pol.flow_off[h] + std::size_t(t) * (hd.dims + 2);
            p[hd.dims + 1] = 0.3f;
        }
    }
}

// a pool of states and noise drawn ahead of time (acting gets its noise from the caller)
constexpr int kPool = 1024;

struct ActInputs {
    std::vector<float> states, eps, uni;
};

ActInputs act_inputs(std::uint64_t seed, int obs, int C, int D) {
    std::mt19937_64 rng(seed + 17);
    std::normal_distribution<float> n01(0.0f, 1.0f);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    ActInputs in;
    in.states.resize(std::size_t(kPool) * obs);
    in.eps.resize(std::size_t(kPool) * std::max(C, 1));
    in.uni.resize(std::size_t(kPool) * std::max(D, 1));
    for (auto& x : in.states) x = n01(rng);
    for (auto& x : in.eps) x = n01(rng);
    for (auto& x : in.uni) x = u01(rng);
    return in;
}

// validate before timing: the C API's deterministic action against the policy in double, and
// valid stochastic actions
bool act_validate(const hsac_policy* cp, hsac_workspace* ws, const nn::PolicyFile& f, const nn::Policy& pol,
                  const ActInputs& in) {
    const int C = pol.lay.C, D = pol.lay.D, obs = f.spec.obs;
    std::vector<double> pd(f.params.begin(), f.params.end()), sd(in.states.begin(), in.states.begin() + obs);
    auto cd = nn::policy_cache_create<double>(pol, 1);
    nn::policy_forward(cd, sd.data(), static_cast<const double*>(nullptr), pd.data(), pol, 1);
    std::vector<std::int32_t> ad(std::size_t(std::max(D, 1)));
    std::vector<float> ac(std::size_t(std::max(C, 1))), b(ac.size());
    const hsac_action out{ad.data(), ac.data(), b.data()};
    if (hsac_policy_act(cp, ws, in.states.data(), HSAC_DETERMINISTIC, 0, &out) != HSAC_OK) return false;
    double worst = 0;
    for (int k = 0; k < C; k++) worst = std::max(worst, std::fabs(double(b[std::size_t(k)]) - cd.b[k]));
    if (!(worst < 1e-3)) {
        std::fprintf(stderr, "bench act: the C API's action disagrees with the double reference (%g)\n",
                     worst);
        return false;
    }
    if (hsac_policy_act(cp, ws, in.states.data(), HSAC_STOCHASTIC, 1, &out) != HSAC_OK) return false;
    for (int i = 0; i < D; i++)
        if (ad[std::size_t(i)] < 0 || ad[std::size_t(i)] >= pol.lay.K[std::size_t(i)]) return false;
    for (int k = 0; k < C; k++)
        if (!(ac[std::size_t(k)] >= pol.lay.lo[std::size_t(k)] &&
              ac[std::size_t(k)] <= pol.lay.hi[std::size_t(k)]))
            return false;
    return true;
}

void act_report(const ActOptions& o, const nn::PolicyFile& f, const std::string& source, const Latency& det,
                const Latency& sto, const Latency& batch, const Latency& raw, bool json) {
    const nn::PolicySpec& spec = f.spec;
    std::string hs;
    for (std::size_t i = 0; i < spec.hidden.size(); i++)
        hs.append(i ? "," : "").append(std::to_string(spec.hidden[i]));
    std::printf(
        "bench act: %s through the C API (libhsac_policy): obs %d, hidden %s, %s, %zu parameters, SIMD %s\n",
        source.c_str(), spec.obs, hs.c_str(), nn::action_space_describe(spec.space).c_str(), f.params.size(),
#if defined(__AVX512F__)
        "avx512"
#elif defined(__AVX2__)
        "avx2"
#else
        "generic"
#endif
    );
    std::printf("%d repetitions x %d calls (us per call; batch: %d agents per call)\n", o.reps, o.calls,
                o.batch);
    std::printf("%-14s %9s %9s %9s   %s\n", "mode", "median", "p99", "mean", "rep medians");
    // nn unpacked: nn::policy_act without the C API on unpacked weights (the trainer's acting path)
    auto row = [](const char* name, const Latency& L) {
        std::printf("%-14s %9.3f %9.3f %9.3f   [%.3f, %.3f]\n", name, L.median_us, L.p99_us, L.mean_us,
                    L.rep_median_lo_us, L.rep_median_hi_us);
    };
    row("deterministic", det);
    row("stochastic", sto);
    row(("batch " + std::to_string(o.batch) + " det").c_str(), batch);
    row("nn unpacked", raw);
    std::printf("batch: %.3f us per agent\n", batch.median_us / o.batch);
    if (!json) return;
    nlohmann::json out = {{"source", source},
                          {"obs", spec.obs},
                          {"hidden", spec.hidden},
                          {"discrete", o.K},
                          {"params", o.params},
                          {"flows", o.flows},
                          {"reps", o.reps},
                          {"calls", o.calls},
                          {"batch", o.batch},
                          {"param_count", f.params.size()},
                          {"median_us", sto.median_us},
                          {"p99_us", sto.p99_us},
                          {"deterministic", to_json(det)},
                          {"stochastic", to_json(sto)},
                          {"batch_deterministic", to_json(batch)},
                          {"batch_us_per_agent", batch.median_us / o.batch},
                          {"nn_unpacked_deterministic", to_json(raw)}};
    std::printf("%s\n", out.dump().c_str());
}

// the policy timed: a file, or a synthetic one of the options' shape (as a policy file in memory)
nn::PolicyFile act_policy(const ActOptions& o, const Args& args, std::string& bytes, std::string& source) {
    if (args.has("policy")) {
        source = args.str("policy", "");
        bytes = run::read_file(source, nn::kPolicyMaxBytes);
        try {
            return nn::policy_file_decode(bytes, "policy file '" + source + "'");
        } catch (const std::runtime_error& e) {
            throw UsageError(e.what());
        }
    }
    nn::PolicyFile f;
    f.env = "synthetic";
    f.spec = act_policy_spec(o);
    nn::ParamLayout layout;
    nn::Policy pol;
    try {
        pol = nn::policy_layout(layout, f.spec);
    } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("bench act: ") + e.what());
    }
    f.params.assign(layout.size, 0.0f);
    nn::policy_init(f.params.data(), pol, o.seed);
    flows_perturb(f.params.data(), pol);
    bytes = nn::policy_file_encode(f);
    source = "a synthetic policy";
    return f;
}

}  // namespace

int bench_act(int argc, char** argv, int first) {
    Args args("bench act",
              {{"policy", "FILE", "a policy file (hsac export) to time instead of a synthetic one"},
               {"hidden", "H,H", "policy torso widths", "256,256"},
               {"obs", "N", "observation size", "9"},
               {"discrete", "K", "discrete actions (one component; 0: continuous only)", "3"},
               {"params", "M,M", "parameter dims per discrete action (case 5), or continuous dims when K = 0",
                "1,1,1"},
               {"flows", "N", "radial flows per continuous head", "0"},
               {"batch", "N", "agents per hsac_policy_act_batch call", "64"},
               {"reps", "N", "timed repetitions (medians and ranges reported)", "7"},
               {"calls", "N", "calls per repetition", "20000"},
               {"seed", "S", "initialisation and noise seed", "1"},
               {"json", "", "print one JSON object as the last line"}},
              argc, argv, first);
    if (args.help()) {
        std::printf(
            "%s",
            args.usage("Times the C API (include/hsac/policy.h) on a loaded policy: hsac_policy_act on\n"
                       "one state, deterministic (argmax, mean action) and stochastic (seeded\n"
                       "noise), and hsac_policy_act_batch on --batch agents. Latency per call in\n"
                       "microseconds; median and p99 over all calls, and the range of the\n"
                       "repetitions' medians.")
                .c_str());
        return 0;
    }
    ActOptions o = act_options(args);
    std::string bytes, source;
    const nn::PolicyFile f = act_policy(o, args, bytes, source);
    nn::ParamLayout layout;
    const nn::Policy pol = nn::policy_layout(layout, f.spec);  // valid: act_policy decoded or built it
    hsac_error err{};
    hsac_policy* cp = hsac_policy_load_memory(bytes.data(), bytes.size(), &err);
    if (!cp) throw UsageError(std::string("bench act: ") + err.message);
    hsac_workspace* ws = hsac_workspace_new(cp, std::max(o.batch, 1), &err);
    hsac_policy_info info{};
    hsac_policy_info_get(cp, &info);
    const int C = info.num_columns, D = info.num_discrete, obs = info.obs_size;
    const ActInputs in = act_inputs(o.seed, obs, C, D);
    std::vector<std::int32_t> ad(std::size_t(std::max(D, 1)) * o.batch, 0);
    std::vector<float> ac(std::size_t(std::max(C, 1)) * o.batch, 0.0f);
    const hsac_action out{ad.data(), ac.data(), nullptr};
    int rc = 0;
    if (!ws || !act_validate(cp, ws, f, pol, in)) {
        rc = 1;
    } else {
        const Latency det = time_each(
            [&](int k) {
                hsac_policy_act(cp, ws, in.states.data() + std::size_t(k % kPool) * obs, HSAC_DETERMINISTIC,
                                0, &out);
            },
            o.reps, o.calls);
        const Latency sto = time_each(
            [&](int k) {
                hsac_policy_act(cp, ws, in.states.data() + std::size_t(k % kPool) * obs, HSAC_STOCHASTIC,
                                std::uint64_t(k), &out);
            },
            o.reps, o.calls);
        // beside it, nn::policy_act on the unpacked weights (the trainer's acting path: the dot kernel)
        auto cache = nn::policy_cache_create<float>(pol, 1);
        const Latency raw = time_each(
            [&](int k) {
                nn::policy_act(ad.data(), ac.data(), cache, in.states.data() + std::size_t(k % kPool) * obs,
                               nullptr, nullptr, f.params.data(), pol, 1);
            },
            o.reps, o.calls);
        const int bcalls = std::max(100, o.calls / o.batch);
        const Latency bat = time_each(
            [&](int k) {
                hsac_policy_act_batch(
                    cp, ws, o.batch,
                    in.states.data() + std::size_t((k * o.batch) % (kPool - o.batch + 1)) * obs,
                    HSAC_DETERMINISTIC, 0, &out);
            },
            o.reps, bcalls);
        act_report(o, f, source, det, sto, bat, raw, args.flag("json"));
    }
    hsac_workspace_free(ws);
    hsac_policy_free(cp);
    return rc;
}

}  // namespace hsac::apps
