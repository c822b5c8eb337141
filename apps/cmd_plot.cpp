// `hsac plot RUN_DIR [--out FILE]` (DESIGN.md §4): a run's panels as one SVG, from RUN_DIR/metrics.csv
// (the panels of apps/plot.h) and RUN_DIR/config.json (the title: env, preset, seed). Writes
// RUN_DIR/plot.svg unless --out names another file, and prints the path. `hsac plot TRACE.json`
// draws a suite trace instead (hsac eval --paths ... --trace; apps/plot_trace.h), to TRACE.svg, and
// `hsac plot SWEEP_DIR [SWEEP_DIR ...]` sweeps of one env side by side (apps/plot_compare.h).
#include <cstdio>
#include <filesystem>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/plot.h"
#include "apps/plot_compare.h"
#include "apps/plot_trace.h"
#include "run/csv.h"
#include "run/files.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

// "platform, preset default, seed 0: runs/platform-s0" (what config.json has of it)
std::string plot_title(const std::string& dir) {
    std::string title;
    const std::string path = dir + "/config.json";
    if (run::path_exists(path)) {
        nlohmann::json j;
        try {
            j = nlohmann::json::parse(run::read_file(path));
        } catch (const std::exception& e) {
            throw UsageError("plot: " + path + ": " + e.what());
        }
        if (j.contains("env") && j["env"].is_string()) title = j["env"].get<std::string>();
        if (j.contains("preset") && j["preset"].is_string())
            title += ", preset " + j["preset"].get<std::string>();
        if (j.contains("seed") && j["seed"].is_number_integer())
            title += ", seed " + std::to_string(j["seed"].get<long long>());
    }
    return title.empty() ? dir : title + ": " + dir;
}

// writes the picture (atomically) and prints where
int write_svg(const std::string& out, const std::string& svg) {
    try {
        run::atomic_write(out, svg);
    } catch (const std::exception& e) {
        throw UsageError(std::string("plot: ") + e.what());
    }
    std::printf("%s\n", out.c_str());
    return 0;
}

// `hsac plot TRACE.json`: the suite trace's panels
int plot_trace_file(const std::string& path, const Args& args) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(run::read_file(path));
    } catch (const std::exception& e) {
        throw UsageError("plot: '" + path + "' is not JSON: " + e.what());
    }
    std::string def = path;
    if (def.size() > 5 && def.compare(def.size() - 5, 5, ".json") == 0) def.resize(def.size() - 5);
    const std::string out = args.str("out", def + ".svg");
    return write_svg(out, plot_trace_svg(j, path));
}

// `hsac plot SWEEP_DIR [SWEEP_DIR ...]`: the comparison panel and table
int plot_sweeps(const std::vector<std::string>& dirs, const Args& args) {
    std::vector<std::string> labels;
    if (args.has("labels")) {
        const std::string all = args.str("labels", "");
        labels = split_commas(all);
        for (const std::string& l : labels)
            if (l.empty()) throw UsageError("plot --labels: an empty label in '" + clip(all) + "'");
        if (labels.size() != dirs.size())
            throw UsageError("plot --labels: " + std::to_string(labels.size()) + " labels for " +
                             std::to_string(dirs.size()) + " sweep directories");
    }
    CompareOptions opt;
    const std::string y = args.str("y", "return");
    if (y == "return") {
        opt.column = "eval_return_mean";
        opt.ylabel = "evaluation return";
    } else if (y == "success") {
        opt.column = "eval_goal_rate";
        opt.ylabel = "evaluation success rate";
    } else {
        throw UsageError("plot --y: '" + clip(y) + "' is not one of: return, success");
    }
    opt.window = static_cast<int>(args.integer("smooth", 7, 1, 1001));
    if (opt.window % 2 == 0)
        throw UsageError("plot --smooth: the window must be odd, not " + std::to_string(opt.window));
    opt.order = static_cast<int>(args.integer("order", 3, 0, 10));
    if (opt.window > 1 && opt.order >= opt.window)
        throw UsageError("plot --order: " + std::to_string(opt.order) + " must be less than the window (" +
                         std::to_string(opt.window) + ")");
    opt.title = args.str("title", "");
    std::vector<CompareSweep> sweeps;
    for (std::size_t k = 0; k < dirs.size(); k++) {
        sweeps.push_back(compare_sweep_read(dirs[k], labels.empty() ? "" : labels[k], opt.column));
        if (sweeps.back().env != sweeps.front().env)
            throw UsageError("plot: " + dirs[k] + " is a sweep of " + sweeps.back().env + ", " +
                             dirs.front() + " of " + sweeps.front().env + "; compare sweeps of one env");
        if (sweeps.back().seeds.empty()) throw UsageError("plot: " + dirs[k] + " has no finished seed yet");
    }
    if (labels.empty()) compare_distinct_labels(sweeps);
    const std::string table = compare_table_md(sweeps);
    const std::string svg = compare_svg(sweeps, opt);
    const std::string out = args.str("out", dirs.front() + "/compare.svg");
    // both destinations checked before either is written: a refusal writes nothing
    const std::string table_out = args.str("table", "");
    for (const std::string& f : {out, table_out}) {
        if (f.empty()) continue;
        const std::string parent = std::filesystem::path(f).parent_path().string();
        if (!parent.empty() && !run::is_directory(parent))
            throw UsageError("plot: no directory '" + parent + "' for " + f);
        if (run::is_directory(f)) throw UsageError("plot: '" + f + "' is a directory");
    }
    try {
        if (!table_out.empty()) run::atomic_write(table_out, table);
        run::atomic_write(out, svg);
    } catch (const std::exception& e) {
        throw UsageError(std::string("plot: ") + e.what());
    }
    std::printf("%s\n%s", out.c_str(), table.c_str());
    if (args.flag("json")) std::printf("%s\n", compare_json(sweeps).dump().c_str());
    return 0;
}

}  // namespace

