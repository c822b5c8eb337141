// The env registry (every row is usable as apps uses it) and the env lifecycle: checkpoints of a
// batch whose state is plain data and of one whose state lives on the heap (rebuilt by replaying
// the in-flight episodes' actions), run under ASan in CI.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "envs/registry.h"
#include "tests/support/catch.h"

namespace he = hsac::envs;

namespace {

// uniformly random actions for every column of the env's description
struct Actions {
    std::vector<std::int32_t> d;
    std::vector<float> p;
};

Actions random_actions(const he::EnvSpec& spec, int n, std::mt19937& g) {
    const he::ActionDesc& ad = spec.action;
    const int dw = he::action_discrete_width(ad);
    Actions a;
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (int i = 0; i < n * dw; i++) a.d.push_back(ad.num_discrete > 0 ? int(g() % ad.choices[i % dw]) : 0);
    for (int i = 0; i < n * ad.num_params; i++) a.p.push_back(u(g));
    return a;
}

// everything `steps` batch steps write, concatenated
std::vector<float> run_steps(he::AnyBatch& b, int steps, unsigned action_seed) {
    const he::EnvSpec& spec = b.spec();
    const int n = b.num_envs();
    he::BatchBuffers buf = he::batch_buffers(spec, n);
    std::mt19937 g(action_seed);
    std::vector<float> out;
    for (int s = 0; s < steps; s++) {
        const Actions a = random_actions(spec, n, g);
        b.step_range(0, n, {a.d.data(), a.p.data()}, buf.view());
        out.insert(out.end(), buf.obs.begin(), buf.obs.end());
        out.insert(out.end(), buf.reward.begin(), buf.reward.end());
        for (int i = 0; i < n; i++)
            out.push_back(float(buf.terminated[i] + 2 * buf.truncated[i] + 4 * buf.success[i]));
    }
    return out;
}

// a task whose state cannot be copied bytewise: a heap-allocated position and a growing trail
// (what a Box2D world is to the batch). Its dynamics draw from the env's stream every step.
struct HeapState {
    std::unique_ptr<double> pos;
    std::vector<double> trail;
};

struct HeapTask {
    using State = HeapState;
    static constexpr he::EnvSpec spec = {
        "heap-test", 2, {1, {3}, 1, {{1, he::ParamMode::Independent, 0, -1}}, 1, {-1}, {1}}, 9};

    template <class Rng>
    static void on_seed(State&, Rng&) {}

    template <class Rng>
    static void reset(State& s, Rng& rng) {
        s.pos = std::make_unique<double>(rng.uniform(-0.5, 0.5));
        s.trail.clear();
    }

    template <class Rng>
    static he::TaskStep step(State& s, Rng& rng, const std::int32_t* ad, const double* params) {
        s.trail.push_back(*s.pos);
        *s.pos += 0.1 * (ad[0] - 1) + 0.05 * params[0] + 0.01 * (rng.uniform(-0.5, 0.5));
        const bool out = std::fabs(*s.pos) > 0.4;
        return {-std::fabs(*s.pos), out, false, 1, out && *s.pos > 0};
    }

    static void observe(float* obs, const State& s) {
        obs[0] = float(*s.pos);
        obs[1] = float(s.trail.size());
    }

    static void unscale(double* params, const float* scaled) { params[0] = scaled[0]; }
};

static_assert(!he::kPlainState<HeapTask>);

}  // namespace

