#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "nn/blob.h"
#include "rl/trainer.h"
#include "tests/support/catch.h"

namespace hr = hsac::rl;
namespace hn = hsac::nn;

namespace {

// A closed-form hybrid task (rl never includes envs): position x in [0, 1], goal at 1. Action 0
// moves by 0.25·(1 + p0), action 1 by 0.1·(1 + p1) plus a small noise from the env's own stream;
// reward = progress − 0.05 per step, terminal at the goal, truncated after 20 steps.
class LineEnv final : public hr::BatchEnv {
public:
    LineEnv(int n, std::uint64_t seed) : x_(std::size_t(n), 0.0), t_(std::size_t(n), 0) {
        for (int i = 0; i < n; i++) rng_.emplace_back(seed, std::uint64_t(i));
    }

    int num_envs() const override { return static_cast<int>(x_.size()); }

    int obs_dim() const override { return 2; }

    int max_episode_steps() const override { return 20; }

    void reset_range(int b, int e, float* obs) override {
        for (int i = b; i < e; i++) {
            x_[std::size_t(i)] = 0.0;
            t_[std::size_t(i)] = 0;
            observe(obs, i);
        }
    }

    void step_range(int b, int e, const std::int32_t* ad, const float* ac, const hr::EnvStepIO& io) override {
        for (int i = b; i < e; i++) {
            const std::size_t r = std::size_t(i);
            const double before = x_[r];
            const double step = ad[r] == 0 ? 0.25 * (1.0 + ac[r * 2]) : 0.1 * (1.0 + ac[r * 2 + 1]);
            x_[r] = std::min(1.0, x_[r] + step + 0.01 * (double(rng_[r].uniform_float()) - 0.5));
            t_[r]++;
            io.reward[r] = static_cast<float>(x_[r] - before - 0.05);
            io.terminated[r] = x_[r] >= 1.0;
            io.truncated[r] = !io.terminated[r] && t_[r] >= 20;
            io.success[r] = io.terminated[r];
            if (io.terminated[r] || io.truncated[r]) {
                observe(io.final_obs, i);
                x_[r] = 0.0;
                t_[r] = 0;
            }
            observe(io.obs, i);
        }
    }

    std::string save_state() const override {
        hsac::nn::BlobWriter w("line-env", 1);
        w.put_array(x_.data(), x_.size());
        w.put_array(t_.data(), t_.size());
        for (const auto& r : rng_) {
            w.put<std::uint64_t>(r.seed());
            w.put<std::uint64_t>(r.stream());
            w.put<std::uint64_t>(r.position());
        }
        return w.finish();
    }

    void load_state(const std::string& blob) override {
        hsac::nn::BlobReader rd(blob, "line-env", 1, "line env");
        rd.get_array(x_.data(), x_.size(), "x");
        rd.get_array(t_.data(), t_.size(), "t");
        for (auto& r : rng_) {
            const auto a = rd.get<std::uint64_t>(), b = rd.get<std::uint64_t>(), c = rd.get<std::uint64_t>();
            r = hr::RngStream(a, b, c);
        }
    }

private:
    void observe(float* obs, int i) const {
        obs[std::size_t(i) * 2] = static_cast<float>(2 * x_[std::size_t(i)] - 1);
        obs[std::size_t(i) * 2 + 1] = static_cast<float>(t_[std::size_t(i)]) / 20.0f;
    }

    std::vector<double> x_;
    std::vector<int> t_;
    std::vector<hr::RngStream> rng_;
};

// Two discrete components (case 6, and its mix with an independent continuous action): each step
// the env shows a random target (t0, t1), t_i < K_i, as two one-hots of 3 (obs 6) and pays 1 per
// component chosen right, plus (with `cont`) up to 0.25 for a continuous action near 0.5. Every
// step ends its episode (terminated), so evaluation counts states; success: both components right.
class PairEnv final : public hr::BatchEnv {
public:
    PairEnv(int n, std::uint64_t seed, std::vector<int> K, bool cont)
        : K_(std::move(K)), cont_(cont), target_(std::size_t(n) * 2, 0) {
        for (int i = 0; i < n; i++) rng_.emplace_back(seed, std::uint64_t(i));
    }

    int num_envs() const override { return static_cast<int>(rng_.size()); }

    int obs_dim() const override { return 6; }

    void reset_range(int b, int e, float* obs) override {
        for (int i = b; i < e; i++) draw(obs, i);
    }

    void step_range(int b, int e, const std::int32_t* ad, const float* ac, const hr::EnvStepIO& io) override {
        for (int i = b; i < e; i++) {
            const std::size_t r = std::size_t(i);
            // ad is (N, 2): one action per component
            const int right0 = ad[r * 2] == target_[r * 2], right1 = ad[r * 2 + 1] == target_[r * 2 + 1];
            float reward = float(right0 + right1);
            if (cont_) reward += 0.25f * (1.0f - std::abs(ac[r] - 0.5f));
            io.reward[r] = reward;
            io.terminated[r] = 1;
            io.truncated[r] = 0;
            io.success[r] = right0 && right1;
            observe(io.final_obs, i);
            draw(io.obs, i);
        }
    }

    std::string save_state() const override {
        hsac::nn::BlobWriter w("pair-env", 1);
        w.put_array(target_.data(), target_.size());
        for (const auto& r : rng_) w.put<std::uint64_t>(r.position());
        return w.finish();
    }

