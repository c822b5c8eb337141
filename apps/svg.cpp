#include "apps/svg.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace hsac::apps {

namespace {

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    return buf;
}

std::string num2(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", v);
    return buf;
}

std::string style_attrs(const SvgStyle& s) {
    std::string a = " stroke=\"" + (s.stroke.empty() ? std::string("none") : svg_escape(s.stroke)) + "\"";
    a += " stroke-width=\"" + num(s.stroke_width) + "\"";
    a += " fill=\"" + (s.fill.empty() ? std::string("none") : svg_escape(s.fill)) + "\"";
    if (s.opacity < 1.0) a += " opacity=\"" + num2(s.opacity) + "\"";
    if (!s.dash.empty()) a += " stroke-dasharray=\"" + svg_escape(s.dash) + "\"";
    return a;
}

}  // namespace

std::string svg_escape(const std::string& s) {
    std::string out;
    for (const char c : s) {
        switch (c) {
            case '&':
                out += "&amp;";
                break;
            case '<':
                out += "&lt;";
                break;
            case '>':
                out += "&gt;";
                break;
            case '"':
                out += "&quot;";
                break;
            default:
                out += c;
        }
    }
    return out;
}

void SvgDoc::rect(double x, double y, double w, double h, const SvgStyle& s) {
    body_ += "<rect x=\"" + num(x) + "\" y=\"" + num(y) + "\" width=\"" + num(w) + "\" height=\"" + num(h) +
             "\"" + style_attrs(s) + "/>\n";
}

void SvgDoc::line(double x1, double y1, double x2, double y2, const SvgStyle& s) {
    body_ += "<line x1=\"" + num(x1) + "\" y1=\"" + num(y1) + "\" x2=\"" + num(x2) + "\" y2=\"" + num(y2) +
             "\"" + style_attrs(s) + "/>\n";
}

void SvgDoc::polyline(const std::vector<std::pair<double, double>>& pts, const SvgStyle& s, bool closed) {
    body_ += closed ? "<polygon points=\"" : "<polyline points=\"";
    for (const auto& [x, y] : pts) body_ += num(x) + "," + num(y) + " ";
    body_ += "\"" + style_attrs(s) + "/>\n";
}

void SvgDoc::path(const std::string& d, const SvgStyle& s) {
    if (d.empty()) return;
    body_ += "<path d=\"" + d + "\"" + style_attrs(s) + "/>\n";
}

void SvgDoc::circle(double cx, double cy, double r, const SvgStyle& s) {
    body_ += "<circle cx=\"" + num(cx) + "\" cy=\"" + num(cy) + "\" r=\"" + num(r) + "\"" + style_attrs(s) +
             "/>\n";
}

void SvgDoc::text(double x, double y, const std::string& str, double size, const std::string& anchor,
                  const std::string& fill, bool bold, double rotate_deg) {
    body_ += "<text x=\"" + num(x) + "\" y=\"" + num(y) + "\" font-size=\"" + num(size) +
             "\" text-anchor=\"" + svg_escape(anchor) + "\" fill=\"" + svg_escape(fill) + "\"" +
             (bold ? " font-weight=\"bold\"" : "") +
             (rotate_deg != 0 ? " transform=\"rotate(" + num(rotate_deg) + " " + num(x) + " " + num(y) + ")\""
                              : "") +
             ">" + svg_escape(str) + "</text>\n";
}

void SvgDoc::clip_begin(double x, double y, double w, double h) {
    const std::string id = "clip" + std::to_string(clips_++);
    body_ += "<clipPath id=\"" + id + "\"><rect x=\"" + num(x) + "\" y=\"" + num(y) + "\" width=\"" + num(w) +
             "\" height=\"" + num(h) + "\"/></clipPath>\n<g clip-path=\"url(#" + id + ")\">\n";
}

void SvgDoc::clip_end() {
    body_ += "</g>\n";
}

std::string SvgDoc::str() const {
    return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" +
           num(width_) + "\" height=\"" + num(height_) + "\" viewBox=\"0 0 " + num(width_) + " " +
           num(height_) +
           "\" font-family=\"DejaVu Sans, Arial, sans-serif\">\n<rect width=\"100%\" height=\"100%\" "
           "fill=\"" +
           svg_escape(background_) + "\"/>\n" + body_ + "</svg>\n";
}

