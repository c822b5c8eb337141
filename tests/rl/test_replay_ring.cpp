#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "rl/replay_ring.h"
#include "rl/rng.h"
#include "tests/rl/ring_rows.h"
#include "tests/support/catch.h"

namespace hr = hsac::rl;
namespace ht = hsac::test;

namespace {

hr::ReplaySpec small_spec(std::size_t capacity, std::size_t max_insert) {
    hr::ReplaySpec s;
    s.capacity = capacity;
    s.obs_dim = 5;
    s.n_discrete = 2;
    s.cont_dim = 3;
    s.max_insert = max_insert;
    return s;
}

// Wilson–Hilferty approximation of the chi-square quantile with k dof at standard-normal z
double chi2_quantile(double k, double z) {
    const double c = 2.0 / (9.0 * k);
    return k * std::pow(1.0 - c + z * std::sqrt(c), 3.0);
}

// z of the one-sided 0.1% tail: with a fixed seed the test is deterministic, the bound just says
// the counts look like a uniform draw (too flat fails as well as too lumpy)
constexpr double kZ999 = 3.0902;

}  // namespace

TEST_CASE("replay spec is validated at construction", "[rl][replay]") {
    auto bad = [](auto edit) {
        hr::ReplaySpec s = small_spec(16, 4);
        edit(s);
        return s;
    };
    CHECK_THROWS_AS(hr::ReplayRing(bad([](hr::ReplaySpec& s) { s.capacity = 0; })), std::invalid_argument);
    CHECK_THROWS_AS(hr::ReplayRing(bad([](hr::ReplaySpec& s) { s.max_insert = 0; })), std::invalid_argument);
    CHECK_THROWS_AS(hr::ReplayRing(bad([](hr::ReplaySpec& s) { s.obs_dim = 0; })), std::invalid_argument);
    CHECK_THROWS_AS(hr::ReplayRing(bad([](hr::ReplaySpec& s) { s.n_discrete = -1; })), std::invalid_argument);
    CHECK_THROWS_AS(hr::ReplayRing(bad([](hr::ReplaySpec& s) { s.cont_dim = -1; })), std::invalid_argument);
    CHECK_THROWS_AS(hr::ReplayRing(bad([](hr::ReplaySpec& s) { s.capacity = 0xFFFFFFFFull; })),
                    std::invalid_argument);
    CHECK_NOTHROW(hr::ReplayRing(small_spec(16, 4)));
}

TEST_CASE("an empty ring samples nothing", "[rl][replay]") {
    const auto spec = small_spec(16, 4);
    hr::ReplayRing ring(spec);
    hr::BatchStorage out(spec, 8);
    hr::RngStream rng(1, 0);
    CHECK(ring.size() == 0);
    CHECK(ring.total_inserted() == 0);
    CHECK(ring.capacity() == 16);
    CHECK_FALSE(ring.sample(out.view(), 8, rng));
    CHECK_FALSE(ring.sample_at(out.view(), 8, rng, 0));
    CHECK_FALSE(ring.sample_at(out.view(), 8, rng, 1));
    CHECK(rng.position() == 0);
}

TEST_CASE("the row checker detects a mixed row", "[rl][replay]") {
    // guard for every other test: a row with one field from a neighbouring transition must fail
    const auto spec = small_spec(16, 4);
    hr::ReplayRing ring(spec);
    ht::StampedRows rows(spec, 4);
    ring.insert(rows.make(0, 4));
    hr::BatchStorage out(spec, 1);
    hr::RngStream rng(3, 0);
    REQUIRE(ring.sample(out.view(), 1, rng));
    REQUIRE(ht::check_row(out.view(), spec, 0));
    const std::uint64_t seq = out.seq[0], other = seq ^ 1;
    auto expect_detected = [&](auto corrupt) {
        hr::BatchStorage copy = out;
        corrupt(copy, other);
        CHECK_FALSE(ht::check_row(copy.view(), spec, 0));
    };
    expect_detected([](hr::BatchStorage& b, std::uint64_t o) { b.obs[4] = ht::field_f(o, ht::kObs + 4); });
    expect_detected(
        [](hr::BatchStorage& b, std::uint64_t o) { b.next_obs[0] = ht::field_f(o, ht::kNextObs); });
    expect_detected([](hr::BatchStorage& b, std::uint64_t o) {
        b.action_d[1] = std::int32_t(ht::stamp_hash(o, ht::kActD + 1));
    });
    expect_detected(
        [](hr::BatchStorage& b, std::uint64_t o) { b.action_c[2] = ht::field_f(o, ht::kActC + 2); });
    expect_detected([](hr::BatchStorage& b, std::uint64_t o) { b.reward[0] = ht::field_f(o, ht::kReward); });
    expect_detected([](hr::BatchStorage& b, std::uint64_t o) { b.logp_c[0] = ht::field_f(o, ht::kLogpC); });
    expect_detected([](hr::BatchStorage& b, std::uint64_t o) { b.episode[0] = ht::episode_of(o); });
    expect_detected([](hr::BatchStorage& b, std::uint64_t) { b.terminated[0] ^= 1; });
    expect_detected([](hr::BatchStorage& b, std::uint64_t o) { b.seq[0] = o; });
}