    void load_state(const std::string& blob) override {
        hsac::nn::BlobReader rd(blob, "pair-env", 1, "pair env");
        rd.get_array(target_.data(), target_.size(), "targets");
        for (auto& r : rng_) r = hr::RngStream(r.seed(), r.stream(), rd.get<std::uint64_t>());
    }

private:
    void draw(float* obs, int i) {
        const std::size_t r = std::size_t(i);
        for (std::size_t c = 0; c < 2; c++)
            target_[r * 2 + c] = static_cast<int>(rng_[r].uniform_below(std::uint32_t(K_[c])));
        observe(obs, i);
    }

    void observe(float* obs, int i) const {
        const std::size_t r = std::size_t(i);
        for (std::size_t j = 0; j < 6; j++) obs[r * 6 + j] = 0.0f;
        obs[r * 6 + std::size_t(target_[r * 2])] = 1.0f;
        obs[r * 6 + 3 + std::size_t(target_[r * 2 + 1])] = 1.0f;
    }

    std::vector<int> K_;
    bool cont_;
    std::vector<int> target_;
    std::vector<hr::RngStream> rng_;
};

// a trainer on PairEnv with discrete components K (and one independent continuous dim with cont)
struct PairSetup {
    hr::LearnerConfig l;
    hr::TrainerConfig t;
    std::vector<int> K;
    bool cont;

    PairSetup(int threads, std::int64_t steps, std::vector<int> k = {3, 2}, bool with_cont = false)
        : K(std::move(k)), cont(with_cont) {
        l.space.discrete = K;
        if (cont) l.space.continuous.push_back(hn::ContinuousComponent{});
        l.obs_dim = 6;
        l.actor_hidden = {32};
        l.critic_hidden = {32};
        l.gamma = 0.5;
        l.lr_actor = 1e-3f;
        l.lr_critic = 1e-3f;
        l.seed = 5;
        t.num_envs = 8;
        t.total_env_steps = steps;
        t.warmup_steps = 200;
        t.learning_starts = 200;
        t.utd = 0.5;
        t.batch = 32;
        t.buffer = 400;  // the ring wraps
        t.eval_every = 0;
        t.eval_episodes = 200;
        t.final_eval_episodes = 200;
        t.eval_envs = 8;
        t.threads = threads;
        t.seed = 5;
    }

    std::unique_ptr<hr::Trainer> make() const {
        const std::vector<int> k = K;
        const bool c = cont;
        return std::make_unique<hr::Trainer>(
            l, t, std::make_unique<PairEnv>(t.num_envs, t.seed, k, c),
            [k, c](std::uint64_t s, int n) { return std::make_unique<PairEnv>(n, s, k, c); });
    }
};

struct Setup {
    hr::LearnerConfig l;
    hr::TrainerConfig t;

    Setup(int threads, std::int64_t steps) {
        l.space = hn::action_space_parameterised({1, 1});
        l.obs_dim = 2;
        l.actor_hidden = {16};
        l.critic_hidden = {16};
        l.gamma = 0.9;
        l.seed = 3;
        t.num_envs = 6;
        t.total_env_steps = steps;
        t.warmup_steps = 60;
        t.learning_starts = 60;
        t.utd = 0.5;
        t.batch = 16;
        t.buffer = 300;  // small: the ring wraps during the run
        t.eval_every = 0;
        t.eval_episodes = 12;
        t.final_eval_episodes = 12;
        t.eval_envs = 4;
        t.threads = threads;
        t.seed = 3;
    }

    std::unique_ptr<hr::Trainer> make() const {
        return std::make_unique<hr::Trainer>(
            l, t, std::make_unique<LineEnv>(t.num_envs, t.seed),
            [](std::uint64_t s, int n) { return std::make_unique<LineEnv>(n, s); });
    }
};

// the checkpoint a plain Setup run writes at 300 env steps
std::string plain_checkpoint_at_300() {
    std::string ckpt;
    hr::TrainerHooks keep;
    keep.on_checkpoint = [&](const hr::Trainer& t, std::int64_t) { ckpt = t.save_state(); };
    Setup p(2, 600);
    p.t.checkpoint_every = 300;
    p.make()->run(keep, 300);
    return ckpt;
}

}  // namespace

TEST_CASE("the trainer gives the same bits at 1, 2 and 8 threads", "[trainer][determinism][threads]") {
    std::string reference;
    hr::EvalResult ref_eval;
    for (int threads : {1, 2, 8}) {
        CAPTURE(threads);
        auto tr = Setup(threads, 600).make();
        const hr::TrainMetrics m = tr->run({});
        REQUIRE(m.env_steps == 600);
        const std::string state = tr->learner().save_state();
        if (reference.empty()) {
            reference = state;
            ref_eval = m.eval;
        } else {
            REQUIRE(state == reference);
            REQUIRE(m.eval.return_mean == ref_eval.return_mean);
        }
    }
}

TEST_CASE("the update-to-data ratio holds exactly and evaluation counts whole episodes", "[trainer]") {
    Setup s(2, 600);
    auto tr = s.make();
    int evals = 0;
    hr::TrainerHooks hooks;
    hooks.on_eval = [&](const hr::TrainMetrics& m) {
        evals++;
        REQUIRE(m.eval.episodes == s.t.final_eval_episodes);
    };
    const hr::TrainMetrics m = tr->run(hooks);
    REQUIRE(evals == 1);
    // learn(t) runs beside act_step(t), on the env steps committed before tick t
    REQUIRE(m.updates == static_cast<std::int64_t>(std::floor(s.t.utd * double(m.env_steps - s.t.num_envs))));
    REQUIRE(m.episodes > 0);
}

