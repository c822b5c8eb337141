// The dense layer as a user would write it with Eigen 3.4, OpenBLAS or libxsmm: the baselines that
// `hsac bench dense` and perf_kernels time side by side with ours. Same contract as
// kernels::dense_forward / dense_backward (ReLU activation, W (O, I) row-major).
#pragma once

#include "perf/baselines/aligned.h"

namespace hsac::perf {

enum class Baseline { Eigen, OpenBlas, Libxsmm };

const char* baseline_name(Baseline which);

// owns whatever a baseline needs beyond the shared buffers (libxsmm's JIT kernels, its transposed
// weight copy and dz transpose), so the timed calls allocate nothing
class DenseBaseline {
public:
    DenseBaseline(Baseline which, int B, int I, int O);
    ~DenseBaseline();
    DenseBaseline(const DenseBaseline&) = delete;
    DenseBaseline& operator=(const DenseBaseline&) = delete;

    // y = relu(x · Wᵀ + b). libxsmm reads the transposed copy made by prepare_weights(w).
    void forward(float* y, const float* x, const float* w, const float* b);
    // dx += dz · W, dw += dzᵀ · x, db += Σ dz, dz = dy ⊙ relu'(y) (dz is scratch)
    void backward(float* dx, float* dw, float* db, float* dz, const float* dy, const float* y, const float* x,
                  const float* w);
    // libxsmm wants W in (I, O) layout; a weight update would have to redo this (not timed)
    void prepare_weights(const float* w);

    bool available() const { return ok_; }

private:
    Baseline which_;
    int B_, I_, O_;
    bool ok_ = true;
    AlignedVec<float> wt_, dzt_;
    void* fwd_ = nullptr;
    void* bwd_dx_ = nullptr;
    void* bwd_dw_ = nullptr;
};

}  // namespace hsac::perf
