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
