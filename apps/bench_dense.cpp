// `hsac bench dense`: one dense-layer shape, ours against Eigen, OpenBLAS and libxsmm in one process.
#include <algorithm>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>

#include "apps/bench.h"
#include "apps/cli.h"
#include "kernels/dense.h"
#include "kernels/dense_bf16.h"
#include "perf/baselines/aligned.h"
#include "perf/baselines/dense_baselines.h"
#include "perf/baselines/peak.h"
#include "perf/baselines/timing.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

// one shape's buffers, 64-byte aligned as arenas are, and what the rows of the table need
struct DenseBench {
    int B = 0, I = 0, O = 0, T = 1, reps = 0;
    double rep_s = 0, fwd_flops = 0, bwd_flops = 0;
    perf::AlignedVec<float> x, w, b, y, dy, dx, dw, db, dz;
};

struct DenseRow {
    std::string name;
    double fwd, fwd_lo, fwd_hi, bwd, bwd_lo, bwd_hi, fwd_us;
};

DenseBench dense_bench_create(int B, int I, int O) {
    DenseBench d;
    d.B = B;
    d.I = I;
    d.O = O;
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    auto fill = [&](perf::AlignedVec<float>& v, std::size_t n) {
        v.resize(n);
        for (auto& e : v) e = u(rng);
    };
    fill(d.x, std::size_t(B) * I);
    fill(d.w, std::size_t(O) * I);
    fill(d.b, std::size_t(O));
    fill(d.dy, std::size_t(B) * O);
    d.y.assign(std::size_t(B) * O, 0.0f);
    d.dz.assign(std::size_t(B) * O, 0.0f);
    d.dx.assign(std::size_t(B) * I, 0.0f);
    d.dw.assign(std::size_t(O) * I, 0.0f);
    d.db.assign(std::size_t(O), 0.0f);
    d.fwd_flops = 2.0 * B * I * O;
    d.bwd_flops = 4.0 * B * I * O;
    return d;
}

DenseRow dense_row(const DenseBench& d, const std::string& name, const perf::TimingStats& f,
                   const perf::TimingStats& g) {
    return {name,
            d.fwd_flops / f.median_s * 1e-9,
            d.fwd_flops / f.max_s * 1e-9,
            d.fwd_flops / f.min_s * 1e-9,
            d.bwd_flops / g.median_s * 1e-9,
            d.bwd_flops / g.max_s * 1e-9,
            d.bwd_flops / g.min_s * 1e-9,
            f.median_s * 1e6};
}

