#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "envs/batch.h"
#include "envs/goal.h"
#include "envs/pendulum.h"
#include "envs/platform.h"
#include "tests/support/catch.h"

namespace he = hsac::envs;

// counts heap allocations, to prove that stepping allocates nothing. The sanitizers bring their own
// operators new/delete, which the shared libstdc++ binds to, so the counter is compiled out there
// (ASan would see our free() of its operator new's memory). gcc 12 flags the malloc/free pair behind
// replaced operators new/delete as mismatched once they are inlined into std::allocator.
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define HSAC_COUNT_ALLOCATIONS 1
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
std::atomic<long> g_allocs{0};
}  // namespace

void* operator new(std::size_t n) {
    g_allocs++;
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}

void operator delete(void* p) noexcept {
    std::free(p);
}

void operator delete(void* p, std::size_t) noexcept {
    std::free(p);
}
#endif

namespace {

// uniformly random learner actions: K-way discrete index and parameters in [−1, 1]
struct Actions {
    std::vector<std::int32_t> d;
    std::vector<float> p;
};

Actions random_actions(const he::EnvSpec& spec, int n, std::mt19937& g) {
    Actions a;
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    const he::ActionDesc& ad = spec.action;
    for (int i = 0; i < n; i++) a.d.push_back(ad.num_discrete > 0 ? int(g() % ad.choices[0]) : 0);
    for (int i = 0; i < n * ad.num_params; i++) a.p.push_back(u(g));
    return a;
}

// everything a step writes, as one comparable record
struct Trace {
    std::vector<float> obs, final_obs, reward;
    std::vector<std::uint8_t> term, trunc;
    std::vector<std::int32_t> frames;

    bool operator==(const Trace&) const = default;
};

void append(Trace& t, const he::BatchBuffers& b, int n, int od) {
    t.obs.insert(t.obs.end(), b.obs.begin(), b.obs.end());
    for (int i = 0; i < n; i++) {
        const bool done = b.terminated[i] || b.truncated[i];
        // final_obs rows are defined only where an episode ended
        for (int j = 0; j < od; j++)
            t.final_obs.push_back(done ? b.final_obs[std::size_t(i) * od + j] : 0.0f);
    }
    t.reward.insert(t.reward.end(), b.reward.begin(), b.reward.end());
    t.term.insert(t.term.end(), b.terminated.begin(), b.terminated.end());
    t.trunc.insert(t.trunc.end(), b.truncated.begin(), b.truncated.end());
    t.frames.insert(t.frames.end(), b.frames.begin(), b.frames.end());
}

// runs a batch for `steps` steps with actions from `action_seed`, stepping the given slices in order
template <class Task, class Rng>
Trace run_batch(int n, std::uint64_t seed, int steps, const std::vector<int>& cuts, unsigned action_seed) {
    const he::EnvSpec& spec = Task::spec;
    auto b = he::env_batch_create<Task, Rng>(n, seed);
    auto buf = he::batch_buffers(spec, n);
    he::reset_range(b, 0, n, buf.obs.data());
    std::mt19937 g(action_seed);
    Trace t;
    for (int s = 0; s < steps; s++) {
        const Actions a = random_actions(spec, n, g);
        // slices [cuts[j], cuts[j+1]) stepped last to first, to show order does not matter either
        for (std::size_t j = cuts.size() - 1; j > 0; j--)
            he::step_range(b, cuts[j - 1], cuts[j], {a.d.data(), a.p.data()}, buf.view());
        append(t, buf, n, spec.obs_dim);
    }
    return t;
}

std::vector<int> random_cuts(int n, std::mt19937& g) {
    std::vector<int> c = {0};
    while (c.back() < n) c.push_back(c.back() + 1 + int(g() % 4));
    c.back() = n;
    return c;
}

// env i stepped alone with the task functions and its own stream, auto-reset written out by hand
template <class Task>
Trace run_alone(int n, std::uint64_t seed, int steps, unsigned action_seed) {
    const he::EnvSpec& spec = Task::spec;
    const int od = spec.obs_dim;
    std::vector<typename Task::State> st(static_cast<std::size_t>(n));
    std::vector<he::StreamRng> rng;
    std::vector<int> ep(std::size_t(n), 0);
    he::BatchBuffers buf = he::batch_buffers(spec, n);
    for (int i = 0; i < n; i++) {
        rng.push_back(he::stream_rng(seed, std::uint64_t(i)));
        Task::on_seed(st[i], rng[i]);
        Task::reset(st[i], rng[i]);
    }
    std::mt19937 g(action_seed);
    Trace t;
    for (int s = 0; s < steps; s++) {
        const Actions a = random_actions(spec, n, g);
        for (int i = 0; i < n; i++) {
            double p[he::kMaxParams];
            Task::unscale(p, a.p.data() + std::size_t(i) * spec.action.num_params);
            const he::TaskStep r = Task::step(st[i], rng[i], &a.d[i], p);
            ep[i]++;
            const bool trunc = !r.terminated && (r.time_limit || ep[i] == spec.max_episode_steps);
            buf.reward[i] = float(r.reward);
            buf.terminated[i] = r.terminated;
            buf.truncated[i] = trunc;
            buf.frames[i] = r.frames;
            if (r.terminated || trunc) {
                Task::observe(buf.final_obs.data() + std::size_t(i) * od, st[i]);
                Task::reset(st[i], rng[i]);
                ep[i] = 0;
            }
            Task::observe(buf.obs.data() + std::size_t(i) * od, st[i]);
        }
        append(t, buf, n, od);
    }
    return t;
}

template <class Task>
void check_slicing_and_determinism(int steps) {
    const int n = 9;
    std::mt19937 g(5);
    const Trace whole = run_batch<Task, he::StreamRng>(n, 42, steps, {0, n}, 77);
    CHECK(whole == run_batch<Task, he::StreamRng>(n, 42, steps, {0, n}, 77));  // same seed, same trajectory
    CHECK(whole == run_alone<Task>(n, 42, steps, 77));                         // batch == each env alone
    for (int rep = 0; rep < 4; rep++) {
        const auto cuts = random_cuts(n, g);
        CHECK(whole == run_batch<Task, he::StreamRng>(n, 42, steps, cuts, 77));  // any slicing
    }
    CHECK_FALSE(whole == run_batch<Task, he::StreamRng>(n, 43, steps, {0, n}, 77));  // the seed matters
}

}  // namespace

