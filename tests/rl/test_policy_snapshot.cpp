#include <cstdint>
#include <stdexcept>
#include <vector>

#include "rl/policy_snapshot.h"
#include "tests/support/catch.h"

namespace hr = hsac::rl;

namespace {

std::vector<float> params_of(std::uint64_t version, std::size_t n) {
    std::vector<float> p(n);
    for (std::size_t k = 0; k < n; k++) p[k] = float(version) * 1000.0f + float(k);
    return p;
}

}  // namespace

TEST_CASE("policy snapshot validates its shape", "[rl][snapshot]") {
    CHECK_THROWS_AS(hr::PolicySnapshot(0), std::invalid_argument);
    CHECK_THROWS_AS(hr::PolicySnapshot(4, nullptr, 1), std::invalid_argument);
    hr::PolicySnapshot s(4, nullptr, 3);
    CHECK(s.size() == 4);
    CHECK(s.buffers() == 3);
}

TEST_CASE("version 0 holds the initial parameters, or zeros", "[rl][snapshot]") {
    const auto init = params_of(7, 21);
    hr::PolicySnapshot s(21, init.data());
    std::vector<float> dst(21, -1.0f);
    const hr::SnapshotRead r = s.read(dst.data());
    CHECK(r.version == 0);
    CHECK(r.tag == 0);
    CHECK(r.retries == 0);
    CHECK(dst == init);

    hr::PolicySnapshot z(5);
    std::vector<float> d5(5, -1.0f);
    CHECK(z.read(d5.data()).version == 0);
    CHECK(d5 == std::vector<float>(5, 0.0f));
}

TEST_CASE("publish then read returns the newest version with its tag", "[rl][snapshot]") {
    for (int buffers : {2, 3, 5}) {
        CAPTURE(buffers);
        constexpr std::size_t kN = 37;
        hr::PolicySnapshot s(kN, nullptr, buffers);
        std::vector<float> dst(kN);
        for (std::uint64_t v = 1; v <= 12; v++) {
            const auto p = params_of(v, kN);
            CHECK(s.publish(p.data(), v * 10 + 1) == v);
            CHECK(s.version() == v);
            const hr::SnapshotRead r = s.read(dst.data());
            CHECK(r.version == v);
            CHECK(r.tag == v * 10 + 1);
            CHECK(dst == p);
            hr::SnapshotRead t;
            std::vector<float> dst2(kN);
            REQUIRE(s.try_read(dst2.data(), &t));
            CHECK(t.version == v);
            CHECK(dst2 == p);
        }
    }
}

TEST_CASE("read_if_newer copies only when a newer version exists", "[rl][snapshot]") {
    hr::PolicySnapshot s(8);
    std::vector<float> dst(8, -3.0f);
    hr::SnapshotRead r;
    CHECK_FALSE(s.read_if_newer(dst.data(), 0, &r));
    CHECK(dst == std::vector<float>(8, -3.0f));
    const auto p1 = params_of(1, 8), p2 = params_of(2, 8);
    s.publish(p1.data(), 5);
    s.publish(p2.data(), 6);
    // a reader holding version 0 jumps straight to the newest
    REQUIRE(s.read_if_newer(dst.data(), 0, &r));
    CHECK(r.version == 2);
    CHECK(r.tag == 6);
    CHECK(dst == p2);
    CHECK_FALSE(s.read_if_newer(dst.data(), r.version, &r));
}
