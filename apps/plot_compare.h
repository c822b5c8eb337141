// `hsac plot SWEEP_DIR SWEEP_DIR ...`: finished sweeps of one env side by side (issue 17's figure of
// the paper's flow study): each sweep's mean evaluation curve over its finished seeds with the 95%
// band, smoothed with Savitzky-Golay as the paper's caption says, in one panel; and the table of
// their final returns with 95% confidence intervals.
//
// What is read: DIR/sweep.json (the finished seeds and their final numbers, which is what the table
// is of), DIR/sweep_config.json (env, preset) and each finished seed's DIR/seed-S/metrics.csv (the
// curve). Seeds still training are left out, so a figure of a sweep in progress shows exactly the
// seeds its sweep.json reports. Bad input (not a sweep directory, malformed JSON, sweeps of
// different envs) is a UsageError naming the directory.
#pragma once

#include <string>
#include <vector>

#include "run/sweep_stats.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

// one sweep as the comparison uses it
struct CompareSweep {
    std::string dir, label, env;
    std::string column;                // the metrics.csv column of the curves
    std::string metric_label;          // the env's success rate name, e.g. "P(landed)"; empty: none
    std::vector<long long> seeds;      // finished seeds, in sweep.json's order
    std::vector<double> final_return;  // their final evaluation return (eval_return_mean)
    std::vector<double> final_metric;  // and success rate (eval_goal_rate; NaN where none)
    std::vector<run::SeedCurve> curves;
};

// what is drawn and tabled
struct CompareOptions {
    std::string column = "eval_return_mean";  // the metrics.csv column of the curves
    std::string ylabel = "evaluation return";
    int window = 7;  // Savitzky-Golay window (odd; 1: no smoothing) and polynomial order
    int order = 3;
    std::string title;  // default: "ENV: ..."
};

// reads one sweep directory (label: the preset unless given); column is eval_return_mean or
// eval_goal_rate (the latter only for envs with a success rate). A finished seed whose metrics.csv
// has no value of the column is refused, naming the file: a curve is never left out silently.
CompareSweep compare_sweep_read(const std::string& dir, const std::string& label, const std::string& column);

// the sweeps' labels made distinct: where two share one, each of those takes its directory instead
void compare_distinct_labels(std::vector<CompareSweep>& sweeps);

// the panel: per sweep its smoothed mean over seeds and smoothed 95% band (a curve of fewer points
// than the window is smoothed with the largest odd window it holds, and its legend entry says so)
std::string compare_svg(const std::vector<CompareSweep>& sweeps, const CompareOptions& opt);

// per sweep: the unsmoothed mean curve's average over its evaluation points (how well it did along
// the whole run, not only at the end), of the sweep's column
double compare_curve_mean(const CompareSweep& s);

// the Markdown table: per sweep the seeds, the final return's mean ± 95% CI, interval, min and
// per-seed values, the success rate, and the curve's average
std::string compare_table_md(const std::vector<CompareSweep>& sweeps);

// the same as one JSON object: {"env", "sweeps": [{"dir", "label", "n", "seeds", "final_return":
// stats, "final_metric": stats, "curve_mean", "curve_column"}]}
nlohmann::json compare_json(const std::vector<CompareSweep>& sweeps);

}  // namespace hsac::apps
