// The learning curve drawn as SVG (apps/svg_plot.h) beside a run's files: the one place a run's
// curve.svg is drawn, so a new plot replaces this function and nothing else.
#pragma once

#include <cstdint>
#include <string>

#include "run/csv.h"

namespace hsac::apps {

// DIR/curve.svg of a run: the evaluation metric (success_label's column where the env has one,
// else the return) against env steps, from the run's metrics table (run::MetricsWriter::table)
std::string run_curve_svg(const run::CsvTable& metrics, const std::string& env, std::uint64_t seed,
                          const char* success_label);

}  // namespace hsac::apps
