// Suite traces (`hsac eval --paths WHICH --trace FILE`) and their picture (`hsac plot FILE`): what
// each held-out item's episode looked like, one panel per item. Design note:
//
//   FILE (JSON, written atomically)          the picture (SVG)
//   {"kind": "hsac-suite-trace", "version": 1,
//    "env", "paths", "source",               title line
//    "value_label", "flag_label",            colour bar of value; the mark's legend
//    "summary": {key: number},               second title line
//    "items": [{"name", "row": {column: number},   panel title: name, outcome, time
//               "course": {"x", "y", "half_width"},  the road: centre line, width 2 × half_width
//               "x", "y", "value", "flag"}]}         the driven line coloured by value, flags marked
//
// Panels keep the course's aspect (metres are square); numbers are rounded to centimetres.
#pragma once

#include <string>

#include "envs/registry.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

// the trace file's object for a suite report (its traces; an empty items list when it has none)
nlohmann::json suite_trace_json(const envs::EnvSuiteReport& rep, const std::string& env,
                                const std::string& paths, const std::string& source);

// the picture of a trace file's object; UsageError naming the first malformed field
std::string plot_trace_svg(const nlohmann::json& trace, const std::string& path);

}  // namespace hsac::apps
