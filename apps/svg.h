// A minimal SVG writer for the `hsac` figures: shapes appended to a string, no dependencies.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace hsac::apps {

// Styling of one shape; empty colours mean "none".
struct SvgStyle {
    std::string stroke = "black";
    double stroke_width = 1.0;
    std::string fill;
    double opacity = 1.0;
    std::string dash;  // stroke-dasharray, e.g. "4,2"
};

class SvgDoc {
public:
    SvgDoc(double width, double height) : width_(width), height_(height) {}

    void rect(double x, double y, double w, double h, const SvgStyle& s);
    void line(double x1, double y1, double x2, double y2, const SvgStyle& s);
    // a polyline through points (closed = a polygon)
    void polyline(const std::vector<std::pair<double, double>>& pts, const SvgStyle& s, bool closed = false);
    // a path with SVG path data d
    void path(const std::string& d, const SvgStyle& s);
    // text at (x, y); anchor is start, middle or end; the string is XML-escaped
    void text(double x, double y, const std::string& str, double size, const std::string& anchor = "start",
              const std::string& fill = "black", bool bold = false);

    // the whole document
    std::string str() const;

private:
    double width_, height_;
    std::string body_;
};

// Path data of the level set {f = level} of a field sampled on an nx × ny grid (f[j·nx + i] at grid
// point (i, j)), by marching squares, mapped to pixels as (px0 + i·dpx, py0 + j·dpy).
std::string svg_contour_path(const std::vector<double>& f, int nx, int ny, double level, double px0,
                             double dpx, double py0, double dpy);

// "&", "<", ">" and quotes escaped for XML text and attributes
std::string svg_escape(const std::string& s);

}  // namespace hsac::apps