TEST_CASE("batch: same seed same trajectory, any slicing equals stepping alone (platform)", "[batch]") {
    check_slicing_and_determinism<he::PlatformTask>(300);
}

TEST_CASE("batch: same seed same trajectory, any slicing equals stepping alone (goal)", "[batch]") {
    check_slicing_and_determinism<he::GoalTask>(300);
}

TEST_CASE("batch: same seed same trajectory, any slicing equals stepping alone (pendulum)", "[batch]") {
    check_slicing_and_determinism<he::PendulumTask>(450);
}

TEST_CASE("batch: observations finite and in range, flags exclusive, rewards as specified", "[batch]") {
    const int n = 16, steps = 2000;
    std::mt19937 g(9);
    SECTION("platform") {
        auto b = he::env_batch_create<he::PlatformTask, he::StreamRng>(n, 1);
        auto buf = he::batch_buffers(he::kPlatformSpec, n);
        he::reset_range(b, 0, n, buf.obs.data());
        // random play almost never reaches the goal (about once in 15,000 episodes), so the first
        // episode of the first kOnP3 envs starts on P3 (as in the time-limit test below): nothing
        // patrols there and every action moves right, so each of them must end at the goal
        constexpr int kOnP3 = 4;
        for (int i = 0; i < kOnP3; i++) b.state[i].px = 1000;
        // the rewards telescope, so an episode's return is (last px − first px) / 1035: the episodes
        // whose return reaches 1 − first px / 1035 are the goals, counted apart from the observation
        std::vector<double> ret(n, 0.0);
        for (int i = 0; i < kOnP3; i++) ret[i] = 1000.0 / 1035;
        long ends = 0, goals = 0, goals_by_return = 0;
        for (int s = 0; s < steps; s++) {
            const Actions a = random_actions(he::kPlatformSpec, n, g);
            he::step_range(b, 0, n, {a.d.data(), a.p.data()}, buf.view());
            for (float o : buf.obs) REQUIRE((std::isfinite(o) && o >= -1.0f && o <= 1.0f));
            for (int i = 0; i < n; i++) {
                REQUIRE_FALSE((buf.terminated[i] && buf.truncated[i]));
                REQUIRE(buf.reward[i] >= -1.0f);
                REQUIRE(buf.reward[i] <= 1.0f);
                REQUIRE(buf.frames[i] >= 1);
                ret[i] += buf.reward[i];
                ends += buf.terminated[i];
                if (buf.terminated[i]) {
                    for (int j = 0; j < 9; j++) REQUIRE(std::isfinite(buf.final_obs[i * 9 + j]));
                    goals += buf.final_obs[i * 9] == 1.0f;  // px = 1035 ⇒ 2·(1055/1055) − 1
                }
                if (buf.terminated[i] || buf.truncated[i]) {
                    // float rewards over at most 200 steps sum to within 1e-5 of the double return
                    REQUIRE(ret[i] < 1.0 + 1e-5);
                    goals_by_return += ret[i] > 1.0 - 1e-5;
                    ret[i] = 0.0;
                }
            }
        }
        CHECK(ends > 100);
        CHECK(goals >= kOnP3);
        CHECK(goals == goals_by_return);
    }
    SECTION("goal") {
        auto b = he::env_batch_create<he::GoalTask, he::StreamRng>(n, 1);
        auto buf = he::batch_buffers(he::kGoalSpec, n);
        he::reset_range(b, 0, n, buf.obs.data());
        long ends = 0;
        for (int s = 0; s < steps; s++) {
            const Actions a = random_actions(he::kGoalSpec, n, g);
            he::step_range(b, 0, n, {a.d.data(), a.p.data()}, buf.view());
            for (int i = 0; i < n; i++) {
                REQUIRE_FALSE((buf.terminated[i] && buf.truncated[i]));
                const float r = buf.reward[i];
                // 50 for a goal, −goal_distance (at most √(20² + 22²) + 14.02) otherwise, 0 mid-episode
                REQUIRE((r == 50.0f || (r <= 0.0f && r > -45.0f)));
                if (!buf.terminated[i] && !buf.truncated[i]) REQUIRE(r == 0.0f);
                ends += buf.terminated[i];
                for (int j = 0; j < 17; j++) {
                    const float o = buf.obs[i * 17 + j];
                    REQUIRE(std::isfinite(o));
                    // velocities, unit vector and the clipped projection are in [−1, 1] by construction
                    if (j == 2 || j == 3 || j >= 7) {
                        if (j != 10 && j != 11) REQUIRE(std::fabs(o) <= 1.0f);
                    }
                }
            }
        }
        CHECK(ends > 100);
    }
}

