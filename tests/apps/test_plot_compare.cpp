#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/curves.h"
#include "apps/plot_compare.h"
#include "run/sweep_report.h"
#include "run/sweep_stats.h"
#include "tests/support/catch.h"
#include "tests/support/temp_dir.h"

namespace ha = hsac::apps;
namespace hr = hsac::run;

namespace {

void write(const std::string& path, const std::string& text) {
    std::ofstream f(path);
    f << text;
}

// a sweep directory as hsac sweep leaves it: its config, its report with the finished seeds, and
// each seed's metrics.csv (seed 9 is still training: it has a directory but is not in sweep.json)
std::string fake_sweep(const hsac::tests::TempDir& tmp, const std::string& name, const std::string& env,
                       const std::vector<double>& finals, double slope) {
    const std::string dir = tmp / name;
    std::filesystem::create_directories(dir);
    write(dir + "/sweep_config.json", "{\"env\": \"" + env + "\", \"preset\": \"" + name + "\"}");
    std::string seeds;
    for (std::size_t s = 0; s < finals.size(); s++) {
        const std::string sd = dir + "/seed-" + std::to_string(s);
        std::filesystem::create_directories(sd);
        std::string csv = "env_steps,eval_return_mean,eval_goal_rate\n";
        for (int k = 1; k <= 10; k++)
            csv += std::to_string(k * 1000) + "," +
                   std::to_string(k < 10 ? slope * k + double(s) : finals[s]) + ",0.5\n";
        write(sd + "/metrics.csv", csv);
        seeds += std::string(s ? "," : "") + "{\"seed\": " + std::to_string(s) +
                 ", \"eval_return_mean\": " + std::to_string(finals[s]) + ", \"eval_goal_rate\": 0.5}";
    }
    std::filesystem::create_directories(dir + "/seed-9");
    write(dir + "/seed-9/metrics.csv", "env_steps,eval_return_mean\n1000,1e9\n");
    write(dir + "/sweep.json", "{\"seeds\": [" + seeds + "]}");
    return dir;
}

}  // namespace

TEST_CASE("plot compare: finished seeds only, the final returns' interval and the curve average",
          "[apps][plot]") {
    const hsac::tests::TempDir tmp;
    const std::string a = fake_sweep(tmp, "paper", "lunar", {200, 210, 220}, 10);
    const ha::CompareSweep s = ha::compare_sweep_read(a, "", "eval_return_mean");
    REQUIRE(s.env == "lunar");
    REQUIRE(s.label == "paper");
    REQUIRE(s.metric_label == "P(landed)");
    REQUIRE(s.seeds == std::vector<long long>{0, 1, 2});  // not the unfinished seed 9
    REQUIRE(s.curves.size() == 3);
    REQUIRE(s.curves[1].y.front() == Approx(11.0));
    // final returns 200, 210, 220: mean 210, std 10, half-width t(0.975, 2)·10/√3
    const hr::SampleStats r = hr::sample_stats(s.final_return);
    const std::string md = ha::compare_table_md({s});
    REQUIRE(md.find("| paper | 3 | 210.0 ± " + hr::fmt_fixed(r.ci95, 1) + " |") != std::string::npos);
    REQUIRE(md.find("0: 200.0, 1: 210.0, 2: 220.0") != std::string::npos);
    // the curve's average: mean over seeds (offsets 0, 1, 2) of 10k for k < 10, then 210
    double want = 0;
    for (int k = 1; k < 10; k++) want += 10.0 * k + 1;
    want = (want + 210) / 10;
    REQUIRE(ha::compare_curve_mean(s) == Approx(want));
    const nlohmann::json j = ha::compare_json({s});
    REQUIRE(j["env"] == "lunar");
    REQUIRE(j["sweeps"][0]["n"] == 3);
    REQUIRE(j["sweeps"][0]["final_return"]["mean"].get<double>() == Approx(210.0));
    // the figure has the legend entry with its seed count, and it is SVG
    const std::string svg = ha::compare_svg({s, ha::compare_sweep_read(a, "again", "eval_return_mean")}, {});
    REQUIRE(svg.find("<svg") != std::string::npos);
    REQUIRE(svg.find("paper (3 seeds)") != std::string::npos);
    REQUIRE(svg.find("again (3 seeds)") != std::string::npos);
    REQUIRE(svg.find("Savitzky-Golay window 7, order 3") != std::string::npos);
    // two sweeps of one preset: their directories tell them apart
    std::vector<ha::CompareSweep> two = {s, s};
    two[1].dir = "elsewhere";
    ha::compare_distinct_labels(two);
    REQUIRE(two[0].label == a);
    REQUIRE(two[1].label == "elsewhere");
    // the success-rate curves: the table's curve column says so, with rates' digits
    const ha::CompareSweep rates = ha::compare_sweep_read(a, "", "eval_goal_rate");
    REQUIRE(ha::compare_table_md({rates}).find("mean evaluation P(landed) over the run") !=
            std::string::npos);
    REQUIRE(ha::compare_table_md({rates}).find("| 0.500 |") != std::string::npos);
    // a curve shorter than the window: the legend says how it was smoothed
    ha::CompareSweep shortc = s;
    for (auto& c : shortc.curves) {
        c.x.resize(4);
        c.y.resize(4);
    }
    REQUIRE(ha::compare_svg({shortc}, {}).find("(3 seeds, window 3)") != std::string::npos);
}

