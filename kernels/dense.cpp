// Dense layer kernels. HSAC_SIMD=0 routes to the scalar references.
#include "kernels/dense.h"

namespace hsac::kernels {

void dense_forward(float* y, const float* x, const float* w, const float* b, int B, int I, int O, Act act) {
    dense_forward_ref(y, x, w, b, B, I, O, act);
}

void dense_backward(float* dx, float* dw, float* db, float* dz, const float* dy, const float* y,
                    const float* x, const float* w, int B, int I, int O, Act act) {
    dense_backward_ref(dx, dw, db, dz, dy, y, x, w, B, I, O, act);
}

}  // namespace hsac::kernels
