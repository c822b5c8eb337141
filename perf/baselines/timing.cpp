#include "perf/baselines/timing.h"

#include <algorithm>
#include <chrono>

namespace hsac::perf {

TimingStats time_calls(const std::function<void()>& fn, int reps, double rep_seconds) {
    using clock = std::chrono::steady_clock;
    // calibrate: double the count until one batch takes a tenth of a repetition
    long n = 1;
    while (true) {
        const auto t0 = clock::now();
        for (long k = 0; k < n; k++) fn();
        const double s = std::chrono::duration<double>(clock::now() - t0).count();
        if (s >= rep_seconds / 10 || n >= (1L << 30)) {
            n = std::max(1L, static_cast<long>(double(n) * rep_seconds / std::max(s, 1e-9)));
            break;
        }
        n *= 2;
    }
    TimingStats st;
    st.calls_per_rep = n;
    for (int r = 0; r < reps; r++) {
        const auto t0 = clock::now();
        for (long k = 0; k < n; k++) fn();
        st.per_call_s.push_back(std::chrono::duration<double>(clock::now() - t0).count() / double(n));
    }
    std::vector<double> sorted = st.per_call_s;
    std::sort(sorted.begin(), sorted.end());
    st.min_s = sorted.front();
    st.max_s = sorted.back();
    st.median_s = sorted.size() % 2 ? sorted[sorted.size() / 2]
                                    : 0.5 * (sorted[sorted.size() / 2 - 1] + sorted[sorted.size() / 2]);
    return st;
}

}  // namespace hsac::perf
