// Shared main for the Google Benchmark binaries: runs the benchmarks, then prints a table that
// pairs every `<op>_<impl>/<shape>` with `<op>_ours/<shape>` (median aggregates when repetitions
// are on): GFLOP/s, ours ÷ impl, and % of the measured single-core peak (HSAC_PEAK_GFLOPS
// overrides the measurement).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "perf/baselines/peak.h"

namespace {

struct Entry {
    double gflops = 0;
    double lo = 1e300, hi = 0;
};

// collects the "flops" rate of every run: medians from aggregates, ranges from the repetitions
class RatioReporter : public benchmark::ConsoleReporter {
public:
    void ReportRuns(const std::vector<Run>& runs) override {
        benchmark::ConsoleReporter::ReportRuns(runs);
        for (const auto& r : runs) {
            const auto it = r.counters.find("flops");
            if (it == r.counters.end()) continue;
            const std::string name = r.run_name.str();
            Entry& e = table_[name];
            if (r.run_type == Run::RT_Aggregate) {
                if (r.aggregate_name == "median") e.gflops = it->second.value * 1e-9;
            } else {
                const double g = it->second.value * 1e-9;
                e.lo = std::min(e.lo, g);
                e.hi = std::max(e.hi, g);
                if (e.gflops == 0) e.gflops = g;
            }
        }
    }

    void print_ratios(double peak) const {
        std::printf("\n%-44s %10s %17s %9s %7s\n", "benchmark", "GFLOP/s", "range", "ours/it", "%peak");
        for (const auto& [name, e] : table_) {
            // "dense_fwd_eigen/256/256/256" -> op "dense_fwd", shape "/256/256/256"
            const auto slash = name.find('/');
            const std::string head = name.substr(0, slash),
                              shape = slash == std::string::npos ? "" : name.substr(slash);
            const auto us = head.rfind('_');
            const std::string op = head.substr(0, us);
            const auto ours = table_.find(op + "_ours" + shape);
            const double ratio = ours == table_.end() ? 0 : ours->second.gflops / e.gflops;
            std::printf("%-44s %10.1f [%6.1f,%6.1f] %8.2fx %6.1f%%\n", name.c_str(), e.gflops, e.lo, e.hi,
                        ratio, 100.0 * e.gflops / peak);
        }
    }

private:
    std::map<std::string, Entry> table_;
};

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    RatioReporter reporter;
    // the peak is a machine constant that load on a shared machine can only lower: measure it before
    // and after the run and keep the larger
    const char* env = std::getenv("HSAC_PEAK_GFLOPS");
    const double peak_before = env ? 0.0 : hsac::perf::measure_peak_gflops();
    benchmark::RunSpecifiedBenchmarks(&reporter);
    const double peak = env ? std::atof(env) : std::max(peak_before, hsac::perf::measure_peak_gflops());
    std::printf("\nsingle-core FP32 peak: %.1f GFLOP/s (%s)\n", peak, env ? "HSAC_PEAK_GFLOPS" : "measured");
    reporter.print_ratios(peak);
    benchmark::Shutdown();
    return 0;
}
