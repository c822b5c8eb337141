#include "apps/plot_trace.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "apps/cli.h"
#include "apps/svg.h"

namespace hsac::apps {

namespace {

using Json = nlohmann::json;

double cm(double v) {
    return std::round(v * 100.0) / 100.0;
}

Json rounded(const std::vector<float>& v) {
    Json a = Json::array();
    for (float x : v) a.push_back(cm(double(x)));
    return a;
}

// a numeric array field of j, finite, of length n (n < 0: any length ≥ 1)
std::vector<double> numbers(const Json& j, const char* key, long n, const std::string& where) {
    if (!j.contains(key) || !j[key].is_array())
        throw UsageError("plot: " + where + ": no array '" + key + "'");
    const Json& a = j[key];
    if ((n >= 0 && long(a.size()) != n) || (n < 0 && a.empty()))
        throw UsageError("plot: " + where + ": '" + key + "' has " + std::to_string(a.size()) + " values" +
                         (n >= 0 ? ", not " + std::to_string(n) : ""));
    std::vector<double> out;
    out.reserve(a.size());
    for (const Json& x : a) {
        if (!x.is_number() || !std::isfinite(x.get<double>()))
            throw UsageError("plot: " + where + ": '" + key + "' holds a value that is not a finite number");
        out.push_back(x.get<double>());
    }
    return out;
}

std::string string_field(const Json& j, const char* key) {
    return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

// a colour for t in [0, 1]: dark blue (slow) through teal and yellow-green to red (fast)
std::string ramp(double t) {
    static const double stops[5][3] = {
        {40, 40, 150}, {30, 140, 190}, {60, 180, 90}, {230, 200, 40}, {220, 40, 30}};
    t = std::clamp(t, 0.0, 1.0) * 4.0;
    const int k = std::min(3, int(t));
    const double f = t - k;
    char buf[16];
    std::snprintf(buf, sizeof buf, "#%02x%02x%02x", int(stops[k][0] + f * (stops[k + 1][0] - stops[k][0])),
                  int(stops[k][1] + f * (stops[k + 1][1] - stops[k][1])),
                  int(stops[k][2] + f * (stops[k + 1][2] - stops[k][2])));
    return buf;
}

std::string fixed(double v, int digits) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v);
    return buf;
}

struct Item {
    std::string name, caption;
    std::vector<double> cx, cy, x, y, value, flag;
    double half_width = 0;
};

Item read_item(const Json& j, std::size_t k) {
    const std::string where = "items[" + std::to_string(k) + "]";
    if (!j.is_object()) throw UsageError("plot: " + where + " is not an object");
    Item it;
    it.name = string_field(j, "name");
    if (!j.contains("course") || !j["course"].is_object())
        throw UsageError("plot: " + where + ": no 'course'");
    const Json& c = j["course"];
    it.cx = numbers(c, "x", -1, where + ".course");
    it.cy = numbers(c, "y", long(it.cx.size()), where + ".course");
    if (!c.contains("half_width") || !c["half_width"].is_number() || !(c["half_width"].get<double>() >= 0))
        throw UsageError("plot: " + where + ".course: no half_width ≥ 0");
    it.half_width = c["half_width"].get<double>();
    it.x = numbers(j, "x", -1, where);
    const long n = long(it.x.size());
    it.y = numbers(j, "y", n, where);
    it.value = numbers(j, "value", n, where);
    it.flag = numbers(j, "flag", n, where);
    // the caption from the item's row: how it ended and, when finished, its time
    if (j.contains("row") && j["row"].is_object()) {
        const Json& r = j["row"];
        const bool fin = r.value("finished", 0.0) > 0.5;
        it.caption = fin ? "finished in " + fixed(r.value("time_s", 0.0), 1) + " s"
                         : "did not finish (" + string_field(r, "outcome_name") + ")";
        if (r.contains("mean_speed")) it.caption += ", " + fixed(r.value("mean_speed", 0.0), 1) + " m/s";
    }
    return it;
}

// one item's panel in the w × h box at (x0, y0); speeds map to colours over [vmin, vmax]
void draw_item(SvgDoc& doc, const Item& it, double x0, double y0, double w, double h, double vmin,
               double vmax) {
    const double top = 34, pad = 8;
    doc.rect(x0 + 2, y0 + 2, w - 4, h - 4, {"#cccccc", 1, "white", 1, ""});
    doc.text(x0 + 10, y0 + 16, it.name, 12, "start", "black", true);
    doc.text(x0 + 10, y0 + 29, it.caption, 10, "start", "#444444");
    double lo_x = it.cx[0], hi_x = it.cx[0], lo_y = it.cy[0], hi_y = it.cy[0];
    for (std::size_t k = 0; k < it.cx.size(); k++) {
        lo_x = std::min(lo_x, it.cx[k]), hi_x = std::max(hi_x, it.cx[k]);
        lo_y = std::min(lo_y, it.cy[k]), hi_y = std::max(hi_y, it.cy[k]);
    }
    for (std::size_t k = 0; k < it.x.size(); k++) {
        lo_x = std::min(lo_x, it.x[k]), hi_x = std::max(hi_x, it.x[k]);
        lo_y = std::min(lo_y, it.y[k]), hi_y = std::max(hi_y, it.y[k]);
    }
    lo_x -= it.half_width, hi_x += it.half_width, lo_y -= it.half_width, hi_y += it.half_width;
    const double pw = w - 2 * pad, ph = h - top - pad;
    const double scale = std::min(pw / std::max(hi_x - lo_x, 1e-6), ph / std::max(hi_y - lo_y, 1e-6));
    const double ox = x0 + pad + 0.5 * (pw - scale * (hi_x - lo_x)),
                 oy = y0 + top + 0.5 * (ph + scale * (hi_y - lo_y));
    auto px = [&](double x) { return ox + scale * (x - lo_x); };
    auto py = [&](double y) { return oy - scale * (y - lo_y); };  // y up
    // points closer than a pixel to the last one kept add nothing but bytes
    auto thin = [](std::vector<std::pair<double, double>>& pts, double px_, double py_) {
        if (pts.empty() || std::hypot(px_ - pts.back().first, py_ - pts.back().second) >= 1.0)
            pts.push_back({px_, py_});
    };
    std::vector<std::pair<double, double>> road;
    for (std::size_t k = 0; k < it.cx.size(); k++) thin(road, px(it.cx[k]), py(it.cy[k]));
    if (road.back() != std::make_pair(px(it.cx.back()), py(it.cy.back())))
        road.push_back({px(it.cx.back()), py(it.cy.back())});
    doc.polyline(road, {"#dddddd", std::max(1.0, 2 * it.half_width * scale), "", 1, ""});
    doc.polyline(road, {"#999999", 0.6, "", 1, "3,3"});
    doc.circle(road.front().first, road.front().second, 3, {"black", 1, "white", 1, ""});
    doc.circle(road.back().first, road.back().second, 3, {"", 0, "black", 1, ""});
    // the driven line: one polyline per run of steps in the same of 16 colour bins
    const double span = std::max(vmax - vmin, 1e-9);
    const int bins = 16;
    auto bin = [&](std::size_t k) {
        return std::clamp(int((it.value[k] - vmin) / span * bins), 0, bins - 1);
    };
    std::size_t step = 1;
    while (step < it.x.size()) {
        const int b = bin(step);
        std::vector<std::pair<double, double>> run{{px(it.x[step - 1]), py(it.y[step - 1])}};
        while (step < it.x.size() && bin(step) == b) thin(run, px(it.x[step]), py(it.y[step])), step++;
        if (run.size() == 1) run.push_back({px(it.x[step - 1]), py(it.y[step - 1])});
        doc.polyline(run, {ramp((b + 0.5) / bins), 1.8, "", 1, ""});
    }
    for (std::size_t k = 0; k < it.x.size(); k++)
        if (it.flag[k] > 0.5) doc.circle(px(it.x[k]), py(it.y[k]), 2.2, {"", 0, "#d0008a", 0.85, ""});
}

}  // namespace