int cmd_plot(int argc, char** argv, int first) {
    // the directories come first: `hsac plot RUN_DIR [--out FILE]`, `hsac plot SWEEP_DIR ...`
    std::vector<std::string> dirs;
    while (first < argc && argv[first][0] != '-') dirs.push_back(argv[first++]);
    Args args("plot",
              {{"out", "FILE", "where to write the SVG", "RUN_DIR/plot.svg, SWEEP_DIR/compare.svg"},
               {"labels", "A,B,...", "sweeps: a legend and table name per directory", "each sweep's preset"},
               {"y", "WHAT", "sweeps: the curves' column, return or success", "return"},
               {"smooth", "W", "sweeps: Savitzky-Golay window (odd; 1: none)", "7"},
               {"order", "P", "sweeps: Savitzky-Golay polynomial order", "3"},
               {"title", "TEXT", "sweeps: the panel's title", "ENV: ..."},
               {"table", "FILE", "sweeps: also write the Markdown table to FILE", ""},
               {"json", "", "sweeps: print the table as one JSON object on the last line", ""}},
              argc, argv, first);
    if (args.help()) {
        std::printf(
            "%s",
            args.usage(
                    "hsac plot RUN_DIR [--out FILE]: the panels of a training run as one SVG, from\n"
                    "RUN_DIR/metrics.csv and RUN_DIR/config.json (hsac train writes both): evaluation\n"
                    "return (mean ± std) and training return, the success rate where the env has one,\n"
                    "discrete and continuous entropy against their targets (dashed), the temperatures\n"
                    "alpha_d and alpha_c (log scale), critic loss (log scale) and actor loss, the\n"
                    "training choice frequency of each discrete action, and the mean log-std of each\n"
                    "continuous head, all against env steps. Panels without data are left out.\n"
                    "Prints the path written. Bad input (no such directory, no or a malformed\n"
                    "metrics.csv) is exit code 2.\n"
                    "hsac plot TRACE.json [--out FILE]: a suite trace (hsac eval --paths WHICH --trace\n"
                    "TRACE.json), one panel per path: the road, the driven line coloured by speed and the\n"
                    "hand-brake steps marked; written to TRACE.svg unless --out names another file.\n"
                    "hsac plot SWEEP_DIR [SWEEP_DIR ...]: finished sweeps of one env side by side (hsac\n"
                    "sweep writes them): each sweep's mean evaluation curve over its finished seeds with\n"
                    "its 95% band, smoothed with Savitzky-Golay (--smooth, --order), in one panel\n"
                    "(SWEEP_DIR/compare.svg of the first unless --out); prints the path and a Markdown\n"
                    "table of the final returns (mean ± 95% CI, min, per seed), the success rate and\n"
                    "each curve's average over the run.")
                .c_str());
        return 0;
    }
    if (dirs.empty()) throw UsageError("plot: RUN_DIR is required (hsac plot RUN_DIR [--out FILE])");
    const bool sweeps = dirs.size() > 1 || run::path_exists(dirs.front() + "/sweep_config.json");
    if (sweeps) return plot_sweeps(dirs, args);
    for (const char* k : {"labels", "y", "smooth", "order", "title", "table", "json"})
        if (args.has(k)) throw UsageError(std::string("plot --") + k + ": only for sweep directories");
    const std::string dir = dirs.front();
    if (run::path_exists(dir) && !run::is_directory(dir)) return plot_trace_file(dir, args);
    if (!run::path_exists(dir)) throw UsageError("plot: no run directory '" + dir + "'");
    const std::string metrics = dir + "/metrics.csv";
    if (!run::path_exists(metrics))
        throw UsageError("plot: no " + metrics + " (is '" + dir + "' a run directory?)");
    const std::string out = args.str("out", dir + "/plot.svg");
    std::string svg;
    try {
        svg = plot_run_svg(run::csv_read(metrics), plot_title(dir));
    } catch (const UsageError&) {
        throw;
    } catch (const std::exception& e) {
        throw UsageError(std::string("plot: ") + e.what());
    }
    return write_svg(out, svg);
}

}  // namespace hsac::apps