TEST_CASE("a resumed run continues bit-identically, and a damaged checkpoint is refused",
          "[trainer][resume]") {
    Setup s(2, 600);
    auto full = s.make();
    full->run({});
    std::string ckpt;
    hr::TrainerHooks hooks;
    hooks.on_checkpoint = [&](const hr::Trainer& t, std::int64_t) {
        // the in-place form a checkpoint file nests (save_state_to), read back as a blob of its own
        hsac::nn::BlobWriter w("hsac-test", 1);
        t.save_state_to(w);
        const std::string outer = w.finish();
        hsac::nn::BlobReader rd(outer, "hsac-test", 1, "test");
        ckpt = rd.get_string();
        rd.expect_end();
    };
    Setup half = s;
    half.t.checkpoint_every = 300;
    auto first = half.make();
    first->run(hooks, 300);
    REQUIRE(first->env_steps() == 300);
    REQUIRE(!ckpt.empty());
    auto resumed = half.make();
    resumed->load_state(ckpt);
    REQUIRE(resumed->env_steps() == 300);
    std::string final_ckpt;
    hr::TrainerHooks keep;
    keep.on_checkpoint = [&](const hr::Trainer& t, std::int64_t) { final_ckpt = t.save_state(); };
    const hr::TrainMetrics done = resumed->run(keep);
    REQUIRE(resumed->learner().save_state() == full->learner().save_state());
    // a finished run resumed from its final checkpoint still reports its final evaluation
    auto again = half.make();
    again->load_state(final_ckpt);
    const hr::TrainMetrics m2 = again->run({});
    REQUIRE(m2.eval.episodes == done.eval.episodes);
    REQUIRE(m2.eval.return_mean == done.eval.return_mean);

    std::string bad = ckpt;
    bad[bad.size() / 3] ^= 1;
    auto victim = half.make();
    const std::string before = victim->learner().save_state();
    REQUIRE_THROWS_WITH(victim->load_state(bad), Catch::Matchers::Contains("checksum"));
    REQUIRE_THROWS_WITH(victim->load_state(ckpt.substr(0, ckpt.size() / 2)),
                        Catch::Matchers::Contains("checkpoint"));
    REQUIRE(victim->learner().save_state() == before);
    // a checkpoint of an older trainer format is refused by its version
    REQUIRE_THROWS_WITH(victim->load_state(hsac::nn::BlobWriter("hsac-trainer", 2).finish()),
                        Catch::Matchers::Contains("version 2 was written by an older hsac"));
}

TEST_CASE("the trainer learns the line task", "[trainer][behaviour]") {
    Setup s(2, 20000);
    s.t.utd = 1.0;
    s.t.buffer = 20000;
    auto tr = s.make();
    const hr::TrainMetrics m = tr->run({});
    // the best policy reaches the goal in 2 steps (action 0 with p0 = 1); random play rarely does
    CHECK(m.eval.success_rate > 0.9);
    CHECK(m.eval.length_mean < 3.5);
}

TEST_CASE("trainer config errors name the field", "[trainer]") {
    Setup s(2, 100);
    s.t.utd = 0;
    REQUIRE_THROWS_WITH(s.make(), Catch::Matchers::Contains("utd"));
    Setup s2(2, 100);
    s2.t.buffer = 4;
    REQUIRE_THROWS_WITH(s2.make(), Catch::Matchers::Contains("buffer"));
}

TEST_CASE("an episode budget ends training at the first tick that meets it", "[trainer]") {
    Setup s(2, 100000);
    s.t.total_episodes = 40;
    auto tr = s.make();
    int evals = 0;
    hr::TrainerHooks hooks;
    hooks.on_eval = [&](const hr::TrainMetrics&) { evals++; };
    const hr::TrainMetrics m = tr->run(hooks);
    // each tick ends at most num_envs episodes, and the tick before did not reach the budget
    REQUIRE(m.episodes >= 40);
    REQUIRE(m.episodes < 40 + s.t.num_envs);
    REQUIRE(m.env_steps < 100000);
    REQUIRE(tr->finished());
    REQUIRE(m.eval.episodes == s.t.final_eval_episodes);
    REQUIRE(evals == 1);
    // a finished run does not train further
    const std::int64_t steps = m.env_steps;
    tr->run({});
    REQUIRE(tr->env_steps() == steps);
    s.t.total_episodes = -1;
    REQUIRE_THROWS_WITH(hr::trainer_config_validate(s.t), Catch::Contains("total_episodes"));
}

TEST_CASE("the collapse monitor reports choice frequencies and per-head log-stds at each evaluation",
          "[trainer]") {
    Setup s(1, 600);
    s.t.eval_every = 300;
    auto tr = s.make();
    std::vector<hr::TrainMetrics> evals;
    hr::TrainerHooks hooks;
    hooks.on_eval = [&](const hr::TrainMetrics& m) { evals.push_back(m); };
    tr->run(hooks);
    REQUIRE(evals.size() == 2);
    for (const auto& m : evals) {
        REQUIRE(m.action_freq.size() == 2);
        REQUIRE(m.head_log_std.size() == 2);
        REQUIRE(m.action_freq[0] + m.action_freq[1] == Approx(1.0).margin(1e-12));
        for (double l : m.head_log_std) {
            REQUIRE(l >= s.l.log_std_min);
            REQUIRE(l <= s.l.log_std_max);
            REQUIRE(l != 0.0);
        }
    }
}