Json suite_trace_json(const envs::EnvSuiteReport& rep, const std::string& env, const std::string& paths,
                      const std::string& source) {
    Json j = {{"kind", "hsac-suite-trace"},
              {"version", 1},
              {"env", env},
              {"paths", paths},
              {"source", source},
              {"value_label", rep.value_label},
              {"flag_label", rep.flag_label}};
    Json summary = Json::object();
    for (const auto& [k, v] : rep.summary) summary[k] = v;
    j["summary"] = summary;
    Json items = Json::array();
    for (std::size_t i = 0; i < rep.traces.size() && i < rep.rows.size(); i++) {
        const envs::EnvSuiteTrace& t = rep.traces[i];
        Json row = Json::object();
        for (std::size_t c = 0; c < rep.columns.size(); c++) row[rep.columns[c]] = rep.rows[i][c];
        if (i < rep.outcomes.size()) row["outcome_name"] = rep.outcomes[i];
        Json flags = Json::array();
        for (std::uint8_t f : t.flag) flags.push_back(int(f));
        items.push_back(
            {{"name", rep.item_names[i]},
             {"row", row},
             {"course",
              {{"x", rounded(t.course_x)}, {"y", rounded(t.course_y)}, {"half_width", t.course_half_width}}},
             {"x", rounded(t.x)},
             {"y", rounded(t.y)},
             {"value", rounded(t.value)},
             {"flag", flags}});
    }
    j["items"] = items;
    return j;
}

