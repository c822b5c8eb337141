#include "run/sweep_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string_view>

#include "run/csv.h"
#include "run/files.h"

namespace hsac::run {

namespace {

using Json = nlohmann::json;

std::string failed_list(const std::vector<SweepSeed>& seeds) {
    std::string failed;
    for (const auto& s : seeds)
        if (s.status == SeedStatus::Failed) failed += (failed.empty() ? "" : ", ") + std::to_string(s.seed);
    return failed;
}

void table_head(std::ostringstream& os, const SweepSpec& spec, const std::vector<SweepSeed>& seeds,
                const SampleStats& ms) {
    os << "# hsac sweep: " << spec.env << ", preset " << spec.preset << ", protocol " << spec.protocol
       << "\n\n";
    os << "Budget per seed: " << sweep_budget_text(spec.trainer) << ". Metric: " << spec.metric_label << " (`"
       << spec.metric << "` of each seed's final evaluation); " << ms.n << " of " << seeds.size()
       << " seeds finished.\n\n";
    os << "| agent | " << spec.metric_label
       << " | ± 95% CI | std | 95% CI | seeds |\n|---|---|---|---|---|---|\n";
    os << "| Hybrid SAC (hsac, this sweep) | " << fmt_fixed(ms.mean) << " | " << fmt_fixed(ms.ci95) << " | "
       << fmt_fixed(ms.std) << " | [" << fmt_fixed(ms.mean - ms.ci95) << ", " << fmt_fixed(ms.mean + ms.ci95)
       << "] | " << ms.n << " |\n";
    for (const auto& p : spec.paper)
        os << "| " << p.agent << " | " << fmt_fixed(p.mean, 3) << " | " << fmt_fixed(p.ci95, 3) << " | – | ["
           << fmt_fixed(p.mean - p.ci95, 3) << ", " << fmt_fixed(p.mean + p.ci95, 3) << "] | 30 |\n";
    if (!spec.paper.empty())
        os << "\nThe paper's rows are Table 1 of Delalleau et al. 2019 (`paper/hybrid_sac.tex`): mean "
              "with the half-width of a 95% confidence interval over 30 seeds. Ours: sample std (n − 1) and "
              "t_{0.975, n−1} · std / √n.\n";
}

void table_seeds(std::ostringstream& os, const SweepSpec& spec, const std::vector<SweepSeed>& seeds) {
    const bool success = !spec.success_label.empty();
    os << "\n## Per seed\n\n| seed | " << (success ? spec.success_label + " | " : "")
       << "return | eval episodes | env steps | "
       << "episodes | updates | wall s |\n|---|" << (success ? "---|" : "") << "---|---|---|---|---|---|\n";
    for (const auto& s : seeds) {
        if (s.status != SeedStatus::Done) continue;
        const Json& j = s.summary;
        os << "| " << s.seed << " | ";
        if (success) os << fmt_fixed(j.value("eval_goal_rate", std::nan(""))) << " | ";
        os << fmt_fixed(j.value("eval_return_mean", std::nan(""))) << " | " << j.value("eval_episodes", 0)
           << " | " << j.value("env_steps", 0LL) << " | " << j.value("episodes", 0LL) << " | "
           << j.value("updates", 0LL) << " | " << fmt_fixed(j.value("wall_s", std::nan("")), 1) << " |\n";
    }
}

// the keys of the finished seeds' held-out suite summaries ("suite" in summary.json) that hold a
// number or null (nothing to measure), over every seed in first-seen order (a summary object's own
// order is alphabetical), and the selector they ran
std::vector<std::string> suite_keys(const std::vector<SweepSeed>& seeds, std::string& which,
                                    const char* field = "suite") {
    std::vector<std::string> keys;
    for (const auto& s : seeds) {
        if (s.status != SeedStatus::Done || !s.summary.contains(field) || !s.summary[field].is_object())
            continue;
        if (which.empty()) which = s.summary[field].value("paths", std::string());
        for (const auto& [k, v] : s.summary[field].items())
            if ((v.is_number() || v.is_null()) && std::find(keys.begin(), keys.end(), k) == keys.end())
                keys.push_back(k);
    }
    return keys;
}

double suite_value(const SweepSeed& s, const std::string& key, const char* field = "suite") {
    if (!s.summary.contains(field) || !s.summary[field].is_object()) return std::nan("");
    const Json& v = s.summary[field].value(key, Json());
    return v.is_number() ? v.get<double>() : std::nan("");
}

std::vector<double> suite_values(const std::vector<SweepSeed>& seeds, const std::string& key,
                                 const char* field = "suite") {
    std::vector<double> v;
    for (const auto& s : seeds) {
        const double x = s.status == SeedStatus::Done ? suite_value(s, key, field) : std::nan("");
        if (std::isfinite(x)) v.push_back(x);
    }
    return v;
}

// field "suite": the run's policy (the selected one under select_paths, else the final weights);
// "suite_final": the final weights beside a selected policy
void table_suite(std::ostringstream& os, const std::vector<SweepSeed>& seeds, const char* field) {
    std::string which;
    const std::vector<std::string> keys = suite_keys(seeds, which, field);
    if (keys.empty()) return;
    const bool selected = std::any_of(seeds.begin(), seeds.end(), [](const SweepSeed& s) {
        return s.status == SeedStatus::Done && s.summary.contains("selected");
    });
    const bool final_weights = std::string_view(field) == "suite_final";
    os << "\n## Held-out suite (`" << which << "`, "
       << (final_weights ? "each seed's final weights, beside the selected policy above"
           : selected    ? "each seed's policy selected on validation paths (select_paths)"
                         : "each seed's final policy")
       << "; `hsac eval --paths`)\n\n| seed |";
    for (const auto& k : keys) os << " " << k << " |";
    os << "\n|---|";
    for (std::size_t i = 0; i < keys.size(); i++) os << "---|";
    os << "\n";
    for (const auto& s : seeds) {
        if (s.status != SeedStatus::Done) continue;
        os << "| " << s.seed << " |";
        for (const auto& k : keys) os << " " << fmt_fixed(suite_value(s, k, field)) << " |";
        os << "\n";
    }
    os << "| mean ± 95% CI |";
    for (const auto& k : keys) {
        const SampleStats st = sample_stats(suite_values(seeds, k, field));
        os << " " << fmt_fixed(st.mean) << " ± " << fmt_fixed(st.ci95) << " |";
    }
    os << "\n";
    if (!selected || final_weights) return;
    os << "\nSelected at env step:";
    for (const auto& s : seeds)
        if (s.status == SeedStatus::Done && s.summary.contains("selected"))
            os << " seed " << s.seed << " " << s.summary["selected"].value("env_steps", 0LL) << ";";
    os << "\n";
}

}  // namespace

std::string fmt_fixed(double v, int digits) {
    if (!std::isfinite(v)) return "–";
    char b[64];
    std::snprintf(b, sizeof b, "%.*f", digits, v);
    return b;
}

std::vector<double> sweep_values(const std::vector<SweepSeed>& seeds, const std::string& key) {
    std::vector<double> v;
    for (const auto& s : seeds)
        if (s.status == SeedStatus::Done) v.push_back(s.summary.value(key, std::nan("")));
    return v;
}

Json stats_json(const SampleStats& s) {
    return {{"n", s.n},
            {"mean", s.mean},
            {"std", s.std},
            {"ci95", s.ci95},
            {"ci95_low", s.mean - s.ci95},
            {"ci95_high", s.mean + s.ci95},
            {"min", s.min},
            {"max", s.max},
            {"median", s.median}};
}

Json sweep_result_json(const SweepSpec& spec, const std::vector<SweepSeed>& seeds, double wall_s) {
    Json j = {
        {"env", spec.env}, {"preset", spec.preset}, {"protocol", spec.protocol}, {"metric", spec.metric}};
    j.update(stats_json(sample_stats(sweep_values(seeds, spec.metric))));
    Json failed = Json::array();
    for (const auto& s : seeds)
        if (s.status == SeedStatus::Failed) failed.push_back(s.seed);
    j["seeds"] = seeds.size();
    j["failed"] = failed;
    j["wall_s"] = wall_s;
    j["dir"] = spec.dir;
    return j;
}

Json sweep_json(const SweepSpec& spec, const std::vector<SweepSeed>& seeds, double wall_s) {
    const std::vector<double> walls = sweep_values(seeds, "wall_s");
    double wall_sum = 0;
    for (double w : walls) wall_sum += w;
    Json rows = Json::array(), failed = Json::array();
    for (const auto& s : seeds) {
        if (s.status == SeedStatus::Failed) failed.push_back({{"seed", s.seed}, {"reason", s.failure}});
        if (s.status != SeedStatus::Done) continue;
        Json r = {{"seed", s.seed}, {"metric", s.summary[spec.metric]}};
        for (const char* k : {"eval_return_mean", "eval_goal_rate", "eval_episodes", "env_steps", "episodes",
                              "updates", "wall_s", "suite", "suite_final", "selected"})
            if (s.summary.contains(k)) r[k] = s.summary[k];
        rows.push_back(r);
    }
    Json paper_rows = Json::array();
    for (const auto& p : spec.paper)
        paper_rows.push_back({{"agent", p.agent}, {"mean", p.mean}, {"ci95", p.ci95}});
    Json cfg_json = spec.settings;
    cfg_json["seeds"] = spec.seeds_spec;
    cfg_json["jobs"] = spec.jobs;
    cfg_json["threads_per_job"] = spec.threads;
    const SampleStats ms = sample_stats(sweep_values(seeds, spec.metric)), ws = sample_stats(walls);
    Json stats = {{spec.metric, stats_json(ms)}, {"wall_s", stats_json(ws)}};
    for (const char* field : {"suite", "suite_final"}) {
        std::string which;
        const std::vector<std::string> keys = suite_keys(seeds, which, field);
        if (keys.empty()) continue;
        Json suite = {{"paths", which}};
        for (const auto& k : keys) suite[k] = stats_json(sample_stats(suite_values(seeds, k, field)));
        stats[field] = suite;
    }
    return {{"config", cfg_json},     {"metric", spec.metric}, {"seeds", rows},
            {"failed", failed},       {"stats", stats},        {"seed_wall_s_sum", wall_sum},
            {"sweep_wall_s", wall_s}, {"paper", paper_rows}};
}

std::string sweep_budget_text(const rl::TrainerConfig& t) {
    std::string b;
    if (t.total_episodes > 0) b = std::to_string(t.total_episodes) + " training episodes";
    if (t.total_episodes == 0 || t.total_env_steps < 1000000000)
        b += (b.empty() ? "" : " or ") + std::to_string(t.total_env_steps) + " env steps";
    if (t.total_episodes > 0 && t.total_env_steps < 1000000000) b += ", whichever comes first";
    b += "; final evaluation: " + std::to_string(t.final_eval_episodes) +
         (t.eval_mode == rl::ActMode::Deterministic ? " deterministic" : " stochastic") + " episodes";
    return b;
}

std::string sweep_table_md(const SweepSpec& spec, const std::vector<SweepSeed>& seeds, double wall_s) {
    const SampleStats ms = sample_stats(sweep_values(seeds, spec.metric));
    const SampleStats ws = sample_stats(sweep_values(seeds, "wall_s"));
    std::ostringstream os;
    table_head(os, spec, seeds, ms);
    table_seeds(os, spec, seeds);
    table_suite(os, seeds, "suite");
    table_suite(os, seeds, "suite_final");
    const std::string failed = failed_list(seeds);
    if (!failed.empty()) os << "\nFailed seeds (see `seed-S/train.log`): " << failed << ".\n";
    os << "\nWall time per seed: mean " << fmt_fixed(ws.mean, 1) << " s, median " << fmt_fixed(ws.median, 1)
       << " s, range [" << fmt_fixed(ws.min, 1) << ", " << fmt_fixed(ws.max, 1)
       << "] s; this sweep invocation " << fmt_fixed(wall_s, 1) << " s with " << spec.jobs << " jobs.\n";
    return os.str();
}

void sweep_report_write(const SweepSpec& spec, const std::vector<SweepSeed>& seeds, double wall_s) {
    atomic_write(spec.dir + "/sweep.json", sweep_json(spec, seeds, wall_s).dump(2) + "\n");
    atomic_write(spec.dir + "/table.md", sweep_table_md(spec, seeds, wall_s));
}

SeedCurve seed_curve_read(const std::string& run_dir, const std::string& metric) {
    SeedCurve c;
    std::vector<double> xs, ys;
    try {
        const CsvTable t = csv_read(run_dir + "/metrics.csv");
        xs = t.numbers("env_steps");
        ys = t.numbers(metric);
    } catch (const std::exception&) {
        return c;
    }
    for (std::size_t r = 0; r < xs.size(); r++) {
        if (std::isnan(xs[r]) || std::isnan(ys[r])) continue;
        if (!c.x.empty() && xs[r] <= c.x.back()) continue;  // keep x increasing
        c.x.push_back(xs[r]);
        c.y.push_back(ys[r]);
    }
    return c;
}

std::vector<SeedCurve> sweep_curves(const SweepSpec& spec, const std::vector<SweepSeed>& seeds) {
    std::vector<SeedCurve> curves;
    for (const auto& s : seeds)
        if (s.status == SeedStatus::Done) curves.push_back(seed_curve_read(s.dir, spec.metric));
    return curves;
}

}  // namespace hsac::run
