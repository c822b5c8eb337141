// Counter-based random streams: Philox4x32-10 (Salmon et al. 2011, "Parallel random numbers: as easy
// as 1, 2, 3") keyed by (seed, stream).
//
// A draw is a pure function of (seed, stream, position): the 64-bit seed is the Philox key, and the
// 128-bit counter is (block index lo, block index hi, stream lo, stream hi). Streams never overlap
// (they differ in the counter's upper half), a stream is resumed exactly from its position (a
// checkpoint stores three integers), and no state is shared between threads: each consumer (the
// learner's sampler, env i, initialisation) owns its own RngStream. Nothing here allocates.
//
//   counter = [ block lo | block hi | stream lo | stream hi ]   key = [ seed lo | seed hi ]
//   block b of stream s ──philox──► 4 × u32 ──► draws 4b, 4b+1, 4b+2, 4b+3
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace hsac::rl {

// splitmix64 (Steele, Lea and Flood 2014): advances the state x and returns its next output; for the
// small keyed draws that need no stream of their own (critic subsets, mirrored rows)
constexpr std::uint64_t splitmix64_next(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

using PhiloxCounter = std::array<std::uint32_t, 4>;
using PhiloxKey = std::array<std::uint32_t, 2>;

// one Philox4x32 block with 10 rounds; matches Random123's philox4x32_10 (its kat_vectors)
constexpr PhiloxCounter philox4x32_10(PhiloxCounter ctr, PhiloxKey key) {
    constexpr std::uint32_t kMul0 = 0xD2511F53u, kMul1 = 0xCD9E8D57u;
    constexpr std::uint32_t kWeyl0 = 0x9E3779B9u, kWeyl1 = 0xBB67AE85u;
    for (int round = 0; round < 10; round++) {
        const std::uint64_t p0 = std::uint64_t{kMul0} * ctr[0];
        const std::uint64_t p1 = std::uint64_t{kMul1} * ctr[2];
        const auto hi0 = static_cast<std::uint32_t>(p0 >> 32), lo0 = static_cast<std::uint32_t>(p0);
        const auto hi1 = static_cast<std::uint32_t>(p1 >> 32), lo1 = static_cast<std::uint32_t>(p1);
        ctr = {hi1 ^ ctr[1] ^ key[0], lo1, hi0 ^ ctr[3] ^ key[1], lo0};
        // the key bump happens between rounds (ten rounds use ten keys, the first unbumped)
        key[0] += kWeyl0;
        key[1] += kWeyl1;
    }
    return ctr;
}

// A sequential view of one (seed, stream) Philox stream. Copyable; copies continue independently
// from the same position. Not thread-safe: one owner at a time.
class RngStream {
public:
    // position = number of 32-bit draws already consumed (0 for a fresh stream, or a saved position())
    constexpr RngStream(std::uint64_t seed, std::uint64_t stream, std::uint64_t position = 0)
        : key_{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32)},
          stream_(stream),
          block_(position / 4),
          lane_(static_cast<unsigned>(position % 4)) {
        refill();
    }

    // the next uniform 32-bit draw
    constexpr std::uint32_t next_u32() {
        if (lane_ == 4) {
            block_++;
            lane_ = 0;
            refill();
        }
        return buf_[lane_++];
    }

    // two draws, high word first
    constexpr std::uint64_t next_u64() {
        const std::uint64_t hi = next_u32();
        return (hi << 32) | next_u32();
    }

    // unbiased uniform integer in [0, n) for n ≥ 1 (Lemire 2019, multiply-shift with rejection);
    // one draw except with probability < n / 2³²
    constexpr std::uint32_t uniform_below(std::uint32_t n) {
        std::uint64_t m = std::uint64_t{next_u32()} * n;
        auto low = static_cast<std::uint32_t>(m);
        if (low < n) {
            // 2³² mod n: products whose low word falls below it would over-represent some values
            const std::uint32_t threshold = (0u - n) % n;
            while (low < threshold) {
                m = std::uint64_t{next_u32()} * n;
                low = static_cast<std::uint32_t>(m);
            }
        }
        return static_cast<std::uint32_t>(m >> 32);
    }

    // uniform float in [0, 1) with 24 random bits (every value exactly representable)
    constexpr float uniform_float() { return static_cast<float>(next_u32() >> 8) * 0x1p-24f; }

    // uniform double in [0, 1) with 53 random bits (two draws, the first the high bits)
    constexpr double uniform_double() {
        const std::uint64_t hi = next_u32() >> 5, lo = next_u32() >> 6;  // 27 + 26 bits
        return static_cast<double>((hi << 26) | lo) * 0x1p-53;
    }

    constexpr std::uint64_t seed() const { return (std::uint64_t{key_[1]} << 32) | key_[0]; }

    constexpr std::uint64_t stream() const { return stream_; }

    // 32-bit draws consumed so far; RngStream(seed(), stream(), position()) continues identically
    constexpr std::uint64_t position() const { return block_ * 4 + lane_; }

private:
    constexpr void refill() {
        buf_ = philox4x32_10({static_cast<std::uint32_t>(block_), static_cast<std::uint32_t>(block_ >> 32),
                              static_cast<std::uint32_t>(stream_), static_cast<std::uint32_t>(stream_ >> 32)},
                             key_);
    }

    PhiloxKey key_;         // 8 B
    std::uint64_t stream_;  // 8 B
    std::uint64_t block_;   // 8 B: index of the block in buf_
    unsigned lane_;         // 4 B: next unread lane of buf_ (4 = exhausted)
    PhiloxCounter buf_{};   // 16 B
};

// n standard normals into dst (Box–Muller on pairs of uniforms, u1 in (0, 1] so the log is finite):
// the noise of the policy's reparameterised samples, deterministic for the stream's position
template <class T>
void rng_fill_normals(T* dst, std::size_t n, RngStream& rng) {
    for (std::size_t k = 0; k < n; k += 2) {
        const double u1 = 1.0 - double(rng.uniform_float()), u2 = double(rng.uniform_float());
        const double r = std::sqrt(-2.0 * std::log(u1)), th = 6.283185307179586 * u2;
        dst[k] = static_cast<T>(r * std::cos(th));
        if (k + 1 < n) dst[k + 1] = static_cast<T>(r * std::sin(th));
    }
}

}  // namespace hsac::rl
