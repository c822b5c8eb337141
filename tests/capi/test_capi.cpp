// The C API (include/hsac/policy.h, include/hsac/env.h) from a C++ test: policy files written by
// nn::policy_file_encode, loaded through the C interface and compared with nn::policy_act; refused
// input (files, arguments, 10⁴ mutated files with their checksums recomputed); zero allocation per
// act; two threads acting on one policy (the tsan preset runs that case).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "nn/blob.h"
#include "nn/policy.h"
#include "nn/policy_file.h"
#include "tests/support/catch.h"
#include "tests/support/temp_dir.h"

#include "hsac/env.h"
#include "hsac/policy.h"

namespace hn = hsac::nn;

// counts every operator new of the process while armed (the zero-allocation check). gcc 12 sees the
// replacement's free() paired with the library's new and warns, though that pairing is the standard's
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
std::atomic<bool> g_count_allocs{false};
std::atomic<long> g_allocs{0};
}  // namespace

void* operator new(std::size_t n) {
    if (g_count_allocs.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}

void* operator new[](std::size_t n) {
    return operator new(n);
}

void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
    if (g_count_allocs.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
    return std::malloc(n ? n : 1);
}

void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept {
    return operator new(n, t);
}

void operator delete(void* p) noexcept {
    std::free(p);
}

void operator delete(void* p, std::size_t) noexcept {
    std::free(p);
}

void operator delete[](void* p) noexcept {
    std::free(p);
}

void operator delete[](void* p, std::size_t) noexcept {
    std::free(p);
}

void operator delete(void* p, const std::nothrow_t&) noexcept {
    std::free(p);
}

void operator delete[](void* p, const std::nothrow_t&) noexcept {
    std::free(p);
}

namespace {

// a policy file of the given space, hidden widths and seed (flows bent away from the identity)
hn::PolicyFile make_policy(const hn::ActionSpace& space, std::vector<int> hidden, std::uint64_t seed,
                           int obs = 9) {
    hn::PolicyFile f;
    f.env = "platform";
    f.spec.obs = obs;
    f.spec.hidden = std::move(hidden);
    f.spec.space = space;
    f.spec.head_gain = 1.0f;  // visible preferences between choices
    hn::ParamLayout layout;
    const hn::Policy pol = hn::policy_layout(layout, f.spec);
    f.params.assign(layout.size, 0.0f);
    hn::policy_init(f.params.data(), pol, seed);
    for (std::size_t h = 0; h < pol.lay.heads.size(); h++)
        for (int t = 0; t < pol.lay.heads[h].flows; t++) {
            float* p = f.params.data() + pol.flow_off[h] + std::size_t(t) * (pol.lay.heads[h].dims + 2);
            p[pol.lay.heads[h].dims] = 0.2f;
            p[pol.lay.heads[h].dims + 1] = -0.4f;
        }
    return f;
}

hn::ActionSpace platform_space() {
    hn::ActionSpace s = hn::action_space_parameterised({1, 1, 1});
    const float lo[3] = {0.0f, 0.0f, 0.0f}, hi[3] = {30.0f, 720.0f, 430.0f};
    for (int j = 0; j < 3; j++) {
        s.continuous[std::size_t(j)].lo = {lo[j]};
        s.continuous[std::size_t(j)].hi = {hi[j]};
    }
    return s;
}

hn::ActionSpace mixed_space() {  // two discrete components, an independent 2-d head with flows
    hn::ActionSpace s;
    s.discrete = {3, 2};
    hn::ContinuousComponent c;
    c.dims = 2;
    c.lo = {-2.0f, 0.0f};
    c.hi = {2.0f, 1.0f};
    c.flows = 2;
    s.continuous.push_back(c);
    return s;
}

struct Loaded {
    hsac_policy* p = nullptr;

    explicit Loaded(const std::string& bytes) {
        hsac_error err{};
        p = hsac_policy_load_memory(bytes.data(), bytes.size(), &err);
        INFO(err.message);
        REQUIRE(p);
        REQUIRE(err.code == HSAC_OK);
    }

    ~Loaded() { hsac_policy_free(p); }

    Loaded(const Loaded&) = delete;
    Loaded& operator=(const Loaded&) = delete;
};

std::vector<float> observations(int n, int obs, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-3.0f, 3.0f);
    std::vector<float> o(std::size_t(n) * obs);
    for (float& x : o) x = u(rng);
    return o;
}

// the file's bytes with the trailing FNV-1a checksum recomputed over the rest
std::string reseal(std::string b) {
    if (b.size() < 8) return b;
    const std::uint64_t h = hn::fnv1a64(std::string_view(b.data(), b.size() - 8));
    std::memcpy(b.data() + b.size() - 8, &h, 8);
    return b;
}

}  // namespace

