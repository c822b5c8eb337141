#include "apps/curves.h"

#include <exception>

#include "apps/svg_plot.h"

namespace hsac::apps {

std::string run_curve_svg(const run::CsvTable& metrics, const std::string& env, std::uint64_t seed,
                          const char* success_label) {
    SvgPanel p;
    p.title = env + " (seed " + std::to_string(seed) + ")";
    p.xlabel = "env steps";
    p.ylabel = std::string("evaluation ") + (success_label ? success_label : "return");
    SvgSeries s;
    s.label = success_label ? success_label : "return";
    try {
        s.x = metrics.numbers("env_steps");
        s.y = metrics.numbers(success_label ? "eval_goal_rate" : "eval_return_mean");
    } catch (const std::exception&) {
        // rows the table cannot give as numbers: an empty plot rather than a failed run
        s.x.clear();
        s.y.clear();
    }
    p.series.push_back(s);
    return svg_render({p}, 1, 560, 340);
}

}  // namespace hsac::apps
