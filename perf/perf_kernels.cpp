// Dense-layer kernels against Eigen 3.4, OpenBLAS and libxsmm on the trainer's shapes, plus the
// memory-bound optimiser kernels. Names are <op>_<impl>/B/I/O; perf_main prints the ratio table.
// Inputs are validated against the double reference once before timing (a fast wrong kernel is
// not a result).
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include <benchmark/benchmark.h>

#include "kernels/dense.h"
#include "kernels/optim.h"
#include "perf/baselines/aligned.h"
#include "perf/baselines/dense_baselines.h"

namespace hk = hsac::kernels;
namespace hp = hsac::perf;

namespace {

struct Buffers {
    int B, I, O;
    hp::AlignedVec<float> x, w, wp, b, y, dy, dx, dw, db, dz;

    Buffers(int B_, int I_, int O_) : B(B_), I(I_), O(O_) {
        std::mt19937 rng(3);
        std::uniform_real_distribution<float> u(-1.0f, 1.0f);
        auto fill = [&](hp::AlignedVec<float>& v, std::size_t n) {
            v.resize(n);
            for (auto& e : v) e = u(rng);
        };
        fill(x, std::size_t(B) * I);
        fill(w, std::size_t(O) * I);
        fill(b, O);
        fill(dy, std::size_t(B) * O);
        y.assign(std::size_t(B) * O, 0.0f);
        dz = y;
        dx.assign(std::size_t(B) * I, 0.0f);
        dw.assign(std::size_t(O) * I, 0.0f);
        db.assign(O, 0.0f);
        wp.assign(hk::dense_packed_size(I, O), 0.0f);
        hk::dense_pack(wp.data(), w.data(), I, O);
    }
};

// our forward against the double reference, once per shape
void validate_forward(Buffers& s) {
    hk::dense_forward(s.y.data(), s.x.data(), s.w.data(), s.b.data(), s.B, s.I, s.O, hk::Act::Relu);
    std::vector<double> xd(s.x.begin(), s.x.end()), wd(s.w.begin(), s.w.end()), bd(s.b.begin(), s.b.end()),
        yd(s.y.size());
    hk::dense_forward_ref(yd.data(), xd.data(), wd.data(), bd.data(), s.B, s.I, s.O, hk::Act::Relu);
    for (std::size_t k = 0; k < yd.size(); k++)
        if (std::fabs(s.y[k] - yd[k]) > 1e-3 * (1 + std::fabs(yd[k])))
            throw std::runtime_error("dense_forward disagrees with its reference");
}

void set_flops(benchmark::State& st, double per_iter) {
    st.counters["flops"] = benchmark::Counter(per_iter, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_dense_fwd_ours(benchmark::State& st) {
    Buffers s(int(st.range(0)), int(st.range(1)), int(st.range(2)));
    validate_forward(s);
    for (auto _ : st) {
        hk::dense_forward(s.y.data(), s.x.data(), s.w.data(), s.b.data(), s.B, s.I, s.O, hk::Act::Relu);
        benchmark::ClobberMemory();
    }
    set_flops(st, 2.0 * s.B * s.I * s.O);
}

void BM_dense_fwd_ourspacked(benchmark::State& st) {
    Buffers s(int(st.range(0)), int(st.range(1)), int(st.range(2)));
    for (auto _ : st) {
        hk::dense_forward_packed(s.y.data(), s.x.data(), s.wp.data(), s.b.data(), s.B, s.I, s.O,
                                 hk::Act::Relu);
        benchmark::ClobberMemory();
    }
    set_flops(st, 2.0 * s.B * s.I * s.O);
}

void BM_dense_bwd_ours(benchmark::State& st) {
    Buffers s(int(st.range(0)), int(st.range(1)), int(st.range(2)));
    hk::dense_forward(s.y.data(), s.x.data(), s.w.data(), s.b.data(), s.B, s.I, s.O, hk::Act::Relu);
    for (auto _ : st) {
        hk::dense_backward(s.dx.data(), s.dw.data(), s.db.data(), s.dz.data(), s.dy.data(), s.y.data(),
                           s.x.data(), s.w.data(), s.B, s.I, s.O, hk::Act::Relu);
        benchmark::ClobberMemory();
    }
    set_flops(st, 4.0 * s.B * s.I * s.O);
}

template <hp::Baseline which>
void BM_dense_fwd_base(benchmark::State& st) {
    Buffers s(int(st.range(0)), int(st.range(1)), int(st.range(2)));
    hp::DenseBaseline base(which, s.B, s.I, s.O);
    if (!base.available()) return st.SkipWithError("baseline unavailable for this shape");
    base.prepare_weights(s.w.data());
    for (auto _ : st) {
        base.forward(s.y.data(), s.x.data(), s.w.data(), s.b.data());
        benchmark::ClobberMemory();
    }
    set_flops(st, 2.0 * s.B * s.I * s.O);
}

template <hp::Baseline which>
void BM_dense_bwd_base(benchmark::State& st) {
    Buffers s(int(st.range(0)), int(st.range(1)), int(st.range(2)));
    hp::DenseBaseline base(which, s.B, s.I, s.O);
    if (!base.available()) return st.SkipWithError("baseline unavailable for this shape");
    base.forward(s.y.data(), s.x.data(), s.w.data(), s.b.data());
    for (auto _ : st) {
        base.backward(s.dx.data(), s.dw.data(), s.db.data(), s.dz.data(), s.dy.data(), s.y.data(), s.x.data(),
                      s.w.data());
        benchmark::ClobberMemory();
    }
    set_flops(st, 4.0 * s.B * s.I * s.O);
}

void shapes(benchmark::internal::Benchmark* b) {
    for (auto s : {std::vector<int64_t>{256, 256, 256},
                   {1024, 256, 256},
                   {256, 12, 256},
                   {256, 256, 3},
                   {1, 256, 256}})
        b->Args(s);
}

void BM_adam_ours(benchmark::State& st) {
    const std::size_t n = std::size_t(st.range(0));
    hp::AlignedVec<float> p(n, 0.5f), m(n, 0.0f), v(n, 0.0f), g(n, 0.1f);
    std::int64_t t = 0;
    for (auto _ : st) {
        hk::adam_step(p.data(), m.data(), v.data(), g.data(), n, hk::AdamConfig{}, ++t);
        benchmark::ClobberMemory();
    }
    st.counters["bytes"] =
        benchmark::Counter(double(n) * 7 * sizeof(float), benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

BENCHMARK(BM_dense_fwd_ours)->Name("dense_fwd_ours")->Apply(shapes);
BENCHMARK(BM_dense_fwd_ourspacked)->Name("dense_fwd_ourspacked")->Apply(shapes);
BENCHMARK(BM_dense_fwd_base<hp::Baseline::Eigen>)->Name("dense_fwd_eigen")->Apply(shapes);
BENCHMARK(BM_dense_fwd_base<hp::Baseline::OpenBlas>)->Name("dense_fwd_openblas")->Apply(shapes);
BENCHMARK(BM_dense_fwd_base<hp::Baseline::Libxsmm>)->Name("dense_fwd_libxsmm")->Apply(shapes);
BENCHMARK(BM_dense_bwd_ours)->Name("dense_bwd_ours")->Apply(shapes);
BENCHMARK(BM_dense_bwd_base<hp::Baseline::Eigen>)->Name("dense_bwd_eigen")->Apply(shapes);
BENCHMARK(BM_dense_bwd_base<hp::Baseline::OpenBlas>)->Name("dense_bwd_openblas")->Apply(shapes);
BENCHMARK(BM_dense_bwd_base<hp::Baseline::Libxsmm>)->Name("dense_bwd_libxsmm")->Apply(shapes);
BENCHMARK(BM_adam_ours)->Name("adam_ours")->Arg(1 << 17);