// ours, plain and with pre-packed weights: rows sliced across threads for T > 1 (the kernel itself
// never threads); returns the packing time
double dense_time_ours(DenseBench& d, std::vector<DenseRow>& rows) {
    const int B = d.B, I = d.I, O = d.O, T = d.T;
    const int grain = std::max(1, (B + 4 * T - 1) / (4 * T));
    auto ours_fwd = [&] {
        if (T == 1)
            return kernels::dense_forward(d.y.data(), d.x.data(), d.w.data(), d.b.data(), B, I, O,
                                          kernels::Act::Relu);
        tbb::parallel_for(0, (B + grain - 1) / grain, [&](int s) {
            const int r0 = s * grain, n = std::min(grain, B - r0);
            kernels::dense_forward(d.y.data() + std::size_t(r0) * O, d.x.data() + std::size_t(r0) * I,
                                   d.w.data(), d.b.data(), n, I, O, kernels::Act::Relu);
        });
    };
    auto ours_bwd = [&] {
        kernels::dense_backward(d.dx.data(), d.dw.data(), d.db.data(), d.dz.data(), d.dy.data(), d.y.data(),
                                d.x.data(), d.w.data(), B, I, O, kernels::Act::Relu);
    };
    ours_fwd();
    const auto ours_bwd_stats = perf::time_calls(ours_bwd, d.reps, d.rep_s);
    rows.push_back(dense_row(d, "ours", perf::time_calls(ours_fwd, d.reps, d.rep_s), ours_bwd_stats));
    // pre-packed weights (one dense_pack per optimiser step), the fair peer of libxsmm, whose
    // transposed weight copy is also made outside the timed loop; backward is the same kernel
    perf::AlignedVec<float> wp(kernels::dense_packed_size(I, O));
    auto ours_pack = [&] { kernels::dense_pack(wp.data(), d.w.data(), I, O); };
    const auto pack_stats = perf::time_calls(ours_pack, d.reps, d.rep_s);
    auto ours_fwd_packed = [&] {
        if (T == 1)
            return kernels::dense_forward_packed(d.y.data(), d.x.data(), wp.data(), d.b.data(), B, I, O,
                                                 kernels::Act::Relu);
        tbb::parallel_for(0, (B + grain - 1) / grain, [&](int s) {
            const int r0 = s * grain, n = std::min(grain, B - r0);
            kernels::dense_forward_packed(d.y.data() + std::size_t(r0) * O, d.x.data() + std::size_t(r0) * I,
                                          wp.data(), d.b.data(), n, I, O, kernels::Act::Relu);
        });
    };
    rows.push_back(
        dense_row(d, "ours_prepacked", perf::time_calls(ours_fwd_packed, d.reps, d.rep_s), ours_bwd_stats));
    // bf16 inputs and pre-packed bf16 weights (W and Wᵀ, once per optimiser step like the FP32
    // pack), fp32 sums (kernels/dense_bf16.h); one thread for the backward, as ours
    if (!kernels::dense_bf16_available()) {
        std::printf("ours_bf16: not run (%s)\n", kernels::dense_bf16_unavailable_reason());
        return pack_stats.median_s;
    }
    std::vector<kernels::bf16> wb(kernels::dense_bf16_packed_size(I, O)),
        xs(kernels::dense_bf16_scratch_size(B, I));
    kernels::dense_bf16_pack(wb.data(), d.w.data(), I, O);
    const std::size_t xrow = kernels::dense_bf16_scratch_size(1, I);
    auto ours_fwd_bf16 = [&] {
        if (T == 1)
            return kernels::dense_forward_bf16(d.y.data(), d.x.data(), wb.data(), d.b.data(), B, I, O,
                                               kernels::Act::Relu, xs.data());
        tbb::parallel_for(0, (B + grain - 1) / grain, [&](int s) {
            const int r0 = s * grain, n = std::min(grain, B - r0);
            kernels::dense_forward_bf16(d.y.data() + std::size_t(r0) * O, d.x.data() + std::size_t(r0) * I,
                                        wb.data(), d.b.data(), n, I, O, kernels::Act::Relu,
                                        xs.data() + std::size_t(r0) * xrow);
        });
    };
    std::vector<kernels::bf16> wbt(kernels::dense_bf16_packed_size(O, I)),
        bs(kernels::dense_bf16_backward_scratch_size(B, I, O));
    kernels::dense_bf16_pack_t(wbt.data(), d.w.data(), O, I);
    auto ours_bwd_bf16 = [&] {
        kernels::dense_backward_bf16(d.dx.data(), d.dw.data(), d.db.data(), d.dz.data(), d.dy.data(),
                                     d.y.data(), d.x.data(), wbt.data(), B, I, O, kernels::Act::Relu,
                                     bs.data());
    };
    const auto bwd_bf16 = perf::time_calls(ours_bwd_bf16, d.reps, d.rep_s);
    rows.push_back(dense_row(d, "ours_bf16", perf::time_calls(ours_fwd_bf16, d.reps, d.rep_s), bwd_bf16));
    return pack_stats.median_s;
}

