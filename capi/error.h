// Filling an hsac_error (include/hsac/policy.h) from inside the C API's libraries.
#pragma once

#include <cstdio>
#include <string>

#include "hsac/policy.h"

namespace hsac::capi {

// code and message into *err (nothing when err is null); never allocates
inline void set_error(hsac_error* err, hsac_status code, const char* msg) noexcept {
    if (!err) return;
    err->code = code;
    std::snprintf(err->message, sizeof(err->message), "%s", msg);
}

inline void set_error(hsac_error* err, hsac_status code, const std::string& msg) noexcept {
    set_error(err, code, msg.c_str());
}

}  // namespace hsac::capi