std::string svg_contour_path(const std::vector<double>& f, int nx, int ny, double level, double px0,
                             double dpx, double py0, double dpy) {
    std::string d;
    // crossing point on the edge between grid points a and b (values fa, fb)
    auto cross = [&](double ia, double ja, double ib, double jb, double fa, double fb) {
        const double t = (level - fa) / (fb - fa);
        return std::pair<double, double>{px0 + (ia + t * (ib - ia)) * dpx, py0 + (ja + t * (jb - ja)) * dpy};
    };
    for (int j = 0; j + 1 < ny; j++) {
        for (int i = 0; i + 1 < nx; i++) {
            const double f00 = f[std::size_t(j) * nx + i], f10 = f[std::size_t(j) * nx + i + 1];
            const double f01 = f[std::size_t(j + 1) * nx + i], f11 = f[std::size_t(j + 1) * nx + i + 1];
            // crossings on the four edges, in the order bottom, right, top, left
            std::pair<double, double> pts[4];
            int n = 0;
            if ((f00 < level) != (f10 < level)) pts[n++] = cross(i, j, i + 1, j, f00, f10);
            if ((f10 < level) != (f11 < level)) pts[n++] = cross(i + 1, j, i + 1, j + 1, f10, f11);
            if ((f11 < level) != (f01 < level)) pts[n++] = cross(i + 1, j + 1, i, j + 1, f11, f01);
            if ((f01 < level) != (f00 < level)) pts[n++] = cross(i, j + 1, i, j, f01, f00);
            // 2 crossings: one segment; 4 (a saddle): pair them in edge order
            for (int k = 0; k + 1 < n; k += 2)
                d += "M" + num(pts[k].first) + "," + num(pts[k].second) + "L" + num(pts[k + 1].first) + "," +
                     num(pts[k + 1].second);
        }
    }
    return d;
}

// ---------------------------------------------------------------- the panel layer

namespace {

constexpr const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                    "#9467bd", "#8c564b", "#17becf"};
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kLegendFont = 10, kLegendRow = 14, kCharW = 6.0, kSwatchW = 22;

// one axis: [lo, hi] in axis units (log10 of the value on a log axis), mapped onto [p_lo, p_hi] pixels
struct Axis {
    double lo = 0, hi = 1;
    bool log = false;
    double p_lo = 0, p_hi = 1;

    // a data value in axis units; NaN where it cannot be drawn
    double unit(double v) const {
        if (!std::isfinite(v) || (log && v <= 0)) return kNaN;
        return log ? std::log10(v) : v;
    }

    // a data value in pixels; NaN where it cannot be drawn
    double px(double v) const { return p_lo + (unit(v) - lo) / (hi - lo) * (p_hi - p_lo); }
};

// the data range of the x (or y, with the bands) values in axis units, NaN bounds where set
void axis_fit(Axis& a, const SvgPanel& p, bool is_x, double set_lo, double set_hi) {
    double mn = std::numeric_limits<double>::infinity(), mx = -mn;
    auto take = [&](const std::vector<double>& v) {
        for (double e : v) {
            const double u = a.unit(e);
            if (std::isfinite(u)) mn = std::min(mn, u), mx = std::max(mx, u);
        }
    };
    for (const auto& s : p.series) {
        if (is_x) {
            take(s.x);
        } else {
            take(s.y), take(s.lo), take(s.hi);
        }
    }
    if (!std::isfinite(mn)) mn = 0, mx = 1;
    if (mn == mx) {
        const double pad = a.log ? 0.5 : std::max(0.5, 0.1 * std::fabs(mn));
        mn -= pad, mx += pad;
    } else if (!is_x) {
        const double pad = 0.05 * (mx - mn);
        mn -= pad, mx += pad;
    }
    const double lo = a.unit(set_lo), hi = a.unit(set_hi);
    a.lo = std::isfinite(lo) ? lo : mn;
    a.hi = std::isfinite(hi) ? hi : mx;
    if (a.hi <= a.lo) a.hi = a.lo + 1;
}

// "nice" tick step covering span with about n ticks
double nice_step(double span, int n) {
    const double raw = span / n, mag = std::pow(10.0, std::floor(std::log10(raw))), f = raw / mag;
    return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * mag;
}

// a tick's text: thousands as "40k" and millions as "1.5M" when the axis reaches them, decimals
// as the step needs (no "-0", no "4e+04")
std::string tick_label(double v, double step, double axis_max) {
    if (std::fabs(v) < 1e-9 * step) v = 0;
    const double div = axis_max >= 1e6 ? 1e6 : axis_max >= 1e4 ? 1e3 : 1;
    const char* suffix = div == 1e6 ? "M" : div == 1e3 ? "k" : "";
    char buf[32];
    if (v != 0 && std::fabs(v) < 1e-4 && div == 1) {
        std::snprintf(buf, sizeof buf, "%.2g", v);
    } else {
        const int decimals = std::clamp(int(-std::floor(std::log10(step / div) + 1e-9)), 0, 6);
        std::snprintf(buf, sizeof buf, "%.*f%s", decimals, v / div, v == 0 ? "" : suffix);
    }
    return buf;
}

