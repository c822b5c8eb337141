// What libhsac_policy was compiled for, checked against the running CPU before any kernel runs.
#pragma once

namespace hsac::capi {

enum : unsigned {
    kCpuAvx2 = 1u << 0,
    kCpuFma = 1u << 1,
    kCpuBmi2 = 1u << 2,
    kCpuAvx512f = 1u << 3,
    kCpuAvx512bw = 1u << 4,
    kCpuAvx512vl = 1u << 5,
    kCpuAvx512dq = 1u << 6,
};

// the instruction sets of this translation unit's compilation (call from code built like the kernels)
constexpr unsigned cpu_compiled() {
    unsigned s = 0;
#if defined(__AVX2__)
    s |= kCpuAvx2;
#endif
#if defined(__FMA__)
    s |= kCpuFma;
#endif
#if defined(__BMI2__)
    s |= kCpuBmi2;
#endif
#if defined(__AVX512F__)
    s |= kCpuAvx512f;
#endif
#if defined(__AVX512BW__)
    s |= kCpuAvx512bw;
#endif
#if defined(__AVX512VL__)
    s |= kCpuAvx512vl;
#endif
#if defined(__AVX512DQ__)
    s |= kCpuAvx512dq;
#endif
    return s;
}

// the first of `need` this CPU lacks, or null (cpu_check.cpp is built for the baseline x86-64)
const char* cpu_missing(unsigned need);

}  // namespace hsac::capi