std::string plot_trace_svg(const Json& trace, const std::string& path) {
    if (!trace.is_object() || string_field(trace, "kind") != "hsac-suite-trace")
        throw UsageError("plot: '" + path + "' is not a suite trace (hsac eval --paths WHICH --trace FILE)");
    if (trace.value("version", 0) != 1)
        throw UsageError("plot: '" + path + "': trace version " + trace.value("version", Json()).dump() +
                         " (this hsac reads 1)");
    if (!trace.contains("items") || !trace["items"].is_array() || trace["items"].empty())
        throw UsageError("plot: '" + path + "': no items");
    std::vector<Item> items;
    for (std::size_t k = 0; k < trace["items"].size(); k++) items.push_back(read_item(trace["items"][k], k));
    double vmin = 0, vmax = 0;
    for (const Item& it : items)
        for (double v : it.value) vmax = std::max(vmax, v);
    const int cols = std::min<int>(4, int(items.size()));
    const int rows = (int(items.size()) + cols - 1) / cols;
    const double pw = 330, ph = 300, head = 70;
    SvgDoc doc(cols * pw, head + rows * ph);
    std::string title = string_field(trace, "env") + ", paths " + string_field(trace, "paths");
    if (!string_field(trace, "source").empty()) title += ": " + string_field(trace, "source");
    doc.text(10, 20, title, 14, "start", "black", true);
    std::string sum;
    if (trace.contains("summary") && trace["summary"].is_object())
        for (auto it = trace["summary"].begin(); it != trace["summary"].end(); ++it)
            if (it->is_number())
                sum += (sum.empty() ? "" : ", ") + it.key() + " " + fixed(it->get<double>(), 3);
    doc.text(10, 38, sum, 10, "start", "#444444");
    // the colour bar and the mark's legend
    const double bx = 10, by = 50, bw = 200;
    for (int k = 0; k < 50; k++)
        doc.rect(bx + k * bw / 50, by, bw / 50 + 0.5, 10, {"", 0, ramp(k / 49.0), 1, ""});
    doc.text(bx, by + 20, fixed(vmin, 0), 9);
    doc.text(bx + bw, by + 20, fixed(vmax, 1), 9, "end");
    doc.text(bx + bw + 8, by + 9, string_field(trace, "value_label"), 10);
    doc.circle(bx + bw + 150, by + 5, 3, {"", 0, "#d0008a", 0.85, ""});
    doc.text(bx + bw + 158, by + 9, string_field(trace, "flag_label"), 10);
    for (std::size_t k = 0; k < items.size(); k++)
        draw_item(doc, items[k], double(k % std::size_t(cols)) * pw,
                  head + double(k / std::size_t(cols)) * ph, pw, ph, vmin, vmax);
    return doc.str();
}

}  // namespace hsac::apps
