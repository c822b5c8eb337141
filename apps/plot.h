// The panels of one run, from its metrics.csv (DESIGN.md §4, `hsac plot`; also each run's
// curve.svg): returns, the success rate, entropies against their targets, temperatures, losses,
// choice frequencies and log-stds against env steps. Columns are found by name (freq_* and
// log_std_* by prefix); a panel whose columns are all missing or empty is left out, and a missing
// target column is a legend note, never an error, so tables of older runs still plot. Rows whose
// freq_* cells are all 0 (an evaluation window with no policy actions, warm-up only) are gaps in the
// collapse-monitor panels, and empty cells are gaps everywhere.
#pragma once

#include <string>
#include <vector>

#include "apps/svg.h"
#include "run/csv.h"

namespace hsac::apps {

// panels per row in plot_run_svg
constexpr int kPlotColumns = 3;

// the run's panels, in reading order; throws std::runtime_error naming metrics.what when the table
// has no env_steps column, or a column a panel uses holds a cell that is not a number
std::vector<SvgPanel> plot_run_panels(const run::CsvTable& metrics);

// the whole figure: plot_run_panels in a grid under the title (a note instead when the table has
// no rows yet); the same errors
std::string plot_run_svg(const run::CsvTable& metrics, const std::string& title);

}  // namespace hsac::apps
