#include <cmath>
#include <string>
#include <vector>

#include "apps/plot.h"
#include "run/csv.h"
#include "tests/support/catch.h"

namespace ha = hsac::apps;
namespace hr = hsac::run;

namespace {

std::vector<std::string> titles(const std::vector<ha::SvgPanel>& panels) {
    std::vector<std::string> t;
    for (const auto& p : panels) t.push_back(p.title);
    return t;
}

const ha::SvgPanel& find(const std::vector<ha::SvgPanel>& panels, const std::string& title) {
    for (const auto& p : panels)
        if (p.title == title) return p;
    FAIL("no panel '" << title << "'");
    return panels.front();
}

}  // namespace

TEST_CASE("a run's panels follow its columns, by name", "[apps][plot]") {
    // columns in an unusual order, a success column that is empty, no target columns
    const hr::CsvTable t = hr::csv_parse(
        "alpha_c,env_steps,eval_return_mean,eval_return_std,eval_goal_rate,alpha_d,entropy_d,entropy_c,"
        "critic_loss,actor_loss,freq_0,freq_1,log_std_0\n"
        "0.2,1000,1,0.5,,0.1,0.9,-1,0.01,-0.2,0.5,0.5,-1\n"
        "0.1,2000,2,0.5,,0.05,0.8,-1.1,0.02,-0.3,0.4,0.6,-1.2\n",
        "m.csv");
    const auto panels = ha::plot_run_panels(t);
    CHECK(titles(panels) == std::vector<std::string>{"return", "discrete entropy", "continuous entropy",
                                                     "temperatures", "critic loss", "actor loss",
                                                     "choice frequency (training)", "mean log-std per head"});
    const ha::SvgPanel& ret = find(panels, "return");
    REQUIRE(ret.series.size() == 2);
    CHECK(ret.series[0].y == std::vector<double>{1, 2});
    CHECK(ret.series[0].lo == std::vector<double>{0.5, 1.5});  // mean ± std
    CHECK(ret.series[0].hi == std::vector<double>{1.5, 2.5});
    CHECK(ret.series[0].x == std::vector<double>{1000, 2000});
    CHECK(find(panels, "temperatures").series[1].y ==
          std::vector<double>{0.2, 0.1});  // alpha_c, not column 0
    CHECK(find(panels, "temperatures").log_y);
    CHECK(find(panels, "critic loss").log_y);
    CHECK(find(panels, "choice frequency (training)").series.size() == 2);
    CHECK(find(panels, "choice frequency (training)").series[1].label == "action 1");
    // the targets are absent: no dashed line, a note instead, never an error
    const ha::SvgPanel& ent = find(panels, "discrete entropy");
    CHECK(ent.series.size() == 1);
    CHECK(ent.notes == std::vector<std::string>{"no target_entropy_d column"});
}

TEST_CASE("target columns are dashed lines; a success column with values gets its panel", "[apps][plot]") {
    const hr::CsvTable t = hr::csv_parse(
        "env_steps,eval_return_mean,eval_goal_rate,entropy_d,target_entropy_d,entropy_c,target_entropy_c\n"
        "1000,1,0.25,0.9,0.5,-1,\n"
        "2000,,0.5,0.8,0.5,-1.1,\n"
        "3000,3,,0.7,0.5,-1.2,\n",
        "m.csv");
    const auto panels = ha::plot_run_panels(t);
    CHECK(titles(panels) == std::vector<std::string>{"return", "evaluation success rate", "discrete entropy",
                                                     "continuous entropy"});
    const ha::SvgPanel& ent = find(panels, "discrete entropy");
    REQUIRE(ent.series.size() == 2);
    CHECK(ent.series[1].dashed);
    CHECK(ent.series[1].y == std::vector<double>{0.5, 0.5, 0.5});
    CHECK(ent.notes.empty());
    CHECK(find(panels, "continuous entropy").notes == std::vector<std::string>{"target_entropy_c is empty"});
    // the empty cell is a gap in the drawing, not a zero
    const std::string svg = ha::plot_run_svg(t, "run <1>");
    CHECK(svg.find("run &lt;1&gt;") != std::string::npos);
    CHECK(svg.find("nan") == std::string::npos);
    CHECK(svg.find(">discrete entropy</text>") != std::string::npos);
    CHECK(svg.find(">temperatures</text>") == std::string::npos);
}

TEST_CASE("rows without policy actions are gaps in the collapse monitor", "[apps][plot]") {
    const hr::CsvTable t = hr::csv_parse(
        "env_steps,freq_0,freq_1,log_std_0\n"
        "1000,0,0,0\n"
        "2000,0.3,0.7,-1\n",
        "m.csv");
    const auto panels = ha::plot_run_panels(t);
    REQUIRE(panels.size() == 2);
    CHECK(std::isnan(panels[0].series[0].y[0]));
    CHECK(panels[0].series[0].y[1] == 0.3);
    CHECK(std::isnan(panels[1].series[0].y[0]));
    CHECK(panels[1].series[0].y[1] == -1);
}

TEST_CASE("plot_run_svg: no rows is a note, a table without env_steps or with bad cells is refused",
          "[apps][plot]") {
    const std::string empty = ha::plot_run_svg(hr::csv_parse("env_steps,eval_return_mean\n", "e.csv"), "t");
    CHECK(empty.find("no evaluations") != std::string::npos);
    CHECK_THROWS_WITH(ha::plot_run_svg(hr::csv_parse("steps,x\n1,2\n", "m.csv"), "t"),
                      Catch::Contains("m.csv") && Catch::Contains("env_steps"));
    CHECK_THROWS_WITH(ha::plot_run_svg(hr::csv_parse("env_steps,alpha_d\n1,high\n", "m.csv"), "t"),
                      Catch::Contains("m.csv") && Catch::Contains("alpha_d"));
}
