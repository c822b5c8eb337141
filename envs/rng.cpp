#include "envs/rng.h"

#include <cmath>
#include <cstring>
#include <string>

#include <openssl/evp.h>

namespace hsac::envs {

namespace {

constexpr int kN = 624, kM = 397;
constexpr std::uint32_t kMatrixA = 0x9908b0dfu, kUpper = 0x80000000u, kLower = 0x7fffffffu;

void mt_init_genrand(Mt19937& m, std::uint32_t s) {
    m.mt[0] = s;
    for (int i = 1; i < kN; i++)
        m.mt[i] = 1812433253u * (m.mt[i - 1] ^ (m.mt[i - 1] >> 30)) + std::uint32_t(i);
    m.pos = kN;
}

void mt_generate(Mt19937& m) {
    auto twist = [&](int i, int j, int k) {
        const std::uint32_t y = (m.mt[i] & kUpper) | (m.mt[j] & kLower);
        m.mt[i] = m.mt[k] ^ (y >> 1) ^ ((y & 1u) ? kMatrixA : 0u);
    };
    int i = 0;
    for (; i < kN - kM; i++) twist(i, i + 1, i + kM);
    for (; i < kN - 1; i++) twist(i, i + 1, i + kM - kN);
    twist(kN - 1, 0, kM - 1);
    m.pos = 0;
}

std::uint64_t splitmix64(std::uint64_t& x) {
    std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

// Marsaglia's polar method with a one-value cache, exactly numpy's legacy_gauss
template <class G>
double polar_gauss(G& g) {
    if (g.has_gauss) {
        g.has_gauss = false;
        const double t = g.gauss;
        g.gauss = 0.0;
        return t;
    }
    double x1, x2, r2;
    do {
        x1 = 2.0 * g.next_double() - 1.0;
        x2 = 2.0 * g.next_double() - 1.0;
        r2 = x1 * x1 + x2 * x2;
    } while (r2 >= 1.0 || r2 == 0.0);
    const double f = std::sqrt(-2.0 * std::log(r2) / r2);
    g.gauss = f * x1;
    g.has_gauss = true;
    return f * x2;
}

}  // namespace

void mt_seed_by_array(Mt19937& m, const std::uint32_t* key, std::size_t n) {
    mt_init_genrand(m, 19650218u);
    int i = 1;
    std::size_t j = 0;
    for (std::size_t k = (std::size_t(kN) > n ? std::size_t(kN) : n); k > 0; k--) {
        m.mt[i] = (m.mt[i] ^ ((m.mt[i - 1] ^ (m.mt[i - 1] >> 30)) * 1664525u)) + key[j] + std::uint32_t(j);
        i++;
        j++;
        if (i >= kN) {
            m.mt[0] = m.mt[kN - 1];
            i = 1;
        }
        if (j >= n) j = 0;
    }
    for (int k = kN - 1; k > 0; k--) {
        m.mt[i] = (m.mt[i] ^ ((m.mt[i - 1] ^ (m.mt[i - 1] >> 30)) * 1566083941u)) - std::uint32_t(i);
        i++;
        if (i >= kN) {
            m.mt[0] = m.mt[kN - 1];
            i = 1;
        }
    }
    m.mt[0] = 0x80000000u;
    m.pos = kN;
}

std::uint32_t mt_next(Mt19937& m) {
    if (m.pos >= kN) mt_generate(m);
    std::uint32_t y = m.mt[m.pos++];
    y ^= y >> 11;
    y ^= (y << 7) & 0x9d2c5680u;
    y ^= (y << 15) & 0xefc60000u;
    y ^= y >> 18;
    return y;
}

int gym_mt_key(std::uint64_t seed, std::uint32_t key[2]) {
    const std::string text = std::to_string(seed);
    unsigned char digest[64];
    unsigned int len = 0;
    EVP_Digest(text.data(), text.size(), digest, &len, EVP_sha512(), nullptr);
    // little-endian words of the first 8 bytes; _int_list_from_bigint drops a zero high word
    for (int w = 0; w < 2; w++)
        key[w] = std::uint32_t(digest[4 * w]) | std::uint32_t(digest[4 * w + 1]) << 8 |
                 std::uint32_t(digest[4 * w + 2]) << 16 | std::uint32_t(digest[4 * w + 3]) << 24;
    return key[1] == 0 ? 1 : 2;
}

double NumpyRng::gauss_draw() {
    return polar_gauss(*this);
}

NumpyRng numpy_rng_from_key(const std::uint32_t* key, std::size_t n) {
    NumpyRng r;
    mt_seed_by_array(r.mt, key, n);
    return r;
}

NumpyRng numpy_rng_from_seed(std::uint64_t seed) {
    std::uint32_t key[2];
    const int n = gym_mt_key(seed, key);
    return numpy_rng_from_key(key, std::size_t(n));
}

namespace {

// Marsaglia and Tsang's ziggurat with 256 layers of equal area v and 52-bit magnitudes (the layout of
// numpy's Generator); r is the base layer's right edge
constexpr double kZigR = 3.6541528853610088, kZigV = 0.00492867323399;

ZigguratTables make_ziggurat() {
    ZigguratTables z;
    const double m = 4503599627370496.0;  // 2^52
    double dn = kZigR, tn = kZigR;
    const double q = kZigV / std::exp(-0.5 * dn * dn);
    z.k[0] = static_cast<std::uint64_t>((dn / q) * m);
    z.k[1] = 0;
    z.w[0] = q / m;
    z.w[255] = dn / m;
    z.f[0] = 1.0;
    z.f[255] = std::exp(-0.5 * dn * dn);
    for (int i = 254; i >= 1; i--) {
        dn = std::sqrt(-2.0 * std::log(kZigV / dn + std::exp(-0.5 * dn * dn)));
        z.k[i + 1] = static_cast<std::uint64_t>((dn / tn) * m);
        tn = dn;
        z.f[i] = std::exp(-0.5 * dn * dn);
        z.w[i] = dn / m;
    }
    return z;
}

}  // namespace

const ZigguratTables kZiggurat = make_ziggurat();

double stream_gauss_slow(StreamRng& g, std::uint64_t u) {
    for (;;) {
        const int i = static_cast<int>(u & 0xff);
        const bool negative = (u >> 8) & 1;
        const std::uint64_t a = (u >> 9) & 0x000fffffffffffffull;
        double x = static_cast<double>(a) * kZiggurat.w[i];
        if (negative) x = -x;
        if (a < kZiggurat.k[i]) return x;
        if (i == 0) {
            // the tail beyond r (Marsaglia's exponential method)
            for (;;) {
                const double xx = -std::log1p(-g.next_double()) / kZigR;
                const double yy = -std::log1p(-g.next_double());
                if (yy + yy > xx * xx) return negative ? -(kZigR + xx) : kZigR + xx;
            }
        }
        // the wedge: accept under the density, otherwise start over with a fresh draw
        if ((kZiggurat.f[i - 1] - kZiggurat.f[i]) * g.next_double() + kZiggurat.f[i] < std::exp(-0.5 * x * x))
            return x;
        u = g.next_u64();
    }
}

StreamRng stream_rng(std::uint64_t seed, std::uint64_t id) {
    std::uint64_t s = seed ^ 0x6A09E667F3BCC909ull;
    StreamRng r;
    r.key = splitmix64(s);
    s ^= id * 0xD1B54A32D192ED03ull;
    r.key ^= splitmix64(s) * 0xBB67AE8584CAA73Bull;
    return r;
}

}  // namespace hsac::envs
