// The CPU check of libhsac_policy, compiled for the baseline x86-64 (capi/CMakeLists.txt), so it
// runs on a CPU that lacks what the rest of the library was built for and can say so.
#include "capi/cpu_check.h"

namespace hsac::capi {

const char* cpu_missing(unsigned need) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_cpu_init();
    if ((need & kCpuAvx2) && !__builtin_cpu_supports("avx2")) return "AVX2";
    if ((need & kCpuFma) && !__builtin_cpu_supports("fma")) return "FMA";
    if ((need & kCpuBmi2) && !__builtin_cpu_supports("bmi2")) return "BMI2";
    if ((need & kCpuAvx512f) && !__builtin_cpu_supports("avx512f")) return "AVX-512F";
    if ((need & kCpuAvx512bw) && !__builtin_cpu_supports("avx512bw")) return "AVX-512BW";
    if ((need & kCpuAvx512vl) && !__builtin_cpu_supports("avx512vl")) return "AVX-512VL";
    if ((need & kCpuAvx512dq) && !__builtin_cpu_supports("avx512dq")) return "AVX-512DQ";
#else
    (void)need;
#endif
    return nullptr;
}

}  // namespace hsac::capi
