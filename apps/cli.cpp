#include "apps/cli.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace hsac::apps {

std::string clip(const std::string& text, std::size_t max_chars) {
    if (text.size() <= max_chars) return text;
    return text.substr(0, max_chars) + "... (" + std::to_string(text.size()) + " characters)";
}

std::vector<std::string> split_commas(const std::string& text) {
    std::vector<std::string> items;
    std::size_t start = 0;
    while (true) {
        const auto comma = text.find(',', start);
        items.push_back(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
        if (comma == std::string::npos) return items;
        start = comma + 1;
    }
}

Args::Args(std::string command, std::vector<OptionSpec> spec, int argc, char** argv, int first)
    : command_(std::move(command)), spec_(std::move(spec)) {
    for (int k = first; k < argc; k++) {
        std::string a = argv[k];
        if (a == "--help" || a == "-h") {
            help_ = true;
            continue;
        }
        if (a.rfind("--", 0) != 0) throw UsageError(command_ + ": unexpected argument '" + clip(a) + "'");
        std::string name = a.substr(2), value;
        bool inline_value = false;
        if (const auto eq = name.find('='); eq != std::string::npos) {
            value = name.substr(eq + 1);
            name = name.substr(0, eq);
            inline_value = true;
        }
        const OptionSpec* opt = nullptr;
        for (const auto& s : spec_)
            if (s.name == name) opt = &s;
        if (!opt)
            throw UsageError(command_ + ": unknown option '--" + clip(name) + "' (see hsac " + command_ +
                             " --help)");
        if (opt->value_name.empty()) {
            if (inline_value) throw UsageError(command_ + ": option '--" + name + "' takes no value");
        } else if (!inline_value) {
            if (k + 1 >= argc) throw UsageError(command_ + ": option '--" + name + "' needs a value");
            value = argv[++k];
            // `--out --quiet`: the value was forgotten, the next flag is not it (--out=--x is a value)
            if (value.rfind("--", 0) == 0)
                throw UsageError(command_ + ": option '--" + name + "' needs a value, not the option '" +
                                 clip(value) + "' (write --" + name + "=" + clip(value) +
                                 " if that is the value)");
        }
        // an empty value is never meant: an empty --out joined with '/config.json' writes into '/'
        if (!opt->value_name.empty() && value.empty())
            throw UsageError(command_ + ": option '--" + name + "' needs a non-empty " + opt->value_name);
        auto& slot = values_[name];
        if (!slot.empty() && !opt->repeatable)
            throw UsageError(command_ + ": option '--" + name + "' given more than once");
        slot.push_back(value);
    }
}

std::string Args::str(const std::string& name, const std::string& fallback) const {
    const auto it = values_.find(name);
    return it == values_.end() ? fallback : it->second.back();
}

std::vector<std::string> Args::all(const std::string& name) const {
    const auto it = values_.find(name);
    return it == values_.end() ? std::vector<std::string>{} : it->second;
}

long long parse_int(const std::string& text, const std::string& what) {
    long long v = 0;
    const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec == std::errc::result_out_of_range && p == text.data() + text.size())
        throw UsageError(what + ": '" + clip(text) + "' is out of range (a 64-bit integer)");
    if (ec != std::errc() || p != text.data() + text.size() || text.empty())
        throw UsageError(what + ": '" + clip(text) + "' is not an integer");
    return v;
}

double parse_real(const std::string& text, const std::string& what) {
    double v = 0;
    const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (ec == std::errc::result_out_of_range && p == text.data() + text.size())
        throw UsageError(what + ": '" + clip(text) + "' is out of range (a double)");
    if (ec != std::errc() || p != text.data() + text.size() || text.empty() || !std::isfinite(v))
        throw UsageError(what + ": '" + clip(text) + "' is not a finite number");
    return v;
}

long long Args::integer(const std::string& name, long long fallback, long long lo, long long hi) const {
    if (!has(name)) return fallback;
    const long long v = parse_int(str(name, ""), command_ + " --" + name);
    if (v < lo || v > hi) {
        std::ostringstream os;
        os << command_ << " --" << name << ": " << v << " is out of range [" << lo << ", " << hi << "]";
        throw UsageError(os.str());
    }
    return v;
}

double Args::real(const std::string& name, double fallback, double lo, double hi) const {
    if (!has(name)) return fallback;
    const double v = parse_real(str(name, ""), command_ + " --" + name);
    if (v < lo || v > hi) {
        std::ostringstream os;
        os << command_ << " --" << name << ": " << v << " is out of range [" << lo << ", " << hi << "]";
        throw UsageError(os.str());
    }
    return v;
}

std::vector<int> Args::int_list(const std::string& name, const std::string& fallback) const {
    std::vector<int> out;
    for (const std::string& item : split_commas(str(name, fallback))) {
        const long long v = parse_int(item, command_ + " --" + name);
        if (v < 1 || v > 1 << 20)
            throw UsageError(command_ + " --" + name + ": '" + clip(item) + "' must be positive");
        out.push_back(static_cast<int>(v));
    }
    return out;
}

std::string Args::usage(const std::string& summary) const {
    std::ostringstream os;
    os << "usage: hsac " << command_ << " [options]\n\n" << summary << "\n\noptions:\n";
    std::vector<std::string> lefts;
    std::size_t width = std::string("  --help").size();
    for (const auto& s : spec_) {
        lefts.push_back("  --" + s.name + (s.value_name.empty() ? "" : " " + s.value_name));
        width = std::max(width, lefts.back().size());
    }
    for (std::size_t k = 0; k < spec_.size(); k++) {
        const OptionSpec& s = spec_[k];
        std::string left = lefts[k];
        left.resize(width, ' ');
        os << left << "  " << s.help;
        if (!s.default_value.empty()) os << " [default: " << s.default_value << "]";
        if (s.repeatable) os << " (repeatable)";
        os << "\n";
    }
    std::string help = "  --help";
    help.resize(width, ' ');
    os << help << "  this text\n";
    return os.str();
}

std::string fmt_duration(double s) {
    char b[32];
    if (!std::isfinite(s) || s < 0) return "?";
    if (s >= 3600) {
        std::snprintf(b, sizeof b, "%dh%02dm", int(s / 3600), int(std::fmod(s, 3600) / 60));
    } else {
        std::snprintf(b, sizeof b, "%dm%02ds", int(s / 60), int(std::fmod(s, 60)));
    }
    return b;
}

}  // namespace hsac::apps