TEST_CASE("evaluate_policy on a bare policy gives the trainer's evaluation", "[trainer][evaluate]") {
    for (hr::ActMode mode : {hr::ActMode::Deterministic, hr::ActMode::Stochastic}) {
        CAPTURE(int(mode));
        Setup s(2, 600);
        s.t.eval_mode = mode;
        auto tr = s.make();
        tr->run({});
        const hr::EvalResult want = tr->evaluate(13, 99);
        REQUIRE(want.episodes == 13);
        // what hsac eval --policy has: a policy laid out by nn::policy_layout and its parameters
        const hn::Policy& lp = tr->learner().policy();
        hn::ParamLayout la;
        const hn::Policy pol = hn::policy_layout(la, lp.spec);
        REQUIRE(la.size >= tr->learner().actor_size());
        const std::vector<float> params(tr->learner().actor_params(),
                                        tr->learner().actor_params() + tr->learner().actor_size());
        LineEnv env(hr::evaluate_num_envs(s.t.eval_envs, 13), 99);
        const hr::EvalResult got = hr::evaluate_policy(pol, params.data(), env, 13, 99, mode);
        CHECK(got.episodes == want.episodes);
        CHECK(got.return_mean == want.return_mean);
        CHECK(got.return_std == want.return_std);
        CHECK(got.success_rate == want.success_rate);
        CHECK(got.length_mean == want.length_mean);
    }
    // fewer episodes than envs: the envs without a quota do not hold the evaluation up
    Setup s(1, 60);
    auto tr = s.make();
    LineEnv env(8, 1);
    const hr::EvalResult few = hr::evaluate_policy(tr->learner().policy(), tr->learner().actor_params(), env,
                                                   3, 1, hr::ActMode::Deterministic);
    CHECK(few.episodes == 3);
    LineEnv wrong(4, 1);
    CHECK_THROWS_AS(hr::evaluate_policy(tr->learner().policy(), tr->learner().actor_params(), wrong, 0, 1,
                                        hr::ActMode::Deterministic),
                    std::invalid_argument);
    CHECK_THROWS_WITH(hr::evaluate_policy(tr->learner().policy(), tr->learner().actor_params(), wrong, 4, 1,
                                          hr::ActMode::BestOfN),
                      Catch::Contains("best-of-n"));
}

TEST_CASE("the trainer learns a task with two discrete components", "[trainer][behaviour][multi]") {
    PairSetup s(2, 4000);
    s.t.utd = 1.0;
    s.t.buffer = 4000;
    s.t.eval_every = 2000;
    auto tr = s.make();
    REQUIRE(tr->layout().D == 2);
    std::vector<hr::TrainMetrics> evals;
    hr::TrainerHooks hooks;
    hooks.on_eval = [&](const hr::TrainMetrics& m) { evals.push_back(m); };
    const hr::TrainMetrics m = tr->run(hooks);
    // random play gets both right on 1/6 of the states and a return of 5/6
    CHECK(m.eval.success_rate > 0.95);
    CHECK(m.eval.return_mean > 1.9);
    // the collapse monitor: component 0's 3 frequencies, then component 1's 2, each summing to 1
    REQUIRE(evals.size() == 2);
    for (const auto& e : evals) {
        REQUIRE(e.action_freq.size() == 5);
        CHECK(e.action_freq[0] + e.action_freq[1] + e.action_freq[2] == Approx(1.0).margin(1e-12));
        CHECK(e.action_freq[3] + e.action_freq[4] == Approx(1.0).margin(1e-12));
        CHECK(e.head_log_std.empty());
    }
    // targets are uniform, so a policy that reads them chooses every action about equally often
    for (double f : evals.back().action_freq) CHECK(f > 0.2);
}

TEST_CASE("two discrete components: the same bits at 1 and 2 threads", "[trainer][determinism][multi]") {
    std::string reference;
    hr::EvalResult ref_eval;
    std::vector<double> ref_freq;
    for (int threads : {1, 2}) {
        CAPTURE(threads);
        PairSetup s(threads, 800, {3, 2}, true);
        s.t.eval_every = 400;
        auto tr = s.make();
        std::vector<double> freq;
        hr::TrainerHooks hooks;
        hooks.on_eval = [&](const hr::TrainMetrics& m) {
            freq.insert(freq.end(), m.action_freq.begin(), m.action_freq.end());
            freq.insert(freq.end(), m.head_log_std.begin(), m.head_log_std.end());
        };
        const hr::TrainMetrics m = tr->run(hooks);
        REQUIRE(m.updates > 0);
        REQUIRE(freq.size() == 2 * (5 + 1));
        // the trainer blob holds wall-clock times: compare the learner and the outcome instead
        const std::string learner = tr->learner().save_state();
        if (reference.empty()) {
            reference = learner;
            ref_eval = m.eval;
            ref_freq = freq;
        } else {
            REQUIRE(learner == reference);
            REQUIRE(m.eval.return_mean == ref_eval.return_mean);
            REQUIRE(freq == ref_freq);
        }
    }
}