TEST_CASE("capi: info describes the policy file", "[capi]") {
    const hn::PolicyFile f = make_policy(platform_space(), {32, 16}, 1);
    Loaded pol(hn::policy_file_encode(f));
    hsac_policy_info info{};
    REQUIRE(hsac_policy_info_get(pol.p, &info) == HSAC_OK);
    REQUIRE(std::string(info.env) == "platform");
    REQUIRE(info.obs_size == 9);
    REQUIRE(info.num_discrete == 1);
    REQUIRE(info.choices[0] == 3);
    REQUIRE(info.num_columns == 3);
    REQUIRE(info.high[1] == 720.0f);
    REQUIRE(info.low[2] == 0.0f);
    for (int j = 0; j < 3; j++) REQUIRE(info.column_action[j] == j);
    REQUIRE(info.num_hidden == 2);
    REQUIRE(info.hidden[0] == 32);
    REQUIRE(std::string(info.activation) == "relu");
    REQUIRE(info.parameters == f.params.size());
    REQUIRE(info.eval_episodes == f.eval.episodes);
    REQUIRE(hsac_policy_info_get(nullptr, &info) == HSAC_ERR_ARGUMENT);
    REQUIRE(std::string(hsac_version()) == "0.1.0");
    // the env options it was trained with, as the file keeps them ("{}": none, the env's defaults)
    REQUIRE(std::string(hsac_policy_env_options(pol.p)) == "{}");
    REQUIRE(hsac_policy_env_options(nullptr) == nullptr);
    hn::PolicyFile g = f;
    g.env_options = R"({"crash_penalty":-10.0,"hand_brake":0.0})";
    Loaded with(hn::policy_file_encode(g));
    REQUIRE(std::string(hsac_policy_env_options(with.p)) == g.env_options);
}

TEST_CASE("capi: deterministic acts are nn::policy_act's bits, alone or batched", "[capi]") {
    for (const hn::ActionSpace& space : {platform_space(), mixed_space()}) {
        const hn::PolicyFile f = make_policy(space, {64, 48}, 2);
        Loaded pol(hn::policy_file_encode(f));
        hn::ParamLayout layout;
        const hn::Policy npol = hn::policy_layout(layout, f.spec);
        const int N = 37, D = npol.lay.D, C = npol.lay.C;
        const auto obs = observations(N, 9, 3);
        // nn's own acting on the packed weights, 16 rows at a time (hsac eval's batch)
        std::vector<float> packed(hn::mlp_packed_size(npol.net));
        hn::mlp_pack(packed.data(), f.params.data(), npol.net);
        auto cache = hn::policy_cache_create<float>(npol, 16);
        std::vector<std::int32_t> want_d(std::size_t(N) * D);
        std::vector<float> want_c(std::size_t(N) * C), want_b(std::size_t(N) * C);
        for (int r0 = 0; r0 < N; r0 += 16) {
            const int B = std::min(16, N - r0);
            hn::policy_act(want_d.data() + std::size_t(r0) * D, want_c.data() + std::size_t(r0) * C, cache,
                           obs.data() + std::size_t(r0) * 9, nullptr, nullptr, f.params.data(), npol, B,
                           packed.data());
            std::copy(cache.b, cache.b + B * C, want_b.begin() + std::ptrdiff_t(r0) * C);
        }
        hsac_error err{};
        hsac_workspace* ws = hsac_workspace_new(pol.p, N, &err);
        REQUIRE(ws);
        std::vector<std::int32_t> d(want_d.size());
        std::vector<float> c(want_c.size()), b(want_b.size());
        // one agent at a time
        for (int r = 0; r < N; r++) {
            const hsac_action out{d.data() + std::size_t(r) * D, c.data() + std::size_t(r) * C,
                                  b.data() + std::size_t(r) * C};
            REQUIRE(hsac_policy_act(pol.p, ws, obs.data() + std::size_t(r) * 9, HSAC_DETERMINISTIC, 99,
                                    &out) == HSAC_OK);
        }
        REQUIRE(d == want_d);
        REQUIRE(c == want_c);
        REQUIRE(b == want_b);
        // all at once
        std::fill(c.begin(), c.end(), -1.0f);
        const hsac_action all{d.data(), c.data(), nullptr};
        REQUIRE(hsac_policy_act_batch(pol.p, ws, N, obs.data(), HSAC_DETERMINISTIC, 0, &all) == HSAC_OK);
        REQUIRE(d == want_d);
        REQUIRE(c == want_c);
        hsac_workspace_free(ws);
    }
}

