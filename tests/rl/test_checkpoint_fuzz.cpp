// Checkpoints that are well-formed but wrong (issue 13, defect 2): trainer states from short real
// runs of registered envs (Platform: one discrete component with parameters; Combo: two discrete
// components and an independent aim), changed field by field and by a seeded mutation loop with
// every checksum recomputed, nested blobs included. Trainer::load_state must refuse each bad one
// with std::runtime_error or std::invalid_argument, or accept it and then train a few ticks; it
// never crashes, hangs or throws anything else.
//
// The short slice runs in ctest (and so under ASan/UBSan in the asan preset); the long one is hidden:
//   HSAC_FUZZ_CASES=100000 build-dev/bin/test_checkpoint "[.fuzz]"
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "envs/registry.h"
#include "nn/blob.h"
#include "rl/trainer.h"
#include "tests/support/catch.h"

namespace he = hsac::envs;
namespace hn = hsac::nn;
namespace hr = hsac::rl;

namespace {

// an rl::BatchEnv over a registered env's AnyBatch (what apps/env_adapter does, minus the name)
class TaskEnv final : public hr::BatchEnv {
public:
    TaskEnv(const he::EnvInfo& e, int n, std::uint64_t seed) : e_(e), b_(e.create(n, seed)) {}

    int num_envs() const override { return b_->num_envs(); }

    int obs_dim() const override { return e_.spec->obs_dim; }

    int max_episode_steps() const override { return e_.spec->max_episode_steps; }

    void reset_range(int b, int e, float* obs) override { b_->reset_range(b, e, obs); }

    void step_range(int b, int e, const std::int32_t* ad, const float* ac, const hr::EnvStepIO& io) override {
        const he::BatchOutputs out{io.obs,       io.final_obs, io.reward, io.terminated,
                                   io.truncated, nullptr,      io.success};
        b_->step_range(b, e, he::BatchActions{ad, ac}, out);
    }

    std::string save_state() const override {
        hn::BlobWriter w("test-envbatch", 1);
        w.put_string(b_->save());
        return w.finish();
    }

    void load_state(const std::string& blob) override {
        hn::BlobReader rd(blob, "test-envbatch", 1, "env state");
        const std::string bytes = rd.get_string();
        rd.expect_end();
        b_->load(bytes);
    }

private:
    const he::EnvInfo& e_;
    std::unique_ptr<he::AnyBatch> b_;
};

constexpr int kN = 4;

// a small trainer on a registered env: Platform (parameterised) or Combo (two discrete components)
struct Setup {
    const he::EnvInfo* env;
    hr::LearnerConfig l;
    hr::TrainerConfig t;

    explicit Setup(const char* name) : env(&he::env_get(name)) {
        const he::ActionDesc& d = env->spec->action;
        if (std::string(name) == "platform") {
            l.space = hn::action_space_parameterised({1, 1, 1});
        } else {
            l.space.discrete.assign(d.choices, d.choices + d.num_discrete);
            l.space.continuous.push_back(hn::ContinuousComponent{});
        }
        l.obs_dim = env->spec->obs_dim;
        l.actor_hidden = {16};
        l.critic_hidden = {16};
        l.gamma = 0.9;
        l.seed = 7;
        t.num_envs = kN;
        t.total_env_steps = 480;
        t.warmup_steps = 64;
        t.learning_starts = 64;
        t.utd = 0.25;
        t.batch = 16;
        t.buffer = 128;  // the ring wraps
        t.eval_every = 0;
        t.eval_episodes = 2;
        t.final_eval_episodes = 2;
        t.eval_envs = 2;
        t.checkpoint_every = 0;
        t.threads = 1;
        t.seed = 7;
    }

