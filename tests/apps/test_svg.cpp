#include <cmath>
#include <string>

#include "apps/svg.h"
#include "tests/support/catch.h"

namespace ha = hsac::apps;

namespace {

std::size_t count(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (auto k = text.find(what); k != std::string::npos; k = text.find(what, k + 1)) n++;
    return n;
}

}  // namespace

TEST_CASE("svg plots contain every series, escape labels, and skip non-finite points", "[apps][svg]") {
    ha::SvgPanel p;
    p.title = "return <eval> & \"more\"";
    ha::SvgSeries s;
    s.label = "seed 0";
    s.x = {0, 1, 2, 3};
    s.y = {0.1, 0.5, NAN, 0.9};
    s.lo = {0, 0.2, 0.8, 0.7};
    s.hi = {0.2, 0.6, 1.0, 1.1};
    p.series.push_back(s);
    const std::string svg = ha::svg_render({p, p}, 2, 300, 200, "curves");
    REQUIRE(svg.find("<svg") != std::string::npos);
    REQUIRE(svg.find("</svg>") != std::string::npos);
    REQUIRE(svg.find("return &lt;eval&gt; &amp; &quot;more&quot;") != std::string::npos);
    REQUIRE(svg.find("nan") == std::string::npos);
    REQUIRE(svg.find("inf") == std::string::npos);
    // the gap at x = 2 breaks the line: points 0–1 a polyline, point 3 alone a dot (per panel)
    CHECK(count(svg, "<polyline") == 2);
    CHECK(count(svg, "<circle") == 2);
    CHECK(count(svg, "<polygon") == 2);  // the band, unbroken (lo and hi are finite everywhere)
    CHECK(count(svg, "<clipPath id=\"clip0\"") == 1);
    CHECK(count(svg, "<clipPath id=\"clip1\"") == 1);
}

TEST_CASE("svg panels: legends, dashed series, notes, markers", "[apps][svg]") {
    ha::SvgPanel p;
    ha::SvgSeries a, b;
    a.label = "entropy";
    a.x = b.x = {0, 1, 2};
    a.y = {1, 2, 3};
    a.markers = true;
    b.label = "target";
    b.y = {2, 2, 2};
    b.dashed = true;
    p.series = {a, b};
    p.notes = {"no <target> column"};
    const std::string svg = ha::svg_render({p}, 1);
    CHECK(svg.find(">entropy</text>") != std::string::npos);
    CHECK(svg.find(">target</text>") != std::string::npos);
    CHECK(svg.find("no &lt;target&gt; column") != std::string::npos);
    CHECK(count(svg, "stroke-dasharray=\"5,3\"") == 2);  // the dashed line and its legend sample
    CHECK(count(svg, "<circle") == 3);                   // a dot per point of the marked series
}

TEST_CASE("log-scale panels tick decades and leave non-positive values out", "[apps][svg]") {
    ha::SvgPanel p;
    p.log_y = true;
    ha::SvgSeries s;
    s.x = {0, 1, 2, 3, 4};
    s.y = {1e-3, 1e-2, 0, 1e-1, 1};
    p.series.push_back(s);
    const std::string svg = ha::svg_render({p}, 1);
    CHECK(svg.find(">0.001</text>") != std::string::npos);
    CHECK(svg.find(">0.01</text>") != std::string::npos);
    CHECK(svg.find(">0.1</text>") != std::string::npos);
    CHECK(svg.find(">1</text>") != std::string::npos);
    CHECK(svg.find("nan") == std::string::npos);
    CHECK(svg.find("inf") == std::string::npos);
    CHECK(count(svg, "<polyline") == 2);  // 0 is a gap on a log axis
    CHECK(svg.find("(log)") != std::string::npos);
}

TEST_CASE("env-step axes read 10k, 20k, not 1e+04", "[apps][svg]") {
    ha::SvgPanel p;
    ha::SvgSeries s;
    s.x = {0, 40000};
    s.y = {0, 1};
    p.series.push_back(s);
    const std::string svg = ha::svg_render({p}, 1);
    CHECK(svg.find(">20k</text>") != std::string::npos);
    CHECK(svg.find(">40k</text>") != std::string::npos);
    CHECK(svg.find("e+0") == std::string::npos);
    CHECK(svg.find(">-0") == std::string::npos);
}

TEST_CASE("the document layer escapes text and draws contours", "[apps][svg]") {
    ha::SvgDoc doc(100, 50);
    doc.text(10, 10, "a < b & c", 9, "start", "#000", false, -90);
    doc.rect(0, 0, 10, 10, {"#444", 1, "", 0.35, ""});
    const std::string svg = doc.str();
    CHECK(svg.rfind("<?xml", 0) == 0);
    CHECK(svg.find("a &lt; b &amp; c") != std::string::npos);
    CHECK(svg.find("rotate(-90.0 10.0 10.0)") != std::string::npos);
    CHECK(svg.find("opacity=\"0.35\"") != std::string::npos);
    // a 2 × 2 field with one corner above the level: one segment across that cell
    const std::string d = ha::svg_contour_path({0, 0, 0, 1}, 2, 2, 0.5, 0, 10, 0, 10);
    CHECK(d == "M10.0,5.0L5.0,10.0");
}
