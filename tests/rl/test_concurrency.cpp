// Multi-threaded stress tests (tag [threads], CTest label tsan): raw std::thread writers and readers,
// no TBB, so ThreadSanitizer sees every access. Every sampled row and every read snapshot is
// checked field by field against the stamp it claims.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>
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

// wall budget of one writer: the tests stay well under 5 s under TSan on 2 cores
constexpr auto kWriterBudget = std::chrono::milliseconds(1500);

struct SamplerResult {
    std::uint64_t rows = 0, bad_rows = 0, bad_window = 0, calls = 0, redraws = 0;
    std::uint64_t at_ok = 0, at_refused = 0;
};

}  // namespace

TEST_CASE("ring stress: one writer, three samplers, every row consistent", "[rl][replay][threads]") {
    // tiny ring and guard so that samplers get lapped and the stamp check is exercised
    const std::size_t guard = GENERATE(as<std::size_t>{}, 4, 64);
    CAPTURE(guard);
    hr::ReplaySpec spec;
    spec.capacity = 128;
    spec.obs_dim = 5;
    spec.n_discrete = 2;
    spec.cont_dim = 3;
    spec.max_insert = guard;
    hr::ReplayRing ring(spec);
    constexpr int kSamplers = 3;
    constexpr std::uint64_t kMaxRows = 400000;
    std::atomic<bool> done{false};
    std::vector<SamplerResult> results(kSamplers);

    std::vector<std::thread> samplers;
    for (int t = 0; t < kSamplers; t++) {
        samplers.emplace_back([&, t] {
            hr::BatchStorage out(spec, 32);
            hr::RngStream rng(99, std::uint64_t(t));
            SamplerResult& res = results[t];
            while (!done.load(std::memory_order_acquire)) {
                const std::uint64_t before = ring.total_inserted();
                if (before == 0) continue;
                const bool deterministic = (res.calls % 4) == 3;
                hr::SampleInfo info;
                bool ok;
                if (deterministic) {
                    ok = ring.sample_at(out.view(), 32, rng, before);
                    ok ? res.at_ok++ : res.at_refused++;
                } else {
                    ok = ring.sample(out.view(), 32, rng, &info);
                    res.redraws += info.redraws;
                }
                res.calls++;
                if (!ok) continue;
                const std::uint64_t after = ring.total_inserted();
                // windows only move forward: a row is at most `capacity` behind the first end seen
                const std::uint64_t lo = before > spec.capacity ? before - spec.capacity : 0;
                const std::uint64_t hi = deterministic ? before : after;
                for (std::size_t r = 0; r < 32; r++) {
                    res.rows++;
                    if (!ht::check_row(out.view(), spec, r)) res.bad_rows++;
                    if (out.seq[r] < lo || out.seq[r] >= hi) res.bad_window++;
                }
            }
        });
    }

    // writer: batches of 1 … 2·guard+3 rows (some above the guard, published in chunks)
    ht::StampedRows rows(spec, 2 * guard + 3);
    std::uint64_t total = 0;
    const auto start = Clock::now();
    for (std::size_t k = 0; total < kMaxRows && Clock::now() - start < kWriterBudget; k++) {
        const std::size_t n = 1 + (k * 7) % (2 * guard + 3);
        ring.insert(rows.make(total, n));
        total += n;
    }
    done.store(true, std::memory_order_release);
    for (auto& th : samplers) th.join();

    SamplerResult sum;
    for (const auto& r : results) {
        CHECK(r.rows > 0);
        sum.rows += r.rows;
        sum.bad_rows += r.bad_rows;
        sum.bad_window += r.bad_window;
        sum.redraws += r.redraws;
        sum.at_ok += r.at_ok;
        sum.at_refused += r.at_refused;
    }
    INFO("inserted " << total << ", rows checked " << sum.rows << ", redraws " << sum.redraws
                     << ", sample_at ok/refused " << sum.at_ok << "/" << sum.at_refused);
    CHECK(ring.total_inserted() == total);
    // the writer wrapped the ring many times while samplers ran
    CHECK(total > 20 * spec.capacity);
    CHECK(sum.bad_rows == 0);
    CHECK(sum.bad_window == 0);
    CHECK(sum.at_ok > 0);
    WARN("ring stress guard " << guard << ": inserted " << total << ", rows checked " << sum.rows
                              << ", redraws " << sum.redraws << ", sample_at ok/refused " << sum.at_ok << "/"
                              << sum.at_refused);
}

