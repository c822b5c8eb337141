// Random sources for the environments. Every physics core is a template on its random source, so
// the hot step dispatches statically (no per-row virtual call). A source provides three calls, in
// the vocabulary of numpy's legacy RandomState, which the original environments use:
//
//   double normal(double sigma)           0 + sigma·z, z standard normal
//   double uniform(double lo, double hi)  lo + (hi − lo)·u, u in [0, 1)
//   double random_sample()                u in [0, 1)
//
// Three sources implement it:
//   NumpyRng   the original gym 0.10.5 / numpy-legacy stream: MT19937 seeded by init_by_array(mt_key),
//              53-bit doubles, Marsaglia's polar normals with numpy's one-value cache. With the key of
//              gym's hash seeding it reproduces the Python environments from a seed, bit for bit.
//   StreamRng  the training source: counter-based, one independent stream per (seed, env id), so a
//              batch gives the same bits whatever the slicing or thread count. Same algorithms on top
//              (53-bit doubles, polar normals), a different bit source.
//   ReplayRng  returns values recorded from the Python environment, checking the kind of each draw;
//              reports draws requested past the end (exhausted) or of the wrong kind (kind_error).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

namespace hsac::envs {

// MT19937 exactly as numpy's mt19937.c (624-word state, init_by_array seeding)
struct Mt19937 {
    std::array<std::uint32_t, 624> mt;  // 2496 B
    int pos = 624;
};

// init_genrand(19650218) followed by the two mixing loops of init_by_array and mt[0] = 2^31
void mt_seed_by_array(Mt19937& m, const std::uint32_t* key, std::size_t n);

// the next raw 32-bit output
std::uint32_t mt_next(Mt19937& m);

// gym 0.10.5 hash seeding: SHA-512 of the decimal string of seed (mod 2^64), first 8 bytes as two
// little-endian uint32 words [w0, w1], w1 dropped if 0 ([0] if both are). Returns the key length (1 or 2)
// and writes the words to key[0..1]. Uses OpenSSL's libcrypto for SHA-512.
int gym_mt_key(std::uint64_t seed, std::uint32_t key[2]);

// numpy legacy RandomState over MT19937
struct NumpyRng {
    Mt19937 mt;
    double gauss = 0;  // cached second polar value
    bool has_gauss = false;
    std::uint64_t draws = 0;  // values returned so far (normal, uniform and random_sample calls)

    double random_sample() {
        draws++;
        return next_double();
    }

    double uniform(double lo, double hi) {
        draws++;
        return lo + (hi - lo) * next_double();
    }

    double normal(double sigma) {
        draws++;
        return 0.0 + sigma * gauss_draw();
    }

    // numpy's legacy_double: ((a >> 5)·2^26 + (b >> 6)) / 2^53 from two consecutive outputs
    double next_double() {
        const std::uint32_t a = mt_next(mt) >> 5, b = mt_next(mt) >> 6;
        return (a * 67108864.0 + b) / 9007199254740992.0;
    }

    // numpy's legacy_gauss (polar method, returns f·x2 and caches f·x1)
    double gauss_draw();
};

// a stream read from a checkpoint can be used: MT19937's position in [0, 624], the cached-normal flag
// a real bool (its byte 0 or 1; read through memcpy, never as a bool) and the cached normal finite
inline bool rng_valid(const NumpyRng& r) {
    unsigned char flag = 0;
    static_assert(sizeof(bool) == 1);
    std::memcpy(&flag, &r.has_gauss, 1);
    return r.mt.pos >= 0 && r.mt.pos <= 624 && flag <= 1 && std::isfinite(r.gauss);
}

// a stream seeded like numpy's RandomState(key) (cache cleared)
NumpyRng numpy_rng_from_key(const std::uint32_t* key, std::size_t n);
// the stream gym's seeding.np_random(seed) gives (gym_mt_key then numpy_rng_from_key)
NumpyRng numpy_rng_from_seed(std::uint64_t seed);

// counter-based generator: output n of stream (seed, id) is mix(key + n·γ), SplitMix64's finaliser over
// a Weyl sequence started at a key derived from (seed, id). Streams share no state, and a stream can
// be restarted anywhere. Normals use a 256-layer ziggurat (one 64-bit output 99% of the time), not
// numpy's polar method: this source is for training, where only the distribution matters.
struct StreamRng {
    std::uint64_t key = 0;
    std::uint64_t counter = 0;  // outputs taken