TEST_CASE("capi: stochastic acts are a function of the seed and follow the policy", "[capi]") {
    const hn::PolicyFile f = make_policy(platform_space(), {32, 32}, 4);
    Loaded pol(hn::policy_file_encode(f));
    hsac_error err{};
    hsac_workspace* ws = hsac_workspace_new(pol.p, 8, &err);
    REQUIRE(ws);
    const auto obs = observations(8, 9, 5);
    std::int32_t d1 = -1, d2 = -1;
    float c1[3], c2[3];
    const hsac_action o1{&d1, c1, nullptr}, o2{&d2, c2, nullptr};
    REQUIRE(hsac_policy_act(pol.p, ws, obs.data(), HSAC_STOCHASTIC, 123, &o1) == HSAC_OK);
    REQUIRE(hsac_policy_act(pol.p, ws, obs.data(), HSAC_STOCHASTIC, 123, &o2) == HSAC_OK);
    REQUIRE(d1 == d2);
    REQUIRE(std::equal(c1, c1 + 3, c2));
    // row 0 of a batch is the single act of the same seed
    std::vector<std::int32_t> db(8);
    std::vector<float> cb(24);
    const hsac_action ob{db.data(), cb.data(), nullptr};
    REQUIRE(hsac_policy_act_batch(pol.p, ws, 8, obs.data(), HSAC_STOCHASTIC, 123, &ob) == HSAC_OK);
    REQUIRE(db[0] == d1);
    REQUIRE(std::equal(c1, c1 + 3, cb.begin()));
    // the choice frequencies over seeds follow the policy's probabilities, within bounds
    hn::ParamLayout layout;
    const hn::Policy npol = hn::policy_layout(layout, f.spec);
    auto cache = hn::policy_cache_create<float>(npol, 1);
    hn::policy_forward(cache, obs.data(), static_cast<const float*>(nullptr), f.params.data(), npol, 1);
    const int n = 20000;
    int count[3] = {0, 0, 0};
    double mean0 = 0;
    for (int s = 0; s < n; s++) {
        REQUIRE(hsac_policy_act(pol.p, ws, obs.data(), HSAC_STOCHASTIC, std::uint64_t(s) * 7919, &o1) ==
                HSAC_OK);
        REQUIRE(d1 >= 0);
        REQUIRE(d1 < 3);
        count[d1]++;
        for (int j = 0; j < 3; j++) {
            REQUIRE(c1[j] >= 0.0f);
            REQUIRE(c1[j] <= (j == 0 ? 30.0f : j == 1 ? 720.0f : 430.0f));
        }
        mean0 += c1[0];
    }
    for (int k = 0; k < 3; k++) {
        const double p = cache.p[k], sd = std::sqrt(p * (1 - p) / n);
        CAPTURE(k, p, count[k]);
        REQUIRE(std::fabs(double(count[k]) / n - p) < 5 * sd + 1e-3);
    }
    REQUIRE(mean0 / n > 0.0);
    hsac_workspace_free(ws);
}