void dense_time_baselines(DenseBench& d, std::vector<DenseRow>& rows) {
    for (auto which : {perf::Baseline::Eigen, perf::Baseline::OpenBlas, perf::Baseline::Libxsmm}) {
        perf::DenseBaseline base(which, d.B, d.I, d.O);
        if (!base.available()) continue;
        base.prepare_weights(d.w.data());
        auto f = [&] { base.forward(d.y.data(), d.x.data(), d.w.data(), d.b.data()); };
        auto g = [&] {
            base.backward(d.dx.data(), d.dw.data(), d.db.data(), d.dz.data(), d.dy.data(), d.y.data(),
                          d.x.data(), d.w.data());
        };
        f();
        rows.push_back(dense_row(d, perf::baseline_name(which), perf::time_calls(f, d.reps, d.rep_s),
                                 perf::time_calls(g, d.reps, d.rep_s)));
    }
}

// %peak of a bf16 row is of the measured bf16 peak (vdpbf16ps chains), of the others the fp32 peak
void dense_report(const DenseBench& d, const std::vector<DenseRow>& rows, double peak, double peak_bf16,
                  nlohmann::json& out) {
    std::printf("dense B=%d I=%d O=%d threads=%d, median of %d (range), measured peak %.1f GFLOP/s/core", d.B,
                d.I, d.O, d.T, d.reps, peak);
    if (peak_bf16 > 0) std::printf(" (bf16: %.1f)", peak_bf16);
    std::printf("\n");
    std::printf("%-15s %22s %22s %10s %8s %8s\n", "impl", "fwd GFLOP/s", "bwd GFLOP/s", "fwd us", "fwd/us",
                "%peak");
    for (const auto& r : rows) {
        std::printf("%-15s %8.1f [%5.1f,%5.1f] %8.1f [%5.1f,%5.1f] %10.3f %7.2fx %7.1f%%\n", r.name.c_str(),
                    r.fwd, r.fwd_lo, r.fwd_hi, r.bwd, r.bwd_lo, r.bwd_hi, r.fwd_us, rows[0].fwd / r.fwd,
                    100.0 * r.fwd / ((r.name == "ours_bf16" && peak_bf16 > 0 ? peak_bf16 : peak) * d.T));
        out[r.name + "_fwd_gflops"] = r.fwd;
        out[r.name + "_bwd_gflops"] = r.bwd;
        out[r.name + "_fwd_gflops_range"] = {r.fwd_lo, r.fwd_hi};
        out[r.name + "_bwd_gflops_range"] = {r.bwd_lo, r.bwd_hi};
        out[r.name + "_fwd_us"] = r.fwd_us;
        out[r.name + "_fwd_bwd_gflops"] =
            (d.fwd_flops + d.bwd_flops) / (d.fwd_flops / r.fwd + d.bwd_flops / r.bwd);
    }
}

}  // namespace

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
    // the peak is a machine constant that load can only lower: the larger of a measurement before
    // and after the timed runs
    const double peak_before = perf::measure_peak_gflops(), bf16_before = perf::measure_bf16_peak_gflops();
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(T));
    DenseBench d = dense_bench_create(B, I, O);
    d.T = T;
    d.reps = reps;
    d.rep_s = rep_s;
    nlohmann::json out = {{"batch", d.B}, {"in", d.I}, {"out", d.O}, {"threads", d.T}, {"reps", d.reps}};
    std::vector<DenseRow> rows;
    out["ours_pack_us"] = dense_time_ours(d, rows) * 1e6;
    dense_time_baselines(d, rows);
    const double peak = std::max(peak_before, perf::measure_peak_gflops());
    const double peak_bf16 = std::max(bf16_before, perf::measure_bf16_peak_gflops());
    out["peak_gflops"] = peak;
    if (peak_bf16 > 0) out["bf16_peak_gflops"] = peak_bf16;
    dense_report(d, rows, peak, peak_bf16, out);
    if (args.flag("json")) std::printf("%s\n", out.dump().c_str());
    return 0;
}

}  // namespace hsac::apps
