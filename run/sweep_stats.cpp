#include "run/sweep_stats.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace hsac::run {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// the continued fraction of I_x(a, b) (Numerical Recipes' betacf, modified Lentz); converges fast
// for x < (a + 1) / (a + b + 2)
double beta_continued_fraction(double a, double b, double x) {
    constexpr double tiny = 1e-300, eps = 1e-16;
    const double qab = a + b, qap = a + 1, qam = a - 1;
    double c = 1, d = 1 - qab * x / qap;
    if (std::fabs(d) < tiny) d = tiny;
    d = 1 / d;
    double h = d;
    for (int m = 1; m <= 100000; m++) {
        const double dm = m, m2 = 2 * dm;
        // even step
        double aa = dm * (b - dm) * x / ((qam + m2) * (a + m2));
        d = 1 + aa * d;
        if (std::fabs(d) < tiny) d = tiny;
        c = 1 + aa / c;
        if (std::fabs(c) < tiny) c = tiny;
        d = 1 / d;
        h *= d * c;
        // odd step
        aa = -(a + dm) * (qab + dm) * x / ((a + m2) * (qap + m2));
        d = 1 + aa * d;
        if (std::fabs(d) < tiny) d = tiny;
        c = 1 + aa / c;
        if (std::fabs(c) < tiny) c = tiny;
        d = 1 / d;
        const double del = d * c;
        h *= del;
        if (std::fabs(del - 1) < eps) break;
    }
    return h;
}

}  // namespace

double incomplete_beta(double a, double b, double x) {
    if (!(a > 0) || !(b > 0) || !(x >= 0) || !(x <= 1)) return kNaN;
    if (x == 0) return 0;
    if (x == 1) return 1;
    // x^a (1 - x)^b / B(a, b), in logs
    const double front =
        std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x));
    // the fraction converges fast on one side of the mean; use the symmetry on the other
    if (x < (a + 1) / (a + b + 2)) return front * beta_continued_fraction(a, b, x) / a;
    return 1 - front * beta_continued_fraction(b, a, 1 - x) / b;
}

namespace {

// P(T > t) for t >= 0: P(|T| > t) / 2 with P(|T| > t) = I_{df/(df+t^2)}(df/2, 1/2)
// = 1 - I_{t^2/(df+t^2)}(1/2, df/2); the form whose argument is not close to 1, so neither loses
// digits to rounding, and a tail keeps its relative precision however small it is
double student_t_upper_tail(double t, double df) {
    const double t2 = t * t;
    if (t2 < df) return 0.5 * (1 - incomplete_beta(0.5, df / 2, t2 / (df + t2)));
    return 0.5 * incomplete_beta(df / 2, 0.5, df / (df + t2));
}

}  // namespace

double student_t_cdf(double t, double df) {
    if (!(df > 0) || std::isnan(t)) return kNaN;
    if (std::isinf(t)) return t > 0 ? 1 : 0;
    const double tail = student_t_upper_tail(std::fabs(t), df);
    return t > 0 ? 1 - tail : tail;
}

double student_t_quantile(double p, double df) {
    if (!(df > 0) || !(p > 0) || !(p < 1)) return kNaN;
    if (p == 0.5) return 0;
    // symmetric: find t >= 0 with upper tail 1 - p (exact in double for p >= 1/2) or p, then sign
    const double tail = p > 0.5 ? 1 - p : p;
    double lo = 0, hi = 2;
    while (student_t_upper_tail(hi, df) > tail) {
        lo = hi;
        hi *= 2;
        if (hi > 1e300)
            return p > 0.5 ? std::numeric_limits<double>::infinity()
                           : -std::numeric_limits<double>::infinity();
    }
    // bisection until the bracket stops shrinking (about 60 halvings in double)
    for (int k = 0; k < 2000; k++) {
        const double mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi) break;
        if (student_t_upper_tail(mid, df) > tail) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    const double t = 0.5 * (lo + hi);
    return p > 0.5 ? t : -t;
}

SampleStats sample_stats(const std::vector<double>& v) {
    SampleStats s;
    s.n = static_cast<int>(v.size());
    s.mean = s.std = s.ci95 = s.min = s.max = s.median = kNaN;
    if (v.empty()) return s;
    std::vector<double> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    const std::size_t n = sorted.size();
    s.min = sorted.front();
    s.max = sorted.back();
    s.median = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
    double sum = 0;
    for (double x : v) sum += x;
    s.mean = sum / double(n);
    if (n < 2) return s;
    // two-pass variance: no cancellation when the spread is small against the mean
    double ss = 0;
    for (double x : v) ss += (x - s.mean) * (x - s.mean);
    s.std = std::sqrt(ss / double(n - 1));
    s.ci95 = student_t_quantile(0.975, double(n - 1)) * s.std / std::sqrt(double(n));
    return s;
}