TEST_CASE("capi: bad arguments and files are refused with a code and a message", "[capi]") {
    hsac::tests::TempDir dir;
    hsac_error err{};
    REQUIRE(hsac_policy_load((dir.path() + "/missing.hsac").c_str(), &err) == nullptr);
    REQUIRE(err.code == HSAC_ERR_IO);
    REQUIRE(std::string(err.message).find("cannot open") != std::string::npos);
    REQUIRE(hsac_policy_load(dir.path().c_str(), &err) == nullptr);
    REQUIRE(err.code == HSAC_ERR_IO);
    REQUIRE(hsac_policy_load(nullptr, &err) == nullptr);
    REQUIRE(err.code == HSAC_ERR_ARGUMENT);
    REQUIRE(hsac_policy_load_memory("not a policy", 12, &err) == nullptr);
    REQUIRE(err.code == HSAC_ERR_FORMAT);
    REQUIRE(std::string(err.message).find("wrong magic") != std::string::npos);
    REQUIRE(hsac_policy_load_memory(nullptr, 0, nullptr) == nullptr);  // err may be NULL
    // a file on disk, then a flipped byte
    const std::string bytes = hn::policy_file_encode(make_policy(platform_space(), {8}, 6));
    const std::string path = dir.path() + "/p.hsac";
    std::FILE* fp = std::fopen(path.c_str(), "wb");
    REQUIRE(fp);
    REQUIRE(std::fwrite(bytes.data(), 1, bytes.size(), fp) == bytes.size());
    std::fclose(fp);
    hsac_policy* p = hsac_policy_load(path.c_str(), &err);
    REQUIRE(p);
    std::string flipped = bytes;
    flipped[flipped.size() / 2] ^= 0x10;
    REQUIRE(hsac_policy_load_memory(flipped.data(), flipped.size(), &err) == nullptr);
    REQUIRE(std::string(err.message).find("checksum mismatch") != std::string::npos);
    // acting with wrong arguments
    hsac_workspace* ws = hsac_workspace_new(p, 2, &err);
    REQUIRE(ws);
    REQUIRE(hsac_workspace_new(p, 0, &err) == nullptr);
    REQUIRE(err.code == HSAC_ERR_ARGUMENT);
    const auto obs = observations(3, 9, 7);
    std::int32_t d[3];
    float c[9];
    const hsac_action out{d, c, nullptr}, no_discrete{nullptr, c, nullptr};
    REQUIRE(hsac_policy_act_batch(p, ws, 3, obs.data(), HSAC_DETERMINISTIC, 0, &out) == HSAC_ERR_ARGUMENT);
    REQUIRE(hsac_policy_act(p, ws, nullptr, HSAC_DETERMINISTIC, 0, &out) == HSAC_ERR_ARGUMENT);
    REQUIRE(hsac_policy_act(p, ws, obs.data(), static_cast<hsac_mode>(7), 0, &out) == HSAC_ERR_ARGUMENT);
    REQUIRE(hsac_policy_act(p, ws, obs.data(), HSAC_DETERMINISTIC, 0, &no_discrete) == HSAC_ERR_ARGUMENT);
    Loaded other(bytes);
    REQUIRE(hsac_policy_act(other.p, ws, obs.data(), HSAC_DETERMINISTIC, 0, &out) == HSAC_ERR_ARGUMENT);
    REQUIRE(hsac_policy_act(p, ws, obs.data(), HSAC_DETERMINISTIC, 0, &out) == HSAC_OK);
    std::vector<float> nan_obs(obs.begin(), obs.begin() + 9);
    nan_obs[4] = std::nanf("");
    REQUIRE(hsac_policy_act(p, ws, nan_obs.data(), HSAC_DETERMINISTIC, 0, &out) == HSAC_ERR_NUMERIC);
    hsac_workspace_free(ws);
    hsac_policy_free(p);
    hsac_workspace_free(nullptr);
    hsac_policy_free(nullptr);
}

