#include <cmath>
#include <string>

#include "apps/svg_plot.h"
#include "tests/support/catch.h"

namespace ha = hsac::apps;

TEST_CASE("svg plots contain every series, escape labels, and skip non-finite points", "[apps][svg]") {
    ha::SvgPanel p;
    p.title = "return <eval>";
    ha::SvgSeries s;
    s.label = "seed 0";
    s.x = {0, 1, 2};
    s.y = {0.1, NAN, 0.9};
    s.lo = {0, 0.2, 0.8};
    s.hi = {0.2, 0.6, 1.0};
    p.series.push_back(s);
    const std::string svg = ha::svg_render({p, p}, 2, 300, 200, "curves");
    REQUIRE(svg.rfind("<svg", 0) == 0);
    REQUIRE(svg.find("</svg>") != std::string::npos);
    REQUIRE(svg.find("return &lt;eval&gt;") != std::string::npos);
    REQUIRE(svg.find("nan") == std::string::npos);
    std::size_t lines = 0;
    for (auto k = svg.find("<polyline"); k != std::string::npos; k = svg.find("<polyline", k + 1)) lines++;
    REQUIRE(lines == 2);
    REQUIRE(svg.find("<polygon") != std::string::npos);  // the band
}
