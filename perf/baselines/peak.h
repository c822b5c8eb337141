// Measured single-core FP32 peak: independent FMA chains in registers, no memory traffic.
#pragma once

namespace hsac::perf {

// GFLOP/s of one thread running `seconds` of back-to-back vector FMAs (median of 5 runs)
double measure_peak_gflops(double seconds = 0.05);

}  // namespace hsac::perf
