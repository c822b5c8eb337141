#include "apps/plot_compare.h"

#include <cmath>
#include <exception>
#include <limits>
#include <string>

#include "apps/cli.h"
#include "apps/svg.h"
#include "envs/registry.h"
#include "run/files.h"
#include "run/sweep_report.h"

namespace hsac::apps {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

nlohmann::json read_json(const std::string& path) {
    if (!run::path_exists(path)) throw UsageError("plot: no " + path + " (is it a sweep directory?)");
    try {
        return nlohmann::json::parse(run::read_file(path));
    } catch (const std::exception& e) {
        throw UsageError("plot: " + path + ": " + e.what());
    }
}

// a finite number of a seed's object, NaN when absent or null
double number_or_nan(const nlohmann::json& j, const char* key) {
    if (!j.contains(key) || !j[key].is_number()) return kNaN;
    return j[key].get<double>();
}

std::vector<double> finite(const std::vector<double>& v) {
    std::vector<double> out;
    for (double x : v)
        if (std::isfinite(x)) out.push_back(x);
    return out;
}

// "281.1 ± 4.5": a mean with its 95% half-width (the half-width left out for one value)
std::string mean_ci(const run::SampleStats& s, int digits) {
    if (s.n == 0) return "–";
    std::string t = run::fmt_fixed(s.mean, digits);
    if (s.n > 1) t += " ± " + run::fmt_fixed(s.ci95, digits);
    return t;
}

}  // namespace

CompareSweep compare_sweep_read(const std::string& dir_in, const std::string& label,
                                const std::string& column) {
    std::string dir = dir_in;
    while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
    if (!run::is_directory(dir)) throw UsageError("plot: no sweep directory '" + dir + "'");
    const nlohmann::json config = read_json(dir + "/sweep_config.json");
    const nlohmann::json sweep = read_json(dir + "/sweep.json");
    CompareSweep s;
    s.dir = dir;
    if (!config.contains("env") || !config["env"].is_string())
        throw UsageError("plot: " + dir + "/sweep_config.json names no env");
    s.env = config["env"].get<std::string>();
    const envs::EnvInfo* env = envs::env_find(s.env);
    if (!env) throw UsageError("plot: " + dir + ": unknown env '" + clip(s.env) + "'");
    if (env->success_label) s.metric_label = env->success_label;
    s.column = column;
    if (column == "eval_goal_rate" && !env->success_label)
        throw UsageError("plot --y success: " + s.env + " has no success rate (" + dir + ")");
    s.label = label;
    if (s.label.empty() && config.contains("preset") && config["preset"].is_string())
        s.label = config["preset"].get<std::string>();
    if (s.label.empty()) s.label = dir;
    if (!sweep.contains("seeds") || !sweep["seeds"].is_array())
        throw UsageError("plot: " + dir + "/sweep.json has no seeds array");
    for (const nlohmann::json& seed : sweep["seeds"]) {
        if (!seed.is_object() || !seed.contains("seed") || !seed["seed"].is_number_integer())
            throw UsageError("plot: " + dir + "/sweep.json: a seed entry without an integer seed");
        const long long id = seed["seed"].get<long long>();
        s.seeds.push_back(id);
        s.final_return.push_back(number_or_nan(seed, "eval_return_mean"));
        s.final_metric.push_back(number_or_nan(seed, "eval_goal_rate"));
        const std::string run_dir = dir + "/seed-" + std::to_string(id);
        s.curves.push_back(run::seed_curve_read(run_dir, column));
        if (s.curves.back().x.empty())
            throw UsageError("plot: " + run_dir + "/metrics.csv: no " + column +
                             " values (missing or unreadable file, or no such column)");
    }
    return s;
}

void compare_distinct_labels(std::vector<CompareSweep>& sweeps) {
    std::vector<bool> clash(sweeps.size(), false);
    for (std::size_t a = 0; a < sweeps.size(); a++)
        for (std::size_t b = a + 1; b < sweeps.size(); b++)
            if (sweeps[a].label == sweeps[b].label) clash[a] = clash[b] = true;
    for (std::size_t a = 0; a < sweeps.size(); a++)
        if (clash[a]) sweeps[a].label = sweeps[a].dir;
}

