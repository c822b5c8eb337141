// Repetition timing shared by `hsac bench` and the perf harnesses: calibrate an iteration count,
// then time `reps` repetitions and report the median with its range.
#pragma once

#include <functional>
#include <vector>

namespace hsac::perf {

struct TimingStats {
    double median_s = 0;  // seconds per call
    double min_s = 0;
    double max_s = 0;
    std::vector<double> per_call_s;  // one entry per repetition
    long calls_per_rep = 0;
};

// times fn() in reps repetitions of about rep_seconds each (one warm-up repetition first).
// The callable runs outside any hot path; the indirection is once per call, not per element.
TimingStats time_calls(const std::function<void()>& fn, int reps, double rep_seconds);

}  // namespace hsac::perf
