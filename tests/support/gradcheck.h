// Catch2 assertions over a finite-difference report (STYLE.md B.9 rules 4 and 7).
#pragma once

#include "tests/support/catch.h"
#include "tests/support/numeric.h"

namespace hsac::test {

// the worst coordinate is within tol, the analytic gradient is not all zero, and the numeric side is
// not bit-identical to it (which would mean the check compared something with itself)
inline void require_fd(const FdReport& r, const char* name, double tol = kFdRelTol) {
    INFO(name << ": worst err " << r.worst << " at index " << r.index << " (analytic " << r.analytic
              << ", numeric " << r.numeric << ")");
    CHECK(r.worst <= tol);
    CHECK(r.analytic_abs_sum > 0.0);
    CHECK_FALSE(r.identical);
}

// every entry of twice equals 2·once to rounding: backward adds rather than overwrites
template <class V>
void require_doubled(const V& once, const V& twice, const char* name) {
    INFO(name);
    REQUIRE(once.size() == twice.size());
    for (std::size_t k = 0; k < once.size(); k++)
        REQUIRE(fd_error(double(twice[k]), 2.0 * double(once[k])) < 1e-12);
}

}  // namespace hsac::test
