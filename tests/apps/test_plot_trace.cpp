#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/plot_trace.h"
#include "envs/registry.h"
#include "tests/support/catch.h"

#include <nlohmann/json.hpp>

namespace ha = hsac::apps;
namespace he = hsac::envs;

namespace {

// two items: a finished drive along a square-ish course with hand-brake steps, and one that ended
// off the road after two steps
he::EnvSuiteReport report() {
    he::EnvSuiteReport rep;
    rep.columns = {"finished", "time_s", "mean_speed"};
    rep.item_names = {"a", "b"};
    rep.outcomes = {"finished", "off_road"};
    rep.rows = {{1, 12.5, 20}, {0, 0, 3}};
    rep.value_label = "speed (m/s)";
    rep.flag_label = "hand brake on";
    he::EnvSuiteTrace t;
    t.course_x = {0, 50, 50, 0};
    t.course_y = {0, 0, 50, 50};
    t.course_half_width = 3.5;
    for (int k = 0; k <= 40; k++) {
        t.x.push_back(float(k < 20 ? 2.5 * k : 50));
        t.y.push_back(float(k < 20 ? 0.123456 : 2.5 * (k - 20)));
        t.value.push_back(float(k));
        t.flag.push_back(k >= 18 && k <= 22 ? 1 : 0);
    }
    he::EnvSuiteTrace u = t;
    u.x.resize(3), u.y.resize(3), u.value.resize(3), u.flag.resize(3);
    rep.traces = {t, u};
    return rep;
}

std::size_t count(const std::string& s, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) n++;
    return n;
}

}  // namespace

TEST_CASE("a suite trace keeps every item's course, line, values and flags, rounded to cm", "[apps][plot]") {
    const nlohmann::json j = ha::suite_trace_json(report(), "drive", "test", "runs/x/checkpoints/latest.bin");
    CHECK(j["kind"] == "hsac-suite-trace");
    CHECK(j["version"] == 1);
    REQUIRE(j["items"].size() == 2);
    const auto& a = j["items"][0];
    CHECK(a["name"] == "a");
    CHECK(a["row"]["time_s"] == 12.5);
    CHECK(a["row"]["outcome_name"] == "finished");
    CHECK(a["course"]["half_width"] == 3.5);
    CHECK(a["x"].size() == 41);
    CHECK(a["y"][0].get<double>() == 0.12);
    CHECK(a["flag"][20] == 1);
    CHECK(j["items"][1]["x"].size() == 3);
}

TEST_CASE("the trace picture has one panel per item, the flags marked, the line coloured", "[apps][plot]") {
    const nlohmann::json j = ha::suite_trace_json(report(), "drive", "test", "src");
    const std::string svg = ha::plot_trace_svg(j, "t.json");
    CHECK(svg.find("<svg") != std::string::npos);
    CHECK(svg.find(">a<") != std::string::npos);
    CHECK(svg.find(">b<") != std::string::npos);
    CHECK(svg.find("finished in 12.5 s") != std::string::npos);
    CHECK(svg.find("did not finish (off_road)") != std::string::npos);
    // five flagged points in item a, none in b's first three, plus the legend's mark
    CHECK(count(svg, "#d0008a") == 5 + 1);
    // speeds 0..40 over 16 colour bins: several colours of runs, not one line per step
    const std::size_t lines = count(svg, "<polyline");
    CHECK(lines > 2 * 2 + 8);
    CHECK(lines < 2 * 2 + 41);
}

TEST_CASE("a malformed trace is refused naming the field", "[apps][plot]") {
    const nlohmann::json good = ha::suite_trace_json(report(), "drive", "test", "src");
    auto refused = [&](nlohmann::json j, const std::string& what) {
        try {
            ha::plot_trace_svg(j, "t.json");
            FAIL("accepted a trace with " << what);
        } catch (const ha::UsageError& e) {
            INFO(e.what());
            CHECK(std::string(e.what()).find(what) != std::string::npos);
        }
    };
    nlohmann::json j = good;
    j["kind"] = "other";
    refused(j, "not a suite trace");
    j = good;
    j["version"] = 2;
    refused(j, "version 2");
    j = good;
    j["items"] = nlohmann::json::array();
    refused(j, "no items");
    j = good;
    j["items"][1]["y"].erase(0);
    refused(j, "items[1]: 'y' has 2 values, not 3");
    j = good;
    j["items"][0]["value"][4] = "fast";
    refused(j, "items[0]: 'value' holds a value that is not a finite number");
    j = good;
    j["items"][0]["course"].erase("half_width");
    refused(j, "items[0].course: no half_width");
    j = good;
    j["items"][0].erase("flag");
    refused(j, "items[0]: no array 'flag'");
}
