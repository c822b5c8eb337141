#include "perf/baselines/dense_baselines.h"

#include <algorithm>
#include <cblas.h>
#include <libxsmm.h>

#include <Eigen/Core>

namespace hsac::perf {

namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MapMat = Eigen::Map<RowMat>;
using CMapMat = Eigen::Map<const RowMat>;
using CMapVec = Eigen::Map<const Eigen::VectorXf>;

void bias_relu(float* y, const float* b, int B, int O) {
    for (int r = 0; r < B; r++)
        for (int o = 0; o < O; o++) y[r * O + o] = std::max(y[r * O + o] + b[o], 0.0f);
}

void relu_grad(float* dz, const float* dy, const float* y, int n) {
    for (int k = 0; k < n; k++) dz[k] = y[k] > 0.0f ? dy[k] : 0.0f;
}

void col_sum_add(float* db, const float* dz, int B, int O) {
    for (int r = 0; r < B; r++)
        for (int o = 0; o < O; o++) db[o] += dz[r * O + o];
}

}  // namespace

const char* baseline_name(Baseline which) {
    switch (which) {
        case Baseline::Eigen:
            return "eigen";
        case Baseline::OpenBlas:
            return "openblas";
        case Baseline::Libxsmm:
            return "libxsmm";
    }
    return "?";
}

DenseBaseline::DenseBaseline(Baseline which, int B, int I, int O) : which_(which), B_(B), I_(I), O_(O) {
    if (which_ == Baseline::OpenBlas) openblas_set_num_threads(1);
    if (which_ != Baseline::Libxsmm) return;
    libxsmm_init();
    wt_.assign(static_cast<size_t>(I) * O, 0.0f);
    dzt_.assign(static_cast<size_t>(B) * O, 0.0f);
    const float one = 1.0f, zero = 0.0f;
    const int flags = LIBXSMM_GEMM_FLAG_NONE, pf = LIBXSMM_GEMM_PREFETCH_NONE;
    // column-major views: y(O×B) = Wt(O×I)·x(I×B); dx(I×B) += W(I×O)·dz(O×B); dw(I×O) += x(I×B)·dzᵀ(B×O)
    libxsmm_blasint lda = O, ldb = I, ldc = O;
    fwd_ = reinterpret_cast<void*>(libxsmm_smmdispatch(O, B, I, &lda, &ldb, &ldc, &one, &zero, &flags, &pf));
    libxsmm_blasint lda2 = I, ldb2 = O, ldc2 = I;
    bwd_dx_ =
        reinterpret_cast<void*>(libxsmm_smmdispatch(I, B, O, &lda2, &ldb2, &ldc2, &one, &one, &flags, &pf));
    libxsmm_blasint lda3 = I, ldb3 = B, ldc3 = I;
    bwd_dw_ =
        reinterpret_cast<void*>(libxsmm_smmdispatch(I, O, B, &lda3, &ldb3, &ldc3, &one, &one, &flags, &pf));
    ok_ = fwd_ && bwd_dx_ && bwd_dw_;
}

DenseBaseline::~DenseBaseline() = default;

void DenseBaseline::prepare_weights(const float* w) {
    if (which_ != Baseline::Libxsmm) return;
    for (int o = 0; o < O_; o++)
        for (int i = 0; i < I_; i++)
            wt_[static_cast<size_t>(i) * O_ + o] = w[static_cast<size_t>(o) * I_ + i];
}

void DenseBaseline::forward(float* y, const float* x, const float* w, const float* b) {
    switch (which_) {
        case Baseline::Eigen: {
            MapMat Y(y, B_, O_);
            Y.noalias() = CMapMat(x, B_, I_) * CMapMat(w, O_, I_).transpose();
            Y.rowwise() += CMapVec(b, O_).transpose();
            Y = Y.cwiseMax(0.0f);
            return;
        }
        case Baseline::OpenBlas:
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, B_, O_, I_, 1.0f, x, I_, w, I_, 0.0f, y, O_);
            bias_relu(y, b, B_, O_);
            return;
        case Baseline::Libxsmm:
            reinterpret_cast<libxsmm_smmfunction>(fwd_)(wt_.data(), x, y);
            bias_relu(y, b, B_, O_);
            return;
    }
}

void DenseBaseline::backward(float* dx, float* dw, float* db, float* dz, const float* dy, const float* y,
                             const float* x, const float* w) {
    relu_grad(dz, dy, y, B_ * O_);
    col_sum_add(db, dz, B_, O_);
    switch (which_) {
        case Baseline::Eigen: {
            const CMapMat Dz(dz, B_, O_);
            MapMat(dw, O_, I_).noalias() += Dz.transpose() * CMapMat(x, B_, I_);
            if (dx) MapMat(dx, B_, I_).noalias() += Dz * CMapMat(w, O_, I_);
            return;
        }
        case Baseline::OpenBlas:
            cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, O_, I_, B_, 1.0f, dz, O_, x, I_, 1.0f, dw,
                        I_);
            if (dx)
                cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, B_, I_, O_, 1.0f, dz, O_, w, I_, 1.0f,
                            dx, I_);
            return;
        case Baseline::Libxsmm:
            for (int r = 0; r < B_; r++)
                for (int o = 0; o < O_; o++)
                    dzt_[static_cast<size_t>(o) * B_ + r] = dz[static_cast<size_t>(r) * O_ + o];
            reinterpret_cast<libxsmm_smmfunction>(bwd_dw_)(x, dzt_.data(), dw);
            if (dx) reinterpret_cast<libxsmm_smmfunction>(bwd_dx_)(w, dz, dx);
            return;
    }
}

}  // namespace hsac::perf
