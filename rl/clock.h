// The interval clock of the trainer, the run library, the commands and the MPI actors: seconds on the steady
// clock (it never goes back, and its zero is arbitrary, so only differences mean anything).
#pragma once

#include <chrono>

namespace hsac::rl {

inline double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace hsac::rl