TEST_CASE("every registry row is complete and its batches step, save and load", "[envs]") {
    REQUIRE(he::env_registry().size() >= 3);
    for (const he::EnvInfo* e : he::env_registry()) {
        INFO(e->name);
        CHECK(std::string(e->spec->name) == e->name);
        CHECK(std::string(he::action_desc_problem(e->spec->action)).empty());
        CHECK(he::env_find(e->name) == e);
        REQUIRE(!e->presets.empty());
        CHECK(std::string(e->presets[0].name) == "default");
        CHECK(he::env_preset_find(*e, e->presets[0].name) == &e->presets[0]);
        CHECK(e->reward_scale > 0);
        // a batch from the row steps finitely, and a checkpoint taken mid-episode continues exactly
        auto a = e->create(5, 3), b = e->create(5, 99);
        std::vector<float> obs(std::size_t(5 * e->spec->obs_dim));
        a->reset_range(0, 5, obs.data());
        for (float o : obs) CHECK(std::isfinite(o));
        run_steps(*a, 23, 1);
        b->load(a->save());
        CHECK(b->save() == a->save());
        const std::vector<float> ta = run_steps(*a, 40, 2), tb = run_steps(*b, 40, 2);
        CHECK(ta == tb);
        // a batch of another size, and short input, are refused by name
        auto c = e->create(4, 3);
        CHECK_THROWS_WITH(c->load(a->save()), Catch::Contains("saved for 5 envs"));
        const std::string s = a->save();
        CHECK_THROWS_WITH(b->load(s.substr(0, s.size() - 1)), Catch::Contains("truncated"));
        CHECK_THROWS_WITH(b->load(s + "x"), Catch::Contains("unexpected bytes"));
    }
}

TEST_CASE("the registry names unknown environments and lists the known ones", "[envs]") {
    CHECK(he::env_find("no-such-env") == nullptr);
    CHECK_THROWS_WITH(he::env_get("no-such-env"), Catch::Contains("unknown environment 'no-such-env'") &&
                                                      Catch::Contains(he::env_names()));
    const std::string names = he::env_names();
    for (const he::EnvInfo* e : he::env_registry()) CHECK(names.find(e->name) != std::string::npos);
}

TEST_CASE("a heap-state batch is rebuilt exactly by replaying its in-flight episodes", "[envs]") {
    he::TaskBatch<HeapTask> a(4, 7), b(4, 8), fresh(4, 7);
    std::vector<float> obs(8);
    a.reset_range(0, 4, obs.data());
    fresh.reset_range(0, 4, obs.data());
    const std::vector<float> warm = run_steps(a, 13, 5);  // episodes end and restart on the way
    CHECK(warm == run_steps(fresh, 13, 5));
    const std::string saved = a.save();
    b.load(saved);
    CHECK(b.save() == saved);
    CHECK(run_steps(a, 30, 6) == run_steps(b, 30, 6));

    SECTION("an action log entry out of range is refused by name") {
        std::string bad = saved;
        // the layout: n, streams, step counters, episode streams, then the action log (int32)
        const std::size_t streams = 4 * sizeof(he::StreamRng);
        const std::size_t log = sizeof(int) + streams + 4 * sizeof(int) + streams;
        const std::int32_t k = 7;
        std::memcpy(bad.data() + log, &k, sizeof k);
        he::TaskBatch<HeapTask> c(4, 1);
        // env 0 is mid-episode only if its counter is positive; force that
        const int steps = 1;
        std::memcpy(bad.data() + sizeof(int) + streams, &steps, sizeof steps);
        CHECK_THROWS_WITH(c.load(bad), Catch::Contains("logged action 7"));
    }
    SECTION("a replay that does not end on the saved stream is refused") {
        std::string bad = saved;
        bad[sizeof(int)] = char(bad[sizeof(int)] ^ 1);  // env 0's current stream
        he::TaskBatch<HeapTask> c(4, 1);
        CHECK_THROWS_WITH(c.load(bad), Catch::Contains("did not reproduce"));
    }
    SECTION("a step counter outside the episode limit is refused") {
        std::string bad = saved;
        const int steps = 9;
        std::memcpy(bad.data() + sizeof(int) + 4 * sizeof(he::StreamRng), &steps, sizeof steps);
        he::TaskBatch<HeapTask> c(4, 1);
        CHECK_THROWS_WITH(c.load(bad), Catch::Contains("step counter 9"));
    }
}