std::string compare_svg(const std::vector<CompareSweep>& sweeps, const CompareOptions& opt) {
    SvgPanel p;
    const std::string env = sweeps.empty() ? std::string() : sweeps.front().env;
    std::string smooth = opt.window > 1 ? "Savitzky-Golay window " + std::to_string(opt.window) + ", order " +
                                              std::to_string(opt.order)
                                        : "not smoothed";
    p.title = !opt.title.empty() ? opt.title : env + ": mean over seeds, 95% CI (" + smooth + ")";
    p.xlabel = "env steps";
    p.ylabel = opt.ylabel;
    const char* palette[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
    for (std::size_t k = 0; k < sweeps.size(); k++) {
        const CompareSweep& s = sweeps[k];
        const run::BandCurve b = run::curve_band(s.curves);
        SvgSeries line;
        line.label = s.label + " (" + std::to_string(s.curves.size()) + " seeds";
        const int n = static_cast<int>(b.x.size()), fits = n % 2 == 1 ? n : n - 1;
        if (opt.window > 1 && fits < opt.window)
            line.label += fits >= 3 ? ", window " + std::to_string(fits) : ", not smoothed";
        line.label += ")";
        line.color = palette[k % (sizeof(palette) / sizeof(palette[0]))];
        line.x = b.x;
        line.y = run::savitzky_golay(b.mean, opt.window, opt.order);
        line.lo = run::savitzky_golay(b.lo, opt.window, opt.order);
        line.hi = run::savitzky_golay(b.hi, opt.window, opt.order);
        p.series.push_back(line);
    }
    return svg_render({p}, 1, 720, 420);
}

double compare_curve_mean(const CompareSweep& s) {
    const run::BandCurve b = run::curve_band(s.curves);
    const std::vector<double> v = finite(b.mean);
    if (v.empty()) return kNaN;
    double sum = 0;
    for (double x : v) sum += x;
    return sum / static_cast<double>(v.size());
}

std::string compare_table_md(const std::vector<CompareSweep>& sweeps) {
    const std::string metric = sweeps.empty() || sweeps.front().metric_label.empty()
                                   ? std::string("success")
                                   : sweeps.front().metric_label;
    const bool rates = !sweeps.empty() && sweeps.front().column == "eval_goal_rate";
    std::string t = "| policy | seeds | final return, mean ± 95% CI | 95% CI | min | " + metric +
                    " | mean evaluation " + (rates ? metric : std::string("return")) +
                    " over the run | per seed |\n|---|---|---|---|---|---|---|---|\n";
    for (const CompareSweep& s : sweeps) {
        const run::SampleStats r = run::sample_stats(finite(s.final_return));
        const run::SampleStats m = run::sample_stats(finite(s.final_metric));
        std::string ci = r.n > 1 ? "[" + run::fmt_fixed(r.mean - r.ci95, 1) + ", " +
                                       run::fmt_fixed(r.mean + r.ci95, 1) + "]"
                                 : "–";
        std::string per;
        for (std::size_t k = 0; k < s.seeds.size(); k++)
            per += (k ? ", " : "") + std::to_string(s.seeds[k]) + ": " + run::fmt_fixed(s.final_return[k], 1);
        t += "| " + s.label + " | " + std::to_string(s.seeds.size()) + " | " + mean_ci(r, 1) + " | " + ci +
             " | " + (r.n ? run::fmt_fixed(r.min, 1) : "–") + " | " + mean_ci(m, 3) + " | " +
             run::fmt_fixed(compare_curve_mean(s), rates ? 3 : 1) + " | " + per + " |\n";
    }
    return t;
}

nlohmann::json compare_json(const std::vector<CompareSweep>& sweeps) {
    nlohmann::json j;
    j["env"] = sweeps.empty() ? "" : sweeps.front().env;
    j["sweeps"] = nlohmann::json::array();
    for (const CompareSweep& s : sweeps) {
        nlohmann::json e;
        e["dir"] = s.dir;
        e["label"] = s.label;
        e["n"] = s.seeds.size();
        e["seeds"] = s.seeds;
        e["final_return"] = run::stats_json(run::sample_stats(finite(s.final_return)));
        e["final_metric"] = run::stats_json(run::sample_stats(finite(s.final_metric)));
        const double cm = compare_curve_mean(s);
        e["curve_mean"] = std::isfinite(cm) ? nlohmann::json(cm) : nlohmann::json();
        e["curve_column"] = s.column;
        j["sweeps"].push_back(e);
    }
    return j;
}

}  // namespace hsac::apps