TEST_CASE("batch: truncated exactly at the time limit, final observation kept", "[batch]") {
    SECTION("platform: TimeLimit(200)") {
        auto b = he::env_batch_create<he::PlatformTask, he::StreamRng>(2, 3);
        auto buf = he::batch_buffers(he::kPlatformSpec, 2);
        he::reset_range(b, 0, 2, buf.obs.data());
        // on P3 no enemy patrols and RUN at power 0 keeps the player still: nothing ends the episode
        b.state[1].px = 1000;
        const std::int32_t d[2] = {0, 0};
        const float p[6] = {-1, -1, -1, -1, -1, -1};
        for (int t = 1; t <= 200; t++) {
            he::step_range(b, 1, 2, {d, p}, buf.view());
            REQUIRE_FALSE(buf.terminated[1]);
            REQUIRE(bool(buf.truncated[1]) == (t == 200));
        }
        CHECK(buf.final_obs[9] == static_cast<float>(2 * (1020.0 / 1055) - 1));  // the true last state
        CHECK(buf.obs[9] == static_cast<float>(2 * (20.0 / 1055) - 1));          // the new episode
        CHECK(b.episode_step[1] == 0);
        CHECK(b.episode_step[0] == 0);  // outside the range: untouched
    }
    SECTION("goal: the environment's 100th step") {
        auto b = he::env_batch_create<he::GoalTask, he::StreamRng>(1, 3);
        auto buf = he::batch_buffers(he::kGoalSpec, 1);
        he::reset_range(b, 0, 1, buf.obs.data());
        b.state[0].time = 99;
        b.episode_step[0] = 99;
        float before[17];
        he::goal_observe_mpdqn(before, b.state[0]);
        const double dist = he::goal_distance(b.state[0]);
        const std::int32_t d[1] = {0};
        const float p[4] = {0, 0, 0, 0};
        he::step_range(b, 0, 1, {d, p}, buf.view());
        CHECK_FALSE(buf.terminated[0]);
        CHECK(buf.truncated[0]);
        CHECK(buf.frames[0] == 0);
        CHECK(buf.reward[0] == static_cast<float>(-dist));
        for (int j = 0; j < 17; j++) CHECK(buf.final_obs[j] == before[j]);
        CHECK(b.state[0].time == 0);
    }
}

