// Measured single-core peaks: independent FMA (or vdpbf16ps) chains in registers, no memory traffic.
#pragma once

namespace hsac::perf {

// GFLOP/s of one thread running `seconds` of back-to-back vector FMAs (median of 5 runs)
double measure_peak_gflops(double seconds = 0.05);

// the same for AVX512-BF16's vdpbf16ps, two bf16 multiply-adds per fp32 lane counted as four flops;
// 0 where the build or the CPU has no AVX512-BF16
double measure_bf16_peak_gflops(double seconds = 0.05);

}  // namespace hsac::perf