    std::uint64_t next_u64() {
        std::uint64_t z = key + ++counter * 0x9E3779B97F4A7C15ull;
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }

    double next_double() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

    double random_sample() { return next_double(); }

    double uniform(double lo, double hi) { return lo + (hi - lo) * next_double(); }

    // an integer in [lo, hi) (numpy's Generator.integers semantics; not its bit stream)
    std::int64_t integers(std::int64_t lo, std::int64_t hi) {
        const std::int64_t k = lo + static_cast<std::int64_t>(next_double() * static_cast<double>(hi - lo));
        return k < hi ? k : hi - 1;
    }

    double normal(double sigma) { return 0.0 + sigma * gauss_draw(); }

    // standard normal (ziggurat): the rectangle test inline, the rare wedge and tail out of line
    double gauss_draw();
};

// every (key, counter) pair is a valid stream
inline bool rng_valid(const StreamRng&) {
    return true;
}

// the 256-layer ziggurat tables (rng.cpp), immutable after static initialisation
struct ZigguratTables {
    std::uint64_t k[256];  // rectangle acceptance bounds on the 52-bit magnitude
    double w[256];         // magnitude → x scale per layer
    double f[256];         // density at each layer's edge
};

extern const ZigguratTables kZiggurat;

// the wedge and tail of layer i for the rejected draw u
double stream_gauss_slow(StreamRng& g, std::uint64_t u);

inline double StreamRng::gauss_draw() {
    const std::uint64_t u = next_u64();
    const int i = static_cast<int>(u & 0xff);
    const std::uint64_t a = (u >> 9) & 0x000fffffffffffffull;
    if (a < kZiggurat.k[i]) {
        // inside the layer's rectangle: about 99% of draws
        const double x = static_cast<double>(a) * kZiggurat.w[i];
        return (u >> 8) & 1 ? -x : x;
    }
    return stream_gauss_slow(*this, u);
}

// stream `id` of `seed` (e.g. id = env index), with its counter at 0
StreamRng stream_rng(std::uint64_t seed, std::uint64_t id);

// one recorded draw: kind 'N' (normal), 'U' (uniform), 'R' (random_sample) or 'I' (integers) and its
// returned value
struct Draw {
    char kind;
    double value;
};

// plays back recorded draws in order; never reads past n
struct ReplayRng {
    const Draw* draws = nullptr;
    std::size_t n = 0;
    std::size_t pos = 0;
    std::size_t exhausted = 0;    // draws requested after the end (each returned 0)
    std::size_t kind_errors = 0;  // draws whose recorded kind differs from the requested one

    double take(char kind) {
        if (pos >= n) {
            exhausted++;
            return 0.0;
        }
        const Draw& d = draws[pos++];
        if (d.kind != kind) kind_errors++;
        return d.value;
    }

    double normal(double) { return take('N'); }

    double uniform(double, double) { return take('U'); }

    double random_sample() { return take('R'); }

    std::int64_t integers(std::int64_t, std::int64_t) { return static_cast<std::int64_t>(take('I')); }

    // every recorded draw consumed, none requested beyond them, all of the right kind
    bool all_consumed_cleanly() const { return pos == n && exhausted == 0 && kind_errors == 0; }
};

// specs/box2d.md §0's deterministic test source: every uniform returns the middle of its range,
// integers their low end, random_sample 0.5, normals 0
struct MidpointRng {
    double normal(double) { return 0.0; }

    double uniform(double lo, double hi) { return lo + (hi - lo) * 0.5; }

    std::int64_t integers(std::int64_t lo, std::int64_t) { return lo; }

    double random_sample() { return 0.5; }
};

inline ReplayRng replay_rng(const std::vector<Draw>& d) {
    return ReplayRng{d.data(), d.size()};
}

}  // namespace hsac::envs