TEST_CASE("batch: the gym stream reproduces the reference episodes from the seed", "[batch]") {
    // EnvBatch<GoalTask, NumpyRng> seeds env i like env.seed(seed + i) and resets: episode 2's start
    auto b = he::env_batch_create<he::GoalTask, he::NumpyRng>(3, 0);
    auto buf = he::batch_buffers(he::kGoalSpec, 3);
    he::reset_range(b, 0, 3, buf.obs.data());
    CHECK(b.state[0].p.y == 13.961728117269612);  // goal_episodes.csv, seed 0, reset_draw
    CHECK(b.state[2].p.y == 4.500674101346554);   // seed 2
}

#if HSAC_COUNT_ALLOCATIONS
TEST_CASE("batch: stepping allocates nothing", "[batch][alloc]") {
    const int n = 32;
    auto pb = he::env_batch_create<he::PlatformTask, he::StreamRng>(n, 1);
    auto gb = he::env_batch_create<he::GoalTask, he::StreamRng>(n, 1);
    auto qb = he::env_batch_create<he::PendulumTask, he::StreamRng>(n, 1);
    auto pbuf = he::batch_buffers(he::kPlatformSpec, n), gbuf = he::batch_buffers(he::kGoalSpec, n),
         qbuf = he::batch_buffers(he::kPendulumSpec, n);
    he::reset_range(pb, 0, n, pbuf.obs.data());
    he::reset_range(gb, 0, n, gbuf.obs.data());
    he::reset_range(qb, 0, n, qbuf.obs.data());
    std::mt19937 g(1);
    const Actions pa = random_actions(he::kPlatformSpec, n, g), ga = random_actions(he::kGoalSpec, n, g),
                  qa = random_actions(he::kPendulumSpec, n, g);
    const auto pv = pbuf.view(), gv = gbuf.view(), qv = qbuf.view();
    const long before = g_allocs.load();
    REQUIRE(before > 0);  // the counter sees the allocations made above
    for (int s = 0; s < 300; s++) {
        he::step_range(pb, 0, n, {pa.d.data(), pa.p.data()}, pv);
        he::step_range(gb, 0, n, {ga.d.data(), ga.p.data()}, gv);
        he::step_range(qb, 0, n, {nullptr, qa.p.data()}, qv);
        he::reset_range(pb, 0, 1, pbuf.obs.data());
    }
    CHECK(g_allocs.load() == before);
}
#endif

namespace {

// the batch's bytes with env i's state replaced (plain states: n, streams, step counters, states)
template <class Task, class Rng = he::StreamRng>
std::string with_state(const he::EnvBatch<Task, Rng>& b, int i, const typename Task::State& s) {
    std::string bytes = he::batch_save(b);
    const std::size_t off =
        sizeof(int) + std::size_t(b.n) * (sizeof(Rng) + sizeof(int)) + std::size_t(i) * sizeof(s);
    std::memcpy(bytes.data() + off, &s, sizeof s);
    return bytes;
}

template <class Task, class Rng = he::StreamRng>
he::EnvBatch<Task, Rng> fresh_batch(int n) {
    auto b = he::env_batch_create<Task, Rng>(n, 3);
    std::vector<float> obs(std::size_t(n * Task::spec.obs_dim));
    he::reset_range(b, 0, n, obs.data());
    return b;
}

template <class Task, class Rng = he::StreamRng>
void require_refused(he::EnvBatch<Task, Rng>& b, const std::string& bytes, const char* what) {
    try {
        he::batch_load(b, bytes);
        FAIL("accepted: " << what);
    } catch (const std::runtime_error& e) {
        CHECK_THAT(e.what(), Catch::Contains("env 1's"));
    }
}

}  // namespace