TEST_CASE("two discrete components: a resumed run continues bit-identically", "[trainer][resume][multi]") {
    PairSetup s(2, 800, {3, 2}, true);
    s.t.eval_every = 400;
    auto full = s.make();
    std::vector<hr::TrainMetrics> full_evals;
    hr::TrainerHooks full_hooks;
    full_hooks.on_eval = [&](const hr::TrainMetrics& m) { full_evals.push_back(m); };
    full->run(full_hooks);

    PairSetup half = s;
    half.t.checkpoint_every = 200;
    std::string ckpt;
    hr::TrainerHooks hooks;
    hooks.on_checkpoint = [&](const hr::Trainer& t, std::int64_t) { ckpt = t.save_state(); };
    auto first = half.make();
    first->run(hooks, 600);
    REQUIRE(first->env_steps() == 600);
    auto resumed = half.make();
    resumed->load_state(ckpt);
    std::vector<hr::TrainMetrics> evals;
    hr::TrainerHooks after;
    after.on_eval = [&](const hr::TrainMetrics& m) { evals.push_back(m); };
    const hr::TrainMetrics done = resumed->run(after);
    REQUIRE(resumed->learner().save_state() == full->learner().save_state());
    REQUIRE(done.episodes == full_evals.back().episodes);
    // the final evaluation row, collapse monitor included (its accumulators are in the checkpoint)
    REQUIRE(evals.size() == 1);
    CHECK(evals[0].eval.return_mean == full_evals.back().eval.return_mean);
    CHECK(evals[0].action_freq == full_evals.back().action_freq);
    CHECK(evals[0].head_log_std == full_evals.back().head_log_std);

    // a checkpoint of another action space ({3, 3}) holds actions this one ({3, 2}) cannot take
    PairSetup other(2, 400, {3, 3}, true);
    other.t.checkpoint_every = 200;
    std::string wide;
    hr::TrainerHooks keep;
    keep.on_checkpoint = [&](const hr::Trainer& t, std::int64_t) { wide = t.save_state(); };
    other.make()->run(keep, 200);
    auto victim = half.make();
    REQUIRE_THROWS_WITH(victim->load_state(wide),
                        Catch::Matchers::Contains("replay action_d row") &&
                            Catch::Matchers::Contains("component 1 = 2 is out of range [0, 2)"));
}

TEST_CASE("acting with two discrete components: one uniform per component, logp_d sums them",
          "[trainer][acting][multi]") {
    hn::PolicySpec ps;
    ps.obs = 6;
    ps.hidden = {8};
    ps.space.discrete = {3, 2};
    ps.space.continuous.push_back(hn::ContinuousComponent{});
    ps.head_gain = 1.0f;  // far from uniform, so a wrong component or action shows
    hn::ParamLayout la;
    const hn::Policy pol = hn::policy_layout(la, ps);
    std::vector<float> params(la.size);
    hn::policy_init(params.data(), pol, 7);
    constexpr int N = 5;
    std::vector<float> obs(N * 6);
    hr::RngStream orng(1, 2);
    for (auto& x : obs) x = 2.0f * orng.uniform_float() - 1.0f;

    hr::ActingState st = hr::acting_create(pol, params.data(), params.size(), N, hr::RngStream(3, 4));
    std::vector<std::int32_t> ad(N * 2, -1);
    std::vector<float> ac(N, 0.0f), lpd(N), lpc(N);
    hr::acting_policy(ad.data(), ac.data(), lpd.data(), lpc.data(), st, obs.data(), pol, N);

    // the same draws by hand: N·C normals, then (D, N) uniforms, component-major
    hr::RngStream rng(3, 4);
    std::vector<float> eps(N), u(2 * N);
    hr::rng_fill_normals(eps.data(), eps.size(), rng);
    for (auto& x : u) x = rng.uniform_float();
    hn::PolicyCache<float> cache = hn::policy_cache_create<float>(pol, N);
    std::vector<std::int32_t> want(N * 2);
    hn::policy_act(want.data(), nullptr, cache, obs.data(), eps.data(), u.data(), params.data(), pol, N);
    CHECK(ad == want);
    CHECK(st.rng.position() == rng.position());
    for (int r = 0; r < N; r++) {
        const float l0 = hn::policy_logprobs(cache, pol, 0)[r * 3 + ad[std::size_t(r) * 2]];
        const float l1 = hn::policy_logprobs(cache, pol, 1)[r * 2 + ad[std::size_t(r) * 2 + 1]];
        CHECK(lpd[std::size_t(r)] == l0 + l1);
        CHECK(ac[std::size_t(r)] == cache.b[r]);
        CHECK(std::isfinite(lpc[std::size_t(r)]));
    }

    // warm-up: per env, one uniform choice per component, then the parameters
    hr::RngStream wa(8, 8), wb(8, 8);
    std::vector<std::int32_t> rad(N * 2);
    std::vector<float> rac(N);
    hr::acting_random(rad.data(), rac.data(), wa, pol.lay, 1, N);
    for (int r = 0; r < N; r++) {
        CHECK(rad[std::size_t(r) * 2] == std::int32_t(wb.uniform_below(3)));
        CHECK(rad[std::size_t(r) * 2 + 1] == std::int32_t(wb.uniform_below(2)));
        CHECK(rac[std::size_t(r)] == 2.0f * wb.uniform_float() - 1.0f);
    }
}

namespace {

// every value of p[0, n) finite
bool finite_all(const float* p, std::size_t n) {
    for (std::size_t i = 0; i < n; i++)
        if (!std::isfinite(p[i])) return false;
    return true;
}

// the line task whose rewards blow up to 1e30 (finite in float) from the 300th tick on: the first
// update that samples such a row has an infinite critic loss, and its step leaves NaN parameters
class BlowupEnv final : public hr::BatchEnv {
public:
    BlowupEnv(int n, std::uint64_t seed) : line_(n, seed) {}

