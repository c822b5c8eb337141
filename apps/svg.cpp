#include "apps/svg.h"

#include <cstdio>

namespace hsac::apps {

namespace {

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    return buf;
}

std::string style_attrs(const SvgStyle& s) {
    std::string a = " stroke=\"" + (s.stroke.empty() ? std::string("none") : s.stroke) + "\"";
    a += " stroke-width=\"" + num(s.stroke_width) + "\"";
    a += " fill=\"" + (s.fill.empty() ? std::string("none") : s.fill) + "\"";
    if (s.opacity < 1.0) a += " opacity=\"" + num(s.opacity) + "\"";
    if (!s.dash.empty()) a += " stroke-dasharray=\"" + s.dash + "\"";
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

void SvgDoc::text(double x, double y, const std::string& str, double size, const std::string& anchor,
                  const std::string& fill, bool bold) {
    body_ += "<text x=\"" + num(x) + "\" y=\"" + num(y) + "\" font-size=\"" + num(size) +
             "\" text-anchor=\"" + anchor + "\" fill=\"" + fill + "\"" +
             (bold ? " font-weight=\"bold\"" : "") + ">" + svg_escape(str) + "</text>\n";
}

std::string SvgDoc::str() const {
    return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" +
           num(width_) + "\" height=\"" + num(height_) + "\" viewBox=\"0 0 " + num(width_) + " " +
           num(height_) +
           "\" font-family=\"DejaVu Sans, Arial, sans-serif\">\n<rect width=\"100%\" height=\"100%\" " +
           "fill=\"white\"/>\n" + body_ + "</svg>\n";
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

}  // namespace hsac::apps
