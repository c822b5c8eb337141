#include "apps/plot.h"

#include <cmath>
#include <utility>

namespace hsac::apps {

namespace {

using Column = std::vector<double>;

// a named column's numbers; empty when the table has no such column
Column column(const run::CsvTable& t, const std::string& name) {
    return t.column(name) < 0 ? Column{} : t.numbers(name);
}

bool has_drawable(const Column& c, bool log) {
    for (double v : c)
        if (std::isfinite(v) && (!log || v > 0)) return true;
    return false;
}

SvgSeries series(std::string label, const Column& x, Column y, bool dashed = false, std::string color = "") {
    SvgSeries s;
    s.label = std::move(label);
    s.x = x;
    s.y = std::move(y);
    s.dashed = dashed;
    s.color = std::move(color);
    return s;
}

SvgPanel panel(std::string title, std::string ylabel, bool log_y = false) {
    SvgPanel p;
    p.title = std::move(title);
    p.xlabel = "env steps";
    p.ylabel = std::move(ylabel);
    p.log_y = log_y;
    return p;
}

// a fraction in [0, 1], with room for lines on 0 and 1
void fraction_range(SvgPanel& p) {
    p.ymin = -0.03;
    p.ymax = 1.03;
}

// evaluations up to this many get a dot on every point
constexpr std::size_t kMarkerRows = 30;

class PanelList {
public:
    explicit PanelList(const run::CsvTable& t) : t_(t), x_(t.numbers("env_steps")), idle_(x_.size(), false) {
        // a row whose choice frequencies are all 0 (they sum to 1 otherwise) had no policy actions
        // since the previous evaluation (warm-up only): its frequencies and log-stds are no measurement
        std::vector<double> sum(x_.size(), 0.0);
        bool any = false;
        for (const auto& name : t_.header) {
            if (name.rfind("freq_", 0) != 0) continue;
            const Column c = col(name);
            for (std::size_t k = 0; k < c.size(); k++) sum[k] += std::isfinite(c[k]) ? c[k] : 0.0;
            any = true;
        }
        for (std::size_t k = 0; any && k < sum.size(); k++) idle_[k] = sum[k] == 0;
    }

    const Column& x() const { return x_; }

    Column col(const std::string& name) const { return column(t_, name); }

    // the columns whose names start with prefix, in the table's order, as series "label_word k";
    // the collapse monitor's columns, so rows without policy actions are gaps
    std::vector<SvgSeries> monitor_series(const std::string& prefix, const std::string& label_word) const {
        std::vector<SvgSeries> out;
        for (const auto& name : t_.header) {
            if (name.rfind(prefix, 0) != 0) continue;
            Column c = col(name);
            for (std::size_t k = 0; k < c.size(); k++)
                if (idle_[k]) c[k] = std::nan("");
            out.push_back(series(label_word + " " + name.substr(prefix.size()), x_, std::move(c)));
        }
        return out;
    }

    // keeps the panel when one of its series has a point to draw; env steps from 0
    void add(SvgPanel p) {
        for (const auto& s : p.series) {
            if (!has_drawable(s.y, p.log_y)) continue;
            if (std::isnan(p.xmin)) p.xmin = 0;
            for (auto& e : p.series) e.markers = !e.dashed && x_.size() <= kMarkerRows;
            panels_.push_back(std::move(p));
            return;
        }
    }

    // an entropy against its target (dashed, the same colour); a missing target is a legend note
    void add_entropy(const std::string& title, const std::string& name, const std::string& target) {
        SvgPanel p = panel(title, "entropy (nats)");
        p.series.push_back(series(name, x_, col(name), false, "#1f77b4"));
        const Column tc = col(target);
        if (has_drawable(tc, false)) {
            p.series.push_back(series("target", x_, tc, true, "#1f77b4"));
        } else {
            p.notes.push_back(t_.column(target) < 0 ? "no " + target + " column" : target + " is empty");
        }
        add(std::move(p));
    }

    std::vector<SvgPanel> take() { return std::move(panels_); }

private:
    const run::CsvTable& t_;
    Column x_;
    std::vector<bool> idle_;  // rows without policy actions (see the constructor)
    std::vector<SvgPanel> panels_;
};

}  // namespace

std::vector<SvgPanel> plot_run_panels(const run::CsvTable& metrics) {
    PanelList l(metrics);
    const Column& x = l.x();

    SvgPanel ret = panel("return", "episode return");
    const Column mean = l.col("eval_return_mean"), sd = l.col("eval_return_std");
    SvgSeries eval = series("evaluation mean", x, mean);
    if (has_drawable(sd, false) && sd.size() == mean.size()) {
        eval.label += " ± std";
        for (std::size_t k = 0; k < mean.size(); k++) {
            eval.lo.push_back(mean[k] - sd[k]);
            eval.hi.push_back(mean[k] + sd[k]);
        }
    }
    ret.series.push_back(std::move(eval));
    ret.series.push_back(series("training episodes", x, l.col("train_return_mean")));
    l.add(std::move(ret));

    SvgPanel goal = panel("evaluation success rate", "success rate");
    goal.series.push_back(series("eval_goal_rate", x, l.col("eval_goal_rate")));
    fraction_range(goal);
    l.add(std::move(goal));

    l.add_entropy("discrete entropy", "entropy_d", "target_entropy_d");
    l.add_entropy("continuous entropy", "entropy_c", "target_entropy_c");

    SvgPanel alpha = panel("temperatures", "alpha", true);
    alpha.series.push_back(series("alpha_d (discrete)", x, l.col("alpha_d")));
    alpha.series.push_back(series("alpha_c (continuous)", x, l.col("alpha_c")));
    l.add(std::move(alpha));

    SvgPanel critic = panel("critic loss", "loss", true);
    critic.series.push_back(series("critic_loss", x, l.col("critic_loss")));
    l.add(std::move(critic));

    SvgPanel actor = panel("actor loss", "loss");
    actor.series.push_back(series("actor_loss", x, l.col("actor_loss")));
    l.add(std::move(actor));

    SvgPanel freq = panel("choice frequency (training)", "fraction of steps");
    freq.series = l.monitor_series("freq_", "action");
    fraction_range(freq);
    l.add(std::move(freq));

    SvgPanel log_std = panel("mean log-std per head", "log std");
    log_std.series = l.monitor_series("log_std_", "head");
    l.add(std::move(log_std));
    return l.take();
}

std::string plot_run_svg(const run::CsvTable& metrics, const std::string& title) {
    const std::vector<SvgPanel> panels = plot_run_panels(metrics);
    if (panels.empty()) {
        SvgDoc doc(640, 80, "#fafafa");
        doc.text(320, 24, title, 15, "middle", "#000", true);
        doc.text(320, 56, metrics.what + ": no evaluations to plot yet", 12, "middle", "#666");
        return doc.str();
    }
    return svg_render(panels, kPlotColumns, 420, 300, title);
}

}  // namespace hsac::apps
