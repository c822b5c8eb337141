// Building nn::ActionSpace pieces in tests.
#pragma once

#include <cstddef>

#include "nn/action_space.h"

namespace hsac::test {

// a continuous component of `dims` dimensions in [lo, hi] per dimension
inline nn::ContinuousComponent comp(int dims, nn::ContinuousMode mode = nn::ContinuousMode::Independent,
                                    int action = -1, int flows = 0, float lo = -1.0f, float hi = 1.0f) {
    nn::ContinuousComponent c;
    c.dims = dims;
    c.mode = mode;
    c.action = action;
    c.flows = flows;
    c.lo.assign(std::size_t(dims), lo);
    c.hi.assign(std::size_t(dims), hi);
    return c;
}

}  // namespace hsac::test
