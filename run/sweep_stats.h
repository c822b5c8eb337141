// Statistics for `hsac sweep`: the Student t quantile behind the 95% confidence intervals,
// summaries of per-seed values, and the learning-curve band over seeds. Plain functions on plain
// data, so tests/run/test_sweep_stats.cpp checks them without a sweep.
#pragma once

#include <vector>

namespace hsac::run {

// the regularised incomplete beta function I_x(a, b) for a, b > 0 and x in [0, 1] (continued
// fraction with modified Lentz, about 1e-14 relative; O(sqrt(max(a, b))) terms)
double incomplete_beta(double a, double b, double x);

// P(T <= t) for Student's t with df > 0 degrees of freedom
double student_t_cdf(double t, double df);

// the p-quantile of Student's t with df > 0 degrees of freedom, p in (0, 1); bisection on the tail
// probability: 1e-12 relative or better for df = 1..10^4, 1e-10 at 10^6 (lgamma's rounding at
// large arguments); NaN outside the domain
double student_t_quantile(double p, double df);

// a summary of n values; std is the sample std (n - 1), ci95 the half-width t_{0.975, n-1} * std
// / sqrt(n). Fields that need more values than there are (mean for n = 0; std and ci95 for n < 2)
// are NaN (written as JSON null).
struct SampleStats {
    int n = 0;
    double mean, std, ci95, min, max, median;
};

SampleStats sample_stats(const std::vector<double>& v);

// one seed's learning curve: evaluation metric y at env steps x (x increasing); the last point is
// the run's final evaluation
struct SeedCurve {
    std::vector<double> x, y;
};

// mean over seeds with its 95% confidence band (lo, hi: mean -+ ci95; equal to the mean where
// n < 2) at each point of x
struct BandCurve {
    std::vector<double> x, mean, lo, hi;
};

// the curve over seeds, as a step function: at every evaluation step of any seed (from the first
// step by which every seed has been evaluated) each seed contributes its latest evaluation so far,
// and a seed that has ended (an episode budget ends seeds at different env steps) keeps its final
// one. The last point is therefore the final evaluations of all seeds. Empty curves are skipped;
// no seeds: empty.
BandCurve curve_band(const std::vector<SeedCurve>& seeds);

// Savitzky-Golay smoothing of equally spaced samples, as scipy.signal.savgol_filter(y, window,
// order, mode="interp"): a point with window/2 neighbours on each side takes the value at its
// centre of the least-squares polynomial of degree `order` through those `window` points; the first
// and last window/2 points take the values of the polynomial through the first (last) `window`
// points. A series shorter than the window is smoothed with the largest odd window it holds, and
// the degree is capped at that window − 1 (a series of 1 or 2 points is returned as it is).
// window must be odd and ≥ 1, order ≥ 0 (std::invalid_argument otherwise); a polynomial of degree
// ≤ order comes back exactly (to rounding); a non-finite sample makes the points whose fit uses it
// NaN.
std::vector<double> savitzky_golay(const std::vector<double>& y, int window, int order);

}  // namespace hsac::run
