#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "run/sweep_stats.h"
#include "tests/support/catch.h"

namespace ha = hsac::run;

namespace {

const double kPi = std::acos(-1.0);

// relative error against a reference value
double rel_err(double got, double want) {
    return std::fabs(got - want) / std::fabs(want);
}

}  // namespace

TEST_CASE("sweep stats: the Student t quantile matches the textbook table", "[run][sweep]") {
    // t_{0.975, df} from the issue, to 7 decimals: within half a unit of the last one
    const double issue[][2] = {{1, 12.7062047}, {2, 4.3026527},  {4, 2.7764451},
                               {9, 2.2621572},  {29, 2.0452296}, {100, 1.9839715}};
    for (const auto& r : issue) {
        INFO("df " << r[0]);
        REQUIRE(std::fabs(ha::student_t_quantile(0.975, r[0]) - r[1]) <= 5e-8);
    }
    // and to 17 digits (mpmath, 30-digit arithmetic)
    const double exact[][2] = {{1, 12.706204736174693},   {2, 4.3026527297494618},  {4, 2.7764451051977935},
                               {9, 2.262157162798205},    {29, 2.0452296421327039}, {100, 1.9839715185235519},
                               {3, 3.1824463052837084},   {17, 2.1098155778333166}, {500, 1.9647198374673674},
                               {1000, 1.9623390808264081}};
    for (const auto& r : exact) {
        INFO("df " << r[0]);
        REQUIRE(rel_err(ha::student_t_quantile(0.975, r[0]), r[1]) < 1e-12);
    }
    // other probabilities (mpmath) and the symmetry t_{1-p} = -t_p
    REQUIRE(rel_err(ha::student_t_quantile(0.995, 7), 3.4994832973504933) < 1e-12);
    REQUIRE(rel_err(ha::student_t_quantile(0.9, 3), 1.6377443536962103) < 1e-12);
    REQUIRE(rel_err(ha::student_t_quantile(0.6, 50), 0.25469934298858811) < 1e-12);
    REQUIRE(ha::student_t_quantile(0.25, 9) == -ha::student_t_quantile(0.75, 9));  // 1 - 0.75 is exact
    REQUIRE(ha::student_t_quantile(0.5, 5) == 0);
    // towards the normal quantile as df grows
    REQUIRE(rel_err(ha::student_t_quantile(0.975, 1e4), 1.9602012398906259) < 1e-12);
    REQUIRE(rel_err(ha::student_t_quantile(0.975, 1e6), 1.9599663568141067) < 1e-9);  // lgamma of 5e5
    // outside the domain
    REQUIRE(std::isnan(ha::student_t_quantile(0.975, 0)));
    REQUIRE(std::isnan(ha::student_t_quantile(1.0, 3)));
    REQUIRE(std::isnan(ha::student_t_quantile(0.0, 3)));
}

TEST_CASE("sweep stats: the Student t quantile matches the closed forms for df 1, 2 and 4", "[run][sweep]") {
    for (double p : {0.51, 0.6, 0.75, 0.9, 0.95, 0.975, 0.99, 0.999, 0.999999, 0.3, 0.01}) {
        INFO("p " << p);
        // df 1 is Cauchy: tan(pi (p - 1/2)) = cot(pi (1 - p)) (exact 1 - p: no loss near p = 1);
        // df 2: (2p - 1) / sqrt(2 p (1 - p))
        const double cauchy = p > 0.5 ? 1 / std::tan(kPi * (1 - p)) : -1 / std::tan(kPi * p);
        REQUIRE(rel_err(ha::student_t_quantile(p, 1), cauchy) < 1e-11);
        REQUIRE(rel_err(ha::student_t_quantile(p, 2), (2 * p - 1) / std::sqrt(2 * p * (1 - p))) < 1e-11);
        // df 4: 2 sign(p - 1/2) sqrt(q - 1), q = cos(acos(sqrt(a)) / 3) / sqrt(a), a = 4 p (1 - p)
        const double a = 4 * p * (1 - p), q = std::cos(std::acos(std::sqrt(a)) / 3) / std::sqrt(a);
        REQUIRE(rel_err(ha::student_t_quantile(p, 4), (p > 0.5 ? 2 : -2) * std::sqrt(q - 1)) < 1e-10);
    }
}