TEST_CASE("plot compare: a directory that is not a sweep is refused, naming it", "[apps][plot]") {
    const hsac::tests::TempDir tmp;
    REQUIRE_THROWS_WITH(ha::compare_sweep_read(tmp / "none", "", "eval_return_mean"),
                        Catch::Contains("no sweep directory"));
    std::filesystem::create_directories(tmp / "half");
    write(tmp / "half/sweep_config.json", "{\"env\": \"lunar\"}");
    REQUIRE_THROWS_WITH(ha::compare_sweep_read(tmp / "half", "", "eval_return_mean"),
                        Catch::Contains("half/sweep.json"));
    write(tmp / "half/sweep.json", "{\"seeds\": [");
    REQUIRE_THROWS_AS(ha::compare_sweep_read(tmp / "half", "", "eval_return_mean"), ha::UsageError);
    write(tmp / "half/sweep.json", "{\"seeds\": [{\"seed\": \"x\"}]}");
    REQUIRE_THROWS_WITH(ha::compare_sweep_read(tmp / "half", "", "eval_return_mean"),
                        Catch::Contains("integer seed"));
    // a finished seed without its curve
    write(tmp / "half/sweep.json", "{\"seeds\": [{\"seed\": 3}]}");
    REQUIRE_THROWS_WITH(ha::compare_sweep_read(tmp / "half", "", "eval_return_mean"),
                        Catch::Contains("half/seed-3/metrics.csv: no eval_return_mean values"));
    // success rates of an env without one
    write(tmp / "half/sweep_config.json", "{\"env\": \"pendulum\"}");
    REQUIRE_THROWS_WITH(ha::compare_sweep_read(tmp / "half", "", "eval_goal_rate"),
                        Catch::Contains("pendulum has no success rate"));
    write(tmp / "half/sweep_config.json", "{\"env\": \"chess\"}");
    write(tmp / "half/sweep.json", "{\"seeds\": []}");
    REQUIRE_THROWS_WITH(ha::compare_sweep_read(tmp / "half", "", "eval_return_mean"),
                        Catch::Contains("unknown env"));
}

TEST_CASE("a sweep's curve names each published level by its agent", "[apps][plot]") {
    // HFO publishes three numbers; each dashed level carries its own agent (it once called the second,
    // MP-DQN without MC mixing, "HSAC")
    hr::SweepSpec spec;
    spec.env = "hfo";
    spec.metric_label = "P(goal)";
    spec.paper = {{"MP-DQN with MC mixing (Bester et al. 2019)", 0.913, 0.070},
                  {"MP-DQN without MC mixing", 0.509, 0.110},
                  {"Hybrid SAC (paper)", 0.639, 0.141}};
    const std::vector<hr::SeedCurve> curves = {{{1, 2, 3}, {0.1, 0.5, 0.9}}, {{1, 2, 3}, {0.2, 0.6, 0.8}}};
    const std::string svg = ha::sweep_curve_svg(spec, curves);
    for (const char* name :
         {"MP-DQN with MC mixing (paper)", "MP-DQN without MC mixing (paper)", "Hybrid SAC (paper)"})
        REQUIRE(svg.find(name) != std::string::npos);
    REQUIRE(svg.find("HSAC (paper)") == std::string::npos);
}
