#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "rl/rng.h"
#include "tests/support/catch.h"

using hsac::rl::philox4x32_10;
using hsac::rl::PhiloxCounter;
using hsac::rl::RngStream;

TEST_CASE("philox4x32_10 matches the Random123 known-answer vectors", "[rl][rng]") {
    // Random123 tests/kat_vectors: zeros, all ones, and the digits of pi
    CHECK(philox4x32_10({0, 0, 0, 0}, {0, 0}) ==
          PhiloxCounter{0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8});
    CHECK(philox4x32_10({0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff}, {0xffffffff, 0xffffffff}) ==
          PhiloxCounter{0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd});
    CHECK(philox4x32_10({0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344}, {0xa4093822, 0x299f31d0}) ==
          PhiloxCounter{0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1});
    // it is usable at compile time
    static_assert(philox4x32_10({0, 0, 0, 0}, {0, 0})[0] == 0x6627e8d5u);
}

TEST_CASE("rng streams are keyed by (seed, stream) and deterministic", "[rl][rng][determinism]") {
    auto draws = [](std::uint64_t seed, std::uint64_t stream) {
        RngStream r(seed, stream);
        std::vector<std::uint32_t> v(64);
        for (auto& e : v) e = r.next_u32();
        return v;
    };
    CHECK(draws(42, 7) == draws(42, 7));
    CHECK(draws(42, 7) != draws(43, 7));
    CHECK(draws(42, 7) != draws(42, 8));
    // seed and stream occupy different words: swapping them changes the stream
    CHECK(draws(7, 42) != draws(42, 7));

    // the stream is Philox over (block, stream) with key = seed, lanes in order
    const std::uint64_t seed = 0x0123456789abcdefull, stream = 0xfedcba9876543210ull;
    RngStream r(seed, stream);
    for (std::uint64_t block = 0; block < 3; block++) {
        const auto expect = philox4x32_10({std::uint32_t(block), std::uint32_t(block >> 32),
                                           std::uint32_t(stream), std::uint32_t(stream >> 32)},
                                          {std::uint32_t(seed), std::uint32_t(seed >> 32)});
        for (int lane = 0; lane < 4; lane++) CHECK(r.next_u32() == expect[lane]);
    }
    CHECK(r.seed() == seed);
    CHECK(r.stream() == stream);
}

TEST_CASE("rng streams resume exactly from a saved position", "[rl][rng][determinism]") {
    RngStream a(5, 1);
    for (int k = 0; k < 13; k++) a.next_u32();  // a position inside a block
    RngStream b(a.seed(), a.stream(), a.position());
    CHECK(a.position() == 13);
    for (int k = 0; k < 40; k++) {
        CHECK(a.next_u32() == b.next_u32());
        CHECK(a.uniform_below(1000) == b.uniform_below(1000));
    }
    CHECK(a.position() == b.position());
}

TEST_CASE("uniform_below stays in range and is flat, uniform_float stays in 0 <= u < 1", "[rl][rng]") {
    RngStream r(2024, 0);
    CHECK(r.uniform_below(1) == 0);
    // n = 3·2³⁰ rejects a quarter of raw draws: the slow path is exercised and still in range
    const std::uint32_t big = 3u << 30;
    for (int k = 0; k < 1000; k++) CHECK(r.uniform_below(big) < big);

    // chi-square over 10 bins, 100000 draws; 9 dof upper 0.1% point is 27.88
    constexpr int kBins = 10, kDraws = 100000;
    std::vector<int> count(kBins, 0);
    for (int k = 0; k < kDraws; k++) count[r.uniform_below(kBins)]++;
    double chi2 = 0;
    for (int c : count)
        chi2 += (c - kDraws / double(kBins)) * (c - kDraws / double(kBins)) / (kDraws / kBins);
    CHECK(chi2 < 27.88);

    float lo = 1, hi = 0;
    for (int k = 0; k < 10000; k++) {
        const float u = r.uniform_float();
        lo = std::min(lo, u);
        hi = std::max(hi, u);
    }
    CHECK(lo >= 0.0f);
    CHECK(hi < 1.0f);
    CHECK(lo < 0.01f);
    CHECK(hi > 0.99f);
}
