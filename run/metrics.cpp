#include "run/metrics.h"

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <stdexcept>
#include <utility>

#include "run/files.h"
#include "run/input_error.h"

namespace hsac::run {

namespace {

// the fixed columns, in order (the per-action and per-head ones follow)
constexpr const char* kColumns[] = {
    "env_steps",        "updates",          "wall_s",           "eval_return_mean",
    "eval_return_std",  "eval_goal_rate",   "eval_length_mean", "train_return_mean",
    "alpha_d",          "alpha_c",          "entropy_d",        "entropy_c",
    "target_entropy_d", "target_entropy_c", "critic_loss",      "actor_loss",
    "q_mean",           "env_steps_per_s",  "updates_per_s"};

int freq_columns(const MetricsSpec& spec) {
    int n = 0;
    for (int k : spec.discrete_actions) n += k;
    return n;
}

std::string fmt(const char* format, double v) {
    char b[64];
    std::snprintf(b, sizeof b, format, v);
    return b;
}

std::string fmt_int(std::int64_t v) {
    char b[32];
    std::snprintf(b, sizeof b, "%" PRId64, v);
    return b;
}

}  // namespace

std::vector<std::string> metrics_header(const MetricsSpec& spec) {
    std::vector<std::string> h(std::begin(kColumns), std::end(kColumns));
    // one discrete component: freq_<action>; several: freq_<component>_<action>, component-major
    const std::size_t D = spec.discrete_actions.size();
    for (std::size_t i = 0; i < D; i++)
        for (int k = 0; k < spec.discrete_actions[i]; k++)
            h.push_back("freq_" + (D > 1 ? std::to_string(i) + "_" : std::string()) + std::to_string(k));
    for (int k = 0; k < spec.heads; k++) h.push_back("log_std_" + std::to_string(k));
    h.push_back("total_env_steps");
    h.push_back("total_episodes");
    if (spec.remote_acting)
        for (const char* c : {"actors_live", "actor_lag_mean", "actor_lag_max"}) h.push_back(c);
    return h;
}

std::vector<std::string> metrics_row(const MetricsSpec& spec, const rl::TrainMetrics& m) {
    const int nf = freq_columns(spec);
    if (m.action_freq.size() > std::size_t(nf) || m.head_log_std.size() > std::size_t(spec.heads))
        throw std::logic_error("metrics.csv: " + std::to_string(m.action_freq.size()) +
                               " choice frequencies and " + std::to_string(m.head_log_std.size()) +
                               " heads for " + std::to_string(nf) + " and " + std::to_string(spec.heads) +
                               " columns");
    const double w = std::max(m.wall_s, 1e-9);
    // a temperature is never 0 after an update (it is clamped to [1e-6, 1e3]): zero means none yet,
    // and then the update statistics are empty cells, not zeros a plot would draw
    const bool updated = m.last.alpha_d != 0 || m.last.alpha_c != 0;
    const auto stat = [updated](double v) { return updated ? fmt("%.6g", v) : std::string(); };
    // no discrete component (Pendulum): no discrete temperature, entropy or target to report
    const bool discrete = !spec.discrete_actions.empty();
    const auto disc = [discrete](std::string cell) { return discrete ? cell : std::string(); };
    // the formats of the first writer, so files from before and after compare cell by cell
    std::vector<std::string> r = {fmt_int(m.env_steps),
                                  fmt_int(m.updates),
                                  fmt("%.3f", m.wall_s),
                                  fmt("%.6g", m.eval.return_mean),
                                  fmt("%.6g", m.eval.return_std),
                                  spec.has_success ? std::to_string(m.eval.success_rate) : "",
                                  fmt("%.4g", m.eval.length_mean),
                                  fmt("%.6g", m.train_return_mean),
                                  disc(fmt("%.6g", updated ? m.last.alpha_d : spec.start_alpha_d)),
                                  fmt("%.6g", updated ? m.last.alpha_c : spec.start_alpha_c),
                                  disc(stat(m.last.entropy_d)),
                                  stat(m.last.entropy_c),
                                  disc(fmt("%.6g", updated ? m.target_entropy_d : spec.target_entropy_d)),
                                  fmt("%.6g", spec.target_entropy_c),
                                  stat(m.last.critic_loss),
                                  stat(m.last.actor_loss),
                                  stat(m.last.q_mean),
                                  fmt("%.1f", double(m.env_steps) / w),
                                  fmt("%.1f", double(m.updates) / w)};
    for (int k = 0; k < nf; k++)
        r.push_back(std::size_t(k) < m.action_freq.size() ? fmt("%.5g", m.action_freq[std::size_t(k)]) : "");
    for (int h = 0; h < spec.heads; h++)
        r.push_back(std::size_t(h) < m.head_log_std.size() ? fmt("%.5g", m.head_log_std[std::size_t(h)])
                                                           : "");
    r.push_back(fmt_int(spec.total_env_steps));
    r.push_back(fmt_int(spec.total_episodes));
    if (spec.remote_acting) {
        const rl::ActingLag& a = m.acting;
        const bool any = m.remote_acting && a.batches > 0;
        r.push_back(m.remote_acting ? fmt_int(a.actors_live) : "");
        r.push_back(any ? fmt("%.4g", a.lag_sum / double(a.batches)) : "");
        r.push_back(any ? fmt_int(a.lag_max) : "");
    }
    return r;
}

std::string metrics_text(const CsvTable& table) {
    std::string out;
    auto line = [&out](const std::vector<std::string>& cells) {
        for (std::size_t c = 0; c < cells.size(); c++) out.append(c ? "," : "").append(cells[c]);
        out += '\n';
    };
    line(table.header);
    for (const auto& r : table.rows) line(r);
    return out;
}

MetricsWriter::MetricsWriter(std::string path, MetricsSpec spec)
    : path_(std::move(path)), spec_(std::move(spec)) {
    table_.header = metrics_header(spec_);
    table_.what = path_;
}

void MetricsWriter::resume(std::int64_t up_to) {
    table_.rows.clear();
    if (!path_exists(path_)) return;
    CsvTable old;
    std::vector<double> steps;
    try {
        old = csv_read(path_);
        steps = old.numbers("env_steps");
    } catch (const std::runtime_error& e) {
        throw InputError(std::string("cannot resume metrics: ") + e.what());
    }
    std::vector<int> from(table_.header.size());
    for (std::size_t c = 0; c < from.size(); c++) from[c] = old.column(table_.header[c]);
    for (std::size_t r = 0; r < old.rows.size(); r++) {
        // rows after the checkpoint are retrained and written again
        if (!(steps[r] <= double(up_to))) continue;
        std::vector<std::string> row(from.size());
        for (std::size_t c = 0; c < from.size(); c++)
            if (from[c] >= 0) row[c] = old.rows[r][std::size_t(from[c])];
        table_.rows.push_back(std::move(row));
    }
}

void MetricsWriter::append(const rl::TrainMetrics& m) {
    table_.rows.push_back(metrics_row(spec_, m));
    atomic_write(path_, metrics_text(table_));
}

}  // namespace hsac::run
