// Sequence-stamped transitions for ReplayRing tests: every field of transition `seq` is derived from
// seq alone, so a row assembled from two different transitions (a torn read, a misaligned column)
// fails check_row.
#pragma once

#include <cstdint>
#include <vector>

#include "rl/replay_ring.h"

namespace hsac::test {

// 24-bit hash of (seq, field): exact as a float, different for neighbouring seqs
inline std::uint32_t stamp_hash(std::uint64_t seq, std::uint32_t field) {
    std::uint64_t z = seq * 0x9E3779B97F4A7C15ull + field * 0xBF58476D1CE4E5B9ull + 0x94D049BB133111EBull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<std::uint32_t>((z ^ (z >> 31)) & 0xFFFFFFu);
}

enum Field : std::uint32_t {
    kObs = 0,
    kNextObs = 1000,
    kActD = 2000,
    kActC = 3000,
    kReward = 4000,
    kLogpD,
    kLogpC,
    kTerminated,
    kTruncated,
    kEpisode
};

inline float field_f(std::uint64_t seq, std::uint32_t field) {
    return static_cast<float>(stamp_hash(seq, field));
}

inline std::uint8_t terminated_of(std::uint64_t seq) {
    return stamp_hash(seq, kTerminated) & 1u;
}

// never both terminated and truncated, as envs guarantee
inline std::uint8_t truncated_of(std::uint64_t seq) {
    return terminated_of(seq) ? 0 : static_cast<std::uint8_t>(stamp_hash(seq, kTruncated) & 1u);
}

// the episode id carries seq itself in its upper bits
inline std::int64_t episode_of(std::uint64_t seq) {
    return static_cast<std::int64_t>((seq << 24) | stamp_hash(seq, kEpisode));
}

// input buffers for up to max_rows consecutive transitions
struct StampedRows {
    rl::ReplaySpec spec;
    std::vector<float> obs, next_obs, action_c, reward, logp_d, logp_c;
    std::vector<std::int32_t> action_d;
    std::vector<std::uint8_t> terminated, truncated;
    std::vector<std::int64_t> episode;

    StampedRows(const rl::ReplaySpec& s, std::size_t max_rows)
        : spec(s),
          obs(max_rows * s.obs_dim),
          next_obs(max_rows * s.obs_dim),
          action_c(max_rows * s.cont_dim),
          reward(max_rows),
          logp_d(max_rows),
          logp_c(max_rows),
          action_d(max_rows * s.n_discrete),
          terminated(max_rows),
          truncated(max_rows),
          episode(max_rows) {}

    // fills rows for transitions first … first+rows−1 and returns the view to insert
    rl::TransitionView make(std::uint64_t first, std::size_t rows) {
        const std::size_t od = spec.obs_dim, nd = spec.n_discrete, cd = spec.cont_dim;
        for (std::size_t r = 0; r < rows; r++) {
            const std::uint64_t seq = first + r;
            for (std::size_t j = 0; j < od; j++) {
                obs[r * od + j] = field_f(seq, kObs + std::uint32_t(j));
                next_obs[r * od + j] = field_f(seq, kNextObs + std::uint32_t(j));
            }
            for (std::size_t j = 0; j < nd; j++)
                action_d[r * nd + j] = static_cast<std::int32_t>(stamp_hash(seq, kActD + std::uint32_t(j)));
            for (std::size_t j = 0; j < cd; j++)
                action_c[r * cd + j] = field_f(seq, kActC + std::uint32_t(j));
            reward[r] = field_f(seq, kReward);
            logp_d[r] = field_f(seq, kLogpD);
            logp_c[r] = field_f(seq, kLogpC);
            terminated[r] = terminated_of(seq);
            truncated[r] = truncated_of(seq);
            episode[r] = episode_of(seq);
        }
        return rl::TransitionView{
            rows,          obs.data(),        next_obs.data(),  action_d.data(), action_c.data(),
            reward.data(), terminated.data(), truncated.data(), logp_d.data(),   logp_c.data(),
            episode.data()};
    }
};

// true if every non-null column of sampled row `row` belongs to transition out.seq[row]
inline bool check_row(const rl::BatchView& out, const rl::ReplaySpec& spec, std::size_t row) {
    const std::uint64_t seq = out.seq[row];
    const std::size_t od = spec.obs_dim, nd = spec.n_discrete, cd = spec.cont_dim;
    bool ok = true;
    for (std::size_t j = 0; j < od; j++) {
        if (out.obs) ok &= out.obs[row * od + j] == field_f(seq, kObs + std::uint32_t(j));
        if (out.next_obs) ok &= out.next_obs[row * od + j] == field_f(seq, kNextObs + std::uint32_t(j));
    }
    for (std::size_t j = 0; j < nd && out.action_d; j++)
        ok &= out.action_d[row * nd + j] ==
              static_cast<std::int32_t>(stamp_hash(seq, kActD + std::uint32_t(j)));
    for (std::size_t j = 0; j < cd && out.action_c; j++)
        ok &= out.action_c[row * cd + j] == field_f(seq, kActC + std::uint32_t(j));
    if (out.reward) ok &= out.reward[row] == field_f(seq, kReward);
    if (out.logp_d) ok &= out.logp_d[row] == field_f(seq, kLogpD);
    if (out.logp_c) ok &= out.logp_c[row] == field_f(seq, kLogpC);
    if (out.terminated) ok &= out.terminated[row] == terminated_of(seq);
    if (out.truncated) ok &= out.truncated[row] == truncated_of(seq);
    if (out.episode) ok &= out.episode[row] == episode_of(seq);
    return ok;
}

}  // namespace hsac::test