    int num_envs() const override { return line_.num_envs(); }

    int obs_dim() const override { return line_.obs_dim(); }

    void reset_range(int b, int e, float* obs) override { line_.reset_range(b, e, obs); }

    void step_range(int b, int e, const std::int32_t* ad, const float* ac, const hr::EnvStepIO& io) override {
        line_.step_range(b, e, ad, ac, io);
        if (b == 0) ticks_++;
        if (ticks_ > 300)
            for (int i = b; i < e; i++) io.reward[i] = 1e30f;
    }

    std::string save_state() const override { return line_.save_state(); }

    void load_state(const std::string& blob) override { line_.load_state(blob); }

private:
    LineEnv line_;
    int ticks_ = 0;
};

// the diverging settings (learning rates 1, γ = τ = 1) on the line task, blowing up
struct Diverging : Setup {
    Diverging() : Setup(1, 6000) {
        l.lr_actor = 1.0f;
        l.lr_critic = 1.0f;
        l.gamma = 1.0;
        l.tau = 1.0;
        t.checkpoint_every = 6;  // one checkpoint per tick
        t.eval_every = 60;
    }

    std::unique_ptr<hr::Trainer> make() const {
        return std::make_unique<hr::Trainer>(
            l, t, std::make_unique<BlowupEnv>(t.num_envs, t.seed),
            [](std::uint64_t s, int n) { return std::make_unique<LineEnv>(n, s); });
    }
};

}  // namespace

TEST_CASE("a diverging run stops with DivergenceError at the first bad tick, checkpoints only good states",
          "[trainer][divergence]") {
    const Diverging s;
    std::vector<std::pair<std::string, std::int64_t>> ckpts;
    hr::TrainerHooks hooks;
    hooks.on_checkpoint = [&](const hr::Trainer& t, std::int64_t steps) {
        ckpts.emplace_back(t.save_state(), steps);
    };
    auto tr = s.make();
    std::string quantity;
    std::int64_t at_steps = 0, at_update = 0;
    try {
        tr->run(hooks);
        FAIL("the run did not diverge");
    } catch (const hr::DivergenceError& e) {
        quantity = e.quantity();
        at_steps = e.env_steps();
        at_update = e.update();
        const std::string msg = e.what();
        CHECK_THAT(msg, Catch::Contains(quantity) &&
                            Catch::Contains("at update " + std::to_string(at_update)) &&
                            Catch::Contains("(env steps " + std::to_string(at_steps) + ")"));
    }
    INFO(quantity << " at update " << at_update << ", env steps " << at_steps);
    // the first symptom here: a gradient whose square overflows float leaves an infinite Adam second
    // moment behind finite parameters (found before the checkpoint), or the next tick's infinite loss
    CHECK((quantity == "learner state (critic adam v)" || quantity == "critic loss" ||
           quantity == "critic gradient norm"));
    CHECK(at_update > 0);
    CHECK(at_steps < s.t.total_env_steps);
    // within one tick: the same run stopped one tick earlier is still whole (every parameter finite)
    auto before = s.make();
    before->run({}, at_steps - s.t.num_envs);
    CHECK(before->env_steps() == at_steps - s.t.num_envs);
    CHECK(finite_all(before->learner().actor_params(), before->learner().actor_size()));
    CHECK(finite_all(before->learner().critic_params(), before->learner().critic_size()));
    // no checkpoint of the diverged state: every one written is older and loads (load_state refuses
    // non-finite values); the newest resumes (its replay holds the 1e30 rewards, so it diverges
    // again, by DivergenceError), and the newest one before the blow-up trains to the end
    REQUIRE(!ckpts.empty());
    CHECK(ckpts.back().second < at_steps);
    for (const auto& c : ckpts) {
        auto t = s.make();
        REQUIRE_NOTHROW(t->load_state(c.first));
    }
    auto again = s.make();
    again->load_state(ckpts.back().first);
    CHECK(again->env_steps() == ckpts.back().second);
    CHECK_THROWS_AS(again->run({}), hr::DivergenceError);
    const std::int64_t blowup = 300 * s.t.num_envs;
    const auto good =
        std::find_if(ckpts.rbegin(), ckpts.rend(), [&](const auto& c) { return c.second <= blowup; });
    REQUIRE(good != ckpts.rend());
    Setup sane(1, 6000);
    auto resumed = sane.make();
    resumed->load_state(good->first);
    CHECK(resumed->env_steps() == good->second);
    const hr::TrainMetrics m = resumed->run({});
    CHECK(resumed->finished());
    CHECK(std::isfinite(m.eval.return_mean));
}

TEST_CASE("divergence checks only read: an ordinary run is unchanged and never flagged",
          "[trainer][divergence]") {
    // the same bits as without the checks is proved end to end (hsac train's reference numbers);
    // here: an ordinary run with a huge reward scale is not mistaken for a diverged one
    Setup s(1, 1200);
    s.l.reward_scale = 1e6;
    auto tr = s.make();
    REQUIRE_NOTHROW(tr->run({}));
    CHECK(tr->finished());
}

