// Seeded mutation fuzz of the two text inputs a user hands hsac besides checkpoints and policy
// files: --config JSON files (through the whole resolution: parse, preset, keys, finalise) and
// metrics.csv tables (through the one CSV reader and hsac plot's panels). Every mutation is
// refused with UsageError / std::runtime_error or accepted as a valid input; never a crash, a hang
// or another exception. A short slice runs in ctest (and under ASan/UBSan in CI); the long run:
// HSAC_FUZZ_CASES=100000 build-dev/bin/test_apps "[.fuzz]"
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <stdexcept>
#include <string>

#include "apps/cli.h"
#include "apps/plot.h"
#include "apps/train_config.h"
#include "envs/registry.h"
#include "run/csv.h"
#include "tests/support/catch.h"

namespace ha = hsac::apps;

namespace {

struct Counts {
    long refused = 0, accepted = 0;
    double max_s = 0;
};

// a byte-level and token-level mutation of text
std::string mutate_text(std::mt19937_64& g, std::string t) {
    static const char* const tokens[] = {"1e308",
                                         "-1",
                                         "0",
                                         "null",
                                         "true",
                                         "\"x\"",
                                         "[]",
                                         "{}",
                                         "[1,2,3]",
                                         "9999999999999999999999",
                                         "NaN",
                                         "-0",
                                         "1.5",
                                         ",",
                                         ":",
                                         "\"",
                                         "{",
                                         "}",
                                         "\"seed\": 7",
                                         "\"env\": \"goal\"",
                                         "\"preset\": \"paper\"",
                                         "\n"};
    const int edits = 1 + int(g() % 4);
    for (int e = 0; e < edits && !t.empty(); e++) {
        const std::size_t at = g() % t.size();
        switch (g() % 4) {
            case 0:
                t[at] = char(g() % 128);
                break;
            case 1:
                t.erase(at, 1 + g() % 6);
                break;
            case 2:
                t.insert(at, tokens[g() % std::size(tokens)]);
                break;
            default: {  // replace a number or string-ish run with a token
                std::size_t end = at;
                while (end < t.size() && t[end] != ',' && t[end] != '\n' && t[end] != '}') end++;
                t.replace(at, end - at, tokens[g() % std::size(tokens)]);
            }
        }
    }
    return t;
}

Counts fuzz_configs(long n, std::uint64_t seed) {
    std::mt19937_64 g(seed);
    std::vector<std::string> good;
    for (const hsac::envs::EnvInfo* e : hsac::envs::env_registry())
        for (const hsac::envs::EnvPreset& p : e->presets) {
            ha::RunConfig c = ha::preset_config(e->name, p.name);
            ha::config_finalise(c);
            good.push_back(ha::config_to_json(c).dump(2));
        }
    Counts k;
    for (long i = 0; i < n; i++) {
        const std::string text = mutate_text(g, good[g() % good.size()]);
        const auto t0 = std::chrono::steady_clock::now();
        try {
            nlohmann::json j;
            try {  // as hsac train reads a --config file: any parse failure is the file's
                j = ha::config_parse_text(text);
            } catch (const nlohmann::json::exception& e) {
                throw ha::UsageError(e.what());
            }
            // as hsac train resolves it: env and preset strings, the preset under the file
            if (!j.is_object() || !j.contains("env") || !j["env"].is_string() ||
                (j.contains("preset") && !j["preset"].is_string()))
                throw ha::UsageError("not a run configuration");
            ha::RunConfig c =
                ha::preset_config(j["env"].get<std::string>(),
                                  j.contains("preset") ? j["preset"].get<std::string>() : "default");
            ha::config_apply_json(c, j, "fuzz.json");
            ha::config_finalise(c);
            k.accepted++;
        } catch (const ha::UsageError&) {
            k.refused++;
        } catch (
            const std::runtime_error&) {  // nlohmann's type errors are caught by the caller as input errors
            k.refused++;
        } catch (const std::invalid_argument&) {
            k.refused++;
        }
        k.max_s =
            std::max(k.max_s, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    return k;
}

Counts fuzz_metrics(long n, std::uint64_t seed) {
    std::mt19937_64 g(seed);
    const std::string good =
        "env_steps,updates,eval_return_mean,eval_return_std,eval_goal_rate,train_return_mean,alpha_d,alpha_c,"
        "entropy_d,entropy_c,target_entropy_d,target_entropy_c,critic_loss,actor_loss,freq_0,freq_1,log_std_"
        "0\n"
        "1000,992,0.5,0.1,0.3,0.4,0.2,0.2,0.6,-1,0.5,-1,0.01,-0.3,0.5,0.5,-1\n"
        "2000,1992,0.7,0.1,0.5,0.6,0.1,0.05,0.4,-1.2,0.5,-1,0.005,-0.4,0.6,0.4,-1.3\n"
        "3000,2992,0.9,0.05,,0.8,0.08,0.01,0.3,-1.1,0.5,-1,0.002,-0.5,0.7,0.3,-1.5\n";
    Counts k;
    for (long i = 0; i < n; i++) {
        const std::string text = mutate_text(g, good);
        const auto t0 = std::chrono::steady_clock::now();
        try {
            const hsac::run::CsvTable t = hsac::run::csv_parse(text, "metrics.csv");
            const std::string svg = ha::plot_run_svg(t, "fuzz");
            REQUIRE(svg.find("</svg>") != std::string::npos);
            k.accepted++;
        } catch (const std::runtime_error&) {
            k.refused++;
        }
        k.max_s =
            std::max(k.max_s, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    return k;
}

long fuzz_cases() {
    const char* env = std::getenv("HSAC_FUZZ_CASES");
    return env ? std::atol(env) : 100000;
}

}  // namespace

TEST_CASE("mutated config files are refused by name or resolve, never crash", "[apps]") {
    const Counts c = fuzz_configs(400, 7);
    CHECK(c.refused + c.accepted == 400);
    CHECK(c.refused > 100);
    CHECK(c.max_s < 10);
}

TEST_CASE("mutated metrics tables are refused by name or plot, never crash", "[apps]") {
    const Counts c = fuzz_metrics(400, 8);
    CHECK(c.refused + c.accepted == 400);
    CHECK(c.accepted > 50);
    CHECK(c.max_s < 10);
}

TEST_CASE("config and metrics fuzz, long: HSAC_FUZZ_CASES mutations each (default 1e5)", "[.fuzz]") {
    const long n = fuzz_cases();
    const Counts c = fuzz_configs(n, 20261216), m = fuzz_metrics(n, 20261217);
    std::printf("config fuzz: %ld mutations, %ld refused, %ld accepted, 0 crashes, max %.3f s per case\n", n,
                c.refused, c.accepted, c.max_s);
    std::printf(
        "metrics csv fuzz: %ld mutations, %ld refused, %ld accepted, 0 crashes, max %.3f s per case\n", n,
        m.refused, m.accepted, m.max_s);
    CHECK(c.refused + c.accepted == n);
    CHECK(m.refused + m.accepted == n);
}
