#include "apps/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace hsac::apps {

namespace {

constexpr const char* kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                    "#9467bd", "#8c564b", "#17becf"};

std::string esc(const std::string& s) {
    std::string o;
    for (char c : s) {
        if (c == '<') {
            o += "&lt;";
        } else if (c == '>') {
            o += "&gt;";
        } else if (c == '&') {
            o += "&amp;";
        } else {
            o += c;
        }
    }
    return o;
}

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    return buf;
}

std::string tick_label(double v) {
    char buf[32];
    if (v == 0) v = 0;  // -0 (ceil of a small negative ratio) prints as "-0"
    const double a = std::fabs(v);
    if (a >= 1e4 && a < 1e7) {
        std::snprintf(buf, sizeof buf, "%gk", v / 1e3);  // env-step axes: 40k, not 4e+04
    } else if (a >= 1e3 && a < 1e4) {
        std::snprintf(buf, sizeof buf, "%g", v);  // 1500, not 1.5e+03
    } else if (a != 0 && (a >= 1e7 || a < 1e-2)) {
        std::snprintf(buf, sizeof buf, "%.1e", v);
    } else {
        std::snprintf(buf, sizeof buf, "%.3g", v);
    }
    return buf;
}

// "nice" tick step covering span with about n ticks
double nice_step(double span, int n) {
    const double raw = span / n, mag = std::pow(10.0, std::floor(std::log10(raw))), f = raw / mag;
    return (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * mag;
}

void fit_range(double& lo, double& hi, bool is_x, const SvgPanel& p) {
    if (!std::isnan(lo) && !std::isnan(hi)) return;
    double a = std::numeric_limits<double>::infinity(), b = -a;
    for (const auto& s : p.series) {
        const auto& v = is_x ? s.x : s.y;
        for (double e : v)
            if (std::isfinite(e)) a = std::min(a, e), b = std::max(b, e);
        if (!is_x) {
            for (double e : s.lo)
                if (std::isfinite(e)) a = std::min(a, e);
            for (double e : s.hi)
                if (std::isfinite(e)) b = std::max(b, e);
        }
    }
    if (!std::isfinite(a)) a = 0, b = 1;
    if (a == b) a -= 0.5, b += 0.5;
    if (std::isnan(lo)) lo = a - (is_x ? 0 : 0.05 * (b - a));
    if (std::isnan(hi)) hi = b + (is_x ? 0 : 0.05 * (b - a));
}

void render_panel(std::ostringstream& os, const SvgPanel& p, int cid, double ox, double oy, int w, int h) {
    const double ml = 62, mr = 12, mt = 26, mb = 42;
    const double pw = w - ml - mr, ph = h - mt - mb;
    double x0 = p.xmin, x1 = p.xmax, y0 = p.ymin, y1 = p.ymax;
    fit_range(x0, x1, true, p);
    fit_range(y0, y1, false, p);
    auto X = [&](double v) { return ox + ml + (v - x0) / (x1 - x0) * pw; };
    auto Y = [&](double v) { return oy + mt + (1 - (v - y0) / (y1 - y0)) * ph; };
    os << "<rect x='" << num(ox + ml) << "' y='" << num(oy + mt) << "' width='" << num(pw) << "' height='"
       << num(ph) << "' fill='white' stroke='#444'/>\n";
    os << "<text x='" << num(ox + ml + pw / 2) << "' y='" << num(oy + 17)
       << "' text-anchor='middle' font-size='13' font-weight='bold'>" << esc(p.title) << "</text>\n";
    // ticks and grid
    const double xs = nice_step(x1 - x0, 5), ys = nice_step(y1 - y0, 5);
    for (double t = std::ceil(x0 / xs) * xs; t <= x1 + 1e-9 * xs; t += xs) {
        os << "<line x1='" << num(X(t)) << "' y1='" << num(oy + mt) << "' x2='" << num(X(t)) << "' y2='"
           << num(oy + mt + ph) << "' stroke='#ddd'/>";
        os << "<text x='" << num(X(t)) << "' y='" << num(oy + mt + ph + 14)
           << "' text-anchor='middle' font-size='10'>" << tick_label(t) << "</text>\n";
    }
    for (double t = std::ceil(y0 / ys) * ys; t <= y1 + 1e-9 * ys; t += ys) {
        os << "<line x1='" << num(ox + ml) << "' y1='" << num(Y(t)) << "' x2='" << num(ox + ml + pw)
           << "' y2='" << num(Y(t)) << "' stroke='#ddd'/>";
        os << "<text x='" << num(ox + ml - 4) << "' y='" << num(Y(t) + 3)
           << "' text-anchor='end' font-size='10'>" << tick_label(t) << "</text>\n";
    }
    os << "<text x='" << num(ox + ml + pw / 2) << "' y='" << num(oy + h - 8)
       << "' text-anchor='middle' font-size='11'>" << esc(p.xlabel) << "</text>\n";
    os << "<text transform='translate(" << num(ox + 14) << "," << num(oy + mt + ph / 2)
       << ") rotate(-90)' text-anchor='middle' font-size='11'>" << esc(p.ylabel) << "</text>\n";
    // clip the data to the plot area (cid: the panel's index, unique within one document)
    os << "<clipPath id='c" << cid << "'><rect x='" << num(ox + ml) << "' y='" << num(oy + mt) << "' width='"
       << num(pw) << "' height='" << num(ph) << "'/></clipPath>\n<g clip-path='url(#c" << cid << ")'>\n";
    int color_k = 0;
    for (const auto& s : p.series) {
        const std::string col = s.color.empty() ? kPalette[color_k++ % 7] : s.color;
        if (!s.lo.empty() && s.lo.size() == s.x.size() && s.hi.size() == s.x.size()) {
            os << "<polygon fill='" << col << "' fill-opacity='0.18' stroke='none' points='";
            for (std::size_t k = 0; k < s.x.size(); k++)
                os << num(X(s.x[k])) << "," << num(Y(s.hi[k])) << " ";
            for (std::size_t k = s.x.size(); k-- > 0;) os << num(X(s.x[k])) << "," << num(Y(s.lo[k])) << " ";
            os << "'/>\n";
        }
        os << "<polyline fill='none' stroke='" << col << "' stroke-width='1.8'"
           << (s.dashed ? " stroke-dasharray='5,3'" : "") << " points='";
        for (std::size_t k = 0; k < s.x.size() && k < s.y.size(); k++)
            if (std::isfinite(s.y[k])) os << num(X(s.x[k])) << "," << num(Y(s.y[k])) << " ";
        os << "'/>\n";
    }
    os << "</g>\n";
    // legend
    color_k = 0;
    double ly = oy + mt + 12;
    for (const auto& s : p.series) {
        const std::string col = s.color.empty() ? kPalette[color_k++ % 7] : s.color;
        if (s.label.empty()) continue;
        os << "<line x1='" << num(ox + ml + pw - 120) << "' y1='" << num(ly - 4) << "' x2='"
           << num(ox + ml + pw - 100) << "' y2='" << num(ly - 4) << "' stroke='" << col
           << "' stroke-width='2'" << (s.dashed ? " stroke-dasharray='5,3'" : "") << "/>";
        os << "<text x='" << num(ox + ml + pw - 96) << "' y='" << num(ly) << "' font-size='10'>"
           << esc(s.label) << "</text>\n";
        ly += 13;
    }
}

}  // namespace

