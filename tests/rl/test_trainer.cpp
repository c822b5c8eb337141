#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "rl/blob.h"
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
        hr::BlobWriter w("line-env", 1);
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
        hr::BlobReader rd(blob, "line-env", 1, "line env");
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
    hooks.on_checkpoint = [&](const std::string& blob, std::int64_t) { ckpt = blob; };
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
    keep.on_checkpoint = [&](const std::string& blob, std::int64_t) { final_ckpt = blob; };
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
    REQUIRE_THROWS_WITH(victim->load_state(hr::BlobWriter("hsac-trainer", 2).finish()),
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
