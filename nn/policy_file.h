// The policy file: a trained policy without the trainer (DESIGN.md §4 `hsac export`), for `hsac eval
// --policy` and the C API. It holds what acting needs and nothing else: the observation size, the
// action description with its bounds, the network shape and the actor's parameters, in a versioned,
// checksummed blob (nn/blob.h), plus the name of the env it was trained on.
//
//   "hsac-policy" v1:  env name | evaluation protocol (envs, episodes, seed) | obs | hidden widths |
//   activation | log-std min, max |
//                      discrete K_i | continuous (dims, mode, discrete, action, flows, lo[], hi[]) |
//                      parameters (the policy block of nn::policy_layout, floats)
//                 v2:  + the passthrough (before the parameters)
//                 v3:  + the env's options (after the parameters): a JSON object of name → number,
//                      empty for the env's defaults; apps/ checks it against the env's registry row
//
// Reading checks every field against what the format allows (counts, widths and depths within the
// limits below, a valid action space, the parameter count of that shape, finite parameters), so a
// damaged file is refused by name even when its checksum is valid.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "nn/policy.h"

namespace hsac::nn {

inline constexpr int kPolicyMaxLayers = 16;
inline constexpr int kPolicyMaxWidth = 4096;
inline constexpr int kPolicyMaxObs = 1 << 16;
inline constexpr std::size_t kPolicyMaxBytes = std::size_t(1)
                                               << 30;  // a file larger than this is refused unread

// how the run that exported the policy evaluated it at the end, so that `hsac eval --policy`
// reproduces the run's number by default
struct PolicyEvalProtocol {
    std::int32_t envs = 16;        // environments stepped together
    std::int32_t episodes = 1000;  // episodes of the final evaluation
    std::uint64_t seed = 0;        // its seed
};

struct PolicyFile {
    std::string env;  // the registry name of the env it was trained on
    PolicyEvalProtocol eval;
    PolicySpec spec;            // obs, hidden, act, space (normalised units and bounds), log-std range
    std::vector<float> params;  // the policy's block (nn::policy_layout from offset 0)
    std::string env_options;    // the env settings it was trained with (JSON object text; empty: defaults)
};

// the file's bytes
std::string policy_file_encode(const PolicyFile& f);

// parses and validates bytes (throws std::runtime_error naming `what` and the first bad field)
PolicyFile policy_file_decode(std::string_view bytes, const std::string& what);

}  // namespace hsac::nn