SvgPanel::SvgPanel()
    : xmin(std::numeric_limits<double>::quiet_NaN()),
      xmax(std::numeric_limits<double>::quiet_NaN()),
      ymin(std::numeric_limits<double>::quiet_NaN()),
      ymax(std::numeric_limits<double>::quiet_NaN()) {}

std::string svg_render(const std::vector<SvgPanel>& panels, int cols, int panel_w, int panel_h,
                       const std::string& title) {
    cols = std::max(1, cols);
    const int rows = static_cast<int>((panels.size() + cols - 1) / cols);
    const int top = title.empty() ? 0 : 30;
    const int W = cols * panel_w, H = rows * panel_h + top;
    std::ostringstream os;
    os << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' viewBox='0 0 "
       << W << " " << H << "' font-family='sans-serif'>\n<rect width='100%' height='100%' fill='#fafafa'/>\n";
    if (!title.empty())
        os << "<text x='" << W / 2 << "' y='20' text-anchor='middle' font-size='15' font-weight='bold'>"
           << esc(title) << "</text>\n";
    for (std::size_t k = 0; k < panels.size(); k++)
        render_panel(os, panels[k], static_cast<int>(k), double(int(k) % cols) * panel_w,
                     top + double(int(k) / cols) * panel_h, panel_w, panel_h);
    os << "</svg>\n";
    return os.str();
}

}  // namespace hsac::apps