TEST_CASE("batch: a loaded task state must be valid (finite, in the task's bounds, counters in range)",
          "[batch]") {
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    {
        auto b = fresh_batch<he::PlatformTask>(3);
        he::batch_load(b, he::batch_save(b));  // a real state loads
        for (double he::PlatformState::*f : {&he::PlatformState::px, &he::PlatformState::py,
                                             &he::PlatformState::vx, &he::PlatformState::vy}) {
            he::PlatformState s = b.state[1];
            s.*f = nan;
            require_refused(b, with_state(b, 1, s), "platform NaN");
        }
        he::PlatformState s = b.state[1];
        s.py = 1e300;  // finite, but a fall of ~1e299 frames
        require_refused(b, with_state(b, 1, s), "platform py 1e300");
    }
    {
        auto b = fresh_batch<he::GoalTask>(3);
        he::batch_load(b, he::batch_save(b));
        he::GoalState s = b.state[1];
        s.time = he::kGoalTimeLimit;
        require_refused(b, with_state(b, 1, s), "goal time 100");
        s = b.state[1];
        s.time = -5;
        require_refused(b, with_state(b, 1, s), "goal time -5");
        s = b.state[1];
        s.p.o = 1e300;  // the angle normalisation would loop ~1e299 times
        require_refused(b, with_state(b, 1, s), "goal orientation 1e300");
        s = b.state[1];
        s.b.vx = std::numeric_limits<double>::infinity();
        require_refused(b, with_state(b, 1, s), "goal ball speed inf");
    }
    {
        auto b = fresh_batch<he::PendulumTask>(3);
        he::batch_load(b, he::batch_save(b));
        he::PendulumState s = b.state[1];
        s.thdot = nan;
        require_refused(b, with_state(b, 1, s), "pendulum NaN");
        s = b.state[1];
        s.thdot = 9;
        require_refused(b, with_state(b, 1, s), "pendulum speed beyond its clip");
    }
}

TEST_CASE("batch: a loaded gym stream must be valid (MT19937 position in [0, 624])", "[batch]") {
    auto b = fresh_batch<he::PlatformTask, he::NumpyRng>(3);
    he::batch_load(b, he::batch_save(b));
    std::string bytes = he::batch_save(b);
    he::NumpyRng r = b.rng[1];
    r.mt.pos = 100000;
    std::memcpy(bytes.data() + sizeof(int) + sizeof(he::NumpyRng), &r, sizeof r);
    require_refused(b, bytes, "mt pos 100000");
}

TEST_CASE("platform: a step with a non-finite parameter or state ends (the frame loop is bounded)",
          "[batch]") {
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    he::StreamRng rng = he::stream_rng(1, 0);
    for (int k = 0; k < 3; k++) {
        he::PlatformState s;
        he::platform_reset(s);
        const double params[3] = {nan, nan, nan};
        const he::PlatformStepResult r = he::platform_step(s, rng, k, params);
        CHECK(r.terminal);
        CHECK(r.frames <= he::kPlatformMaxFrames);
    }
    he::PlatformState s;
    he::platform_reset(s);
    s.py = nan;  // never below the platforms, never on one
    const double params[3] = {10, 100, 100};
    const he::PlatformStepResult r = he::platform_step(s, rng, 1, params);
    CHECK(r.terminal);
    CHECK(r.frames == he::kPlatformMaxFrames);
}

TEST_CASE("goal: a step with a non-finite parameter ends (the frame loop is bounded)", "[batch]") {
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    he::StreamRng rng = he::stream_rng(1, 0);
    for (int k = 0; k < 3; k++) {
        he::GoalState s;
        he::goal_reset(s, rng);
        const double params[4] = {nan, nan, nan, nan};
        const he::GoalStepResult r = he::goal_step(s, rng, k, params);
        CHECK(r.terminal);
        CHECK(r.frames <= he::kGoalMaxFrames);
    }
}
