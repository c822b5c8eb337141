// bf16 dense forward: inputs and weights rounded to bfloat16, products and sums in fp32 (issue 19).
//
// Why: the FP32 update already runs at 57–70 % of this CPU's FP32 peak; AVX512-BF16's vdpbf16ps
// does two bf16 multiply-adds per fp32 lane per instruction, twice the FP32 flop rate. The weights
// are rounded once per parameter change (dense_bf16_pack, as the FP32 path pre-packs), the inputs per
// call; every product of two bf16 values is exact in fp32, so the only rounding beyond the two
// conversions is in the fp32 sums.
//
// bf16: the upper 16 bits of an IEEE fp32 (8 exponent bits, 7 stored mantissa bits), stored as
// std::uint16_t. Conversion rounds to nearest, ties to even; NaN stays a quiet NaN; fp32 denormals
// become a signed zero (as VCVTNE2PS2BF16 treats them).
//
// Packed weights: panels of kBf16NR = 16 outputs (one zmm of fp32 results); panel p holds
// P = ⌈I/2⌉ pairs, pair k being 32 bf16 values, output lane j's (W[p·16+j][2k], W[p·16+j][2k+1]), zero
// past O and past I: wp[(p·P + k)·32 + 2j + h] = bf16(W[p·16 + j][2k + h]).
//
// Runtime check: dense_bf16_available() is true where the build has the AVX512-BF16 kernel and the
// CPU runs it; elsewhere dense_forward_bf16 computes the same definition with the scalar reference
// (slow, but the same rounding of inputs and weights), and callers that want speed fall back to FP32
// with a message (dense_bf16_unavailable_reason()).
#pragma once

#include <cstddef>
#include <cstdint>

#include "kernels/dense.h"

namespace hsac::kernels {

using bf16 = std::uint16_t;

inline constexpr int kBf16NR = 16;

bf16 bf16_from_float(float f);
float bf16_to_float(bf16 h);
// dst[k] = bf16_from_float(src[k]), vectorised where the kernel is available
void bf16_convert(bf16* dst, const float* src, std::size_t n);

// whether the fast kernel runs here, and if not, why (empty when it does)
bool dense_bf16_available();
const char* dense_bf16_unavailable_reason();

// bf16 values of dense_bf16_pack's output for an (O, I) weight matrix
inline std::size_t dense_bf16_packed_size(int I, int O) {
    const std::size_t panels = static_cast<std::size_t>((O + kBf16NR - 1) / kBf16NR);
    const std::size_t pairs = static_cast<std::size_t>((I + 1) / 2);
    return panels * pairs * 2 * kBf16NR;
}

// wp (dense_bf16_packed_size(I, O)) = W (O, I) rounded to bf16 in the packed layout above, and its
// scalar twin (the specification)
void dense_bf16_pack(bf16* wp, const float* w, int I, int O);
void dense_bf16_pack_ref(bf16* wp, const float* w, int I, int O);

// bf16 values of the input scratch dense_forward_bf16 needs for B rows of I inputs
inline std::size_t dense_bf16_scratch_size(int B, int I) {
    return static_cast<std::size_t>(B) * static_cast<std::size_t>((I + 1) / 2) * 2;
}

// y (B, O) = act(bf16(x) · bf16(W)ᵀ + b), x (B, I) fp32 (rows may be unaligned), wp from
// dense_bf16_pack, b fp32 (may be null), xs caller scratch of dense_bf16_scratch_size(B, I). Each
// output is one fp32 chain over the input pairs in order, each pair's two products added to it.
void dense_forward_bf16(float* y, const float* x, const bf16* wp, const float* b, int B, int I, int O,
                        Act act, bf16* xs);

// the pack of mᵀ for an (R, C) row-major m: C outputs by R inputs, as dense_bf16_pack(mᵀ); for the
// backward pass, W (O, I) gives Wᵀ's pack (dense_bf16_packed_size(O, I) values), made once per
// parameter change like the forward's
void dense_bf16_pack_t(bf16* wp, const float* m, int R, int C);

// bf16 values of dense_backward_bf16's scratch
inline std::size_t dense_bf16_backward_scratch_size(int B, int I, int O) {
    const std::size_t pb = static_cast<std::size_t>((B + 1) / 2) * 2;
    const std::size_t dx = static_cast<std::size_t>(B) * static_cast<std::size_t>((O + 1) / 2) * 2;
    const std::size_t dw = static_cast<std::size_t>(O) * pb + dense_bf16_packed_size(B, I);
    return dx + dw;  // both dz roundings are made in one pass
}

// Backward of dense_forward_bf16 with the contract of kernels::dense_backward (dx, dw, db accumulate,
// dx is set instead with dx_assign; each may be null; dz scratch receives dy ⊙ act'(y), may alias dy,
// and may be null whatever the activation: the products read only dz's bf16 roundings) and the
// products in bf16: dx += bf16(dz) · bf16(W) from wpt = dense_bf16_pack_t(W, O, I) (pairs along O),
// dW += bf16(dz)ᵀ · bf16(x) (pairs along the batch, x rounded per call), db in fp32. scratch holds
// dense_bf16_backward_scratch_size(B, I, O) values.
void dense_backward_bf16(float* dx, float* dw, float* db, float* dz, const float* dy, const float* y,
                         const float* x, const bf16* wpt, int B, int I, int O, Act act, bf16* scratch,
                         bool dx_assign = false);

// its scalar definition (pairs in order, the odd product first within a pair)
void dense_backward_bf16_ref(float* dx, float* dw, float* db, float* dz, const float* dy, const float* y,
                             const float* x, const bf16* wpt, int B, int I, int O, Act act,
                             bool dx_assign = false);

// the scalar definition: y = act(b + Σ_k bf16(x_k)·bf16(w_k)) summed in fp32 over pairs k = (2m, 2m+1)
// in order, the odd product first within a pair (as vdpbf16ps); wp packed as above
void dense_forward_bf16_ref(float* y, const float* x, const bf16* wp, const float* b, int B, int I, int O,
                            Act act);

}  // namespace hsac::kernels
