// The one wall clock of the trainer, the run library and the commands: seconds on the steady clock,
// for intervals only (it never goes back, and its zero is arbitrary).
#pragma once

#include <chrono>

namespace hsac::rl {

inline double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace hsac::rl