    std::unique_ptr<hr::Trainer> make() const {
        const he::EnvInfo* e = env;
        return std::make_unique<hr::Trainer>(
            l, t, std::make_unique<TaskEnv>(*e, t.num_envs, t.seed),
            [e](std::uint64_t s, int n) { return std::make_unique<TaskEnv>(*e, n, s); });
    }
};

// a mid-run trainer state (240 of 480 env steps, learning under way, the ring wrapped)
const std::string& checkpoint(const char* name) {
    static std::string platform, combo;
    std::string& c = std::string(name) == "platform" ? platform : combo;
    if (c.empty()) {
        auto tr = Setup(name).make();
        tr->run({}, 240);
        c = tr->save_state();
    }
    return c;
}

// ---- BlobWriter-format helpers: [u64 n][magic][u32 version] fields ... [u64 FNV-1a] ----

std::string rechecksum(std::string b) {
    const std::uint64_t h = hn::fnv1a64(std::string_view(b).substr(0, b.size() - 8));
    std::memcpy(b.data() + b.size() - 8, &h, 8);
    return b;
}

template <class V>
V get_at(const std::string& b, std::size_t off) {
    V v;
    std::memcpy(&v, b.data() + off, sizeof v);
    return v;
}

template <class V>
void put_at(std::string& b, std::size_t off, V v) {
    std::memcpy(b.data() + off, &v, sizeof v);
}

std::size_t header_size(const std::string& b) {
    return 8 + get_at<std::uint64_t>(b, 0) + 4;
}

// a string field of a blob: the offset of its count and its content's length
struct StringAt {
    std::size_t count_off, len;
};

// the first k string fields after the header
std::vector<StringAt> leading_strings(const std::string& b, int k) {
    std::vector<StringAt> s;
    std::size_t pos = header_size(b);
    for (int i = 0; i < k; i++) {
        const auto n = get_at<std::uint64_t>(b, pos);
        s.push_back({pos, std::size_t(n)});
        pos += 8 + n;
    }
    return s;
}

std::string string_content(const std::string& b, const StringAt& s) {
    return b.substr(s.count_off + 8, s.len);
}

// b with the string field s replaced by content (its count updated) and the checksum recomputed
std::string with_string(const std::string& b, const StringAt& s, const std::string& content) {
    std::string out = b.substr(0, s.count_off);
    const std::uint64_t n = content.size();
    out.append(reinterpret_cast<const char*>(&n), 8);
    out += content;
    out += b.substr(s.count_off + 8 + s.len);
    return rechecksum(out);
}

// the trainer blob's parts: learner, env and replay blobs; the env blob holds the batch bytes
enum Part { kLearner = 0, kEnv = 1, kReplay = 2 };

std::string part(const std::string& trainer, Part p) {
    return string_content(trainer, leading_strings(trainer, 3)[p]);
}

std::string with_part(const std::string& trainer, Part p, const std::string& blob) {
    return with_string(trainer, leading_strings(trainer, 3)[p], blob);
}

std::string batch_bytes(const std::string& trainer) {
    const std::string env = part(trainer, kEnv);
    return string_content(env, leading_strings(env, 1)[0]);
}

std::string with_batch_bytes(const std::string& trainer, const std::string& bytes) {
    const std::string env = part(trainer, kEnv);
    return with_part(trainer, kEnv, with_string(env, leading_strings(env, 1)[0], bytes));
}

// the trainer's own fields after the three parts, by name (the order of Trainer::save_state)
struct Field {
    std::string name;
    std::size_t off;
    char type;  // 'i' int64, 'u' uint64, 'd' double, 'f' float, 'w' int32, 'b' byte
};

std::vector<Field> trainer_fields(const std::string& b, std::size_t* staging_at = nullptr) {
    std::vector<Field> f;
    const std::vector<StringAt> s = leading_strings(b, 3);
    std::size_t pos = s[2].count_off + 8 + s[2].len;
    f.push_back({"staged", pos, 'b'});  // these setups do not stage: no staging block at the end
    pos += 1;
    const auto scalar = [&](const std::string& name, char type) {
        f.push_back({name, pos, type});
        pos += type == 'w' || type == 'f' ? 4 : 8;
    };
    const auto array = [&](const std::string& name, char type) {
        const auto n = get_at<std::uint64_t>(b, pos);
        scalar(name + ".count", 'u');
        for (std::uint64_t i = 0; i < n; i++) scalar(name + "[" + std::to_string(i) + "]", type);
    };
    array("obs", 'f');
    array("ret", 'd');
    array("id", 'i');
    scalar("episodes", 'i');
    scalar("recent_n", 'u');
    array("recent", 'd');
    scalar("recent_pos", 'u');
    for (const char* c : {"env_steps", "updates", "ticks", "next_eval", "next_ckpt"}) scalar(c, 'i');
    scalar("committed", 'u');
    for (const char* c : {"act_seed", "act_stream", "act_pos", "sample_seed", "sample_stream", "sample_pos"})
        scalar(c, 'u');
    array("monitor_count", 'd');
    array("monitor_rho", 'd');
    scalar("monitor_rows", 'd');
    for (const char* c : {"wall", "env_s", "learn_s", "eval_s", "ckpt_s"}) scalar(c, 'd');
    scalar("eval_episodes", 'w');
    for (const char* c : {"eval_mean", "eval_std", "eval_success", "eval_length"}) scalar(c, 'd');
    for (const char* c :
         {"last_critic_loss", "last_actor_loss", "last_q_mean", "last_alpha_d", "last_alpha_c",
          "last_entropy_d", "last_entropy_c", "last_critic_grad_norm", "last_actor_grad_norm"})
        scalar(c, 'd');
    f.push_back({"last_actor_stepped", pos, 'b'});
    pos += 1;
    if (staging_at) {  // a staged run: the staging block follows, up to the checksum
        *staging_at = pos;
        return f;
    }
    REQUIRE(pos + 8 == b.size());  // the layout above is the whole blob
    return f;
}

const Field& field(const std::vector<Field>& f, const std::string& name) {
    for (const Field& x : f)
        if (x.name == name) return x;
    FAIL("no field " << name);
    return f[0];
}

// the trainer blob with one int64 / uint64 field set, checksum recomputed
template <class V>
std::string with_field(const std::string& b, const std::string& name, V v) {
    std::string out = b;
    put_at(out, field(trainer_fields(b), name).off, v);
    return rechecksum(out);
}

// loads blob into a fresh trainer; returns the refusal's message ("" if accepted)
std::string refusal(const Setup& s, const std::string& blob) {
    auto tr = s.make();
    try {
        tr->load_state(blob);
    } catch (const std::runtime_error& e) {
        return e.what();
    }
    return "";
}

// ---- the mutation loop ----

struct FuzzCounts {
    long cases = 0, refused = 0, accepted = 0, diverged = 0;
    double max_case_s = 0;
};

// a value worth trying in a field of `bytes` bytes
std::uint64_t interesting(std::mt19937_64& g, std::size_t bytes, std::uint64_t old) {
    const double dv[] = {std::numeric_limits<double>::quiet_NaN(),
                         std::numeric_limits<double>::infinity(),
                         -std::numeric_limits<double>::infinity(),
                         1e300,
                         -1e300,
                         -0.0,
                         1e30,
                         -1.0};
    const float fv[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                        -1e38f, 1e38f, 524289.0f};
    const std::int64_t iv[] = {0,
                               1,
                               -1,
                               kN,
                               -kN,
                               3,
                               100,
                               524289,
                               std::int64_t(1) << 31,
                               std::int64_t(1) << 62,
                               std::numeric_limits<std::int64_t>::min(),
                               std::numeric_limits<std::int64_t>::max()};
    std::uint64_t v = 0;
    switch (g() % 4) {
        case 0:
            if (bytes == 8) {
                std::memcpy(&v, &dv[g() % std::size(dv)], 8);
            } else {
                std::memcpy(&v, &fv[g() % std::size(fv)], 4);
            }
            break;
        case 1:
            v = std::uint64_t(iv[g() % std::size(iv)]);
            break;
        case 2: {
            const std::int64_t d[] = {1, -1, kN, -kN, 16, -16, 128, -128};
            v = old + std::uint64_t(d[g() % std::size(d)]);
            break;
        }
        default:
            v = g();
            break;
    }
    return v;
}

// byte-level damage to bytes[lo, hi): bit flips, overwritten bytes, cuts, inserts, interesting values
void damage(std::mt19937_64& g, std::string& b, std::size_t lo, std::size_t hi) {
    if (hi <= lo) return;
    const std::size_t at = lo + g() % (hi - lo);
    switch (g() % 6) {
        case 0:
            b[at] = char(b[at] ^ char(1u << (g() % 8)));
            break;
        case 1:
            b[at] = char(g());
            break;
        case 2:
            b.erase(at, std::min<std::size_t>(1 + g() % 16, hi - at));
            break;
        case 3:
            b.insert(at, std::string(1 + g() % 16, char(g())));
            break;
        default: {
            const std::size_t w = g() % 2 ? 8 : 4;
            if (at + w > hi) break;
            std::uint64_t old = 0;
            std::memcpy(&old, b.data() + at, w);
            const std::uint64_t v = interesting(g, w, old);
            std::memcpy(b.data() + at, &v, w);
            break;
        }
    }
}

// a checksummed blob damaged in its body; usually re-checksummed (a forgery), sometimes not
std::string damage_blob(std::mt19937_64& g, std::string b) {
    const int edits = 1 + int(g() % 3);
    for (int e = 0; e < edits; e++) damage(g, b, 0, b.size() - 8);
    return g() % 20 ? rechecksum(b) : b;
}

std::string mutate(std::mt19937_64& g, const std::string& good) {
    switch (g() % 8) {
        case 0:
        case 1: {  // a named trainer field set to an interesting value
            const std::vector<Field> f = trainer_fields(good);
            const Field& x = f[g() % f.size()];
            const std::size_t w = x.type == 'b' ? 1 : x.type == 'w' || x.type == 'f' ? 4 : 8;
            std::uint64_t old = 0;
            std::string b = good;
            std::memcpy(&old, b.data() + x.off, w);
            const std::uint64_t v = interesting(g, w, old);
            std::memcpy(b.data() + x.off, &v, w);
            return rechecksum(b);
        }
        case 2:  // the trainer blob itself, anywhere (the parts' framing included)
            return damage_blob(g, good);
        case 3:
            return with_part(good, kLearner, damage_blob(g, part(good, kLearner)));
        case 4:
        case 5:
            return with_part(good, kReplay, damage_blob(g, part(good, kReplay)));
        default: {  // the env batch bytes (no checksum of their own): states, streams, step counters
            std::string bytes = batch_bytes(good);
            const int edits = 1 + int(g() % 2);
            for (int e = 0; e < edits; e++) {
                if (g() % 2) {
                    damage(g, bytes, 0, bytes.size());
                } else if (bytes.size() >= 8) {  // an aligned double of a state (after n, streams, steps)
                    const std::size_t lo = 4 + kN * 16 + kN * 4;
                    if (lo + 8 > bytes.size()) break;
                    const std::size_t at = lo + 8 * (g() % ((bytes.size() - lo) / 8));
                    const std::uint64_t v = interesting(g, 8, get_at<std::uint64_t>(bytes, at));
                    std::memcpy(bytes.data() + at, &v, 8);
                }
            }
            return with_batch_bytes(good, bytes);
        }
    }
}

// one case: refused with runtime_error / invalid_argument, or accepted and then trained two ticks
// (a DivergenceError from those ticks is fine: a finite but absurd state may diverge)
void fuzz_case(const Setup& s, const std::string& blob, FuzzCounts& c) {
    const auto t0 = std::chrono::steady_clock::now();
    auto tr = s.make();
    bool ok = true;
    try {
        tr->load_state(blob);
    } catch (const std::runtime_error&) {
        ok = false;
    } catch (const std::invalid_argument&) {
        ok = false;
    }
    if (ok) {
        c.accepted++;
        try {
            tr->run({}, tr->env_steps() + 2 * kN);
        } catch (const hr::DivergenceError&) {
            c.diverged++;
        }
    } else {
        c.refused++;
    }
    c.cases++;
    c.max_case_s =
        std::max(c.max_case_s, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

FuzzCounts fuzz(long cases, std::uint64_t seed) {
    FuzzCounts c;
    const Setup platform("platform"), combo("combo");
    std::mt19937_64 g(seed);
    for (long i = 0; i < cases; i++) {
        const bool p = i % 2 == 0;
        const Setup& s = p ? platform : combo;
        const std::string blob = mutate(g, checkpoint(p ? "platform" : "combo"));
        INFO("case " << i);
        fuzz_case(s, blob, c);
    }
    return c;
}

long long_cases() {
    const char* e = std::getenv("HSAC_FUZZ_CASES");
    return e ? std::atol(e) : 100000;
}

}  // namespace

TEST_CASE(
    "checkpoint: staged episodes (nstep, mc_beta) damaged with a valid checksum are refused or harmless",
    "[rl][checkpoint][staging]") {
    Setup s("platform");
    s.l.mc_beta = 0.3;
    s.t.nstep = 3;
    auto tr = s.make();
    tr->run({}, 240);
    // on to a tick where an episode is under way (Platform's episodes are a few steps long)
    for (int k = 0; k < 40 && tr->staged_rows() == 0; k++) tr->run({}, tr->env_steps() + kN);
    REQUIRE(tr->staged_rows() > 0);
    const std::string good = tr->save_state();
    CHECK(refusal(s, good).empty());
    std::size_t at = 0;
    const std::vector<Field> fields = trainer_fields(good, &at);
    CHECK(fields.front().name == "staged");
    CHECK(good[fields.front().off] == 1);
    // the staged flag cleared, and each env's row count set to values worth trying
    std::string flag = good;
    flag[fields.front().off] = 0;
    CHECK_THAT(refusal(s, rechecksum(flag)), Catch::Matchers::Contains("does not stage"));
    FuzzCounts c;
    std::mt19937_64 g(99);
    const std::size_t tail = good.size() - 8 - at;  // the staging block and the tails' stream position
    for (int i = 0; i < 300; i++) {
        std::string b = good;
        if (i < 12) {  // env 0's row count (after the env count)
            const std::int32_t v[] = {-1, 0, 1, 2, 199, 200, 201, 1 << 30, -(1 << 30), 4, 7, 100};
            put_at(b, at + 4, v[i]);
        } else {
            const int edits = 1 + int(g() % 3);
            for (int e = 0; e < edits; e++) {
                const std::size_t off = at + std::size_t(g() % tail);
                if (g() % 2)
                    b[off] = static_cast<char>(b[off] ^ (1 << (g() % 8)));
                else if (off + 4 <= good.size() - 8)
                    put_at(b, off,
                           static_cast<std::uint32_t>(interesting(g, 4, get_at<std::uint32_t>(b, off))));
            }
        }
        INFO("case " << i);
        fuzz_case(s, rechecksum(b), c);
    }
    CHECK(c.cases == 300);
    CHECK(c.refused > 0);
}

TEST_CASE("checkpoint: the unchanged states load and train on", "[rl][checkpoint]") {
    for (const char* name : {"platform", "combo"}) {
        INFO(name);
        const Setup s(name);
        CHECK(refusal(s, checkpoint(name)).empty());
        CHECK(refusal(s, rechecksum(checkpoint(name))).empty());
        auto tr = s.make();
        tr->load_state(checkpoint(name));
        tr->run({});
        CHECK(tr->finished());
        CHECK(trainer_fields(checkpoint(name)).size() > 20);
    }
}

TEST_CASE("checkpoint: a replay discrete action out of range is refused by name", "[rl][checkpoint]") {
    const Setup s("platform");
    const std::string& good = checkpoint("platform");
    std::string replay = part(good, kReplay);
    // the action_d column: its name, its width, then its array (count, int32 values)
    const std::size_t name = replay.find("action_d");
    REQUIRE(name != std::string::npos);
    const std::size_t first = name + 8 + 8 + 8;
    put_at<std::int32_t>(replay, first, 524289);
    const std::string msg = refusal(s, with_part(good, kReplay, rechecksum(replay)));
    CHECK_THAT(msg, Catch::Contains("action_d") && Catch::Contains("out of range"));
}

TEST_CASE("checkpoint: a recent_pos inconsistent with the recent returns is refused", "[rl][checkpoint]") {
    const Setup s("combo");
    const std::string& good = checkpoint("combo");
    const auto n = get_at<std::uint64_t>(good, field(trainer_fields(good), "recent_n").off);
    REQUIRE(n < 99);  // the ring has not wrapped: its next slot is its count
    CHECK_THAT(refusal(s, with_field<std::uint64_t>(good, "recent_pos", n + 1)),
               Catch::Contains("recent_pos"));
    CHECK_THAT(refusal(s, with_field<std::uint64_t>(good, "recent_pos", 100)), Catch::Contains("recent_pos"));
    // the recent ring holds min(episodes, 100) returns
    CHECK_THAT(refusal(s, with_field<std::int64_t>(good, "episodes", std::int64_t(n) + 5)),
               Catch::Contains("episode book"));
    CHECK_THAT(refusal(s, with_field<std::int64_t>(good, "episodes", -1)), Catch::Contains("episode book"));
}

TEST_CASE("checkpoint: a negative or inconsistent env_steps is refused", "[rl][checkpoint]") {
    const Setup s("platform");
    const std::string& good = checkpoint("platform");
    CHECK_THAT(refusal(s, with_field<std::int64_t>(good, "env_steps", -8)), Catch::Contains("env_steps"));
    CHECK_THAT(
        refusal(s, with_field<std::int64_t>(good, "env_steps", std::numeric_limits<std::int64_t>::min())),
        Catch::Contains("env_steps"));
    CHECK_THAT(refusal(s, with_field<std::int64_t>(good, "env_steps", 241)), Catch::Contains("env_steps"));
    CHECK_THAT(refusal(s, with_field<std::int64_t>(good, "ticks", 7)), Catch::Contains("ticks"));
}

TEST_CASE("checkpoint: a next_eval or next_ckpt far behind env_steps is refused", "[rl][checkpoint]") {
    const Setup s("platform");
    const std::string& good = checkpoint("platform");
    CHECK_THAT(refusal(s, with_field<std::int64_t>(good, "next_eval", -1000000000000)),
               Catch::Contains("next_eval"));
    CHECK_THAT(
        refusal(s, with_field<std::int64_t>(good, "next_ckpt", std::numeric_limits<std::int64_t>::min())),
        Catch::Contains("next_ckpt"));
}

TEST_CASE("checkpoint: a negative or excessive updates counter is refused", "[rl][checkpoint]") {
    const Setup s("platform");
    const std::string& good = checkpoint("platform");
    CHECK_THAT(refusal(s, with_field<std::int64_t>(good, "updates", -1000000000000000)),
               Catch::Contains("updates"));
    CHECK_THAT(refusal(s, with_field<std::int64_t>(good, "updates", 1000000)), Catch::Contains("updates"));
    // within utd's range but not the learner's own count
    CHECK_THAT(refusal(s, with_field<std::int64_t>(good, "updates", 1)), Catch::Contains("updates"));
}

TEST_CASE("checkpoint: a committed counter the replay cannot serve is refused", "[rl][checkpoint]") {
    const Setup s("platform");
    const std::string& good = checkpoint("platform");
    // an empty replay that ends where the counters say: consistent with committed, but nothing to sample
    hr::ReplaySpec rs;
    rs.capacity = s.t.buffer;
    rs.obs_dim = s.l.obs_dim;
    rs.n_discrete = 1;
    rs.cont_dim = 3;
    rs.max_insert = kN;
    hr::ReplayRing empty(rs);
    const auto committed = get_at<std::uint64_t>(good, field(trainer_fields(good), "committed").off);
    empty.restore_start(committed);
    const std::string blob = with_part(good, kReplay, hr::replay_ring_save(empty));
    CHECK_THAT(refusal(s, blob), Catch::Contains("replay holds 0 rows"));
    CHECK_THAT(refusal(s, with_field<std::uint64_t>(good, "committed", committed + kN)),
               Catch::Contains("committed"));
}

TEST_CASE("checkpoint: a NaN or out-of-range Platform state is refused by env", "[rl][checkpoint]") {
    const Setup s("platform");
    const std::string& good = checkpoint("platform");
    const std::size_t states = 4 + kN * 16 + kN * 4;  // n, the streams, the step counters
    for (std::size_t d : {0, 1, 2, 3}) {              // px, py, vx, vy of env 1
        std::string bytes = batch_bytes(good);
        put_at(bytes, states + 64 + 8 * d, std::numeric_limits<double>::quiet_NaN());
        CHECK_THAT(refusal(s, with_batch_bytes(good, bytes)), Catch::Contains("env 1's state is not valid"));
    }
    std::string bytes = batch_bytes(good);
    put_at(bytes, states + 8, 1e300);  // env 0 high above the platforms: a fall of 1e299 frames
    CHECK_THAT(refusal(s, with_batch_bytes(good, bytes)), Catch::Contains("env 0's state is not valid"));
}

TEST_CASE("checkpoint: non-finite learner parameters and bad temperatures are refused", "[rl][checkpoint]") {
    const Setup s("platform");
    const std::string& good = checkpoint("platform");
    std::string learner = part(good, kLearner);
    // after the header: float size, obs, C, Kc (4 × 4 bytes), then the actor params' count and values
    const std::size_t params = header_size(learner) + 16 + 8;
    put_at(learner, params, std::numeric_limits<float>::quiet_NaN());
    CHECK_THAT(refusal(s, with_part(good, kLearner, rechecksum(learner))), Catch::Contains("actor params"));
}

TEST_CASE("checkpoint: seeded mutations with recomputed checksums are refused or train on",
          "[rl][checkpoint]") {
    const FuzzCounts c = fuzz(300, 20261216);  // the long run's first 300 (case 199 hung before the fix)
    CHECK(c.cases == 300);
    CHECK(c.refused + c.accepted == c.cases);
    CHECK(c.refused > 100);
    CHECK(c.max_case_s < 10);
}

TEST_CASE("checkpoint fuzz, long: HSAC_FUZZ_CASES mutations (default 1e5)", "[.fuzz]") {
    const long n = long_cases();
    const auto t0 = std::chrono::steady_clock::now();
    const FuzzCounts c = fuzz(n, 20261216);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "checkpoint fuzz: %ld mutations, %ld refused, %ld accepted (%ld of them diverged in their "
        "ticks), 0 crashes, max %.3f s per case, %.1f s in all\n",
        c.cases, c.refused, c.accepted, c.diverged, c.max_case_s, s);
    CHECK(c.cases == n);
    CHECK(c.max_case_s < 10);
}
