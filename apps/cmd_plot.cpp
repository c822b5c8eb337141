// `hsac plot RUN_DIR [--out FILE]` (DESIGN.md §4): a run's panels as one SVG, from RUN_DIR/metrics.csv
// (the panels of apps/plot.h) and RUN_DIR/config.json (the title: env, preset, seed). Writes
// RUN_DIR/plot.svg unless --out names another file, and prints the path. `hsac plot TRACE.json`
// draws a suite trace instead (hsac eval --paths ... --trace; apps/plot_trace.h), to TRACE.svg.
#include <cstdio>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/plot.h"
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

}  // namespace

int cmd_plot(int argc, char** argv, int first) {
    // the run directory comes first: `hsac plot RUN_DIR [--out FILE]`
    std::string dir;
    if (first < argc && argv[first][0] != '-') dir = argv[first++];
    Args args("plot", {{"out", "FILE", "where to write the SVG", "RUN_DIR/plot.svg"}}, argc, argv, first);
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
                    "hand-brake steps marked; written to TRACE.svg unless --out names another file.")
                .c_str());
        return 0;
    }
    if (dir.empty()) throw UsageError("plot: RUN_DIR is required (hsac plot RUN_DIR [--out FILE])");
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