// Staged returns (nstep, mc_beta): the per-episode staging keeps every trainer guarantee
TEST_CASE("staged returns: the same bits at 1, 2 and 8 threads", "[trainer][determinism][threads][staging]") {
    for (hr::ReturnEntropy mode : {hr::ReturnEntropy::Update, hr::ReturnEntropy::Collect}) {
        CAPTURE(int(mode));
        std::uint64_t reference = 0;
        for (int threads : {1, 2, 8}) {
            CAPTURE(threads);
            Setup s(threads, 600);
            s.t.nstep = 3;
            s.l.mc_beta = 0.3;
            s.l.return_entropy = mode;
            auto tr = s.make();
            const hr::TrainMetrics m = tr->run({});
            REQUIRE(m.env_steps == 600);
            // every env step is in the ring or waits for its episode's end
            REQUIRE(std::int64_t(tr->committed()) + tr->staged_rows() == m.env_steps);
            if (threads == 1) reference = tr->state_hash();
            REQUIRE(tr->state_hash() == reference);
        }
    }
}

TEST_CASE("staged returns: the update-to-data ratio counts env steps, not staged rows",
          "[trainer][staging]") {
    Setup s(2, 600);
    s.l.mc_beta = 0.2;
    auto tr = s.make();
    const hr::TrainMetrics m = tr->run({});
    REQUIRE(m.updates == static_cast<std::int64_t>(std::floor(s.t.utd * double(m.env_steps - s.t.num_envs))));
    REQUIRE(tr->staged_rows() > 0);
}

TEST_CASE("staged returns: a run resumed mid-episode continues bit-identically",
          "[trainer][resume][staging]") {
    Setup s(2, 600);
    s.t.nstep = 2;
    s.l.mc_beta = 0.25;
    auto full = s.make();
    full->run({});
    std::string ckpt;
    hr::TrainerHooks hooks;
    hooks.on_checkpoint = [&](const hr::Trainer& t, std::int64_t) { ckpt = t.save_state(); };
    Setup half = s;
    half.t.checkpoint_every = 294;  // 49 ticks of 6 envs: episodes of up to 20 steps are under way
    auto first = half.make();
    first->run(hooks, 294);
    REQUIRE(first->staged_rows() > 0);
    auto resumed = half.make();
    resumed->load_state(ckpt);
    REQUIRE(resumed->staged_rows() == first->staged_rows());
    REQUIRE(resumed->state_hash() == first->state_hash());
    resumed->run({});
    REQUIRE(resumed->learner().save_state() == full->learner().save_state());
    REQUIRE(resumed->committed() == full->committed());
    REQUIRE(resumed->staged_rows() == full->staged_rows());
    // a run that does not stage refuses the checkpoint, and the other way round
    auto plain = Setup(2, 600).make();
    REQUIRE_THROWS_WITH(plain->load_state(ckpt), Catch::Matchers::Contains("stages episodes"));
    REQUIRE_THROWS_WITH(half.make()->load_state(plain_checkpoint_at_300()),
                        Catch::Matchers::Contains("does not stage"));
}

TEST_CASE("staged returns need the env's episode limit", "[trainer][staging]") {
    Setup s(1, 600);
    s.t.nstep = 2;

    // an env that does not say its limit cannot be staged
    class NoLimit final : public hr::BatchEnv {
    public:
        int num_envs() const override { return 6; }

        int obs_dim() const override { return 2; }

        void reset_range(int, int, float*) override {}

        void step_range(int, int, const std::int32_t*, const float*, const hr::EnvStepIO&) override {}

        std::string save_state() const override { return {}; }

        void load_state(const std::string&) override {}
    };

    REQUIRE_THROWS_WITH(hr::Trainer(s.l, s.t, std::make_unique<NoLimit>(), nullptr),
                        Catch::Matchers::Contains("episode limit"));
}

TEST_CASE("prioritised replay: the same bits at 1, 2 and 8 threads, and a resumed run continues them",
          "[trainer][determinism][threads][per]") {
    const auto per = [](int threads) {
        Setup s(threads, 600);
        s.t.per_alpha = 0.6;
        s.t.per_beta = 0.4;
        s.t.per_beta_updates = 200;
        return s;
    };
    std::uint64_t reference = 0;
    std::string learner;
    for (int threads : {1, 2, 8}) {
        CAPTURE(threads);
        auto tr = per(threads).make();
        const hr::TrainMetrics m = tr->run({});
        REQUIRE(m.env_steps == 600);
        if (threads == 1) {
            reference = tr->state_hash();
            learner = tr->learner().save_state();
        }
        REQUIRE(tr->state_hash() == reference);
    }
    // the draws differ from uniform replay's (same seed)
    auto uniform = Setup(1, 600).make();
    uniform->run({});
    REQUIRE(uniform->learner().save_state() != learner);

    // stopped at 300 steps (the ring has wrapped: buffer 300) and resumed: the uninterrupted bits
    std::string ckpt;
    hr::TrainerHooks hooks;
    hooks.on_checkpoint = [&](const hr::Trainer& t, std::int64_t) { ckpt = t.save_state(); };
    Setup half = per(2);
    half.t.checkpoint_every = 330;
    auto first = half.make();
    first->run(hooks, 330);
    REQUIRE(!ckpt.empty());
    auto resumed = half.make();
    resumed->load_state(ckpt);
    REQUIRE(resumed->state_hash() == first->state_hash());
    resumed->run({});
    REQUIRE(resumed->learner().save_state() == learner);
    // a run without prioritised replay refuses the checkpoint, and the other way round
    auto plain = Setup(2, 600).make();
    REQUIRE_THROWS_WITH(plain->load_state(ckpt), Catch::Matchers::Contains("uses prioritised replay"));
    const std::string plain_ckpt = plain_checkpoint_at_300();
    auto victim = half.make();
    const std::string before = victim->learner().save_state();
    REQUIRE_THROWS_WITH(victim->load_state(plain_ckpt),
                        Catch::Matchers::Contains("does not use prioritised replay"));
    REQUIRE(victim->learner().save_state() == before);
}