struct Tick {
    double value;  // in data units
    std::string label;
};

std::vector<Tick> axis_ticks(const Axis& a, int n) {
    std::vector<Tick> t;
    auto add_linear = [&](double lo, double hi, bool positive_only) {
        const double step = nice_step(hi - lo, n), top = std::max(std::fabs(lo), std::fabs(hi));
        for (double k = std::ceil(lo / step - 1e-9); k * step <= hi + 1e-9 * step; k++)
            if (!positive_only || k > 0) t.push_back({k * step, tick_label(k * step, step, top)});
    };
    if (!a.log) {
        add_linear(a.lo, a.hi, false);
        return t;
    }
    const double span = a.hi - a.lo;
    if (span < 0.6) {  // less than a factor of 4: plain steps between the values
        add_linear(std::pow(10.0, a.lo), std::pow(10.0, a.hi), true);
        return t;
    }
    // decades, with 2 and 5 between them when the axis spans less than two decades
    const int every = std::max(1, int(std::ceil(span / 6)));
    for (int e = int(std::floor(a.lo)); e <= int(std::ceil(a.hi)); e++) {
        for (const double m : {1.0, 2.0, 5.0}) {
            if ((m != 1 && span >= 2) || (m == 1 && e % every != 0)) continue;
            const double v = m * std::pow(10.0, e), u = std::log10(v);
            if (u < a.lo - 1e-9 || u > a.hi + 1e-9) continue;
            char buf[32];
            std::snprintf(buf, sizeof buf, "%g", v);
            t.push_back({v, v < 1e-3 ? buf : tick_label(v, std::pow(10.0, e), v)});
        }
    }
    return t;
}

// the legend above the plot area: entries left to right, wrapped to the width
struct LegendItem {
    std::string text, color;
    bool dashed = false, band = false, note = false;
    double x = 0;
    int row = 0;
};

std::vector<LegendItem> legend_layout(const SvgPanel& p, const std::vector<std::string>& colors, double width,
                                      int& rows) {
    std::vector<LegendItem> items;
    for (std::size_t k = 0; k < p.series.size(); k++) {
        const SvgSeries& s = p.series[k];
        if (!s.label.empty()) items.push_back({s.label, colors[k], s.dashed, !s.lo.empty(), false});
    }
    for (const auto& n : p.notes) items.push_back({n, "#666", false, false, true});
    double x = 0;
    rows = items.empty() ? 0 : 1;
    for (auto& it : items) {
        const double w = (it.note ? 0 : kSwatchW + 4) + kCharW * double(it.text.size()) + 14;
        if (x > 0 && x + w > width) x = 0, rows++;
        it.x = x, it.row = rows - 1;
        x += w;
    }
    return items;
}

// runs of consecutive drawable points: [begin, end) index pairs
std::vector<std::pair<std::size_t, std::size_t>> drawable_runs(std::size_t n, const std::vector<double>& px,
                                                               const std::vector<double>& py) {
    std::vector<std::pair<std::size_t, std::size_t>> runs;
    for (std::size_t k = 0; k < n;) {
        if (!std::isfinite(px[k]) || !std::isfinite(py[k])) {
            k++;
            continue;
        }
        std::size_t e = k;
        while (e < n && std::isfinite(px[e]) && std::isfinite(py[e])) e++;
        runs.emplace_back(k, e);
        k = e;
    }
    return runs;
}

void draw_series(SvgDoc& doc, const SvgSeries& s, const std::string& color, const Axis& ax, const Axis& ay) {
    const std::size_t n = std::min(s.x.size(), s.y.size());
    std::vector<double> px(n), py(n);
    for (std::size_t k = 0; k < n; k++) px[k] = ax.px(s.x[k]), py[k] = ay.px(s.y[k]);
    if (s.lo.size() == n && s.hi.size() == n) {
        std::vector<double> plo(n), phi(n);
        for (std::size_t k = 0; k < n; k++) {
            plo[k] = ay.px(s.lo[k]), phi[k] = ay.px(s.hi[k]);
            if (!std::isfinite(phi[k])) plo[k] = kNaN;  // a band point needs both ends
        }
        for (const auto& [b, e] : drawable_runs(n, px, plo)) {
            std::vector<std::pair<double, double>> pts;
            for (std::size_t k = b; k < e; k++) pts.emplace_back(px[k], phi[k]);
            for (std::size_t k = e; k-- > b;) pts.emplace_back(px[k], plo[k]);
            doc.polyline(pts, {"", 0, color, 0.18, ""}, true);
        }
    }
    const SvgStyle line{color, 1.8, "", 1.0, s.dashed ? "5,3" : ""}, dot{"", 0, color, 1.0, ""};
    for (const auto& [b, e] : drawable_runs(n, px, py)) {
        if (e - b > 1) {
            std::vector<std::pair<double, double>> pts;
            for (std::size_t k = b; k < e; k++) pts.emplace_back(px[k], py[k]);
            doc.polyline(pts, line);
        }
        if (s.markers || e - b == 1)
            for (std::size_t k = b; k < e; k++) doc.circle(px[k], py[k], 2.2, dot);
    }
}

