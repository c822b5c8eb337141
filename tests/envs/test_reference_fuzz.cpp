// Mutated copies of the reference CSVs (tests/data/reference): load_reference refuses each damaged
// pair with std::runtime_error / std::invalid_argument or loads it, and a loaded one replays (both
// sources) without crashing or hanging. A seeded loop; the long run is hidden:
//   HSAC_FUZZ_CASES=10000 build-dev/bin/test_envs "[.fuzz]"
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <vector>

#include "envs/reference.h"
#include "tests/support/catch.h"

namespace he = hsac::envs;
namespace fs = std::filesystem;

namespace {

const std::string kRef = HSAC_REFERENCE_DIR;

std::string slurp(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

void write(const std::string& path, const std::string& text) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << text;
}

// one edit: a byte, a cut, an insert, a field replaced by an awkward token, a line dropped or doubled
void edit(std::mt19937_64& g, std::string& t) {
    if (t.empty()) return;
    const std::size_t at = g() % t.size();
    const char* tokens[] = {"",    "nan",        "inf",  "-inf", "1e999", "-1", "999999999999", "abc",
                            "1,2", "4294967296", "0x10", " ",    "-0",    "3",  "2147483648",   "1e-320"};
    switch (g() % 6) {
        case 0:
            t[at] = char(g());
            break;
        case 1:
            t.erase(at, 1 + g() % 64);
            break;
        case 2:
            t.insert(at, std::string(1 + g() % 4, ",\n0-.e9"[g() % 7]));
            break;
        case 3: {  // the field around at
            const std::size_t b = t.find_last_of(",\n", at), e = t.find_first_of(",\n", at);
            const std::size_t lo = b == std::string::npos ? 0 : b + 1,
                              hi = e == std::string::npos ? t.size() : e;
            if (lo <= hi) t.replace(lo, hi - lo, tokens[g() % std::size(tokens)]);
            break;
        }
        default: {  // a whole line
            const std::size_t b = t.rfind('\n', at), e = t.find('\n', at);
            const std::size_t lo = b == std::string::npos ? 0 : b + 1,
                              hi = e == std::string::npos ? t.size() : e + 1;
            const std::string line = t.substr(lo, hi - lo);
            if (g() % 2)
                t.erase(lo, hi - lo);
            else
                t.insert(lo, line);
            break;
        }
    }
}

struct Counts {
    long cases = 0, refused = 0, loaded = 0;
    double max_case_s = 0;
};

Counts fuzz(long cases, std::uint64_t seed) {
    const fs::path dir = fs::temp_directory_path() / ("hsac-ref-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const std::string traj = (dir / "traj.csv").string(), eps = (dir / "episodes.csv").string();

    struct Source {
        he::RefEnv env;
        std::string traj, eps;
    };

    const Source src[] = {
        {he::RefEnv::Platform, slurp(kRef + "/platform_traj.csv"), slurp(kRef + "/platform_episodes.csv")},
        {he::RefEnv::Goal, slurp(kRef + "/goal_traj.csv"), slurp(kRef + "/goal_episodes.csv")}};
    std::mt19937_64 g(seed);
    Counts c;
    for (long i = 0; i < cases; i++) {
        const Source& s = src[i % 2];
        std::string t = s.traj, e = s.eps;
        const int edits = 1 + int(g() % 3);
        for (int k = 0; k < edits; k++) edit(g, g() % 3 ? t : e);
        write(traj, t);
        write(eps, e);
        const auto t0 = std::chrono::steady_clock::now();
        try {
            const he::Reference ref = he::load_reference(s.env, traj, eps);
            c.loaded++;
            // a loaded reference replays (mismatches are expected, crashes and hangs are not)
            for (he::ReplaySource rs : {he::ReplaySource::Draws, he::ReplaySource::MtKey}) {
                try {
                    (void)he::replay_reference(ref, rs);
                } catch (const std::runtime_error&) {
                } catch (const std::invalid_argument&) {
                }
            }
        } catch (const std::runtime_error&) {
            c.refused++;
        } catch (const std::invalid_argument&) {
            c.refused++;
        }
        c.cases++;
        c.max_case_s = std::max(c.max_case_s,
                                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    fs::remove_all(dir);
    return c;
}

}  // namespace

TEST_CASE("reference: mutated CSV copies are refused or loaded and replayed, never crash", "[reference]") {
    const Counts c = fuzz(200, 5);
    CHECK(c.refused + c.loaded == 200);
    CHECK(c.refused > 0);
    CHECK(c.max_case_s < 10);
}

TEST_CASE("reference fuzz, long: HSAC_FUZZ_CASES mutated CSV pairs (default 1e4)", "[.fuzz]") {
    const char* env = std::getenv("HSAC_FUZZ_CASES");
    const long n = env ? std::atol(env) : 10000;
    const Counts c = fuzz(n, 20261216);
    std::printf(
        "reference fuzz: %ld mutated CSV pairs, %ld refused, %ld loaded and replayed, 0 crashes, max %.3f s "
        "per case\n",
        c.cases, c.refused, c.loaded, c.max_case_s);
    CHECK(c.cases == n);
    CHECK(c.max_case_s < 10);
}
