// `hsac bench dense`: one dense-layer shape, ours against Eigen, OpenBLAS and libxsmm in one process.
#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>

#include "apps/bench.h"
#include "apps/cli.h"
#include "kernels/dense.h"
#include "perf/baselines/aligned.h"
#include "perf/baselines/dense_baselines.h"
#include "perf/baselines/peak.h"
#include "perf/baselines/timing.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

int bench_dense(int argc, char** argv, int first) {
    Args args("bench dense",
              {{"batch", "B", "rows of x", "256"},
               {"in", "I", "input features", "256"},
               {"out", "O", "output features", "256"},
               {"threads", "T", "threads for our kernel (rows sliced across TBB workers) and OpenBLAS", "1"},
               {"reps", "N", "timed repetitions (median reported)", "5"},
               {"rep-seconds", "S", "length of one repetition", "0.1"},
               {"json", "", "print one JSON object as the last line"}},
              argc, argv, first);
    if (args.help()) {
        std::printf("%s", args.usage("Times y = relu(x·Wᵀ + b) and its backward (dx, dW, db) for one shape.\n"
                                     "GFLOP/s use 2·B·I·O for forward and 4·B·I·O for backward.")
                              .c_str());
        return 0;
    }
    const int B = static_cast<int>(args.integer("batch", 256, 1, 1 << 16));
    const int I = static_cast<int>(args.integer("in", 256, 1, 1 << 14));
    const int O = static_cast<int>(args.integer("out", 256, 1, 1 << 14));
    const int T = static_cast<int>(args.integer("threads", 1, 1, 256));
    const int reps = static_cast<int>(args.integer("reps", 5, 1, 1000));
    const double rep_s = args.real("rep-seconds", 0.1, 1e-3, 60.0);
    const bool json = args.flag("json");
    // the peak is a machine constant that load can only lower: the larger of a measurement before
    // and after the timed runs
    const double peak_before = perf::measure_peak_gflops();
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(T));

    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    auto fill = [&](perf::AlignedVec<float>& v, std::size_t n) {
        v.resize(n);
        for (auto& e : v) e = u(rng);
    };
    perf::AlignedVec<float> x, w, b, y, dy, dx, dw, db, dz;  // 64-byte aligned, as arenas are
    fill(x, std::size_t(B) * I);
    fill(w, std::size_t(O) * I);
    fill(b, std::size_t(O));
    fill(dy, std::size_t(B) * O);
    y.assign(std::size_t(B) * O, 0.0f);
    dz.assign(std::size_t(B) * O, 0.0f);
    dx.assign(std::size_t(B) * I, 0.0f);
    dw.assign(std::size_t(O) * I, 0.0f);
    db.assign(std::size_t(O), 0.0f);

    const double fwd_flops = 2.0 * B * I * O, bwd_flops = 4.0 * B * I * O;
    nlohmann::json out = {{"batch", B}, {"in", I}, {"out", O}, {"threads", T}, {"reps", reps}};

    // ours: rows sliced across threads for T > 1 (the kernel itself never threads)
    const int grain = std::max(1, (B + 4 * T - 1) / (4 * T));
    auto ours_fwd = [&] {
        if (T == 1)
            return kernels::dense_forward(y.data(), x.data(), w.data(), b.data(), B, I, O,
                                          kernels::Act::Relu);
        tbb::parallel_for(0, (B + grain - 1) / grain, [&](int s) {
            const int r0 = s * grain, n = std::min(grain, B - r0);
            kernels::dense_forward(y.data() + std::size_t(r0) * O, x.data() + std::size_t(r0) * I, w.data(),
                                   b.data(), n, I, O, kernels::Act::Relu);
        });
    };
    auto ours_bwd = [&] {
        kernels::dense_backward(dx.data(), dw.data(), db.data(), dz.data(), dy.data(), y.data(), x.data(),
                                w.data(), B, I, O, kernels::Act::Relu);
    };

    struct Row {
        std::string name;
        double fwd, fwd_lo, fwd_hi, bwd, bwd_lo, bwd_hi, fwd_us;
    };

    std::vector<Row> rows;
    auto record = [&](const std::string& name, const perf::TimingStats& f, const perf::TimingStats& g) {
        rows.push_back({name, fwd_flops / f.median_s * 1e-9, fwd_flops / f.max_s * 1e-9,
                        fwd_flops / f.min_s * 1e-9, bwd_flops / g.median_s * 1e-9, bwd_flops / g.max_s * 1e-9,
                        bwd_flops / g.min_s * 1e-9, f.median_s * 1e6});
    };
    ours_fwd();
    const auto ours_bwd_stats = perf::time_calls(ours_bwd, reps, rep_s);
    record("ours", perf::time_calls(ours_fwd, reps, rep_s), ours_bwd_stats);
    // pre-packed weights (one dense_pack per optimiser step), the fair peer of libxsmm, whose
    // transposed weight copy is also made outside the timed loop; backward is the same kernel
    perf::AlignedVec<float> wp(kernels::dense_packed_size(I, O));
    auto ours_pack = [&] { kernels::dense_pack(wp.data(), w.data(), I, O); };
    const auto pack_stats = perf::time_calls(ours_pack, reps, rep_s);
    auto ours_fwd_packed = [&] {
        if (T == 1)
            return kernels::dense_forward_packed(y.data(), x.data(), wp.data(), b.data(), B, I, O,
                                                 kernels::Act::Relu);
        tbb::parallel_for(0, (B + grain - 1) / grain, [&](int s) {
            const int r0 = s * grain, n = std::min(grain, B - r0);
            kernels::dense_forward_packed(y.data() + std::size_t(r0) * O, x.data() + std::size_t(r0) * I,
                                          wp.data(), b.data(), n, I, O, kernels::Act::Relu);
        });
    };
    record("ours_prepacked", perf::time_calls(ours_fwd_packed, reps, rep_s), ours_bwd_stats);
    out["ours_pack_us"] = pack_stats.median_s * 1e6;
    for (auto which : {perf::Baseline::Eigen, perf::Baseline::OpenBlas, perf::Baseline::Libxsmm}) {
        perf::DenseBaseline base(which, B, I, O);
        if (!base.available()) continue;
        base.prepare_weights(w.data());
        auto f = [&] { base.forward(y.data(), x.data(), w.data(), b.data()); };
        auto g = [&] {
            base.backward(dx.data(), dw.data(), db.data(), dz.data(), dy.data(), y.data(), x.data(),
                          w.data());
        };
        f();
        record(perf::baseline_name(which), perf::time_calls(f, reps, rep_s),
               perf::time_calls(g, reps, rep_s));
    }
    const double peak = std::max(peak_before, perf::measure_peak_gflops());
    out["peak_gflops"] = peak;
    std::printf("dense B=%d I=%d O=%d threads=%d, median of %d (range), measured peak %.1f GFLOP/s/core\n", B,
                I, O, T, reps, peak);
    std::printf("%-15s %22s %22s %10s %8s %8s\n", "impl", "fwd GFLOP/s", "bwd GFLOP/s", "fwd us", "fwd/us",
                "%peak");
    for (const auto& r : rows) {
        std::printf("%-15s %8.1f [%5.1f,%5.1f] %8.1f [%5.1f,%5.1f] %10.3f %7.2fx %7.1f%%\n", r.name.c_str(),
                    r.fwd, r.fwd_lo, r.fwd_hi, r.bwd, r.bwd_lo, r.bwd_hi, r.fwd_us, rows[0].fwd / r.fwd,
                    100.0 * r.fwd / (peak * T));
        out[r.name + "_fwd_gflops"] = r.fwd;
        out[r.name + "_bwd_gflops"] = r.bwd;
        out[r.name + "_fwd_gflops_range"] = {r.fwd_lo, r.fwd_hi};
        out[r.name + "_bwd_gflops_range"] = {r.bwd_lo, r.bwd_hi};
        out[r.name + "_fwd_us"] = r.fwd_us;
        out[r.name + "_fwd_bwd_gflops"] = (fwd_flops + bwd_flops) / (fwd_flops / r.fwd + bwd_flops / r.bwd);
    }
    if (json) std::printf("%s\n", out.dump().c_str());
    return 0;
}

}  // namespace hsac::apps
