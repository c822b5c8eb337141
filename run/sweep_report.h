// The report of `hsac sweep`, rewritten after each finished seed and at the end:
//
//   DIR/sweep.json   the configuration, every finished seed's numbers, the failed seeds with their
//                    reasons, the statistics of the metric and of wall time, the paper's rows
//   DIR/table.md     the same as a Markdown table beside the paper's numbers, and per seed
//
// and the one JSON object `hsac sweep --json` prints. The learning curves over seeds come from
// every seed's metrics.csv (seed_curve_read); drawing them (DIR/curve.svg) is apps/'s.
#pragma once

#include <string>
#include <vector>

#include "run/sweep_plan.h"
#include "run/sweep_stats.h"

#include <nlohmann/json.hpp>

namespace hsac::run {

// a number for tables and texts: fixed `digits` decimals, "–" when not finite
std::string fmt_fixed(double v, int digits = 4);

// a summary key of every Done seed, in seed order (a missing key is NaN)
std::vector<double> sweep_values(const std::vector<SweepSeed>& seeds, const std::string& key);

// n, mean, std, ci95, ci95_low, ci95_high, min, max, median (NaN: null)
nlohmann::json stats_json(const SampleStats& s);

// the result `--json` prints: env, preset, protocol, metric, the stats of the metric, seeds (the
// count), failed (their seeds), wall_s (of this invocation) and dir
nlohmann::json sweep_result_json(const SweepSpec& spec, const std::vector<SweepSeed>& seeds, double wall_s);

// DIR/sweep.json's object; wall_s is this invocation's so far
nlohmann::json sweep_json(const SweepSpec& spec, const std::vector<SweepSeed>& seeds, double wall_s);

// "20000 training episodes or ... env steps, whichever comes first; final evaluation: ..."
std::string sweep_budget_text(const rl::TrainerConfig& t);

// DIR/table.md's text
std::string sweep_table_md(const SweepSpec& spec, const std::vector<SweepSeed>& seeds, double wall_s);

// writes DIR/sweep.json and DIR/table.md (atomically)
void sweep_report_write(const SweepSpec& spec, const std::vector<SweepSeed>& seeds, double wall_s);

// a run's learning curve from its metrics.csv: env_steps against the metric column, rows without
// either skipped, x kept increasing; empty when the file is missing or unreadable (a curve is
// never worth failing a sweep for)
SeedCurve seed_curve_read(const std::string& run_dir, const std::string& metric);

// the curves of every Done seed, in seed order
std::vector<SeedCurve> sweep_curves(const SweepSpec& spec, const std::vector<SweepSeed>& seeds);

}  // namespace hsac::run
