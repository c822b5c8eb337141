// `hsac bench act`: single-state action selection (the in-game use), deterministic and stochastic.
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
    int obs = 0, K = 0, flows = 0, reps = 0, calls = 0;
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

// validate before timing: the float policy against the same policy in double, and valid actions
bool act_validate(std::int32_t* ad, float* ac, nn::PolicyCache<float>& cache, const ActInputs& in,
                  const nn::ParamArena& arena, const nn::Policy& pol, int obs) {
    const int C = pol.lay.C, D = pol.lay.D;
    std::vector<double> pd(arena.params, arena.params + arena.n),
        sd(in.states.begin(), in.states.begin() + obs), ed(in.eps.begin(), in.eps.begin() + C);
    auto cd = nn::policy_cache_create<double>(pol, 1);
    nn::policy_forward(cd, sd.data(), ed.data(), pd.data(), pol, 1);
    nn::policy_act(ad, ac, cache, in.states.data(), in.eps.data(), in.uni.data(), arena.params, pol, 1);
    double worst = 0;
    for (int k = 0; k < C; k++) worst = std::max(worst, std::fabs(double(cache.b[k]) - cd.b[k]));
    for (int k = 0; k < pol.lay.Kc; k++)
        worst = std::max(worst, std::fabs(double(cache.ellk[k]) - cd.ellk[k]) / (1 + std::fabs(cd.ellk[k])));
    for (int k = 0; k < pol.lay.n_logits; k++)
        worst = std::max(worst, std::fabs(double(cache.p[k]) - cd.p[k]));
    if (!(worst < 1e-3)) {
        std::fprintf(stderr, "bench act: float policy disagrees with the double reference (%g)\n", worst);
        return false;
    }
    for (int i = 0; i < D; i++)
        if (ad[i] < 0 || ad[i] >= pol.lay.K[std::size_t(i)]) return false;
    for (int k = 0; k < C; k++)
        if (!(ac[k] >= pol.lay.lo[std::size_t(k)] && ac[k] <= pol.lay.hi[std::size_t(k)])) return false;
    return true;
}

void act_report(const ActOptions& o, const nn::PolicySpec& spec, const nn::Policy& pol, const Latency& det,
                const Latency& sto, bool json) {
    std::string hs;
    for (std::size_t i = 0; i < o.hidden.size(); i++)
        hs.append(i ? "," : "").append(std::to_string(o.hidden[i]));
    std::printf("bench act: obs %d, hidden %s, %s, %zu parameters, SIMD %s\n", o.obs, hs.c_str(),
                nn::action_space_describe(spec.space).c_str(), pol.end - pol.begin,
#if defined(__AVX512F__)
                "avx512"
#elif defined(__AVX2__)
                "avx2"
#else
                "generic"
#endif
    );
    std::printf("%d repetitions x %d calls, one state per call (us per call)\n", o.reps, o.calls);
    std::printf("%-14s %9s %9s %9s   %s\n", "mode", "median", "p99", "mean", "rep medians");
    auto row = [](const char* name, const Latency& L) {
        std::printf("%-14s %9.3f %9.3f %9.3f   [%.3f, %.3f]\n", name, L.median_us, L.p99_us, L.mean_us,
                    L.rep_median_lo_us, L.rep_median_hi_us);
    };
    row("deterministic", det);
    row("stochastic", sto);
    if (!json) return;
    nlohmann::json out = {{"obs", o.obs},
                          {"hidden", o.hidden},
                          {"discrete", o.K},
                          {"params", o.params},
                          {"flows", o.flows},
                          {"reps", o.reps},
                          {"calls", o.calls},
                          {"param_count", pol.end - pol.begin},
                          {"median_us", sto.median_us},
                          {"p99_us", sto.p99_us},
                          {"deterministic", to_json(det)},
                          {"stochastic", to_json(sto)}};
    std::printf("%s\n", out.dump().c_str());
}

}  // namespace

int bench_act(int argc, char** argv, int first) {
    Args args("bench act",
              {{"hidden", "H,H", "policy torso widths", "256,256"},
               {"obs", "N", "observation size", "9"},
               {"discrete", "K", "discrete actions (one component; 0: continuous only)", "3"},
               {"params", "M,M", "parameter dims per discrete action (case 5), or continuous dims when K = 0",
                "1,1,1"},
               {"flows", "N", "radial flows per continuous head", "0"},
               {"reps", "N", "timed repetitions (medians and ranges reported)", "7"},
               {"calls", "N", "single-state calls per repetition", "20000"},
               {"seed", "S", "initialisation and noise seed", "1"},
               {"json", "", "print one JSON object as the last line"}},
              argc, argv, first);
    if (args.help()) {
        std::printf("%s",
                    args.usage("Times one policy call on one state: MLP forward, softmax, Gaussian heads\n"
                               "(and flows), then argmax + tanh(mean) (deterministic) or CDF sampling +\n"
                               "the reparameterised sample (stochastic, noise drawn ahead of time).\n"
                               "Latency per call, in microseconds; median and p99 over all calls.")
                        .c_str());
        return 0;
    }
    const ActOptions o = act_options(args);
    const nn::PolicySpec spec = act_policy_spec(o);
    nn::ParamLayout layout;
    nn::Policy pol;
    try {
        pol = nn::policy_layout(layout, spec);
    } catch (const std::invalid_argument& e) {
        throw UsageError(std::string("bench act: ") + e.what());
    }
    nn::ParamArena arena = nn::arena_create(layout);
    nn::policy_init(arena.params, pol, o.seed);
    flows_perturb(arena.params, pol);
    auto cache = nn::policy_cache_create<float>(pol, 1);
    const int C = pol.lay.C, D = pol.lay.D, obs = o.obs;
    const ActInputs in = act_inputs(o.seed, obs, C, D);
    std::vector<std::int32_t> ad(std::size_t(std::max(D, 1)), 0);
    std::vector<float> ac(std::size_t(std::max(C, 1)), 0.0f);
    if (!act_validate(ad.data(), ac.data(), cache, in, arena, pol, obs)) return 1;

    const float* params_ptr = arena.params;
    const Latency det = time_each(
        [&](int k) {
            const int s = k % kPool;
            nn::policy_act(ad.data(), ac.data(), cache, in.states.data() + std::size_t(s) * obs, nullptr,
                           nullptr, params_ptr, pol, 1);
        },
        o.reps, o.calls);
    const Latency sto = time_each(
        [&](int k) {
            const int s = k % kPool;
            nn::policy_act(ad.data(), ac.data(), cache, in.states.data() + std::size_t(s) * obs,
                           in.eps.data() + std::size_t(s) * C, in.uni.data() + std::size_t(s) * D, params_ptr,
                           pol, 1);
        },
        o.reps, o.calls);
    act_report(o, spec, pol, det, sto, args.flag("json"));
    return 0;
}

}  // namespace hsac::apps
