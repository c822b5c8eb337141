#include "perf/baselines/peak.h"

#include <algorithm>
#include <chrono>
#include <vector>

#include <xsimd/xsimd.hpp>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace hsac::perf {

namespace {

// 20 independent accumulators hide the FMA latency (4 cycles × 2 pipes needs ≥ 8; more is safe)
double run_once(long iters) {
    using B = xsimd::batch<float>;
    constexpr int kAcc = 20;
    B acc[kAcc];
    for (int k = 0; k < kAcc; k++) acc[k] = B(0.001f * float(k));
    const B a(0.999999f), c(1e-7f);
    const auto t0 = std::chrono::steady_clock::now();
    for (long n = 0; n < iters; n++) {
#pragma GCC unroll 20
        for (int k = 0; k < kAcc; k++) {
#if defined(__AVX512F__)
            // xsimd 8.1 lowers avx512 fma to mul + add under -ffp-contract=off
            if constexpr (B::size == 16) {
                acc[k] = B(_mm512_fmadd_ps(acc[k], a, c));
                continue;
            }
#endif
            acc[k] = xsimd::fma(acc[k], a, c);
        }
    }
    const auto t1 = std::chrono::steady_clock::now();
    B sum(0.0f);
    for (int k = 0; k < kAcc; k++) sum += acc[k];
    volatile float sink = xsimd::hadd(sum);
    (void)sink;
    const double s = std::chrono::duration<double>(t1 - t0).count();
    return 2.0 * kAcc * double(B::size) * double(iters) / s * 1e-9;
}

#if defined(__AVX512BF16__)
// the same with vdpbf16ps: 16 lanes × 2 bf16 products added to fp32 per instruction, counted as
// 64 flops (two multiply-adds per lane, as the bf16 kernels count theirs)
double run_once_bf16(long iters) {
    constexpr int kAcc = 20;
    __m512 acc[kAcc];
    for (int k = 0; k < kAcc; k++) acc[k] = _mm512_set1_ps(0.001f * float(k));
    const __m512bh a = _mm512_cvtne2ps_pbh(_mm512_set1_ps(0.999f), _mm512_set1_ps(0.998f));
    const __m512bh c = _mm512_cvtne2ps_pbh(_mm512_set1_ps(1e-7f), _mm512_set1_ps(2e-7f));
    const auto t0 = std::chrono::steady_clock::now();
    for (long n = 0; n < iters; n++) {
#pragma GCC unroll 20
        for (int k = 0; k < kAcc; k++) acc[k] = _mm512_dpbf16_ps(acc[k], a, c);
    }
    const auto t1 = std::chrono::steady_clock::now();
    __m512 sum = _mm512_setzero_ps();
    for (int k = 0; k < kAcc; k++) sum = _mm512_add_ps(sum, acc[k]);
    volatile float sink = _mm512_reduce_add_ps(sum);
    (void)sink;
    const double s = std::chrono::duration<double>(t1 - t0).count();
    return 4.0 * kAcc * 16.0 * double(iters) / s * 1e-9;
}
#endif

// the median of 5 runs of `once` lasting about `seconds` each
template <class F>
double measure(F once, double seconds) {
    long iters = 1 << 16;
    while (true) {
        const auto t0 = std::chrono::steady_clock::now();
        once(iters);
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (s > seconds / 4) {
            iters = static_cast<long>(double(iters) * seconds / s);
            break;
        }
        iters *= 2;
    }
    std::vector<double> runs;
    for (int r = 0; r < 5; r++) runs.push_back(once(iters));
    std::sort(runs.begin(), runs.end());
    return runs[2];
}

}  // namespace

double measure_peak_gflops(double seconds) {
    return measure(run_once, seconds);
}

double measure_bf16_peak_gflops(double seconds) {
#if defined(__AVX512BF16__)
    if (!__builtin_cpu_supports("avx512bf16")) return 0.0;  // built for a CPU with it, run on one without
    return measure(run_once_bf16, seconds);
#else
    (void)seconds;
    return 0.0;
#endif
}

}  // namespace hsac::perf
