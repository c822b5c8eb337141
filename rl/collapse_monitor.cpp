#include "rl/collapse_monitor.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hsac::rl {

CollapseMonitor collapse_monitor_create(const nn::ActionLayout& lay) {
    CollapseMonitor m;
    m.count.assign(std::size_t(std::max(lay.n_logits, 1)), 0.0);
    m.rho_sum.assign(std::size_t(std::max(lay.C, 1)), 0.0);
    return m;
}

void collapse_monitor_add(CollapseMonitor& m, const std::int32_t* ad, const float* rho,
                          const nn::ActionLayout& lay, int N) {
    const std::size_t n = std::size_t(N), D = std::size_t(lay.D), C = std::size_t(lay.C);
    for (std::size_t r = 0; r < n; r++)
        for (std::size_t c = 0; c < D; c++)
            m.count[std::size_t(lay.logit_off[c]) + std::size_t(ad[r * D + c])] += 1;
    if (C > 0) {
        for (std::size_t j = 0; j < n * C; j++) m.rho_sum[j % C] += double(rho[j]);
        m.rho_rows += N;
    }
}

void collapse_monitor_take(std::vector<double>& freq, std::vector<double>& log_std, CollapseMonitor& m,
                           const nn::ActionLayout& lay) {
    freq.assign(std::size_t(lay.n_logits), 0.0);
    for (int c = 0; c < lay.D; c++) {
        const std::size_t off = std::size_t(lay.logit_off[std::size_t(c)]),
                          K = std::size_t(lay.K[std::size_t(c)]);
        double total = 0;
        for (std::size_t k = 0; k < K; k++) total += m.count[off + k];
        for (std::size_t k = 0; k < K; k++) freq[off + k] = total > 0 ? m.count[off + k] / total : 0.0;
    }
    log_std.assign(lay.heads.size(), 0.0);
    for (std::size_t h = 0; h < lay.heads.size() && m.rho_rows > 0; h++) {
        double s = 0;
        for (int j = 0; j < lay.heads[h].dims; j++) s += m.rho_sum[std::size_t(lay.heads[h].col + j)];
        log_std[h] = s / (m.rho_rows * lay.heads[h].dims);
    }
    std::fill(m.count.begin(), m.count.end(), 0.0);
    std::fill(m.rho_sum.begin(), m.rho_sum.end(), 0.0);
    m.rho_rows = 0;
}

void collapse_monitor_write(nn::BlobWriter& w, const CollapseMonitor& m) {
    w.put_array(m.count.data(), m.count.size());
    w.put_array(m.rho_sum.data(), m.rho_sum.size());
    w.put<double>(m.rho_rows);
}

CollapseMonitor collapse_monitor_read(nn::BlobReader& rd, const nn::ActionLayout& lay) {
    CollapseMonitor m = collapse_monitor_create(lay);
    rd.get_array(m.count.data(), m.count.size(), "collapse monitor counts");
    rd.get_array(m.rho_sum.data(), m.rho_sum.size(), "collapse monitor log-stds");
    m.rho_rows = rd.get<double>();
    const auto bad = [](const char* what) {
        throw std::runtime_error(std::string("checkpoint: collapse monitor ") + what);
    };
    for (double v : m.count)
        if (!(v >= 0 && v < 9e15)) bad("count is negative, not finite or not below 2^53");
    for (double v : m.rho_sum)
        if (!std::isfinite(v)) bad("log-std sum is not finite");
    if (!(m.rho_rows >= 0 && m.rho_rows < 9e15)) bad("row count is negative, not finite or not below 2^53");
    return m;
}

}  // namespace hsac::rl