TEST_CASE("sweep stats: the Student t cdf inverts its quantile for df 1 to 1000", "[run][sweep]") {
    for (int df = 1; df <= 1000; df += df < 40 ? 1 : 37) {
        for (double p : {0.975, 0.9, 0.995, 0.2}) {
            const double t = ha::student_t_quantile(p, df);
            INFO("df " << df << " p " << p << " t " << t);
            REQUIRE(std::fabs(ha::student_t_cdf(t, df) - p) < 1e-13);
        }
    }
    REQUIRE(ha::student_t_cdf(0, 3) == 0.5);
    REQUIRE(std::fabs(ha::student_t_cdf(1, 1) - 0.75) < 1e-15);  // Cauchy: 1/2 + atan(1)/pi
}

TEST_CASE("sweep stats: the incomplete beta function matches closed forms", "[run][sweep]") {
    for (double x : {0.0, 0.01, 0.3, 0.5, 0.77, 0.999, 1.0}) {
        INFO("x " << x);
        REQUIRE(std::fabs(ha::incomplete_beta(1, 1, x) - x) < 1e-14);                         // uniform
        REQUIRE(std::fabs(ha::incomplete_beta(2, 1, x) - x * x) < 1e-14);                     // x^a
        REQUIRE(std::fabs(ha::incomplete_beta(1, 3, x) - (1 - std::pow(1 - x, 3))) < 1e-14);  // 1-(1-x)^b
        // the arcsine law: I_x(1/2, 1/2) = 2 asin(sqrt x) / pi
        REQUIRE(std::fabs(ha::incomplete_beta(0.5, 0.5, x) - 2 * std::asin(std::sqrt(x)) / kPi) < 1e-13);
    }
    REQUIRE(std::isnan(ha::incomplete_beta(0, 1, 0.5)));
    REQUIRE(std::isnan(ha::incomplete_beta(1, 1, 1.5)));
}

TEST_CASE("sweep stats: sample statistics: mean, n-1 std, t interval, median", "[run][sweep]") {
    const ha::SampleStats s = ha::sample_stats({2, 4, 4, 4, 5, 5, 7, 9});
    REQUIRE(s.n == 8);
    REQUIRE(s.mean == 5);
    REQUIRE(std::fabs(s.std - std::sqrt(32.0 / 7)) < 1e-14);
    REQUIRE(std::fabs(s.ci95 - ha::student_t_quantile(0.975, 7) * s.std / std::sqrt(8.0)) < 1e-14);
    REQUIRE(s.min == 2);
    REQUIRE(s.max == 9);
    REQUIRE(s.median == 4.5);
    REQUIRE(ha::sample_stats({3, 1, 2}).median == 2);
    // a tiny spread on a large mean: no cancellation (two-pass variance)
    const ha::SampleStats big = ha::sample_stats({1e9 + 1, 1e9 + 2, 1e9 + 3});
    REQUIRE(std::fabs(big.std - 1) < 1e-6);
    // too few values: NaN, not a made-up number
    const ha::SampleStats one = ha::sample_stats({0.5});
    REQUIRE(one.n == 1);
    REQUIRE(one.mean == 0.5);
    REQUIRE(std::isnan(one.std));
    REQUIRE(std::isnan(one.ci95));
    const ha::SampleStats none = ha::sample_stats({});
    REQUIRE(none.n == 0);
    REQUIRE(std::isnan(none.mean));
}

TEST_CASE("sweep stats: the learning-curve band uses shared evaluation points and the final evaluations",
          "[run][sweep]") {
    // seed a ends early (an episode budget): its final evaluation is at 25; b and c share 10 and 20
    ha::SeedCurve a{{10, 20, 25}, {0.1, 0.2, 0.8}}, b{{10, 20, 30, 35}, {0.3, 0.4, 0.5, 0.9}},
        c{{10, 20, 30, 36}, {0.2, 0.3, 0.6, 1.0}};
    const ha::BandCurve band = ha::curve_band({a, b, c});
    // every evaluation step; a keeps its final 0.8 after 25, b its 0.9 after 35
    REQUIRE(band.x == std::vector<double>{10, 20, 25, 30, 35, 36});
    const double want[] = {0.2, 0.3, 0.5, (0.8 + 0.5 + 0.6) / 3, (0.8 + 0.9 + 0.6) / 3, 0.9};
    for (std::size_t k = 0; k < 6; k++) REQUIRE(std::fabs(band.mean[k] - want[k]) < 1e-12);
    // the last point is the final evaluations (0.8, 0.9, 1.0)
    const double half = ha::student_t_quantile(0.975, 2) * 0.1 / std::sqrt(3.0);
    REQUIRE(std::fabs(band.hi[5] - band.mean[5] - half) < 1e-12);
    REQUIRE(std::fabs(band.mean[5] - band.lo[5] - half) < 1e-12);
    // a seed evaluated late: points start once every seed has been evaluated
    const ha::SeedCurve late{{20, 30}, {0.5, 0.7}};
    REQUIRE(ha::curve_band({a, late}).x == std::vector<double>{20, 25, 30});
    // a single seed: its own curve, no band
    const ha::BandCurve solo = ha::curve_band({b});
    REQUIRE(solo.x == b.x);
    REQUIRE(solo.lo == solo.mean);
    REQUIRE(solo.hi == solo.mean);
    // empty curves are skipped
    REQUIRE(ha::curve_band({}).x.empty());
    REQUIRE(ha::curve_band({ha::SeedCurve{}, a}).x.size() == 3);
}

