#include <cmath>
#include <cstdint>
#include <cstring>
#include <set>
#include <string>

#include "envs/reference.h"
#include "envs/rng.h"
#include "tests/support/catch.h"

namespace he = hsac::envs;

namespace {

const std::string kRef = HSAC_REFERENCE_DIR;

std::uint64_t bits(double x) {
    std::uint64_t b;
    std::memcpy(&b, &x, 8);
    return b;
}

}  // namespace

TEST_CASE("MT19937 and numpy legacy reproduce rng_check.csv", "[rng]") {
    const he::CsvTable t = he::read_csv(kRef + "/rng_check.csv");
    REQUIRE(t.rows.size() == 48);
    int checked = 0;
    for (std::size_t r = 0; r < t.rows.size(); r++) {
        const auto& row = t.rows[r];
        const std::uint64_t seed = std::stoull(row[t.col("seed")]);
        const std::string kind = row[t.col("kind")];
        const int index = std::stoi(row[t.col("index")]);
        const std::string value = row[t.col("value")];
        // the key from gym's SHA-512 hash seeding equals the recorded one
        std::uint32_t key[2];
        const int n = he::gym_mt_key(seed, key);
        const std::string key_text =
            n == 2 ? std::to_string(key[0]) + " " + std::to_string(key[1]) : std::to_string(key[0]);
        CHECK(key_text == row[t.col("mt_key")]);
        // a fresh stream per row, advanced to the row's index
        he::NumpyRng rng = he::numpy_rng_from_key(key, std::size_t(n));
        INFO("seed " << seed << " " << kind << "[" << index << "]");
        if (kind == "uint32") {
            std::uint32_t v = 0;
            for (int i = 0; i <= index; i++) v = he::mt_next(rng.mt);
            CHECK(std::to_string(v) == value);
        } else if (kind == "random_sample") {
            double v = 0;
            for (int i = 0; i <= index; i++) v = rng.random_sample();
            CHECK(bits(v) == bits(std::stod(value)));
        } else {
            REQUIRE(kind == "standard_normal");
            double v = 0;
            for (int i = 0; i <= index; i++) v = rng.gauss_draw();
            CHECK(bits(v) == bits(std::stod(value)));
        }
        checked++;
    }
    CHECK(checked == 48);
}

TEST_CASE("gym hash seeding gives the documented keys", "[rng]") {
    std::uint32_t key[2];
    REQUIRE(he::gym_mt_key(0, key) == 2);
    CHECK(key[0] == 547404849u);
    CHECK(key[1] == 309914516u);
    REQUIRE(he::gym_mt_key(1, key) == 2);
    CHECK(key[0] == 2739863373u);
    CHECK(key[1] == 598274112u);
}

TEST_CASE("the polar normal caches its second value across calls with different sigma", "[rng]") {
    he::NumpyRng a = he::numpy_rng_from_seed(29), b = he::numpy_rng_from_seed(29);
    const double z1 = a.gauss_draw(), z2 = a.gauss_draw();
    CHECK(b.normal(0.025) == 0.0 + 0.025 * z1);
    CHECK(b.normal(1.0) == z2);
    CHECK(b.draws == 2);
}

TEST_CASE("stream generator: same (seed, id) same stream, different ids differ, doubles in 0 <= u < 1",
          "[rng]") {
    he::StreamRng a = he::stream_rng(7, 3), b = he::stream_rng(7, 3);
    for (int i = 0; i < 1000; i++) REQUIRE(a.next_u64() == b.next_u64());
    std::set<std::uint64_t> firsts;
    for (std::uint64_t id = 0; id < 256; id++) firsts.insert(he::stream_rng(7, id).next_u64());
    for (std::uint64_t seed = 0; seed < 256; seed++) firsts.insert(he::stream_rng(seed, 1000).next_u64());
    CHECK(firsts.size() == 512);
    he::StreamRng c = he::stream_rng(1, 0);
    double sum = 0, sum2 = 0;
    const int n = 200000;
    for (int i = 0; i < n; i++) {
        const double u = c.random_sample();
        REQUIRE(u >= 0.0);
        REQUIRE(u < 1.0);
        sum += u;
        const double z = c.normal(1.0);
        sum2 += z * z;
    }
    // mean 1/2 and E[z²] = 1, each within 5 standard errors
    CHECK(std::abs(sum / n - 0.5) < 5 * 0.2887 / std::sqrt(double(n)));
    CHECK(std::abs(sum2 / n - 1.0) < 5 * std::sqrt(2.0 / n));
}

TEST_CASE("replay source counts unconsumed, exhausted and wrong-kind draws", "[rng]") {
    const std::vector<he::Draw> d = {{'N', 0.5}, {'U', 0.25}};
    he::ReplayRng r = he::replay_rng(d);
    CHECK(r.normal(1.0) == 0.5);
    CHECK_FALSE(r.all_consumed_cleanly());  // one left
    CHECK(r.random_sample() == 0.25);       // wrong kind
    CHECK(r.kind_errors == 1);
    CHECK(r.uniform(0, 1) == 0.0);  // past the end
    CHECK(r.exhausted == 1);
    CHECK_FALSE(r.all_consumed_cleanly());
}

TEST_CASE("stream generator: ziggurat normals have the standard normal's moments and CDF", "[rng]") {
    he::StreamRng g = he::stream_rng(2024, 0);
    const int n = 1000000;
    double m1 = 0, m2 = 0, m4 = 0;
    // CDF at a few points, the tail beyond the base layer's edge r = 3.654 included
    const double pts[] = {-3.8, -2.0, -1.0, -0.3, 0.0, 0.5, 1.5, 2.5, 3.7};
    long below[9] = {};
    for (int i = 0; i < n; i++) {
        const double z = g.gauss_draw();
        m1 += z;
        m2 += z * z;
        m4 += z * z * z * z;
        for (int j = 0; j < 9; j++) below[j] += z < pts[j];
    }
    m1 /= n, m2 /= n, m4 /= n;
    // 5 standard errors: sd(z) = 1, sd(z²) = √2, sd(z⁴) = √96
    CHECK(std::abs(m1) < 5 / std::sqrt(double(n)));
    CHECK(std::abs(m2 - 1) < 5 * std::sqrt(2.0 / n));
    CHECK(std::abs(m4 - 3) < 5 * std::sqrt(96.0 / n));
    for (int j = 0; j < 9; j++) {
        const double p = 0.5 * std::erfc(-pts[j] / std::sqrt(2.0));
        INFO("P(z < " << pts[j] << ")");
        CHECK(std::abs(double(below[j]) / n - p) < 5 * std::sqrt(p * (1 - p) / n) + 1e-7);
    }
}