TEST_CASE("capi: 10^4 mutated policy files (checksums recomputed) are refused or are valid files",
          "[capi][fuzz]") {
    // Structural mutations (cuts, trailing bytes, counts, sizes, codes, bounds, non-finite values)
    // must all be refused. Byte flips anywhere else either break a field, which must be refused, or
    // leave a valid policy file (a changed weight is a valid policy): then it must re-encode to
    // exactly those bytes and act with finite actions within its bounds.
    const std::string base = hn::policy_file_encode(make_policy(mixed_space(), {6, 5}, 8, 4));
    const auto obs = observations(1, 4, 9);
    std::mt19937_64 rng(2026);
    int refused = 0, valid = 0;
    const int cases = 10000;
    for (int k = 0; k < cases; k++) {
        std::string b = base.substr(0, base.size() - 8);  // without the checksum
        bool must_refuse = true;
        switch (k % 6) {
            case 0:  // cut anywhere
                b.resize(rng() % b.size());
                break;
            case 1:  // trailing bytes
                b.append(1 + rng() % 16, char(rng()));
                break;
            case 2: {  // a 64-bit count or 32-bit field set to an extreme value
                const std::size_t at = 19 + rng() % (b.size() - 27);
                const std::uint64_t v =
                    std::array<std::uint64_t, 4>{~0ull, 1ull << 40, 0x80000000ull, 0}[rng() % 4];
                std::memcpy(b.data() + at, &v, (rng() & 1) ? 8 : 4);
                must_refuse = false;  // may land inside a float parameter
                break;
            }
            case 3: {  // a NaN or infinite float anywhere in the parameters (the last floats)
                const float bad = (rng() & 1) ? std::nanf("") : INFINITY;
                const std::size_t at = b.size() - 4 * (1 + rng() % 40);
                std::memcpy(b.data() + at, &bad, 4);
                break;
            }
            default: {  // one to four random bytes changed anywhere
                const int n = 1 + int(rng() % 4);
                for (int i = 0; i < n; i++) b[rng() % b.size()] = char(rng());
                must_refuse = false;
            }
        }
        b.append(8, '\0');
        b = reseal(b);
        hsac_error err{};
        hsac_policy* p = hsac_policy_load_memory(b.data(), b.size(), &err);
        if (!p) {
            refused++;
            REQUIRE(err.code == HSAC_ERR_FORMAT);
            REQUIRE(err.message[0] != '\0');
            continue;
        }
        CAPTURE(k);
        REQUIRE_FALSE(must_refuse);
        valid++;
        // a genuine policy file: decodes and re-encodes to these bytes, and acts sanely
        const hn::PolicyFile f = hn::policy_file_decode(b, "mutant");
        REQUIRE(hn::policy_file_encode(f) == b);
        hsac_policy_info info{};
        REQUIRE(hsac_policy_info_get(p, &info) == HSAC_OK);
        hsac_workspace* ws = hsac_workspace_new(p, 1, &err);
        REQUIRE(ws);
        std::vector<float> o(std::size_t(info.obs_size), 0.5f);
        std::vector<std::int32_t> d(std::size_t(std::max(info.num_discrete, 1)));
        std::vector<float> c(std::size_t(std::max(info.num_columns, 1)));
        const hsac_action out{d.data(), c.data(), nullptr};
        for (hsac_mode m : {HSAC_DETERMINISTIC, HSAC_STOCHASTIC}) {
            // weights that overflow only away from the zero observation are reported, not handed out
            const hsac_status st = hsac_policy_act(p, ws, o.data(), m, 1, &out);
            REQUIRE((st == HSAC_OK || st == HSAC_ERR_NUMERIC));
            if (st != HSAC_OK) continue;
            for (int i = 0; i < info.num_discrete; i++) REQUIRE((d[i] >= 0 && d[i] < info.choices[i]));
            for (int j = 0; j < info.num_columns; j++) {
                CAPTURE(j, c[j], info.low[j], info.high[j]);
                REQUIRE((c[j] >= info.low[j] && c[j] <= info.high[j]));
            }
        }
        hsac_workspace_free(ws);
        hsac_policy_free(p);
    }
    std::printf("capi fuzz: %d mutated files, %d refused, %d valid policy files\n", cases, refused, valid);
    REQUIRE(refused + valid == cases);
    REQUIRE(refused > cases / 2);
}