TEST_CASE("sweep stats: Savitzky-Golay matches scipy's savgol_filter (mode interp), ends included",
          "[run][sweep]") {
    // scipy.signal.savgol_filter(y, 7, 3) and (y, 5, 2), scipy 1.10.1 (Debian 12's python3-scipy)
    const std::vector<double> y = {1, 4, 2, 8, 5, 7, 3, 9, 6, 0, 2};
    const double want73[] = {1.3809523809523752, 2.5476190476190532, 4.261904761904772, 5.857142857142861,
                             5.428571428571432,  6.28571428571429,   6.380952380952385, 5.904761904761909,
                             4.690476190476194,  2.9761904761904843, 0.9285714285714408};
    const double want52[] = {1.0285714285714271, 3.0857142857142854, 4.571428571428569,  5.34285714285714,
                             7.142857142857141,  4.685714285714282,  5.9999999999999964, 6.857142857142853,
                             5.5714285714285685, 3.685714285714282,  0.2285714285714251};
    const std::vector<double> got73 = ha::savitzky_golay(y, 7, 3), got52 = ha::savitzky_golay(y, 5, 2);
    REQUIRE(got73.size() == y.size());
    for (std::size_t k = 0; k < y.size(); k++) {
        REQUIRE(std::fabs(got73[k] - want73[k]) < 1e-12);
        REQUIRE(std::fabs(got52[k] - want52[k]) < 1e-12);
    }
}

TEST_CASE("sweep stats: Savitzky-Golay keeps polynomials up to its order and handles short series",
          "[run][sweep]") {
    std::vector<double> cubic, quartic;
    for (int k = 0; k < 20; k++) {
        const double t = 0.5 * k - 3;
        cubic.push_back(2 - t + 0.5 * t * t - 0.25 * t * t * t);
        quartic.push_back(t * t * t * t);
    }
    const std::vector<double> c = ha::savitzky_golay(cubic, 7, 3);
    for (std::size_t k = 0; k < cubic.size(); k++) REQUIRE(std::fabs(c[k] - cubic[k]) < 1e-9);
    // degree 4 is smoothed (not kept) by order 3, inside and at the ends
    const std::vector<double> q = ha::savitzky_golay(quartic, 7, 3);
    REQUIRE(std::fabs(q[10] - quartic[10]) > 1e-3);
    REQUIRE(std::fabs(q[0] - quartic[0]) > 1e-3);
    // window 1 and series of one or two points: unchanged
    REQUIRE(ha::savitzky_golay(quartic, 1, 0) == quartic);
    REQUIRE(ha::savitzky_golay({3.0, 5.0}, 7, 3) == std::vector<double>{3.0, 5.0});
    REQUIRE(ha::savitzky_golay({}, 7, 3).empty());
    // four points with window 7: the largest odd window (3), order capped at 2: a parabola through
    // three points is the points themselves
    const std::vector<double> four = {1, 3, 2, 7};
    const std::vector<double> s4 = ha::savitzky_golay(four, 7, 3);
    for (std::size_t k = 0; k < 4; k++) REQUIRE(std::fabs(s4[k] - four[k]) < 1e-12);
    // a NaN only spoils the points whose window holds it
    std::vector<double> gap(15, 1.0);
    gap[14] = std::nan("");
    const std::vector<double> g = ha::savitzky_golay(gap, 5, 2);
    REQUIRE(std::fabs(g[5] - 1.0) < 1e-12);
    REQUIRE(std::isnan(g[14]));
    REQUIRE(std::isnan(g[12]));
    REQUIRE_THROWS_AS(ha::savitzky_golay(cubic, 6, 3), std::invalid_argument);
    REQUIRE_THROWS_AS(ha::savitzky_golay(cubic, 7, -1), std::invalid_argument);
}
