// The parameter-collapse monitor (algorithm.md §7.7): over the policy's own training actions since
// the last report (warm-up excluded), how often each discrete action of each component was chosen
// and each Gaussian head's mean bounded log-std. Accumulated by the act node, reported (and reset)
// at each evaluation. Plain data sized once; adding allocates nothing.
#pragma once

#include <cstdint>
#include <vector>

#include "nn/action_space.h"
#include "nn/blob.h"

namespace hsac::rl {

struct CollapseMonitor {
    std::vector<double> count;    // (Σ K_i) choices, component-major (one unused 0 when D = 0)
    std::vector<double> rho_sum;  // (max(C, 1)) Σ over rows of the bounded log-std per sample column
    double rho_rows = 0;          // rows summed into rho_sum
};

CollapseMonitor collapse_monitor_create(const nn::ActionLayout& lay);

// adds N rows: ad (N, max(D, 1)) the chosen actions, rho (N, C) their bounded log-stds
void collapse_monitor_add(CollapseMonitor& m, const std::int32_t* ad, const float* rho,
                          const nn::ActionLayout& lay, int N);

// Writes freq (Σ K_i, component-major: component 0's K_0 frequencies, then component 1's, ...;
// each component's sum to 1, or all 0 before any row) and log_std (one per head: the mean over
// rows and the head's dims), then resets the accumulators.
void collapse_monitor_take(std::vector<double>& freq, std::vector<double>& log_std, CollapseMonitor& m,
                           const nn::ActionLayout& lay);

// checkpoint fields (read checks the shapes against lay and the values: counts in [0, 2^53), sums
// finite; throws std::runtime_error naming the field)
void collapse_monitor_write(nn::BlobWriter& w, const CollapseMonitor& m);
CollapseMonitor collapse_monitor_read(nn::BlobReader& rd, const nn::ActionLayout& lay);

}  // namespace hsac::rl
