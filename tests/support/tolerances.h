// Named tolerances for every numeric test (STYLE.md: no unexplained literals).
#pragma once

namespace hsac::test {

// central finite differences in double against an analytic gradient: |a−n| / max(|a|+|n|, floor)
inline constexpr double kFdRelTol = 1e-6;
// below this magnitude an error is judged absolutely (gradients that are zero by symmetry)
inline constexpr double kFdFloor = 1e-8;
// float SIMD kernel against its double reference: |f − d| ≤ atol + rtol·|d|
inline constexpr double kSimdAbsTol = 1e-5;
inline constexpr double kSimdRelTol = 1e-5;

// float accumulation over I terms of magnitude ~1 loses ~sqrt(I)·eps; the absolute part scales with it
inline double simd_abs_tol(int terms) {
    return kSimdAbsTol * (terms > 100 ? double(terms) / 100.0 : 1.0);
}

}  // namespace hsac::test

namespace hsac::test {

// a whole float network (several dense layers, softmax, tanh, exp, flows) against the same network
// in double: each stage adds a few ulps of relative error on O(1) values; 1e-4 is about a thousand
// float ulps, so it allows for the stages compounding while still catching any wrong formula
inline constexpr double kNetFloatTol = 1e-4;

// whole-network FD checks: components below 1e-4 of the largest gradient entry are judged against
// that scale (fd_check's scale_floor), because the central difference's absolute noise ε·|L|/h is
// the same for every component; a real error in any sizeable component still fails at 1e-6
inline constexpr double kFdNetScaleFloor = 1e-4;

}  // namespace hsac::test
