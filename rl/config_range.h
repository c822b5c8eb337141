// The numeric range of every learner and trainer configuration field, named by its config key (what
// `hsac train --set KEY=VALUE` and config files use). learner_config_validate and
// trainer_config_validate check their fields against this one table, and `hsac train --help-keys`
// prints it, so a range is written once.
#pragma once

#include <span>
#include <string>
#include <string_view>

namespace hsac::rl {

struct ConfigRange {
    const char* key;
    double lo, hi;
    bool lo_open = false;  // (lo, … rather than [lo, …
    bool hi_open = false;
    bool integer = false;  // printed without a fraction
};

// every range, learner fields first
std::span<const ConfigRange> config_ranges();

// the range of a key, or null (keys without a numeric range: booleans, choices, lists)
const ConfigRange* config_range_find(std::string_view key);

// the shortest decimal text that reads back as v, as a double, or as a float when single (a float
// field set to 0.001 is written 0.001, not 0.0010000000474974513)
std::string config_shortest_text(double v, bool single);

// "[0, 1]", "(0, 1]", "[1, 1000000000000]" (integers in full, never 1e+12)
std::string config_range_text(const ConfigRange& r);

// a value as a config text: integers in full, others with up to 17 significant digits
std::string config_number_text(double v, bool integer);

// throws std::invalid_argument "<what>: key 'tau' = 2 is outside (0, 1]" for a value outside the
// key's range or not finite ("what" names the config, e.g. "learner config"); a key without a range
// is a logic error
void config_range_check(std::string_view key, double v, std::string_view what);

}  // namespace hsac::rl
