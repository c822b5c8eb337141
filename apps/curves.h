// The learning curves drawn as SVG (apps/svg.h) beside a run's and a sweep's files: the one place
// each curve.svg is drawn.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "run/csv.h"
#include "run/sweep_plan.h"
#include "run/sweep_stats.h"

namespace hsac::apps {

// DIR/curve.svg of a run: the panels of `hsac plot` (apps/plot.h: returns, success rate, entropies
// against their targets, temperatures, losses, choice frequencies, log-stds) from the run's metrics
// table (run::MetricsWriter::table)
std::string run_curve_svg(const run::CsvTable& metrics, const std::string& env, std::uint64_t seed);

// DIR/curve.svg of a sweep: every seed's curve (thin grey), their mean with its 95% band, and the
// paper's final numbers as dashed levels
std::string sweep_curve_svg(const run::SweepSpec& spec, const std::vector<run::SeedCurve>& curves);

}  // namespace hsac::apps
