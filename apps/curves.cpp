#include "apps/curves.h"

#include <exception>

#include "apps/plot.h"
#include "apps/svg.h"

namespace hsac::apps {

std::string run_curve_svg(const run::CsvTable& metrics, const std::string& env, std::uint64_t seed) {
    // the panels of `hsac plot`, refreshed after every evaluation
    return plot_run_svg(metrics, env + " (seed " + std::to_string(seed) + ")");
}

std::string sweep_curve_svg(const run::SweepSpec& spec, const std::vector<run::SeedCurve>& curves) {
    SvgPanel p;
    p.title = spec.env + ": " + spec.metric_label + " over " + std::to_string(curves.size()) +
              " seeds (mean, 95% CI)";
    p.xlabel = "env steps";
    p.ylabel = "evaluation " + spec.metric_label;
    for (const auto& c : curves) {
        SvgSeries s;
        s.x = c.x;
        s.y = c.y;
        s.color = "#c8c8c8";
        p.series.push_back(s);
    }
    const run::BandCurve b = run::curve_band(curves);
    SvgSeries mean;
    mean.label = "hsac, mean ± CI";
    mean.color = "#1f77b4";
    mean.x = b.x;
    mean.y = b.mean;
    mean.lo = b.lo;
    mean.hi = b.hi;
    p.series.push_back(mean);
    if (!b.x.empty()) {
        // every published final number as a dashed level, named by its agent (the citation in
        // parentheses left out: the legend has room for short names)
        const char* colors[] = {"#d62728", "#2ca02c", "#9467bd", "#8c564b"};
        for (std::size_t k = 0; k < spec.paper.size() && k < 4; k++) {
            std::string name = spec.paper[k].agent;
            if (const std::size_t cut = name.find(" ("); cut != std::string::npos) name.resize(cut);
            SvgSeries s;
            s.label = name + " (paper)";
            s.color = colors[k];
            s.dashed = true;
            s.x = {b.x.front(), b.x.back()};
            s.y = {spec.paper[k].mean, spec.paper[k].mean};
            p.series.push_back(s);
        }
    }
    return svg_render({p}, 1, 640, 380);
}

}  // namespace hsac::apps