BandCurve curve_band(const std::vector<SeedCurve>& seeds) {
    BandCurve out;
    std::vector<const SeedCurve*> use;
    for (const auto& c : seeds)
        if (!c.x.empty() && c.x.size() == c.y.size()) use.push_back(&c);
    if (use.empty()) return out;
    auto add = [&](double x, const std::vector<double>& ys) {
        const SampleStats s = sample_stats(ys);
        const double half = std::isnan(s.ci95) ? 0 : s.ci95;
        out.x.push_back(x);
        out.mean.push_back(s.mean);
        out.lo.push_back(s.mean - half);
        out.hi.push_back(s.mean + half);
    };
    // every evaluation step of any seed, from the first step at which every seed has been
    // evaluated; each seed contributes its latest evaluation at or before x (an ended seed keeps its
    // final one), so the last point is the final evaluations: the table's mean and interval
    std::vector<double> xs;
    double start = -1e300;
    for (const SeedCurve* c : use) {
        xs.insert(xs.end(), c->x.begin(), c->x.end());
        start = std::max(start, c->x.front());
    }
    std::sort(xs.begin(), xs.end());
    xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
    std::vector<double> ys(use.size());
    for (double x : xs) {
        if (x < start) continue;
        for (std::size_t s = 0; s < use.size(); s++) {
            const SeedCurve& c = *use[s];
            const auto it = std::upper_bound(c.x.begin(), c.x.end(), x);
            ys[s] = c.y[std::size_t(it - c.x.begin()) - 1];
        }
        add(x, ys);
    }
    return out;
}

namespace {

// the weights c (length w) with Σ_i c_i·y_i = the value at offset p (from the window's centre) of
// the degree-d least-squares polynomial through w equally spaced points at offsets −h..h: c = V·G⁻¹·v(p)
// with V the Vandermonde matrix of the offsets, G = VᵀV and v(p) = (1, p, …, p^d); G is solved by
// Gaussian elimination with partial pivoting (d ≤ w − 1 keeps it regular)
std::vector<double> sg_weights(int w, int d, double p) {
    const int h = w / 2, n = d + 1;
    std::vector<double> g(static_cast<std::size_t>(n * n), 0.0), rhs(static_cast<std::size_t>(n), 0.0);
    for (int i = -h; i <= h; i++) {
        double pa = 1;
        for (int a = 0; a < n; a++, pa *= i) {
            double pb = 1;
            for (int b = 0; b < n; b++, pb *= i) g[std::size_t(a * n + b)] += pa * pb;
        }
    }
    double pp = 1;
    for (int a = 0; a < n; a++, pp *= p) rhs[std::size_t(a)] = pp;
    // solve G·z = v(p) (G is symmetric, so c_i = Σ_a z_a·i^a)
    for (int col = 0; col < n; col++) {
        int piv = col;
        for (int r = col + 1; r < n; r++)
            if (std::fabs(g[std::size_t(r * n + col)]) > std::fabs(g[std::size_t(piv * n + col)])) piv = r;
        for (int b = 0; b < n; b++) std::swap(g[std::size_t(col * n + b)], g[std::size_t(piv * n + b)]);
        std::swap(rhs[std::size_t(col)], rhs[std::size_t(piv)]);
        for (int r = col + 1; r < n; r++) {
            const double f = g[std::size_t(r * n + col)] / g[std::size_t(col * n + col)];
            for (int b = col; b < n; b++) g[std::size_t(r * n + b)] -= f * g[std::size_t(col * n + b)];
            rhs[std::size_t(r)] -= f * rhs[std::size_t(col)];
        }
    }
    std::vector<double> z(static_cast<std::size_t>(n));
    for (int r = n - 1; r >= 0; r--) {
        double v = rhs[std::size_t(r)];
        for (int b = r + 1; b < n; b++) v -= g[std::size_t(r * n + b)] * z[std::size_t(b)];
        z[std::size_t(r)] = v / g[std::size_t(r * n + r)];
    }
    std::vector<double> c(static_cast<std::size_t>(w));
    for (int i = -h; i <= h; i++) {
        double v = 0, pi = 1;
        for (int a = 0; a < n; a++, pi *= i) v += z[std::size_t(a)] * pi;
        c[std::size_t(i + h)] = v;
    }
    return c;
}

}  // namespace

std::vector<double> savitzky_golay(const std::vector<double>& y, int window, int order) {
    if (window < 1 || window % 2 == 0)
        throw std::invalid_argument("Savitzky-Golay: the window must be odd and at least 1, not " +
                                    std::to_string(window));
    if (order < 0) throw std::invalid_argument("Savitzky-Golay: the order must be at least 0");
    const int n = static_cast<int>(y.size());
    int w = std::min(window, n % 2 == 1 ? n : n - 1);
    if (w < 3) return y;
    const int d = std::min(order, w - 1), h = w / 2;
    std::vector<double> out(y.size());
    auto apply = [&](const std::vector<double>& c, int start) {
        double v = 0;
        for (int i = 0; i < w; i++) v += c[std::size_t(i)] * y[std::size_t(start + i)];
        return v;
    };
    const std::vector<double> centre = sg_weights(w, d, 0);
    for (int k = h; k < n - h; k++) out[std::size_t(k)] = apply(centre, k - h);
    for (int k = 0; k < h; k++) {
        out[std::size_t(k)] = apply(sg_weights(w, d, double(k - h)), 0);
        out[std::size_t(n - 1 - k)] = apply(sg_weights(w, d, double(h - k)), n - w);
    }
    return out;
}

}  // namespace hsac::run
