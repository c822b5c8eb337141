// Flag parsing shared by every `hsac` subcommand: `--key value`, `--key=value` and bare `--flag`.
// Unknown or malformed flags raise UsageError, which main() turns into a message and exit code 2.
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "run/input_error.h"

namespace hsac::apps {

// a bad flag, value or input file: the message names the problem; exit code 2 (main() treats the
// run library's InputError, its base, the same way)
struct UsageError : run::InputError {
    using run::InputError::InputError;
};

// one option a command accepts, for parsing and for --help
struct OptionSpec {
    std::string name;        // without the leading dashes
    std::string value_name;  // empty for a boolean flag
    std::string help;
    std::string default_value;  // shown in --help; empty for none
    bool repeatable = false;    // e.g. --set key=value ...
};

class Args {
public:
    // parses argv[first..argc); throws UsageError on unknown flags, missing values, stray words
    Args(std::string command, std::vector<OptionSpec> spec, int argc, char** argv, int first);

    bool help() const { return help_; }

    bool has(const std::string& name) const { return values_.count(name) != 0; }

    bool flag(const std::string& name) const { return has(name); }

    std::string str(const std::string& name, const std::string& fallback) const;
    std::vector<std::string> all(const std::string& name) const;
    long long integer(const std::string& name, long long fallback, long long lo, long long hi) const;
    double real(const std::string& name, double fallback, double lo, double hi) const;
    // comma-separated positive integers, e.g. "256,256"
    std::vector<int> int_list(const std::string& name, const std::string& fallback) const;

    std::string usage(const std::string& summary) const;

private:
    std::string command_;
    std::vector<OptionSpec> spec_;
    std::map<std::string, std::vector<std::string>> values_;
    bool help_ = false;
};

// a duration for progress lines: "4m05s", "1h02m"; "?" when not finite or negative
std::string fmt_duration(double seconds);

// text for a message: at most max_chars of it, then how long it was (a 5 MB value is not echoed)
std::string clip(const std::string& text, std::size_t max_chars = 80);

// the items of a comma-separated list, empty ones included ("" is one empty item, "a," two)
std::vector<std::string> split_commas(const std::string& text);

// strict number parsing with a message naming `what` on failure
long long parse_int(const std::string& text, const std::string& what);
double parse_real(const std::string& text, const std::string& what);

}  // namespace hsac::apps
