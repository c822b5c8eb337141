// Dense (fully connected) layer with a fused activation: forward, backward, and their scalar twins.
//
// Layouts: x (B, I), y (B, O) and dy (B, O) are row-major with rows packed (leading dimension I or O);
// W (O, I) is row-major, one row of weights per output feature, as in torch.nn.Linear; b has O entries.
//
// Flop model (for benchmarks): forward 2·B·I·O; backward 4·B·I·O with dx, 2·B·I·O without.
#pragma once

#include <cstddef>

namespace hsac::kernels {

// activation fused into the dense output; its derivative is taken from the output y
enum class Act : int { Identity = 0, Relu = 1, LeakyRelu = 2, Tanh = 3 };

// slope of LeakyRelu for negative inputs (the torch default)
inline constexpr float kLeakySlope = 0.01f;

// y = act(x · Wᵀ + b): y (B, O) is written; b may be null (no bias). Rows may be unaligned.
// For B = 1 a matrix-vector path streams W once (the acting path).
// ldw: the row stride of W when it is the first I columns of a wider matrix (0: I), e.g. a critic's
// observation columns.
void dense_forward(float* y, const float* x, const float* w, const float* b, int B, int I, int O, Act act,
                   int ldw = 0);

// Whether dense_forward(B, I, O) computes every output as one FMA chain along k = 0, 1, … I − 1
// from zero, then adds the bias and applies the activation (the packed path within one k-block).
// Then a forward over more columns can be split: y0 = dense_forward of the first I0 columns without
// bias, continued by dense_forward_continue over the rest, has the bits of the whole forward.
bool dense_forward_is_one_chain(int B, int I, int O);
// the same for dense_forward_packed
bool dense_forward_packed_is_one_chain(int I, int O);

// y (R, O) = act(base[r / rows_per_base] + xa[r] · Waᵀ + b): continues base's FMA chains over A more
// columns, in order, then adds b (may be null) and applies act. wt (A, O) holds those columns of W
// transposed (wt[j·O + o] = W[o][I0 + j]); xa's rows (A values each) are ldxa apart. With base from
// dense_forward of the first I0 columns (no bias) this is the whole forward's bits where
// dense_forward_is_one_chain holds: the multi-pass critic computes its observation part once per
// row and continues it once per pass.
void dense_forward_continue(float* y, const float* base, int rows_per_base, const float* xa, int ldxa,
                            const float* wt, const float* b, int R, int A, int O, Act act);

// y (B, O) = x · W[:, :I]ᵀ (no bias, no activation) from wp = dense_pack of the whole W (O, I_packed),
// I ≤ I_packed; x (B, I). For O > kDensePackThinO and I_packed within one k-block
// (dense_forward_packed_is_one_chain(I_packed, O)): the first I steps of the packed forward's chains.
void dense_forward_packed_prefix(float* y, const float* x, const float* wp, int I_packed, int B, int I,
                                 int O);

// Backward of dense_forward. dy (B, O) is the gradient with respect to y; y and x are the forward
// output and input. Accumulates: dx (B, I) += dz · W (dx may be null when x is data),
// dw (O, I) += dzᵀ · x (dw may be null: input gradients only), db (O) += Σ_b dz (db may be null),
// where dz = dy ⊙ act'(y).
// dz (B, O) is caller scratch that receives dz; it may alias dy (dy is then overwritten), and it
// may be null when act is Identity (dz = dy is used directly).
// dx_begin: only dx's columns [dx_begin, I) are computed, the others left as they are (a critic
// needs the gradient at its action inputs, not at the observation that comes first).
// dx_assign: those columns are set to dz · W instead (the bits of adding it to zeros), so a caller
// whose dx is fresh scratch need not zero it first (an MLP's inner layers).
void dense_backward(float* dx, float* dw, float* db, float* dz, const float* dy, const float* y,
                    const float* x, const float* w, int B, int I, int O, Act act, int dx_begin = 0,
                    bool dx_assign = false);

// Pre-packed weights, for a W that is read by several forwards before it changes (one pack per
// optimiser step instead of one per call, and the acting path): panels of kDensePackNR outputs,
// each panel I rows of kDensePackNR floats, panel p at wp + p·I·kDensePackNR, entry
// wp[p·I·NR + i·NR + j] = W[p·NR + j][i], zero past O. Thin heads (O ≤ kDensePackThinO) keep the
// plain (O, I) layout, which their dot-product path reads. The layout is the same in every build.
inline constexpr int kDensePackNR = 32;
inline constexpr int kDensePackThinO = 8;

// floats needed by dense_pack for an (O, I) weight matrix
inline std::size_t dense_packed_size(int I, int O) {
    if (O <= kDensePackThinO) return static_cast<std::size_t>(O) * static_cast<std::size_t>(I);
    return static_cast<std::size_t>((O + kDensePackNR - 1) / kDensePackNR) * kDensePackNR *
           static_cast<std::size_t>(I);
}

// wp (dense_packed_size(I, O) floats) = W (O, I) in the packed layout above
void dense_pack(float* wp, const float* w, int I, int O);

// y = act(x · Wᵀ + b) with W given pre-packed by dense_pack; same contract as dense_forward.
// Batch invariant: a row's output is the same bits whatever B is and wherever the row sits in x (the
// acting path relies on it: one agent's action equals its row of a batched call, and `hsac eval`'s).
// dense_forward has the same property for O ≤ kDensePackThinO and among batches of B > 4 rows.
void dense_forward_packed(float* y, const float* x, const float* wp, const float* b, int B, int I, int O,
                          Act act);

// scalar references (the specification); instantiated for float and double
template <class T>
void dense_forward_ref(T* y, const T* x, const T* w, const T* b, int B, int I, int O, Act act, int ldw = 0);

template <class T>
void dense_forward_continue_ref(T* y, const T* base, int rows_per_base, const T* xa, int ldxa, const T* wt,
                                const T* b, int R, int A, int O, Act act);

template <class T>
void dense_pack_ref(T* wp, const T* w, int I, int O);

template <class T>
void dense_forward_packed_prefix_ref(T* y, const T* x, const T* wp, int I_packed, int B, int I, int O);

template <class T>
void dense_forward_packed_ref(T* y, const T* x, const T* wp, const T* b, int B, int I, int O, Act act);

template <class T>
void dense_backward_ref(T* dx, T* dw, T* db, T* dz, const T* dy, const T* y, const T* x, const T* w, int B,
                        int I, int O, Act act, int dx_begin = 0, bool dx_assign = false);

// act applied to one value, and act'(z) expressed through y = act(z) (shared with nn/ and tests)
template <class T>
T act_apply(T z, Act act);

template <class T>
T act_grad_from_output(T y, Act act);

}  // namespace hsac::kernels