TEST_CASE("insert counts, wraps around and keeps the newest capacity rows", "[rl][replay]") {
    const auto spec = small_spec(100, 16);
    hr::ReplayRing ring(spec);
    ht::StampedRows rows(spec, 128);
    hr::BatchStorage out(spec, 256);
    hr::RngStream rng(11, 0);
    std::uint64_t total = 0;
    // batches below, at and above max_insert (the latter are published in chunks)
    for (std::size_t n : {1, 7, 16, 17, 50, 3, 99, 40, 128, 2}) {
        ring.insert(rows.make(total, n));
        total += n;
        CHECK(ring.total_inserted() == total);
        CHECK(ring.size() == std::min<std::uint64_t>(total, 100));

        // every sampled row is complete, belongs to the window, and the whole window is reachable
        std::vector<int> seen(100, 0);
        const std::uint64_t lo = total - ring.size();
        for (int rep = 0; rep < 20; rep++) {
            hr::SampleInfo info;
            REQUIRE(ring.sample(out.view(), 256, rng, &info));
            CHECK(info.redraws == 0);
            CHECK(info.window_end == total);
            for (std::size_t r = 0; r < 256; r++) {
                REQUIRE(out.seq[r] >= lo);
                REQUIRE(out.seq[r] < total);
                REQUIRE(ht::check_row(out.view(), spec, r));
                seen[out.seq[r] - lo]++;
            }
        }
        for (std::size_t k = 0; k < ring.size(); k++) CHECK(seen[k] > 0);
    }
    CHECK(total > 3 * ring.capacity());
}

TEST_CASE("sampling is uniform over the window (chi-square, fixed seed)", "[rl][replay]") {
    const auto spec = small_spec(64, 8);
    for (std::size_t inserted : {40, 64 + 37, 1000}) {
        CAPTURE(inserted);
        hr::ReplayRing ring(spec);
        ht::StampedRows rows(spec, inserted);
        ring.insert(rows.make(0, inserted));
        const std::size_t n = ring.size();
        const std::uint64_t lo = inserted - n;
        hr::BatchStorage out(spec, 256);
        hr::RngStream rng(20261213, 4);
        std::vector<double> count(n, 0.0);
        constexpr int kBatches = 250;  // 64000 rows: ~1000 per bin at n = 64
        for (int b = 0; b < kBatches; b++) {
            REQUIRE(ring.sample(out.view(), 256, rng));
            for (std::size_t r = 0; r < 256; r++) count[out.seq[r] - lo] += 1.0;
        }
        const double expect = kBatches * 256.0 / double(n);
        double chi2 = 0;
        for (double c : count) chi2 += (c - expect) * (c - expect) / expect;
        const double dof = double(n) - 1;
        CAPTURE(chi2, chi2_quantile(dof, -kZ999), chi2_quantile(dof, kZ999));
        CHECK(chi2 < chi2_quantile(dof, kZ999));
        CHECK(chi2 > chi2_quantile(dof, -kZ999));
    }
}

TEST_CASE("indices are a pure function of the rng stream and the window", "[rl][replay][determinism]") {
    const auto spec = small_spec(50, 8);
    hr::ReplayRing ring(spec);
    ht::StampedRows rows(spec, 200);
    ring.insert(rows.make(0, 120));
    hr::BatchStorage a(spec, 64), b(spec, 64);

    auto seqs = [&](hr::RngStream rng, bool at, std::uint64_t end) {
        hr::BatchStorage o(spec, 64);
        const bool ok = at ? ring.sample_at(o.view(), 64, rng, end) : ring.sample(o.view(), 64, rng);
        REQUIRE(ok);
        for (std::size_t r = 0; r < 64; r++) REQUIRE(ht::check_row(o.view(), spec, r));
        return o.seq;
    };
    const auto base = seqs(hr::RngStream(42, 9), false, 0);
    CHECK(base == seqs(hr::RngStream(42, 9), false, 0));
    CHECK(base != seqs(hr::RngStream(43, 9), false, 0));
    CHECK(base != seqs(hr::RngStream(42, 10), false, 0));
    // a quiescent sample() and sample_at(total) draw the same rows
    CHECK(base == seqs(hr::RngStream(42, 9), true, 120));

    // the exact indices: window [70, 120), offsets from uniform_below(50) on the same stream
    hr::RngStream ref(42, 9);
    for (std::size_t r = 0; r < 64; r++) CHECK(base[r] == 70 + ref.uniform_below(50));

    // sample_at pins the window: more inserts (up to the guard) leave its rows unchanged
    ring.insert(rows.make(120, 8));
    CHECK(base == seqs(hr::RngStream(42, 9), true, 120));
    CHECK(base != seqs(hr::RngStream(42, 9), false, 0));
    // an end in the future is refused
    hr::RngStream r2(42, 9);
    CHECK_FALSE(ring.sample_at(a.view(), 64, r2, 129));
    // once the writer has lapped the window, sample_at reports it instead of returning stale rows,
    // and still advances the stream by the same draws as a success would
    ring.insert(rows.make(128, 60));
    hr::RngStream r3(42, 9), r4(42, 9);
    CHECK_FALSE(ring.sample_at(a.view(), 64, r3, 120));
    REQUIRE(ring.sample_at(b.view(), 64, r4, 188));
    CHECK(r3.position() == r4.position());
}