TEST_CASE("capi: acting allocates nothing", "[capi]") {
    const hn::PolicyFile f = make_policy(mixed_space(), {64, 64}, 10);
    Loaded pol(hn::policy_file_encode(f));
    hsac_error err{};
    hsac_workspace* ws = hsac_workspace_new(pol.p, 64, &err);
    REQUIRE(ws);
    const auto obs = observations(64, 9, 11);
    std::vector<std::int32_t> d(128);
    std::vector<float> c(128), b(128);
    const hsac_action out{d.data(), c.data(), b.data()};
    g_allocs = 0;
    g_count_allocs = true;
    for (int k = 0; k < 100; k++) {
        hsac_policy_act(pol.p, ws, obs.data(), HSAC_DETERMINISTIC, 0, &out);
        hsac_policy_act(pol.p, ws, obs.data(), HSAC_STOCHASTIC, std::uint64_t(k), &out);
        hsac_policy_act_batch(pol.p, ws, 64, obs.data(), HSAC_STOCHASTIC, std::uint64_t(k), &out);
    }
    g_count_allocs = false;
    REQUIRE(g_allocs == 0);
    // the counter does count: a workspace allocates
    g_count_allocs = true;
    hsac_workspace* ws2 = hsac_workspace_new(pol.p, 1, &err);
    g_count_allocs = false;
    REQUIRE(g_allocs > 0);
    hsac_workspace_free(ws2);
    hsac_workspace_free(ws);
}

TEST_CASE("capi: two threads act on one policy with their own workspaces", "[capi][threads]") {
    // 10^6 acts per thread under TSan (HSAC_CAPI_ACTS overrides; the plain build runs 10^5)
    const char* env = std::getenv("HSAC_CAPI_ACTS");
#if defined(__SANITIZE_THREAD__)
    const long acts = env ? std::atol(env) : 1000000;
#else
    const long acts = env ? std::atol(env) : 100000;
#endif
    const hn::PolicyFile f = make_policy(platform_space(), {8}, 12);
    Loaded pol(hn::policy_file_encode(f));
    const auto obs = observations(16, 9, 13);
    // what each thread must see: the single-threaded actions of the 16 states
    std::vector<std::int32_t> want(16);
    std::vector<float> want_c(48);
    {
        hsac_workspace* ws = hsac_workspace_new(pol.p, 1, nullptr);
        for (int s = 0; s < 16; s++) {
            const hsac_action out{&want[std::size_t(s)], want_c.data() + s * 3, nullptr};
            hsac_policy_act(pol.p, ws, obs.data() + s * 9, HSAC_DETERMINISTIC, 0, &out);
        }
        hsac_workspace_free(ws);
    }
    std::atomic<long> wrong{0};
    auto run = [&](int t) {
        hsac_workspace* ws = hsac_workspace_new(pol.p, 1, nullptr);
        std::int32_t d = 0;
        float c[3];
        const hsac_action out{&d, c, nullptr};
        for (long k = 0; k < acts; k++) {
            const int s = int((k + t) % 16);
            hsac_policy_act(pol.p, ws, obs.data() + s * 9, HSAC_DETERMINISTIC, 0, &out);
            if (d != want[std::size_t(s)] || !std::equal(c, c + 3, want_c.begin() + s * 3)) wrong++;
        }
        hsac_workspace_free(ws);
    };
    std::thread a(run, 0), b(run, 1);
    a.join();
    b.join();
    REQUIRE(wrong == 0);
}

