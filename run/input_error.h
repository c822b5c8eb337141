// The one error type the run library raises for a user's mistake rather than a fault: a bad seed
// list, a damaged checkpoint, a run directory in use or started with another configuration. The
// message names the problem; apps/ reports it as a usage error (exit 2), everything else as exit 1.
#pragma once

#include <stdexcept>

namespace hsac::run {

struct InputError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

}  // namespace hsac::run