TEST_CASE("columns stay aligned with absent dims and skipped outputs", "[rl][replay]") {
    hr::ReplaySpec spec;
    spec.capacity = 33;
    spec.obs_dim = 17;
    spec.n_discrete = 0;
    spec.cont_dim = 0;
    spec.max_insert = 5;
    hr::ReplayRing ring(spec);
    ht::StampedRows rows(spec, 40);
    hr::TransitionView in = rows.make(0, 40);
    in.action_d = nullptr;
    in.action_c = nullptr;
    ring.insert(in);
    hr::BatchStorage out(spec, 32);
    hr::BatchView v = out.view();
    v.next_obs = nullptr;
    v.episode = nullptr;
    v.logp_d = nullptr;
    out.next_obs.assign(out.next_obs.size(), -1.0f);
    hr::RngStream rng(8, 8);
    REQUIRE(ring.sample(v, 32, rng));
    for (std::size_t r = 0; r < 32; r++) {
        CHECK(out.seq[r] >= 7);
        CHECK(ht::check_row(v, spec, r));
    }
    // skipped columns are untouched
    CHECK(std::all_of(out.next_obs.begin(), out.next_obs.end(), [](float x) { return x == -1.0f; }));
}

TEST_CASE("a ring exported with read_range and refilled after restore_start samples identically",
          "[rl][replay][determinism]") {
    const auto spec = small_spec(50, 8);
    hr::ReplayRing a(spec);
    ht::StampedRows rows(spec, 173);
    a.insert(rows.make(0, 173));

    // export the held window, oldest first
    const std::uint64_t first = a.total_inserted() - a.size();
    CHECK(first == 123);
    hr::BatchStorage ex(spec, 50);
    REQUIRE(a.read_range(ex.view(), first, 50));
    for (std::size_t r = 0; r < 50; r++) {
        CHECK(ex.seq[r] == first + r);
        CHECK(ht::check_row(ex.view(), spec, r));
    }
    // ranges that are not held are refused
    CHECK_FALSE(a.read_range(ex.view(), 0, 10));   // long overwritten
    CHECK_FALSE(a.read_range(ex.view(), 170, 4));  // past the newest
    hr::BatchStorage scratch(spec, 50);
    CHECK_FALSE(a.read_range(scratch.view(), 110, 20));  // straddles the overwritten edge

    hr::ReplayRing b(spec);
    b.restore_start(first);
    CHECK(b.start() == first);
    CHECK(b.size() == 0);
    CHECK(b.total_inserted() == first);
    hr::RngStream r0(1, 1);
    CHECK_FALSE(b.sample(scratch.view(), 4, r0));
    CHECK_FALSE(b.sample_at(scratch.view(), 4, r0, first));
    CHECK_FALSE(b.read_range(scratch.view(), first - 1, 1));
    b.insert(hr::TransitionView{50, ex.obs.data(), ex.next_obs.data(), ex.action_d.data(), ex.action_c.data(),
                                ex.reward.data(), ex.terminated.data(), ex.truncated.data(), ex.logp_d.data(),
                                ex.logp_c.data(), ex.episode.data()});
    CHECK(b.total_inserted() == 173);
    CHECK(b.size() == 50);
    CHECK_THROWS_AS(b.restore_start(0), std::logic_error);

    // same stream, same window: same rows, in both the concurrent and the deterministic path
    for (bool at : {false, true}) {
        hr::BatchStorage sa(spec, 64), sb(spec, 64);
        hr::RngStream ra(77, 3), rb(77, 3);
        REQUIRE((at ? a.sample_at(sa.view(), 64, ra, 173) : a.sample(sa.view(), 64, ra)));
        REQUIRE((at ? b.sample_at(sb.view(), 64, rb, 173) : b.sample(sb.view(), 64, rb)));
        CHECK(sa.seq == sb.seq);
        CHECK(sa.obs == sb.obs);
        CHECK(sa.action_d == sb.action_d);
        CHECK(sa.episode == sb.episode);
        for (std::size_t r = 0; r < 64; r++) CHECK(ht::check_row(sb.view(), spec, r));
    }
    // and both continue identically
    a.insert(rows.make(173, 0));
    ht::StampedRows more(spec, 9);
    a.insert(more.make(173, 9));
    b.insert(more.make(173, 9));
    hr::BatchStorage sa(spec, 64), sb(spec, 64);
    hr::RngStream ra(78, 3), rb(78, 3);
    REQUIRE(a.sample(sa.view(), 64, ra));
    REQUIRE(b.sample(sb.view(), 64, rb));
    CHECK(sa.seq == sb.seq);
    CHECK(sa.reward == sb.reward);
}