TEST_CASE("capi: the env API steps the registry's envs", "[capi][env]") {
    hsac_error err{};
    REQUIRE(hsac_env_new("nope", 1, 0, &err) == nullptr);
    REQUIRE(std::string(err.message).find("known: platform") != std::string::npos);
    REQUIRE(hsac_env_new("platform", 0, 0, &err) == nullptr);
    REQUIRE(std::string(hsac_env_names()).find("goal") != std::string::npos);
    hsac_env* env = hsac_env_new("platform", 3, 5, &err);
    REQUIRE(env);
    hsac_env_info info{};
    REQUIRE(hsac_env_info_get(env, &info) == HSAC_OK);
    REQUIRE(info.num_envs == 3);
    REQUIRE(info.obs_size == 9);
    REQUIRE(info.discrete_width == 1);
    REQUIRE(info.num_columns == 3);
    std::vector<float> obs(27), rew(3);
    std::vector<std::uint8_t> term(3), trunc(3), succ(3);
    REQUIRE(hsac_env_reset(env, obs.data()) == HSAC_OK);
    const std::int32_t ad[3] = {0, 1, 2};
    const std::vector<float> ac(9, 0.0f);
    const hsac_env_step_out out{obs.data(), nullptr, rew.data(), term.data(), trunc.data(), succ.data()};
    int ended = 0;
    for (int t = 0; t < 200; t++) {
        REQUIRE(hsac_env_step(env, ad, ac.data(), &out) == HSAC_OK);
        for (int i = 0; i < 3; i++) ended += term[std::size_t(i)] || trunc[std::size_t(i)];
    }
    REQUIRE(ended > 0);
    REQUIRE(hsac_env_step(env, nullptr, ac.data(), &out) == HSAC_ERR_ARGUMENT);
    const std::int32_t bad[3] = {0, 3, 1};  // Platform has choices 0..2
    REQUIRE(hsac_env_step(env, bad, ac.data(), &out) == HSAC_ERR_ARGUMENT);
    std::vector<float> nan_ac(ac);
    nan_ac[4] = std::nanf("");
    REQUIRE(hsac_env_step(env, ad, nan_ac.data(), &out) == HSAC_ERR_ARGUMENT);
    REQUIRE(hsac_env_set_option(env, "hand_brake", 0, &err) == HSAC_ERR_ARGUMENT);  // Platform has none
    REQUIRE(std::string(err.message).find("known: none") != std::string::npos);
    hsac_env_free(env);
}

TEST_CASE("capi: env options reach every env, as hsac train's env.NAME does", "[capi][env]") {
    hsac_error err{};
    hsac_env* plain = hsac_env_new("drive", 2, 3, &err);
    hsac_env* past = hsac_env_new("drive", 2, 3, &err);
    REQUIRE((plain && past));
    REQUIRE(hsac_env_set_option(past, "lookahead_past_end", 1, &err) == HSAC_OK);
    REQUIRE(hsac_env_set_option(past, "lookahead_past_end", 2, &err) == HSAC_ERR_ARGUMENT);
    REQUIRE(std::string(err.message).find("outside [0, 1]") != std::string::npos);
    REQUIRE(hsac_env_set_option(past, "nope", 1, &err) == HSAC_ERR_ARGUMENT);
    REQUIRE(std::string(err.message).find("known: hand_brake, stall_penalty") != std::string::npos);
    REQUIRE(hsac_env_set_option(past, nullptr, 1, &err) == HSAC_ERR_ARGUMENT);
    // the option changes the look-ahead points past a path's end and nothing else: same rewards, same
    // ends, the same car part of the observation
    hsac_env_info info{};
    REQUIRE(hsac_env_info_get(past, &info) == HSAC_OK);
    const int od = info.obs_size;
    std::vector<float> a(std::size_t(2 * od)), b(a.size()), ra(2), rb(2);
    std::vector<std::uint8_t> ta(2), tb(2), tra(2), trb(2), sa(2), sb(2);
    REQUIRE(hsac_env_reset(plain, a.data()) == HSAC_OK);
    REQUIRE(hsac_env_reset(past, b.data()) == HSAC_OK);
    const std::int32_t hb[2] = {0, 0};
    const float act[4] = {0.3f, 0.0f, 0.3f, 0.0f};
    bool differed = false;
    for (int step = 0; step < 1200; step++) {
        const hsac_env_step_out oa{a.data(), nullptr, ra.data(), ta.data(), tra.data(), sa.data()};
        const hsac_env_step_out ob{b.data(), nullptr, rb.data(), tb.data(), trb.data(), sb.data()};
        REQUIRE(hsac_env_step(plain, hb, act, &oa) == HSAC_OK);
        REQUIRE(hsac_env_step(past, hb, act, &ob) == HSAC_OK);
        REQUIRE((ra == rb && ta == tb && tra == trb));
        for (int e = 0; e < 2; e++)
            for (int k = 0; k < 14; k++) REQUIRE(a[std::size_t(e * od + k)] == b[std::size_t(e * od + k)]);
        differed = differed || a != b;
    }
    // a gentle throttle without steering, from random training starts: some reach the last 250 m
    CHECK(differed);
    hsac_env_free(plain);
    hsac_env_free(past);
}
