// Helpers for numeric tests: seeded random buffers, unaligned views, finite-difference checks.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <functional>
#include <random>
#include <vector>

#include "tests/support/tolerances.h"

namespace hsac::test {

// the two upstreams of a twin critic, as nn::critic_backward takes them
template <class T>
std::array<const T*, 2> twins(const T* a, const T* b) {
    return {a, b};
}

// whether a and b hold the same bits (== treats −0 and +0 as equal)
template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// uniform values in [lo, hi), deterministic for a seed
template <class T>
std::vector<T> random_vec(std::size_t n, unsigned seed, double lo = -1.0, double hi = 1.0) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(lo, hi);
    std::vector<T> v(n);
    for (auto& e : v) e = static_cast<T>(u(rng));
    return v;
}

// a float buffer whose data() is deliberately misaligned by `offset` floats (1 ⇒ 4-byte aligned only)
struct Unaligned {
    std::vector<float> storage;
    std::size_t offset;

    Unaligned(const std::vector<float>& v, std::size_t off)
        : storage(v.size() + off + 16, -7.0f), offset(off) {
        for (std::size_t k = 0; k < v.size(); k++) storage[off + k] = v[k];
    }

    float* data() { return storage.data() + offset; }
};

// error measure of STYLE.md rule 5
inline double fd_error(double analytic, double numeric) {
    return std::fabs(analytic - numeric) / std::max(std::fabs(analytic) + std::fabs(numeric), kFdFloor);
}

// central difference of f at x[k] with step h = 1e-6·max(1, |x|), rounded so x ± h is exact
inline double fd_derivative(const std::function<double()>& f, double& xk) {
    const double x0 = xk;
    double h = 1e-6 * std::max(1.0, std::fabs(x0));
    const volatile double xp = x0 + h;
    h = xp - x0;
    xk = x0 + h;
    const double fp = f();
    xk = x0 - h;
    const double fm = f();
    xk = x0;
    return (fp - fm) / (2 * h);
}

// max over the entries of |a − d| / (atol + rtol·|d|); ≤ 1 means within tolerance
inline double max_scaled_error(const float* a, const double* d, std::size_t n, double atol, double rtol) {
    double worst = 0;
    for (std::size_t k = 0; k < n; k++)
        worst = std::max(worst, std::fabs(double(a[k]) - d[k]) / (atol + rtol * std::fabs(d[k])));
    return worst;
}

}  // namespace hsac::test

namespace hsac::test {

// worst coordinate of a finite-difference check (STYLE.md B.9: report name, index, a, n and err)
struct FdReport {
    double worst = 0;       // max fd_error over the checked coordinates
    std::size_t index = 0;  // where it occurred
    double analytic = 0, numeric = 0;
    double analytic_abs_sum = 0;  // guard: a zero gradient would pass vacuously
    bool identical = true;        // guard: every numeric value bit-equal to its analytic one
};

// compares grad[k] with the central difference of loss at x[k], for at most max_coords coordinates
// (a deterministic stride through x when it is longer)
//
// scale_floor > 0 judges components far below the gradient's scale absolutely: the error's floor
// becomes max(kFdFloor, scale_floor·max_k |grad_k|). Central differences in double carry an absolute
// noise of about ε·|L|/h ≈ 1e-10·|L| whatever the component, so a weight whose true gradient is
// 1e-7 (a leaky-ReLU negative branch, a saturated softmax) cannot be checked relatively.
inline FdReport fd_check(const std::function<double()>& loss, double* x, const double* grad, std::size_t n,
                         std::size_t max_coords = 2000, double scale_floor = 0.0) {
    FdReport r;
    double gmax = 0;
    for (std::size_t k = 0; k < n; k++) gmax = std::max(gmax, std::fabs(grad[k]));
    const double floor = std::max(kFdFloor, scale_floor * gmax);
    const std::size_t stride = n > max_coords ? (n + max_coords - 1) / max_coords : 1;
    for (std::size_t k = 0; k < n; k += stride) {
        const double num = fd_derivative(loss, x[k]);
        const double e = std::fabs(grad[k] - num) / std::max(std::fabs(grad[k]) + std::fabs(num), floor);
        r.analytic_abs_sum += std::fabs(grad[k]);
        if (num != grad[k]) r.identical = false;
        if (e >= r.worst) {
            r.worst = e;
            r.index = k;
            r.analytic = grad[k];
            r.numeric = num;
        }
    }
    return r;
}

inline FdReport fd_check(const std::function<double()>& loss, std::vector<double>& x,
                         const std::vector<double>& grad, std::size_t max_coords = 2000,
                         double scale_floor = 0.0) {
    return fd_check(loss, x.data(), grad.data(), x.size(), max_coords, scale_floor);
}

// widens a float vector to double
inline std::vector<double> to_double(const std::vector<float>& v) {
    return std::vector<double>(v.begin(), v.end());
}

}  // namespace hsac::test