TEST_CASE("prioritised replay with staged returns and an ensemble: same bits at 1 and 2 threads",
          "[trainer][determinism][threads][per][staging]") {
    std::uint64_t reference = 0;
    for (int threads : {1, 2}) {
        Setup s(threads, 600);
        s.t.per_alpha = 1.0;
        s.t.nstep = 3;
        s.l.mc_beta = 0.2;
        s.l.critics = 4;
        s.l.critic_subset = 2;
        s.l.critic_actor = hr::CriticActor::Mean;
        auto tr = s.make();
        tr->run({});
        if (threads == 1) reference = tr->state_hash();
        REQUIRE(tr->state_hash() == reference);
    }
}

TEST_CASE(
    "mirror augmentation: odd rows reflected in place, same bits at 1 and 2 threads, bad columns refused",
    "[trainer][mirror]") {
    // the reflection itself: rows 1 and 3 of 4 change sign in the named columns, nothing else moves
    const int B = 4, O = 3, C = 2;
    std::vector<float> obs(B * O), next(B * O), ac(B * C), obs0, next0, ac0;
    for (int i = 0; i < B * O; i++) {
        obs[std::size_t(i)] = 1.0f + float(i);
        next[std::size_t(i)] = 100.0f + float(i);
    }
    for (int i = 0; i < B * C; i++) ac[std::size_t(i)] = 0.5f + float(i);
    obs0 = obs, next0 = next, ac0 = ac;
    hr::BatchView v;
    v.obs = obs.data();
    v.next_obs = next.data();
    v.action_c = ac.data();
    hr::mirror_rows(v, B, O, C, {0, 2}, {1});
    for (int b = 0; b < B; b++) {
        for (int i = 0; i < O; i++) {
            const float s = (b % 2 == 1 && i != 1) ? -1.0f : 1.0f;
            const std::size_t k = std::size_t(b * O + i);
            CHECK(obs[k] == s * obs0[k]);
            CHECK(next[k] == s * next0[k]);
        }
        for (int j = 0; j < C; j++) {
            const std::size_t k = std::size_t(b * C + j);
            CHECK(ac[k] == ((b % 2 == 1 && j == 1) ? -ac0[k] : ac0[k]));
        }
    }

    // in a run: a different training from the plain one, and the same bits at any thread count
    std::string plain, mirrored;
    {
        auto tr = Setup(1, 600).make();
        tr->run({});
        plain = tr->learner().save_state();
    }
    for (int threads : {1, 2}) {
        Setup s(threads, 600);
        s.t.mirror = true;
        s.t.mirror_obs = {0};
        s.t.mirror_params = {1};
        auto tr = s.make();
        tr->run({});
        const std::string st = tr->learner().save_state();
        CHECK(st != plain);
        if (mirrored.empty())
            mirrored = st;
        else
            REQUIRE(st == mirrored);
    }

    // with prioritised replay the rows reflected are fair random bits of (seed, update), not the odd
    // positions (which follow the rows' places in the replay there): the same bits at 1 and 2 threads
    std::vector<std::uint8_t> w1(200), w2(200), w3(200);
    hr::mirror_draw(w1.data(), 200, 3, 7);
    hr::mirror_draw(w2.data(), 200, 3, 7);
    hr::mirror_draw(w3.data(), 200, 3, 8);
    REQUIRE(w1 == w2);
    CHECK(w1 != w3);
    int ones = 0;
    for (std::uint8_t x : w1) ones += x;
    CHECK(ones > 70);
    CHECK(ones < 130);
    obs = obs0, next = next0, ac = ac0;
    const std::uint8_t pick[B] = {1, 0, 0, 1};
    hr::mirror_rows(v, B, O, C, {0, 2}, {1}, pick);
    for (int b = 0; b < B; b++)
        for (int i = 0; i < O; i++) {
            const std::size_t k = std::size_t(b * O + i);
            CHECK(obs[k] == ((pick[b] && i != 1) ? -obs0[k] : obs0[k]));
        }
    std::string per;
    for (int threads : {1, 2}) {
        Setup s(threads, 600);
        s.t.mirror = true;
        s.t.mirror_obs = {0};
        s.t.mirror_params = {1};
        s.t.per_alpha = 0.6;
        auto tr = s.make();
        tr->run({});
        const std::string st = tr->learner().save_state();
        if (per.empty())
            per = st;
        else
            REQUIRE(st == per);
    }

    // columns outside the env's, or no columns at all, are refused by name
    const auto refused = [](std::vector<int> o, std::vector<int> p, const char* what) {
        Setup s(1, 600);
        s.t.mirror = true;
        s.t.mirror_obs = std::move(o);
        s.t.mirror_params = std::move(p);
        REQUIRE_THROWS_WITH(s.make(), Catch::Matchers::Contains(what));
    };
    refused({2}, {}, "mirror observation column 2");
    refused({0}, {-1}, "mirror parameter column -1");
    refused({}, {}, "mirror needs");
}