void draw_legend(SvgDoc& doc, const std::vector<LegendItem>& items, double x0, double y0) {
    for (const auto& it : items) {
        const double x = x0 + it.x, y = y0 + kLegendRow * it.row;
        double tx = x;
        if (!it.note) {
            if (it.band) doc.rect(x, y - 8, kSwatchW, 8, {"", 0, it.color, 0.18, ""});
            doc.line(x, y - 4, x + kSwatchW, y - 4, {it.color, 2, "", 1.0, it.dashed ? "5,3" : ""});
            tx += kSwatchW + 4;
        }
        doc.text(tx, y, it.text, kLegendFont, "start", it.note ? "#666" : "#000");
    }
}

}  // namespace

SvgPanel::SvgPanel() : xmin(kNaN), xmax(kNaN), ymin(kNaN), ymax(kNaN) {}

void svg_draw_panel(SvgDoc& doc, const SvgPanel& p, double ox, double oy, double w, double h) {
    const double ml = 62, mr = 22, mb = 42;
    std::vector<std::string> colors;
    int palette_k = 0;
    for (const auto& s : p.series) colors.push_back(s.color.empty() ? kPalette[palette_k++ % 7] : s.color);
    int legend_rows = 0;
    const auto legend = legend_layout(p, colors, w - ml - mr, legend_rows);
    const double mt = 28 + kLegendRow * legend_rows;
    const double pw = w - ml - mr, ph = std::max(20.0, h - mt - mb);
    Axis ax, ay;
    ay.log = p.log_y;
    axis_fit(ax, p, true, p.xmin, p.xmax);
    axis_fit(ay, p, false, p.ymin, p.ymax);
    ax.p_lo = ox + ml, ax.p_hi = ox + ml + pw;
    ay.p_lo = oy + mt + ph, ay.p_hi = oy + mt;

    doc.rect(ox + ml, oy + mt, pw, ph, {"#444", 1, "white", 1.0, ""});
    doc.text(ox + ml + pw / 2, oy + 17, p.title, 13, "middle", "#000", true);
    draw_legend(doc, legend, ox + ml, oy + 28 + kLegendRow - 3);
    const SvgStyle grid{"#ddd", 1, "", 1.0, ""};
    for (const Tick& t : axis_ticks(ax, 5)) {
        const double x = ax.px(t.value);
        doc.line(x, oy + mt, x, oy + mt + ph, grid);
        doc.text(x, oy + mt + ph + 14, t.label, 10, "middle");
    }
    for (const Tick& t : axis_ticks(ay, 5)) {
        const double y = ay.px(t.value);
        doc.line(ox + ml, y, ox + ml + pw, y, grid);
        doc.text(ox + ml - 4, y + 3, t.label, 10, "end");
    }
    doc.text(ox + ml + pw / 2, oy + h - 10, p.xlabel, 11, "middle");
    doc.text(ox + 14, oy + mt + ph / 2, p.ylabel + (p.log_y ? " (log)" : ""), 11, "middle", "black", false,
             -90);
    doc.clip_begin(ox + ml - 3, oy + mt - 3, pw + 6, ph + 6);  // room for the dots on the edges
    for (std::size_t k = 0; k < p.series.size(); k++) draw_series(doc, p.series[k], colors[k], ax, ay);
    doc.clip_end();
    doc.rect(ox + ml, oy + mt, pw, ph, {"#444", 1, "", 1.0, ""});  // the frame over the data's edges
}

std::string svg_render(const std::vector<SvgPanel>& panels, int cols, int panel_w, int panel_h,
                       const std::string& title) {
    cols = std::max(1, cols);
    const int rows = (int(panels.size()) + cols - 1) / cols;
    const double top = title.empty() ? 0 : 30;
    const double W = double(cols * panel_w), H = double(rows * panel_h) + top;
    SvgDoc doc(W, std::max(H, top + 10), "#fafafa");
    if (!title.empty()) doc.text(W / 2, 20, title, 15, "middle", "#000", true);
    for (std::size_t k = 0; k < panels.size(); k++)
        svg_draw_panel(doc, panels[k], double(int(k) % cols * panel_w), top + double(int(k) / cols * panel_h),
                       panel_w, panel_h);
    return doc.str();
}

}  // namespace hsac::apps
