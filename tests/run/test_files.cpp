#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "apps/svg_plot.h"
#include "nn/blob.h"
#include "run/files.h"
#include "tests/support/catch.h"

#include <sys/stat.h>

namespace ha = hsac::apps;

namespace {

std::string temp_dir() {
    char tmpl[] = "/tmp/hsac_test_XXXXXX";
    const char* d = ::mkdtemp(tmpl);
    REQUIRE(d != nullptr);
    return d;
}

}  // namespace

TEST_CASE("atomic_write replaces a file and leaves no temporary", "[apps][files]") {
    const std::string dir = temp_dir(), path = dir + "/a.txt";
    hsac::run::atomic_write(path, "first");
    REQUIRE(hsac::run::read_file(path) == "first");
    hsac::run::atomic_write(path, "second, longer");
    REQUIRE(hsac::run::read_file(path) == "second, longer");
    REQUIRE(::access((path + ".tmp." + std::to_string(::getpid())).c_str(), F_OK) != 0);
}

TEST_CASE("a full disk during atomic_write keeps the previous file intact", "[apps][files]") {
    const std::string dir = temp_dir(), path = dir + "/ckpt.bin";
    hsac::run::atomic_write(path, "the good checkpoint");
    ::setenv("HSAC_FAULT_WRITE_AFTER", "4", 1);
    REQUIRE_THROWS_WITH(hsac::run::atomic_write(path, "a new checkpoint that does not fit"),
                        Catch::Matchers::Contains("No space left"));
    ::unsetenv("HSAC_FAULT_WRITE_AFTER");
    REQUIRE(hsac::run::read_file(path) == "the good checkpoint");
    REQUIRE(::access((path + ".tmp." + std::to_string(::getpid())).c_str(), F_OK) != 0);
}

TEST_CASE("file errors name the path", "[apps][files]") {
    REQUIRE_THROWS_WITH(hsac::run::read_file("/nonexistent/x.json"),
                        Catch::Matchers::Contains("/nonexistent/x.json"));
    REQUIRE_THROWS_WITH(hsac::run::atomic_write("/nonexistent/dir/x.json", "x"),
                        Catch::Matchers::Contains("/nonexistent/dir"));
    const std::string dir = temp_dir();
    hsac::run::make_dirs(dir + "/a/b/c");

    struct stat st {};

    REQUIRE(::stat((dir + "/a/b/c").c_str(), &st) == 0);
    hsac::run::atomic_write(dir + "/file", "x");
    REQUIRE_THROWS(hsac::run::make_dirs(dir + "/file/sub"));
}

TEST_CASE("fnv1a64 matches the published test vectors", "[apps][files]") {
    REQUIRE(hsac::nn::fnv1a64("") == 0xcbf29ce484222325ull);
    REQUIRE(hsac::nn::fnv1a64("a") == 0xaf63dc4c8601ec8cull);
    REQUIRE(hsac::nn::fnv1a64("foobar") == 0x85944171f73967e8ull);
}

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
