#include "rl/episode_book.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hsac::rl {

EpisodeBook episode_book_create(int N) {
    EpisodeBook b;
    b.ret.assign(std::size_t(N), 0.0);
    b.id.resize(std::size_t(N));
    for (int i = 0; i < N; i++) b.id[std::size_t(i)] = i;
    b.recent.reserve(kRecentReturns);
    return b;
}

void episode_book_step(EpisodeBook& b, const float* reward, const std::uint8_t* terminated,
                       const std::uint8_t* truncated) {
    const std::size_t N = b.ret.size();
    for (std::size_t r = 0; r < N; r++) {
        b.ret[r] += double(reward[r]);
        if (!(terminated[r] || truncated[r])) continue;
        if (b.recent.size() < kRecentReturns) {
            b.recent.push_back(b.ret[r]);
        } else {
            b.recent[b.recent_pos] = b.ret[r];
        }
        b.recent_pos = (b.recent_pos + 1) % kRecentReturns;
        b.ret[r] = 0;
        b.id[r] = b.episodes + std::int64_t(N);
        b.episodes++;
    }
}

double episode_book_recent_mean(const EpisodeBook& b) {
    double s = 0;
    for (double x : b.recent) s += x;
    return b.recent.empty() ? 0 : s / double(b.recent.size());
}

void episode_book_write(nn::BlobWriter& w, const EpisodeBook& b) {
    w.put_array(b.ret.data(), b.ret.size());
    w.put_array(b.id.data(), b.id.size());
    w.put<std::int64_t>(b.episodes);
    w.put<std::uint64_t>(b.recent.size());
    w.put_array(b.recent.data(), b.recent.size());
    w.put<std::uint64_t>(b.recent_pos);
}

EpisodeBook episode_book_read(nn::BlobReader& rd, int N) {
    EpisodeBook b = episode_book_create(N);
    rd.get_array(b.ret.data(), b.ret.size(), "episode returns");
    rd.get_array(b.id.data(), b.id.size(), "episode ids");
    b.episodes = rd.get<std::int64_t>();
    const auto n = rd.get<std::uint64_t>();
    if (n > kRecentReturns) throw std::runtime_error("checkpoint: corrupt recent-return count");
    b.recent.resize(std::size_t(n));
    rd.get_array(b.recent.data(), b.recent.size(), "recent returns");
    const auto pos = rd.get<std::uint64_t>();
    const auto bad = [](const std::string& what) {
        throw std::runtime_error("checkpoint: episode book: " + what);
    };
    if (b.episodes < 0) bad("episodes = " + std::to_string(b.episodes) + " is negative");
    // the ring fills first (pos = count), then wraps (count = 100, pos < 100)
    if (n != std::uint64_t(std::min<std::int64_t>(b.episodes, std::int64_t(kRecentReturns))))
        bad("recent-return count " + std::to_string(n) + " is not min(episodes, " +
            std::to_string(kRecentReturns) + ")");
    if (pos >= kRecentReturns || (n < kRecentReturns && pos != n))
        bad("recent_pos = " + std::to_string(pos) + " is out of range for " + std::to_string(n) +
            " recent returns");
    b.recent_pos = std::size_t(pos);
    for (double r : b.ret)
        if (!std::isfinite(r)) bad("a running episode's return is not finite");
    for (double r : b.recent)
        if (!std::isfinite(r)) bad("a recent return is not finite");
    return b;
}

}  // namespace hsac::rl
