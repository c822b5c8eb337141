// Minimal SVG line plots for run directories and figures: one or more panels, each with axes,
// ticks, titled series (polylines), optional shaded bands (mean ± CI), in a grid. No dependencies;
// the output opens in any browser. Written atomically by the caller (see run/files.h).
#pragma once

#include <string>
#include <vector>

namespace hsac::apps {

struct SvgSeries {
    std::string label;
    std::vector<double> x, y;
    std::string color;           // CSS colour; empty picks from the palette
    std::vector<double> lo, hi;  // optional band (same length as x), drawn under the line
    bool dashed = false;
};

struct SvgPanel {
    std::string title, xlabel, ylabel;
    std::vector<SvgSeries> series;
    // axis ranges; NaN (the default) fits the data
    double xmin, xmax, ymin, ymax;
    SvgPanel();
};

// panels laid out row-major, `cols` per row, each panel_w × panel_h pixels; an optional title on top
std::string svg_render(const std::vector<SvgPanel>& panels, int cols, int panel_w = 420, int panel_h = 300,
                       const std::string& title = "");

}  // namespace hsac::apps
