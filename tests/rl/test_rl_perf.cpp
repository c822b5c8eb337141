// Throughput of the replay ring and the policy snapshot (hidden tag [.perf]; not run by ctest).
// Run: build-rl/bin/test_rl "[.perf]"  — prints medians and ranges over 7 repetitions.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "rl/policy_snapshot.h"
#include "rl/replay_ring.h"
#include "rl/rng.h"
#include "tests/rl/ring_rows.h"
#include "tests/support/catch.h"

namespace hr = hsac::rl;
namespace ht = hsac::test;
using Clock = std::chrono::steady_clock;

namespace {

constexpr int kReps = 7;

struct Stats {
    double median, lo, hi;
};

Stats stats(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return {v[v.size() / 2], v.front(), v.back()};
}

double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

TEST_CASE("replay ring throughput: insert and sample (obs 17, batch 256)", "[.perf][rl][replay]") {
    // Platform-shaped transitions: obs 17, one discrete choice, three action parameters
    hr::ReplaySpec spec;
    spec.capacity = 1u << 20;
    spec.obs_dim = 17;
    spec.n_discrete = 1;
    spec.cont_dim = 3;
    spec.max_insert = 256;
    hr::ReplayRing ring(spec);
    constexpr std::size_t kInsertBatch = 64, kBatch = 256;
    ht::StampedRows rows(spec, kInsertBatch);
    const hr::TransitionView in = rows.make(0, kInsertBatch);

    // validate before timing: a sampled row must be exactly an inserted one
    ring.insert(in);
    hr::BatchStorage out(spec, kBatch);
    hr::RngStream rng(1, 0);
    REQUIRE(ring.sample(out.view(), kBatch, rng));
    for (std::size_t r = 0; r < kBatch; r++) REQUIRE(ht::check_row(out.view(), spec, r));

    // insert: 2²⁰ rows per repetition (one full lap of the ring)
    std::vector<double> ins;
    for (int rep = 0; rep < kReps; rep++) {
        const std::size_t n_batches = spec.capacity / kInsertBatch;
        const auto t0 = Clock::now();
        for (std::size_t b = 0; b < n_batches; b++) ring.insert(in);
        ins.push_back(double(n_batches * kInsertBatch) / seconds_since(t0));
    }
    // the timed inserts all happened: every row published, the ring full
    const std::uint64_t total =
        kInsertBatch + std::uint64_t(kReps) * (spec.capacity / kInsertBatch) * kInsertBatch;
    REQUIRE(ring.total_inserted() == total);
    REQUIRE(ring.size() == spec.capacity);

    // sample from a full ring (random rows: cache misses included)
    std::vector<double> smp;
    std::uint64_t checksum = 0;
    constexpr int kCalls = 4000;
    std::vector<std::uint64_t> stamped(kBatch);
    for (int rep = 0; rep < kReps; rep++) {
        const auto t0 = Clock::now();
        for (int c = 0; c < kCalls; c++) {
            ring.sample(out.view(), kBatch, rng);
            checksum += out.seq[c % kBatch];
        }
        smp.push_back(double(kCalls) * kBatch / seconds_since(t0));
        // untimed: the last batch drew from the newest capacity rows, each an inserted row; every
        // insert repeated the rows stamped 0 … kInsertBatch − 1, so row seq holds stamp seq mod 64
        hr::BatchView v = out.view();
        for (std::size_t r = 0; r < kBatch; r++) {
            REQUIRE(v.seq[r] >= total - spec.capacity);
            REQUIRE(v.seq[r] < total);
            stamped[r] = v.seq[r] % kInsertBatch;
        }
        v.seq = stamped.data();
        for (std::size_t r = 0; r < kBatch; r++) REQUIRE(ht::check_row(v, spec, r));
    }
    // every summed seq came from that window too
    const std::uint64_t n_summed = std::uint64_t(kReps) * kCalls;
    CHECK(checksum >= n_summed * (total - spec.capacity));
    CHECK(checksum < n_summed * total);
    const Stats si = stats(ins), ss = stats(smp);
    std::printf("replay insert (batch %zu, obs %d): median %.3g transitions/s [%.3g, %.3g]\n", kInsertBatch,
                spec.obs_dim, si.median, si.lo, si.hi);
    std::printf("replay sample (batch %zu, obs %d): median %.3g rows/s [%.3g, %.3g]  (checksum %llu)\n",
                kBatch, spec.obs_dim, ss.median, ss.lo, ss.hi, static_cast<unsigned long long>(checksum));
}

TEST_CASE("policy snapshot throughput: publish and read", "[.perf][rl][snapshot]") {
    constexpr std::size_t kN = 20000;  // a 2×64 actor is ~6k floats, 2×256 ~70k
    hr::PolicySnapshot snap(kN);
    std::vector<float> src(kN, 1.5f), dst(kN);
    std::vector<double> pub, rd;
    constexpr int kCalls = 2000;
    for (int rep = 0; rep < kReps; rep++) {
        auto t0 = Clock::now();
        for (int c = 0; c < kCalls; c++) snap.publish(src.data());
        pub.push_back(double(kCalls) / seconds_since(t0));
        t0 = Clock::now();
        for (int c = 0; c < kCalls; c++) snap.read(dst.data());
        rd.push_back(double(kCalls) / seconds_since(t0));
    }
    // the timed calls happened: every publish made a version, and the reads got the last one
    REQUIRE(snap.version() == std::uint64_t(kReps) * kCalls);
    REQUIRE(snap.read(dst.data()).version == snap.version());
    REQUIRE(dst == src);
    const Stats sp = stats(pub), sr = stats(rd);
    std::printf("snapshot publish (%zu floats): median %.3g /s [%.3g, %.3g]\n", kN, sp.median, sp.lo, sp.hi);
    std::printf("snapshot read    (%zu floats): median %.3g /s [%.3g, %.3g]\n", kN, sr.median, sr.lo, sr.hi);
}