namespace {

// every float of version v: a hash of (v, k), exact in float, so a mix of two versions is visible
float snap_value(std::uint64_t v, std::size_t k) {
    return float(ht::stamp_hash(v, std::uint32_t(k)));
}

}  // namespace

TEST_CASE("snapshot stress: one publisher, three readers, never a torn copy", "[rl][snapshot][threads]") {
    const int buffers = GENERATE(2, 3);
    CAPTURE(buffers);
    constexpr std::size_t kN = 1000;
    constexpr std::uint64_t kMaxVersions = 200000;
    constexpr int kReaders = 3;
    std::vector<float> init(kN);
    for (std::size_t k = 0; k < kN; k++) init[k] = snap_value(0, k);
    hr::PolicySnapshot snap(kN, init.data(), buffers);
    std::atomic<bool> done{false};

    struct ReaderResult {
        std::uint64_t reads = 0, torn = 0, bad_tag = 0, backwards = 0, retries = 0, skipped = 0;
    };

    std::vector<ReaderResult> results(kReaders);
    std::vector<std::thread> readers;
    for (int t = 0; t < kReaders; t++) {
        readers.emplace_back([&, t] {
            std::vector<float> dst(kN);
            ReaderResult& res = results[t];
            std::uint64_t last = 0;
            auto check = [&](const hr::SnapshotRead& r) {
                res.reads++;
                res.retries += r.retries;
                if (r.version < last) res.backwards++;
                last = r.version;
                if (r.tag != (r.version == 0 ? 0 : r.version * 3 + 1)) res.bad_tag++;
                for (std::size_t k = 0; k < kN; k++)
                    if (dst[k] != snap_value(r.version, k)) {
                        res.torn++;
                        break;
                    }
            };
            for (std::uint64_t i = 0; !done.load(std::memory_order_acquire); i++) {
                hr::SnapshotRead r;
                // the three reading paths in turn
                if (i % 3 == 0) {
                    check(snap.read(dst.data()));
                } else if (i % 3 == 1) {
                    if (snap.try_read(dst.data(), &r)) check(r);
                } else if (snap.read_if_newer(dst.data(), last, &r)) {
                    check(r);
                } else {
                    res.skipped++;
                }
            }
            // after the writer stops, a read returns its final version
            check(snap.read(dst.data()));
        });
    }

    std::vector<float> src(kN);
    std::uint64_t v = 0;
    const auto start = Clock::now();
    while (v < kMaxVersions && Clock::now() - start < kWriterBudget) {
        for (std::size_t k = 0; k < kN; k++) src[k] = snap_value(v + 1, k);
        const std::uint64_t got = snap.publish(src.data(), (v + 1) * 3 + 1);
        REQUIRE(got == v + 1);
        v = got;
    }
    done.store(true, std::memory_order_release);
    for (auto& th : readers) th.join();

    std::uint64_t reads = 0, retries = 0;
    for (const auto& r : results) {
        CHECK(r.reads > 1);
        CHECK(r.torn == 0);
        CHECK(r.bad_tag == 0);
        CHECK(r.backwards == 0);
        reads += r.reads;
        retries += r.retries;
    }
    CHECK(v > 100);
    std::vector<float> dst(kN);
    CHECK(snap.read(dst.data()).version == v);
    WARN("snapshot stress buffers " << buffers << ": published " << v << ", reads " << reads << ", retries "
                                    << retries);
}
