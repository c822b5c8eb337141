// The one SVG writer of the `hsac` figures, no dependencies; the output opens in any browser.
// Two layers over one document:
// - SvgDoc: shapes appended to a string (rectangles, lines, polylines, paths, circles, text,
//   clipped groups). It is the only place that formats SVG elements and escapes text.
// - SvgPanel and svg_render: line-plot panels drawn onto an SvgDoc: axes, ticks, several series
//   per panel with a legend above the plot area, shaded bands (lo/hi), dashed series (targets,
//   reference levels), an optional log-scale y axis, and gaps where a point is missing.
// Users: `hsac toy --grid` (shapes and contours), each run's and each sweep's curve.svg, `hsac plot`.
// The caller writes the text (atomically for run directories, see run/files.h).
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace hsac::apps {

// ---------------------------------------------------------------- the document layer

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
    // a width × height pixel document on a background colour
    SvgDoc(double width, double height, std::string background = "white")
        : width_(width), height_(height), background_(std::move(background)) {}

    void rect(double x, double y, double w, double h, const SvgStyle& s);
    void line(double x1, double y1, double x2, double y2, const SvgStyle& s);
    void circle(double cx, double cy, double r, const SvgStyle& s);
    // a polyline through points (closed = a polygon)
    void polyline(const std::vector<std::pair<double, double>>& pts, const SvgStyle& s, bool closed = false);
    // a path with SVG path data d (nothing when d is empty)
    void path(const std::string& d, const SvgStyle& s);
    // text at (x, y); anchor is start, middle or end; the string is XML-escaped; rotate_deg turns
    // it about (x, y) (−90: reading upwards, for a y-axis label)
    void text(double x, double y, const std::string& str, double size, const std::string& anchor = "start",
              const std::string& fill = "black", bool bold = false, double rotate_deg = 0);

    // shapes until clip_end() are clipped to the rectangle (ids are unique within the document)
    void clip_begin(double x, double y, double w, double h);
    void clip_end();

    // the whole document
    std::string str() const;

private:
    double width_, height_;
    std::string background_;
    std::string body_;
    int clips_ = 0;
};

// Path data of the level set {f = level} of a field sampled on an nx × ny grid (f[j·nx + i] at grid
// point (i, j)), by marching squares, mapped to pixels as (px0 + i·dpx, py0 + j·dpy).
std::string svg_contour_path(const std::vector<double>& f, int nx, int ny, double level, double px0,
                             double dpx, double py0, double dpy);

// "&", "<", ">" and quotes escaped for XML text and attributes
std::string svg_escape(const std::string& s);

// ---------------------------------------------------------------- the panel layer

// One line of a panel. A point whose x or y is not finite (or y ≤ 0 on a log axis) is a gap: the
// line breaks there, and a point with no neighbour is drawn as a dot.
struct SvgSeries {
    std::string label;  // the legend entry; empty: not in the legend
    std::vector<double> x, y;
    std::string color;           // CSS colour; empty picks from the palette
    std::vector<double> lo, hi;  // optional band (same length as x), drawn under the line, with gaps too
    bool dashed = false;         // targets and reference levels
    bool markers = false;        // a dot on every point (sparse data: where the evaluations were)
};

struct SvgPanel {
    std::string title, xlabel, ylabel;
    std::vector<SvgSeries> series;
    std::vector<std::string> notes;  // legend lines without a line sample, e.g. "no target column"
    bool log_y = false;              // log10 y axis (non-positive values are gaps)
    // axis ranges; NaN (the default) fits the data
    double xmin, xmax, ymin, ymax;
    SvgPanel();
};

// a panel with its frame, ticks, labels, legend and data in the w × h pixel box at (x, y)
void svg_draw_panel(SvgDoc& doc, const SvgPanel& p, double x, double y, double w, double h);

// panels laid out row-major, `cols` per row, each panel_w × panel_h pixels; an optional title on top
std::string svg_render(const std::vector<SvgPanel>& panels, int cols, int panel_w = 420, int panel_h = 300,
                       const std::string& title = "");

}  // namespace hsac::apps
