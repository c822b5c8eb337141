// Episode book-keeping of the training envs: each env's running return and episode id, the count of
// finished episodes and the returns of the latest ones (the learning curve's training column).
// Plain data sized once (the recent ring is reserved), so a tick allocates nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "nn/blob.h"

namespace hsac::rl {

constexpr std::size_t kRecentReturns = 100;

struct EpisodeBook {
    std::vector<double> ret;       // (N) return so far of each env's running episode
    std::vector<std::int64_t> id;  // (N) its id: 0 … N − 1 first, then N, N + 1, … as episodes end
    std::int64_t episodes = 0;     // finished episodes
    std::vector<double> recent;    // ring of the last kRecentReturns finished returns
    std::size_t recent_pos = 0;    // next slot of the ring to write
};

EpisodeBook episode_book_create(int N);

// adds a tick's rewards (N) and books the episodes that ended (terminated or truncated)
void episode_book_step(EpisodeBook& book, const float* reward, const std::uint8_t* terminated,
                       const std::uint8_t* truncated);

// mean of the recent returns (0 before the first episode ends)
double episode_book_recent_mean(const EpisodeBook& book);

// checkpoint fields; read checks the shapes against N, the values (finite returns, episodes ≥ 0,
// the recent ring's count and position consistent with episodes) and throws std::runtime_error
// naming the field
void episode_book_write(nn::BlobWriter& w, const EpisodeBook& book);
EpisodeBook episode_book_read(nn::BlobReader& rd, int N);

}  // namespace hsac::rl
