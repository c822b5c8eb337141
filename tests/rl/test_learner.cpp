#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <new>
#include <string>
#include <vector>

#include <tbb/global_control.h>

#include "kernels/dense_bf16.h"
#include "rl/learner.h"
#include "tests/support/catch.h"
#include "tests/support/gradcheck.h"
#include "tests/support/numeric.h"

namespace hr = hsac::rl;
namespace hn = hsac::nn;
namespace ht = hsac::test;

// counting allocator hooks: the steady-state update must not allocate. Sanitizer runtimes bring their
// own operator new (and its nothrow forms), which a malloc-backed replacement would mismatch, so the
// counter exists only in plain builds (the dev and nosimd presets run it).
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define HSAC_COUNT_ALLOCATIONS 1
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
thread_local long g_allocs = 0;
thread_local bool g_counting = false;
}  // namespace

void* operator new(std::size_t n) {
    if (g_counting) g_allocs++;
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}

void operator delete(void* p) noexcept {
    std::free(p);
}

void operator delete(void* p, std::size_t) noexcept {
    std::free(p);
}
#else
#define HSAC_COUNT_ALLOCATIONS 0

namespace {
long g_allocs = 0;
bool g_counting = false;
}  // namespace
#endif

namespace {

struct Rep {
    const char* name;
    hn::ActionSpace space;
    bool multipass;
    hn::CriticHeads heads = hn::CriticHeads::Joint;
};

std::vector<Rep> representations() {
    std::vector<Rep> reps;
    hn::ActionSpace s1;  // case 1: discrete SAC
    s1.discrete = {3};
    reps.push_back({"1 discrete", s1, false});
    hn::ActionSpace s2;  // case 2: independent continuous
    s2.continuous.push_back(hn::ContinuousComponent{});
    s2.continuous[0].dims = 2;
    reps.push_back({"2 continuous", s2, false});
    hn::ActionSpace s3 = s2;  // case 3: correlated through radial flows
    s3.continuous[0].flows = 3;
    reps.push_back({"3 flows", s3, false});
    hn::ActionSpace s4;  // case 4: continuous conditioned on the discrete action
    s4.discrete = {3};
    hn::ContinuousComponent c4;
    c4.dims = 2;
    c4.mode = hn::ContinuousMode::Conditioned;
    s4.continuous.push_back(c4);
    reps.push_back({"4 conditioned", s4, true});
    const auto s5 = hn::action_space_parameterised({1, 2, 1});  // case 5: parameterised (Goal-like)
    reps.push_back({"5 parameterised, multi-pass", s5, true});
    reps.push_back({"5 parameterised, P-DQN", s5, false});
    hn::ActionSpace sm;  // mixed: discrete plus an independent continuous component
    sm.discrete = {3};
    sm.continuous.push_back(hn::ContinuousComponent{});
    reps.push_back({"mixed", sm, false});
    hn::ActionSpace s6;  // case 6: several discrete components
    s6.discrete = {3, 2};
    reps.push_back({"6 joint", s6, false});
    reps.push_back({"6 factored", s6, false, hn::CriticHeads::Factored});
    hn::ActionSpace s6m = s6;  // case 6 mixed with an independent 2-D continuous component
    s6m.discrete = {2, 3, 2};
    s6m.continuous.push_back(hn::ContinuousComponent{});
    s6m.continuous[0].dims = 2;
    reps.push_back({"6 joint, mixed", s6m, false});
    reps.push_back({"6 factored, mixed", s6m, false, hn::CriticHeads::Factored});
    return reps;
}

hr::LearnerConfig tiny_config(const Rep& rep) {
    hr::LearnerConfig cfg;
    cfg.space = rep.space;
    cfg.obs_dim = 3;
    cfg.actor_hidden = {5};
    cfg.critic_hidden = {4};
    cfg.hidden_act = hsac::kernels::Act::Tanh;  // smooth: no kinks under the finite difference
    cfg.max_batch = 4;
    cfg.multipass = rep.multipass;
    cfg.critic_heads = rep.heads;
    cfg.discrete_target_includes_cont_entropy = true;  // the joint objective, exactly
    cfg.init_alpha_d = 0.3;
    cfg.init_alpha_c = 0.4;
    cfg.gamma = 0.9;
    cfg.seed = 5;
    return cfg;
}

template <class T>
struct BatchData {
    std::vector<T> obs, next_obs, action_c, reward;
    std::vector<std::int32_t> action_d;
    std::vector<std::uint8_t> terminated;

    hr::LearnerBatch<T> view() const {
        return {obs.data(),      next_obs.data(), action_d.data(),
                action_c.data(), reward.data(),   terminated.data()};
    }
};

template <class T>
BatchData<T> random_batch(int B, int obs, const hn::ActionLayout& lay, unsigned seed) {
    const int C = lay.C;
    BatchData<T> d;
    d.obs = ht::random_vec<T>(std::size_t(B) * obs, seed);
    d.next_obs = ht::random_vec<T>(std::size_t(B) * obs, seed + 1);
    d.action_c = ht::random_vec<T>(std::size_t(B) * std::max(C, 1), seed + 2, -0.9, 0.9);
    d.reward = ht::random_vec<T>(std::size_t(B), seed + 3);
    for (int b = 0; b < B; b++) {
        if (lay.D == 0) d.action_d.push_back(0);
        for (int i = 0; i < lay.D; i++) d.action_d.push_back((b + i) % lay.K[std::size_t(i)]);
        d.terminated.push_back(b == 1 ? 1 : 0);
    }
    return d;
}

// finite differences of a composite loss of magnitude ~1: the central difference carries about
// 1e-10 to 1e-9 of rounding noise, so gradients below kSmall are judged absolutely
// (|a − n| ≤ 1e-9; algorithm.md §6.5 asks only |a − n| ≤ 1e-6·max(1, |n|))
void require_fd_composite(const std::function<double()>& loss, double* x, const double* grad, std::size_t n,
                          const char* name) {
    constexpr double kSmall = 1e-3;
    double worst = 0, sum = 0;
    std::size_t where = 0;
    for (std::size_t k = 0; k < n; k++) {
        const double num = ht::fd_derivative(loss, x[k]);
        const double e = std::fabs(grad[k] - num) / std::max(std::fabs(grad[k]) + std::fabs(num), kSmall);
        sum += std::fabs(grad[k]);
        if (e > worst) worst = e, where = k;
    }
    INFO(name << ": worst error " << worst << " at " << where << " (analytic " << grad[where] << ")");
    CHECK(worst <= ht::kFdRelTol);
    CHECK(sum > 0.0);
}

// after three warm-up updates, the full critic and actor losses of L against finite differences on
// a fresh batch; returns the critic gradient
std::vector<double> require_losses_fd(hr::LearnerT<double>& L) {
    const int B = 3, C = L.layout().C;
    const auto warm = random_batch<double>(B, 3, L.layout(), 100);
    for (int k = 0; k < 3; k++) L.update(warm.view(), B);
    const auto batch = random_batch<double>(B, 3, L.layout(), 200);
    const auto eps = ht::random_vec<double>(std::size_t(B) * std::max(C, 1), 300);
    L.critic_grads(batch.view(), B, eps.data());
    std::vector<double> gc(L.critic_grad(), L.critic_grad() + L.critic_size());
    auto critic_loss = [&] { return L.critic_grads(batch.view(), B, eps.data()); };
    require_fd_composite(critic_loss, L.critic_params(), gc.data(), L.critic_size(), "critic loss");
    L.actor_grads(batch.view(), B, eps.data());
    std::vector<double> ga(L.actor_grad(), L.actor_grad() + L.actor_size());
    auto actor_loss = [&] { return L.actor_grads(batch.view(), B, eps.data()); };
    require_fd_composite(actor_loss, L.actor_params(), ga.data(), L.actor_size(), "actor loss");
    return gc;
}

}  // namespace

TEST_CASE("full critic and actor losses match finite differences for every representation", "[learner][fd]") {
    for (const Rep& rep : representations()) {
        INFO("representation " << rep.name);
        hr::LearnerT<double> L(tiny_config(rep));
        const int B = 3, C = L.layout().C;
        // train a few steps in double first, so the check is not only at the initialisation
        const auto warm = random_batch<double>(B, 3, L.layout(), 100);
        for (int k = 0; k < 3; k++) L.update(warm.view(), B);
        const auto batch = random_batch<double>(B, 3, L.layout(), 200);
        const auto eps = ht::random_vec<double>(std::size_t(B) * std::max(C, 1), 300);
        const auto eps2 = ht::random_vec<double>(std::size_t(B) * std::max(C, 1), 301);

        L.critic_grads(batch.view(), B, eps.data());
        std::vector<double> gc(L.critic_grad(), L.critic_grad() + L.critic_size());
        double* cp = L.critic_params();
        auto critic_loss = [&] { return L.critic_grads(batch.view(), B, eps.data()); };
        require_fd_composite(critic_loss, cp, gc.data(), L.critic_size(), "critic loss");

        L.actor_grads(batch.view(), B, eps2.data());
        std::vector<double> ga(L.actor_grad(), L.actor_grad() + L.actor_size());
        double* ap = L.actor_params();
        auto actor_loss = [&] { return L.actor_grads(batch.view(), B, eps2.data()); };
        require_fd_composite(actor_loss, ap, ga.data(), L.actor_size(), "actor loss");

        // temperature: dL/dlog α_d = mean entropy − target, sign so that descent lowers α above target
        L.actor_grads(batch.view(), B, eps2.data());
        L.alpha_grads(B);
        // one temperature per discrete component, each against its own ε-greedy target
        for (int i = 0; i < L.layout().D; i++) {
            const int Ki = L.layout().K[std::size_t(i)];
            const double target = hr::epsgreedy_entropy(Ki, 0.1);
            REQUIRE(std::isfinite(L.alpha_grad()[std::size_t(i)]));
            CHECK(L.alpha_grad()[std::size_t(i)] + target >= -1e-9);
            CHECK(L.alpha_grad()[std::size_t(i)] + target <= std::log(double(Ki)) + 1e-9);
        }
        REQUIRE(L.alpha_grad().size() == std::size_t(std::max(L.layout().D, 1) + 1));
    }
}

TEST_CASE("the paper's discrete variant and every weighting variant train without non-finite values",
          "[learner]") {
    for (const Rep& rep : representations()) {
        for (auto mode : {hr::ContWeighting::Paper, hr::ContWeighting::Floor, hr::ContWeighting::Mixture,
                          hr::ContWeighting::Uniform, hr::ContWeighting::PerActionAlpha}) {
            INFO("representation " << rep.name << ", weighting " << static_cast<int>(mode));
            auto cfg = tiny_config(rep);
            cfg.discrete_target_includes_cont_entropy = false;
            cfg.weighting.mode = mode;
            cfg.order = mode == hr::ContWeighting::Floor ? hr::UpdateOrder::Simultaneous
                                                         : hr::UpdateOrder::Sequential;
            cfg.policy_delay = 2;
            cfg.grad_clip = 1.0f;
            hr::Learner L(cfg);
            const auto batch = random_batch<float>(4, 3, L.layout(), 7);
            for (int k = 0; k < 20; k++) {
                const auto st = L.update(batch.view(), 4);
                REQUIRE(std::isfinite(st.critic_loss));
                REQUIRE(std::isfinite(st.actor_loss));
                REQUIRE(st.actor_stepped == (k % 2 == 0));
            }
            REQUIRE(std::isfinite(L.alpha_d()));
            REQUIRE(std::isfinite(L.alpha_c()));
        }
    }
}

namespace {

// one-step hybrid bandit: action 1 with parameter x pays 1 − 4(x − 0.5)², the others pay 0.2;
// every step is terminal, so Q is the reward and the optimum is (1, x = 0.5)
struct Bandit {
    static float reward(int a, float x) { return a == 1 ? 1.0f - 4.0f * (x - 0.5f) * (x - 0.5f) : 0.2f; }
};

hr::LearnerConfig bandit_config(std::uint64_t seed, hr::Precision precision = hr::Precision::Fp32) {
    hr::LearnerConfig cfg;
    cfg.precision = precision;
    cfg.space = hn::action_space_parameterised({1, 1, 1});
    cfg.obs_dim = 2;
    cfg.actor_hidden = {32};
    cfg.critic_hidden = {32};
    cfg.max_batch = 64;
    cfg.lr_actor = 3e-3f;
    cfg.lr_critic = 3e-3f;
    cfg.lr_alpha = 3e-3f;
    cfg.gamma = 0.0;
    cfg.seed = seed;
    return cfg;
}

// runs the bandit for `updates` updates (one env step per update, 64-row batches from all data)
struct BanditRun {
    hr::Learner learner;
    std::vector<float> entropy_d;

    explicit BanditRun(std::uint64_t seed, int updates, hr::Precision precision = hr::Precision::Fp32)
        : learner(bandit_config(seed, precision)) {
        const int B = 64, N = 4096;
        std::vector<float> obs(std::size_t(N) * 2, 0.0f), ac(std::size_t(N) * 3), rew(N);
        for (int i = 0; i < N; i++) obs[std::size_t(i) * 2] = 1.0f;
        std::vector<std::int32_t> ad(N);
        std::vector<std::uint8_t> term(N, 1);
        hsac::rl::RngStream rng(seed, 9);
        // fill the buffer with the learner's own stochastic actions, refreshed as it learns
        BatchData<float> batch;
        batch.obs.assign(std::size_t(B) * 2, 0.0f);
        for (int b = 0; b < B; b++) batch.obs[std::size_t(b) * 2] = 1.0f;
        batch.next_obs = batch.obs;
        batch.action_c.assign(std::size_t(B) * 3, 0.0f);
        batch.reward.assign(B, 0.0f);
        batch.action_d.assign(B, 0);
        batch.terminated.assign(B, 1);
        int filled = 0;
        for (int u = 0; u < updates; u++) {
            // act on one row (the first slot of the acting buffer) and append it
            std::int32_t a;
            float b[3];
            learner.act(&a, b, nullptr, obs.data(), 1, hr::ActMode::Stochastic, rng);
            const int i = filled % N;
            ad[i] = a;
            std::copy(b, b + 3, ac.begin() + std::ptrdiff_t(i) * 3);
            rew[i] = Bandit::reward(a, b[a]);
            filled++;
            const int have = std::min(filled, N);
            for (int r = 0; r < B; r++) {
                const int j = static_cast<int>(rng.uniform_below(std::uint32_t(have)));
                batch.action_d[r] = ad[j];
                std::copy(ac.begin() + std::ptrdiff_t(j) * 3, ac.begin() + std::ptrdiff_t(j) * 3 + 3,
                          batch.action_c.begin() + std::ptrdiff_t(r) * 3);
                batch.reward[r] = rew[j];
            }
            const auto st = learner.update(batch.view(), B);
            entropy_d.push_back(float(st.entropy_d));
        }
    }
};

// a learner loaded from a's state and a itself, updated side by side (and a acting best-of-N once),
// allocate nothing and end in the same state
void require_resume_without_allocation(hr::Learner& a, const hr::LearnerConfig& cfg,
                                       const BatchData<float>& batch, int updates) {
    hr::Learner c(cfg);
    c.load_state(a.save_state());
    std::vector<std::int32_t> ad(std::size_t(4) * std::max(a.layout().D, 1));
    std::vector<float> bb(std::size_t(4) * std::max(a.layout().C, 1)), env(bb.size());
    hsac::rl::RngStream rng(1, 1);
    g_allocs = 0;
    g_counting = true;
    for (int k = 0; k < updates; k++) {
        a.update(batch.view(), 4);
        c.update(batch.view(), 4);
    }
    a.act(ad.data(), bb.data(), env.data(), batch.obs.data(), 4, hr::ActMode::BestOfN, rng);
    g_counting = false;
    if (HSAC_COUNT_ALLOCATIONS) REQUIRE(g_allocs == 0);
    REQUIRE(a.save_state() == c.save_state());
}

// the bandit's deterministic policy at state (1, 0): action 1 with parameter 0.5
void check_bandit_learned(BanditRun& run) {
    std::int32_t a;
    float b[3], obs[2] = {1.0f, 0.0f};
    hsac::rl::RngStream rng(0, 0);
    run.learner.act(&a, b, nullptr, obs, 1, hr::ActMode::Deterministic, rng);
    CHECK(a == 1);
    CHECK(std::fabs(b[1] - 0.5f) < 0.1f);
}

}  // namespace

TEST_CASE("a one-step hybrid bandit: the policy finds the right action and its parameter",
          "[learner][behaviour]") {
    for (std::uint64_t seed : {1, 2}) {
        CAPTURE(seed);
        BanditRun run(seed, 3000);
        check_bandit_learned(run);
        // the discrete temperature holds the entropy near its target (ε-greedy, ε = 0.1)
        double h = 0;
        for (std::size_t k = run.entropy_d.size() - 500; k < run.entropy_d.size(); k++) h += run.entropy_d[k];
        h /= 500;
        CHECK(std::fabs(h - hr::epsgreedy_entropy(3, 0.1)) < 0.1);
    }
}

TEST_CASE("same seed, same bits, and state save and load resume bit-identically", "[learner][determinism]") {
    auto cfg = tiny_config(representations()[4]);
    cfg.hidden_act = hsac::kernels::Act::Relu;
    hr::Learner a(cfg), b(cfg);
    const auto batch = random_batch<float>(4, 3, a.layout(), 11);
    for (int k = 0; k < 10; k++) {
        a.update(batch.view(), 4);
        b.update(batch.view(), 4);
    }
    REQUIRE(std::memcmp(a.actor_params(), b.actor_params(), a.actor_size() * sizeof(float)) == 0);
    REQUIRE(std::memcmp(a.critic_params(), b.critic_params(), a.critic_size() * sizeof(float)) == 0);

    const std::string blob = a.save_state();
    hr::Learner c(cfg);
    c.load_state(blob);
    for (int k = 0; k < 5; k++) {
        a.update(batch.view(), 4);
        c.update(batch.view(), 4);
    }
    REQUIRE(std::memcmp(a.actor_params(), c.actor_params(), a.actor_size() * sizeof(float)) == 0);
    REQUIRE(std::memcmp(a.target_params(), c.target_params(), a.critic_size() * sizeof(float)) == 0);
    REQUIRE(a.alpha_d() == c.alpha_d());

    // a corrupted or foreign blob is refused and changes nothing
    std::string bad = blob;
    bad[bad.size() / 2] ^= 0x40;
    const std::vector<float> before(c.actor_params(), c.actor_params() + c.actor_size());
    REQUIRE_THROWS_WITH(c.load_state(bad), Catch::Matchers::Contains("checksum"));
    REQUIRE_THROWS_WITH(c.load_state(blob.substr(0, 40)), Catch::Matchers::Contains("learner state"));
    auto other = cfg;
    other.space = hn::action_space_parameterised({1, 1, 1});
    hr::Learner d(other);
    REQUIRE_THROWS_WITH(d.load_state(blob), Catch::Matchers::Contains("continuous columns"));
    REQUIRE(std::memcmp(before.data(), c.actor_params(), before.size() * sizeof(float)) == 0);
}

TEST_CASE("soft values between updates read the target after its Polyak step", "[learner][staging]") {
    // the trainer bootstraps staged tails with soft_values between updates: a learner resumed from
    // the same state (no packed weights yet) must give the same bits, so nothing reads a stale pack
    auto cfg = tiny_config(representations()[4]);
    cfg.hidden_act = hsac::kernels::Act::Relu;
    cfg.actor_hidden = {40};
    cfg.critic_hidden = {40};
    cfg.max_batch = 6;
    hr::Learner a(cfg);
    const int B = 6;
    const auto batch = random_batch<float>(B, 3, a.layout(), 12);
    const auto obs = ht::random_vec<float>(std::size_t(B) * 3, 13);
    const auto eps = ht::random_vec<float>(std::size_t(B) * std::max(a.layout().C, 1), 14);
    for (int k = 0; k < 3; k++) a.update(batch.view(), B);
    hr::Learner c(cfg);
    c.load_state(a.save_state());
    std::vector<float> va(B), vc(B);
    a.soft_values(va.data(), obs.data(), B, eps.data());
    c.soft_values(vc.data(), obs.data(), B, eps.data());
    for (int b = 0; b < B; b++) CHECK(va[std::size_t(b)] == vc[std::size_t(b)]);
}

TEST_CASE("update and act allocate nothing after construction", "[learner][alloc]") {
    for (const Rep& rep : representations()) {
        INFO(rep.name);
        auto cfg = tiny_config(rep);
        cfg.weighting.mode = hr::ContWeighting::PerActionAlpha;
        cfg.update_shards = rep.multipass ? 2 : 1;  // the sharded path too
        hr::Learner L(cfg);
        const auto batch = random_batch<float>(4, 3, L.layout(), 3);
        std::vector<std::int32_t> ad(std::size_t(4) * std::max(L.layout().D, 1));
        std::vector<float> b(std::size_t(4) * std::max(L.layout().C, 1)), env(b.size());
        hsac::rl::RngStream rng(1, 1);
        L.update(batch.view(), 4);
        g_allocs = 0;
        g_counting = true;
        for (int k = 0; k < 5; k++) L.update(batch.view(), 4);
        for (auto mode : {hr::ActMode::Stochastic, hr::ActMode::Deterministic, hr::ActMode::BestOfN})
            L.act(ad.data(), b.data(), env.data(), batch.obs.data(), 4, mode, rng);
        g_counting = false;
        if (HSAC_COUNT_ALLOCATIONS) REQUIRE(g_allocs == 0);
    }
}

TEST_CASE("learner config errors name the field", "[learner]") {
    auto cfg = tiny_config(representations()[0]);
    cfg.gamma = 1.5;
    REQUIRE_THROWS_WITH(hr::Learner(cfg), Catch::Matchers::Contains("gamma"));
    cfg = tiny_config(representations()[0]);
    cfg.log_std_min = 3.0f;
    REQUIRE_THROWS_WITH(hr::Learner(cfg), Catch::Matchers::Contains("log_std_min"));
    cfg = tiny_config(representations()[0]);
    cfg.space = hn::action_space_parameterised({1, 1});
    cfg.space.discrete.push_back(2);
    REQUIRE_THROWS_WITH(hr::Learner(cfg), Catch::Matchers::Contains("several discrete components"));
}

TEST_CASE("case 6: a two-component bandit with a steering parameter, joint and factored heads",
          "[learner][behaviour]") {
    // reward 0.6·[a0 = 2] + 0.4·[a1 = 1] − (x − 0.3)²: each component and the independent parameter
    // has one optimum; every step is terminal
    auto reward = [](const std::int32_t* a, float x) {
        return 0.6f * float(a[0] == 2) + 0.4f * float(a[1] == 1) - (x - 0.3f) * (x - 0.3f);
    };
    for (auto heads : {hn::CriticHeads::Joint, hn::CriticHeads::Factored}) {
        CAPTURE(static_cast<int>(heads));
        hr::LearnerConfig cfg = bandit_config(4);
        cfg.space = hn::ActionSpace{};
        cfg.space.discrete = {3, 2};
        cfg.space.continuous.push_back(hn::ContinuousComponent{});
        cfg.critic_heads = heads;
        hr::Learner L(cfg);
        const int B = 64, N = 4096, D = 2;
        BatchData<float> batch;
        batch.obs.assign(std::size_t(B) * 2, 1.0f);
        batch.next_obs = batch.obs;
        batch.action_c.assign(std::size_t(B), 0.0f);
        batch.reward.assign(B, 0.0f);
        batch.action_d.assign(std::size_t(B) * D, 0);
        batch.terminated.assign(B, 1);
        std::vector<std::int32_t> ad(std::size_t(N) * D);
        std::vector<float> ac(N), rew(N), entropy;
        hsac::rl::RngStream rng(4, 9);
        const float obs[2] = {1.0f, 1.0f};
        for (int u = 0; u < 2500; u++) {
            const int i = u % N;
            float x;
            L.act(&ad[std::size_t(i) * D], &x, nullptr, obs, 1, hr::ActMode::Stochastic, rng);
            ac[std::size_t(i)] = x;
            rew[std::size_t(i)] = reward(&ad[std::size_t(i) * D], x);
            const int have = std::min(u + 1, N);
            for (int r = 0; r < B; r++) {
                const std::size_t j = rng.uniform_below(std::uint32_t(have));
                std::copy_n(&ad[j * D], D, &batch.action_d[std::size_t(r) * D]);
                batch.action_c[std::size_t(r)] = ac[j];
                batch.reward[std::size_t(r)] = rew[j];
            }
            entropy.push_back(float(L.update(batch.view(), B).entropy_d));
        }
        std::int32_t a[2];
        float x;
        L.act(a, &x, nullptr, obs, 1, hr::ActMode::Deterministic, rng);
        CHECK(a[0] == 2);
        CHECK(a[1] == 1);
        CHECK(std::fabs(x - 0.3f) < 0.1f);
        // each component's temperature holds its own entropy near its ε-greedy target
        double h = 0;
        for (std::size_t k = entropy.size() - 500; k < entropy.size(); k++) h += entropy[k];
        h /= 500;
        CHECK(std::fabs(h - (hr::epsgreedy_entropy(3, 0.1) + hr::epsgreedy_entropy(2, 0.1))) < 0.15);
        REQUIRE(L.alpha_grad().size() == 3);
    }
}

TEST_CASE("a sharded update equals the whole-batch update and its bits do not depend on the threads",
          "[learner][shards]") {
    for (const Rep& rep : representations()) {
        INFO(rep.name);
        // double: 1, 2 and 3 shards give the same parameters to rounding (rows 4 = 2 + 2 = 1 + 1 + 2)
        std::vector<std::vector<double>> params;
        for (int shards : {1, 2, 3}) {
            auto cfg = tiny_config(rep);
            cfg.update_shards = shards;
            cfg.grad_clip = 0.5f;
            hr::LearnerT<double> L(cfg);
            const auto batch = random_batch<double>(4, 3, L.layout(), 21);
            for (int k = 0; k < 3; k++) L.update(batch.view(), 4);
            std::vector<double> p(L.actor_params(), L.actor_params() + L.actor_size());
            p.insert(p.end(), L.critic_params(), L.critic_params() + L.critic_size());
            p.push_back(L.alpha_d());
            p.push_back(L.alpha_c());
            params.push_back(p);
        }
        for (std::size_t s = 1; s < params.size(); s++) {
            double worst = 0;
            for (std::size_t i = 0; i < params[0].size(); i++)
                worst = std::max(worst, std::fabs(params[s][i] - params[0][i]));
            CHECK(worst <= 1e-12);
        }
        // float, 2 shards: the same bits on one thread and on two
        std::string ref;
        for (int threads : {1, 2}) {
            tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
            auto cfg = tiny_config(rep);
            cfg.update_shards = 2;
            hr::Learner L(cfg);
            const auto batch = random_batch<float>(4, 3, L.layout(), 22);
            for (int k = 0; k < 4; k++) L.update(batch.view(), 4);
            if (ref.empty())
                ref = L.save_state();
            else
                REQUIRE(L.save_state() == ref);
        }
    }
}

TEST_CASE("the critic loss with staged returns matches finite differences and the target by hand",
          "[learner][fd][staging]") {
    const std::vector<Rep> reps = representations();
    for (int which : {4, 10})  // parameterised (case 5), and three discrete components with a 2-D aim
        for (hr::ReturnEntropy mode :
             {hr::ReturnEntropy::Update, hr::ReturnEntropy::Collect, hr::ReturnEntropy::None}) {
            const Rep& rep = reps[std::size_t(which)];
            INFO(rep.name << ", entropy mode " << int(mode));
            hr::LearnerConfig cfg = tiny_config(rep);
            cfg.mc_beta = 0.3;
            cfg.return_entropy = mode;
            hr::LearnerT<double> L(cfg);
            const int B = 3, C = L.layout().C;
            auto batch = random_batch<double>(B, 3, L.layout(), 200);
            const auto disc = ht::random_vec<double>(std::size_t(B), 210, 0.1, 0.9);
            const auto pd = ht::random_vec<double>(std::size_t(B), 211),
                       pc = ht::random_vec<double>(std::size_t(B), 212);
            const auto G = ht::random_vec<double>(std::size_t(B), 213, -3, 3);
            const auto Pd = ht::random_vec<double>(std::size_t(B), 214),
                       Pc = ht::random_vec<double>(std::size_t(B), 215);
            hr::LearnerBatch<double> v = batch.view();
            v.ret = {disc.data(), pd.data(), pc.data(), G.data(), Pd.data(), Pc.data()};
            const auto eps = ht::random_vec<double>(std::size_t(B) * std::max(C, 1), 300);
            L.critic_grads(v, B, eps.data());
            std::vector<double> gc(L.critic_grad(), L.critic_grad() + L.critic_size());
            auto critic_loss = [&] { return L.critic_grads(v, B, eps.data()); };
            require_fd_composite(critic_loss, L.critic_params(), gc.data(), L.critic_size(),
                                 "staged critic loss");
            // the target it regresses to: y = β(G − w·P) + (1 − β)(c r − w·p + γ^m V̄(s')), V̄ from soft_values
            std::vector<double> vbar(static_cast<std::size_t>(B));
            L.soft_values(vbar.data(), v.next_obs, B, eps.data());
            double wd = 0, wc = 0;
            L.penalty_weights(&wd, &wc);
            const double ad = mode == hr::ReturnEntropy::Update    ? L.alpha_d()
                              : mode == hr::ReturnEntropy::Collect ? 1
                                                                   : 0;
            CHECK(wd == ad);
            std::vector<double> y(static_cast<std::size_t>(B));
            hr::staged_targets(y.data(), v.reward, v.terminated, vbar.data(), v.ret, cfg.reward_scale, wd, wc,
                               0.3, B);
            for (int b = 0; b < B; b++) {
                const std::size_t i = std::size_t(b);
                const double y1 = cfg.reward_scale * v.reward[i] - wd * pd[i] - wc * pc[i] +
                                  (v.terminated[i] ? 0.0 : disc[i] * vbar[i]);
                CHECK(y[i] == Approx(0.3 * (G[i] - wd * Pd[i] - wc * Pc[i]) + 0.7 * y1).epsilon(1e-14));
            }
        }
}

TEST_CASE("MP-DQN's initial parameter policy and the annealed discrete target", "[learner]") {
    hr::LearnerConfig cfg = bandit_config(4);
    cfg.init_params = {-0.8, -0.9722, 0.8605};
    hr::Learner L(cfg);
    // every state starts at the given normalised parameters
    const auto obs = ht::random_vec<float>(16 * 2, 7, -3, 3);
    std::vector<std::int32_t> ad(16);
    std::vector<float> b(16 * 3);
    hr::RngStream rng(1, 1);
    L.act(ad.data(), b.data(), nullptr, obs.data(), 16, hr::ActMode::Deterministic, rng);
    for (int r = 0; r < 16; r++)
        for (int j = 0; j < 3; j++)
            CHECK(b[std::size_t(r * 3 + j)] == Approx(cfg.init_params[std::size_t(j)]).margin(1e-6));
    hr::LearnerConfig wrong = cfg;
    wrong.init_params = {0.5};
    REQUIRE_THROWS_WITH(hr::Learner(wrong), Catch::Matchers::Contains("init_params has 1 values for 3"));
    wrong.init_params = {0.5, 1.0, 0.0};
    REQUIRE_THROWS_WITH(hr::Learner(wrong), Catch::Matchers::Contains("init_params"));

    // ε falls linearly from 0.5 to 0.1 over 10 updates, then stays
    hr::LearnerConfig an = bandit_config(4);
    an.target_entropy_d_eps = 0.1;
    an.target_entropy_d_eps_start = 0.5;
    an.entropy_anneal_updates = 10;
    hr::Learner A(an);
    CHECK(A.target_entropy_d() == Approx(hr::epsgreedy_entropy(3, 0.5)));
    auto data = random_batch<float>(8, 2, A.layout(), 40);
    for (int u = 0; u < 6; u++) A.update(data.view(), 8);
    // the sixth update (u = 5) used ε = 0.1 + 0.4 · (1 − 5/10) = 0.3
    CHECK(A.target_entropy_d() == Approx(hr::epsgreedy_entropy(3, 0.3)));
    // a learner loaded from that state reports the same target before its first update
    hr::Learner B(an);
    B.load_state(A.save_state());
    CHECK(B.target_entropy_d() == A.target_entropy_d());
    for (int u = 0; u < 10; u++) A.update(data.view(), 8);
    CHECK(A.target_entropy_d() == Approx(hr::epsgreedy_entropy(3, 0.1)));
}

TEST_CASE("periodic resets redraw only the last layers, and the targets take them", "[learner][reset]") {
    hr::LearnerConfig a = bandit_config(6), b = a;
    a.reset_every = 3;
    hr::Learner A(a), B(b);
    auto data = random_batch<float>(8, 2, A.layout(), 41);
    for (int u = 0; u < 3; u++) {
        A.update(data.view(), 8);
        B.update(data.view(), 8);
    }
    // three identical updates, then A's reset: the first layer is B's, the last layer is not
    const hn::Mlp& an = A.policy().net;
    const std::size_t w0 = an.w[0], b0 = an.b[0], wl = an.w[std::size_t(an.layers() - 1)];
    for (std::size_t k = w0; k < b0; k++) REQUIRE(A.actor_params()[k] == B.actor_params()[k]);
    int same = 0;
    for (std::size_t k = wl; k < an.end; k++) same += A.actor_params()[k] == B.actor_params()[k];
    CHECK(same < int(an.end - wl) / 10);
    const hn::Mlp& q = A.critic().q[0];
    const std::size_t ql = q.w[std::size_t(q.layers() - 1)];
    for (std::size_t k = ql; k < q.end; k++) REQUIRE(A.target_params()[k] == A.critic_params()[k]);
    for (std::size_t k = q.w[0]; k < q.b[0]; k++) REQUIRE(A.critic_params()[k] == B.critic_params()[k]);
    // the reset is a function of (seed, update count): a second run gives the same bits
    hr::Learner A2(a);
    for (int u = 0; u < 5; u++) {
        A2.update(data.view(), 8);
        if (u >= 3) A.update(data.view(), 8);
    }
    CHECK(A2.save_state() == A.save_state());
}

TEST_CASE("critics with layer norm: the full critic and actor losses match finite differences",
          "[learner][fd][layer_norm]") {
    const std::vector<Rep> reps = representations();
    for (int which : {4, 6}) {  // parameterised (multi-pass), and discrete with an independent aim
        const Rep& rep = reps[std::size_t(which)];
        INFO(rep.name);
        hr::LearnerConfig cfg = tiny_config(rep);
        cfg.critic_layer_norm = true;
        hr::LearnerT<double> L(cfg);
        require_losses_fd(L);
    }
}

TEST_CASE("reset_count limits periodic resets to the first ones", "[learner][reset]") {
    hr::LearnerConfig once = bandit_config(8), always = once;
    once.reset_every = always.reset_every = 3;
    once.reset_count = 1;
    hr::Learner A(once), B(always);
    auto data = random_batch<float>(8, 2, A.layout(), 43);
    for (int u = 0; u < 5; u++) {
        A.update(data.view(), 8);
        B.update(data.view(), 8);
    }
    // both reset after update 3; only B resets again after update 6
    REQUIRE(A.save_state() == B.save_state());
    A.update(data.view(), 8);
    B.update(data.view(), 8);
    CHECK(A.save_state() != B.save_state());
    // B's last layer is a fresh draw, A's the trained one
    const hn::Mlp& an = A.policy().net;
    const std::size_t wl = an.w[std::size_t(an.layers() - 1)];
    int same = 0;
    for (std::size_t k = wl; k < an.end; k++) same += A.actor_params()[k] == B.actor_params()[k];
    CHECK(same < int(an.end - wl) / 10);
}

TEST_CASE("critic ensembles: finite differences, the subset's min, resume and no allocation",
          "[learner][fd][ensemble]") {
    const std::vector<Rep> reps = representations();
    // parameterised (multi-pass), mixed, case 6 joint and factored; min and mean actors
    for (int which : {4, 6, 7, 8})
        for (auto actor : {hr::CriticActor::Min, hr::CriticActor::Mean}) {
            const Rep& rep = reps[std::size_t(which)];
            INFO(rep.name << (actor == hr::CriticActor::Mean ? ", mean" : ", min"));
            hr::LearnerConfig cfg = tiny_config(rep);
            cfg.critics = 4;
            cfg.critic_subset = 2;
            cfg.critic_actor = actor;
            hr::LearnerT<double> L(cfg);
            REQUIRE(L.critic().q.size() == 4);
            const std::vector<double> gc = require_losses_fd(L);
            // every member is regressed: each one's block has gradient
            for (const hn::Mlp& q : L.critic().q) {
                double s = 0;
                for (std::size_t j = q.begin; j < q.end; j++) s += std::fabs(gc[j]);
                CHECK(s > 0.0);
            }
        }

    SECTION("the target's min over a subset is at least the min over every member") {
        // the members' initialisation does not depend on the subset, so before any update two
        // learners hold the same critics; V̄ is increasing in the min, and a subset's min ≥ the whole's
        hr::LearnerConfig all = tiny_config(reps[4]);
        all.critics = all.critic_subset = 5;
        hr::LearnerConfig sub = all;
        sub.critic_subset = 2;
        hr::LearnerT<double> A(all), S(sub);
        const int B = 4;
        const auto obs = ht::random_vec<double>(std::size_t(B) * 3, 21);
        const auto eps = ht::random_vec<double>(std::size_t(B) * std::max(A.layout().C, 1), 22);
        std::vector<double> va(B), vs(B);
        A.soft_values(va.data(), obs.data(), B, eps.data());
        S.soft_values(vs.data(), obs.data(), B, eps.data());
        int strict = 0;
        for (int b = 0; b < B; b++) {
            CHECK(vs[std::size_t(b)] >= va[std::size_t(b)]);
            strict += vs[std::size_t(b)] > va[std::size_t(b)];
        }
        CHECK(strict > 0);
        // one member: its own values, no min
        hr::LearnerConfig one = all;
        one.critics = 1;
        one.critic_subset = 2;  // min(subset, critics)
        hr::LearnerT<double> O(one);
        O.soft_values(vs.data(), obs.data(), B, eps.data());
        for (int b = 0; b < B; b++) CHECK(std::isfinite(vs[std::size_t(b)]));
    }

    SECTION("the subsets: distinct, sorted, a pure function of (seed, update), every member as often") {
        const int N = 10, M = 2, U = 20000;
        std::vector<int> count(N, 0), first(M), again(M);
        int changed = 0;
        for (int u = 0; u < U; u++) {
            std::vector<int> s(M);
            hr::critic_subset_draw(s.data(), 7, std::uint64_t(u), N, M);
            for (int j = 0; j < M; j++) {
                REQUIRE(s[std::size_t(j)] >= 0);
                REQUIRE(s[std::size_t(j)] < N);
                if (j > 0) REQUIRE(s[std::size_t(j)] > s[std::size_t(j) - 1]);
                count[std::size_t(s[std::size_t(j)])]++;
            }
            if (u == 0) first = s;
            changed += s != first;
        }
        hr::critic_subset_draw(again.data(), 7, 0, N, M);
        REQUIRE(again == first);
        CHECK(changed > U / 2);
        // another seed, other subsets
        int differ = 0;
        for (int u = 0; u < 20; u++) {
            hr::critic_subset_draw(first.data(), 7, std::uint64_t(u), N, M);
            hr::critic_subset_draw(again.data(), 8, std::uint64_t(u), N, M);
            differ += first != again;
        }
        CHECK(differ > 10);
        // each member is drawn M/N of the time: 4000 of 20,000, binomial sd ≈ 57
        for (int c : count) CHECK(std::abs(c - U * M / N) < 300);
        // the whole ensemble: 0 … N−1
        std::vector<int> whole(N);
        hr::critic_subset_draw(whole.data(), 7, 3, N, N);
        for (int j = 0; j < N; j++) REQUIRE(whole[std::size_t(j)] == j);
    }

    SECTION("same bits on rerun and after save and load, and no allocation") {
        auto cfg = tiny_config(reps[4]);
        cfg.hidden_act = hsac::kernels::Act::Relu;
        cfg.critics = 6;
        cfg.critic_subset = 2;
        cfg.critic_actor = hr::CriticActor::Mean;
        hr::Learner a(cfg), b(cfg);
        const auto batch = random_batch<float>(4, 3, a.layout(), 11);
        for (int k = 0; k < 7; k++) {
            a.update(batch.view(), 4);
            b.update(batch.view(), 4);
        }
        REQUIRE(std::memcmp(a.critic_params(), b.critic_params(), a.critic_size() * sizeof(float)) == 0);
        require_resume_without_allocation(a, cfg, batch, 5);
        // another ensemble size is another parameter block: refused by shape
        auto other = cfg;
        other.critics = 4;
        hr::Learner d(other);
        REQUIRE_THROWS_WITH(d.load_state(a.save_state()), Catch::Matchers::Contains("learner state"));
    }

    SECTION("config errors name the keys") {
        auto cfg = tiny_config(reps[0]);
        cfg.critics = 0;
        REQUIRE_THROWS_WITH(hr::Learner(cfg), Catch::Matchers::Contains("critics"));
        cfg.critics = 33;
        REQUIRE_THROWS_WITH(hr::Learner(cfg), Catch::Matchers::Contains("critics"));
        cfg = tiny_config(reps[0]);
        cfg.critic_subset = 0;
        REQUIRE_THROWS_WITH(hr::Learner(cfg), Catch::Matchers::Contains("critic_subset"));
    }
}

TEST_CASE("precision=bf16: the bandit is learned, same bits on rerun and resume, no allocation",
          "[learner][bf16]") {
    if (!hsac::kernels::dense_bf16_available()) {
        // the learner falls back to FP32 and says why
        hr::Learner L(bandit_config(1, hr::Precision::Bf16));
        REQUIRE_FALSE(L.bf16());
        REQUIRE_THAT(L.precision_note(), Catch::Matchers::Contains("this run uses FP32"));
        WARN("AVX512-BF16 not available here: " << L.precision_note());
        return;
    }
    SECTION("the one-step hybrid bandit, as in FP32") {
        for (std::uint64_t seed : {1, 2}) {
            CAPTURE(seed);
            BanditRun run(seed, 3000, hr::Precision::Bf16);
            REQUIRE(run.learner.bf16());
            REQUIRE(run.learner.precision_note().empty());
            check_bandit_learned(run);
        }
    }
    SECTION("determinism, save and load, other bits than FP32, no allocation") {
        const std::vector<Rep> reps = representations();
        for (int which : {4, 6, 7}) {  // multi-pass parameterised, mixed, case 6
            const Rep& rep = reps[std::size_t(which)];
            INFO(rep.name);
            auto cfg = tiny_config(rep);
            cfg.hidden_act = hsac::kernels::Act::Relu;
            cfg.actor_hidden = {40};
            cfg.critic_hidden = {33, 17};
            cfg.critics = 3;
            cfg.update_shards = 2;
            auto f32 = cfg;
            cfg.precision = hr::Precision::Bf16;
            hr::Learner a(cfg), b(cfg), f(f32);
            const auto batch = random_batch<float>(4, 3, a.layout(), 11);
            for (int k = 0; k < 6; k++) {
                a.update(batch.view(), 4);
                b.update(batch.view(), 4);
                f.update(batch.view(), 4);
            }
            REQUIRE(a.save_state() == b.save_state());
            REQUIRE(std::memcmp(a.critic_params(), f.critic_params(), a.critic_size() * sizeof(float)) != 0);
            require_resume_without_allocation(a, cfg, batch, 4);
            std::vector<std::int32_t> ad(std::size_t(4) * std::max(a.layout().D, 1));
            std::vector<float> bb(std::size_t(4) * std::max(a.layout().C, 1));
            hsac::rl::RngStream rng(1, 1);
            // acting stays FP32: the same action as an FP32 learner holding the same parameters
            hr::Learner fa(f32);
            fa.load_state(a.save_state());
            std::vector<std::int32_t> ad2(ad.size());
            std::vector<float> bb2(bb.size());
            a.act(ad.data(), bb.data(), nullptr, batch.obs.data(), 4, hr::ActMode::Deterministic, rng);
            fa.act(ad2.data(), bb2.data(), nullptr, batch.obs.data(), 4, hr::ActMode::Deterministic, rng);
            REQUIRE(ad == ad2);
            REQUIRE(bb == bb2);
        }
    }
    SECTION("config errors") {
        auto cfg = bandit_config(1, hr::Precision::Bf16);
        cfg.critic_layer_norm = true;
        REQUIRE_THROWS_WITH(hr::Learner(cfg), Catch::Matchers::Contains("critic_layer_norm"));
        REQUIRE_THROWS_WITH(hr::LearnerT<double>(bandit_config(1, hr::Precision::Bf16)),
                            Catch::Matchers::Contains("only in the float learner"));
    }
}

TEST_CASE("the learning-rate schedule: constant, then linear to lr_final, then level", "[learner]") {
    // lr_final 0: the networks stop moving once the schedule has reached its end
    hr::LearnerConfig c = bandit_config(4);
    c.lr_decay_start = 2;
    c.lr_decay_updates = 2;
    c.lr_final = 0;
    hr::Learner A(c);
    auto data = random_batch<float>(8, 2, A.layout(), 42);
    std::vector<std::vector<float>> actor, critic;
    for (int u = 0; u < 6; u++) {
        actor.emplace_back(A.actor_params(), A.actor_params() + A.policy().net.end);
        critic.emplace_back(A.critic_params(), A.critic_params() + A.critic().q.back().end);
        A.update(data.view(), 8);
    }
    actor.emplace_back(A.actor_params(), A.actor_params() + A.policy().net.end);
    critic.emplace_back(A.critic_params(), A.critic_params() + A.critic().q.back().end);
    // updates 0-2 at the full rate (u = 2 is the schedule's start), u = 3 at half, u ≥ 4 at zero
    for (int u = 0; u < 4; u++) {
        CHECK(actor[std::size_t(u + 1)] != actor[std::size_t(u)]);
        CHECK(critic[std::size_t(u + 1)] != critic[std::size_t(u)]);
    }
    for (int u = 4; u < 6; u++) {
        CHECK(actor[std::size_t(u + 1)] == actor[std::size_t(u)]);
        CHECK(critic[std::size_t(u + 1)] == critic[std::size_t(u)]);
    }
    // before its start the schedule gives the constant rate's bits
    hr::LearnerConfig k = bandit_config(4);
    hr::Learner K(k), S(c);
    for (int u = 0; u < 3; u++) {
        K.update(data.view(), 8);
        S.update(data.view(), 8);
    }
    CHECK(K.save_state() == S.save_state());
    // the middle of the ramp (u = 3: half the rate) is exactly a constant learner at half the rate
    hr::LearnerConfig half = k;
    half.lr_actor = k.lr_actor * 0.5f;
    half.lr_critic = k.lr_critic * 0.5f;
    hr::Learner H(half), M(c);
    H.load_state(S.save_state());
    M.load_state(S.save_state());
    H.update(data.view(), 8);
    M.update(data.view(), 8);
    CHECK(H.save_state() == M.save_state());
    // and it is part of the state only through the update count: a loaded learner follows it
    hr::Learner R(c);
    R.load_state(S.save_state());
    for (int u = 0; u < 3; u++) {
        R.update(data.view(), 8);
        S.update(data.view(), 8);
    }
    CHECK(R.save_state() == S.save_state());
    hr::LearnerConfig bad = c;
    bad.lr_final = 1.5;
    REQUIRE_THROWS_WITH(hr::Learner(bad), Catch::Matchers::Contains("lr_final"));
}

TEST_CASE("actor_ema: an averaged actor that changes no training bits, follows its recursion and resumes",
          "[learner][ema]") {
    auto base = tiny_config(representations()[4]);
    base.hidden_act = hsac::kernels::Act::Relu;
    base.actor_hidden = {128, 64};  // over 8,192 parameters: the average's update runs in parallel ranges
    base.max_batch = 4;
    base.policy_delay = 2;  // the average moves on actor steps only
    base.update_shards = 2;
    auto cfg = base;
    cfg.actor_ema = 0.1;
    hr::Learner off(base), on(cfg);
    const std::size_t n = on.actor_size();
    REQUIRE(off.policy_params() == off.actor_params());
    REQUIRE(on.policy_params() != on.actor_params());
    REQUIRE(std::memcmp(on.policy_params(), on.actor_params(), n * sizeof(float)) == 0);

    const auto batch = random_batch<float>(4, 3, on.layout(), 31);
    std::vector<double> avg(on.policy_params(), on.policy_params() + n);
    int actor_steps = 0;
    for (int k = 0; k < 7; k++) {
        off.update(batch.view(), 4);
        const auto st = on.update(batch.view(), 4);
        if (st.actor_stepped) {
            actor_steps++;
            for (std::size_t i = 0; i < n; i++) avg[i] = 0.9 * avg[i] + 0.1 * double(on.actor_params()[i]);
        }
    }
    REQUIRE(actor_steps == 4);
    // training is untouched: the same actor, critics and targets as without the average
    REQUIRE(std::memcmp(off.actor_params(), on.actor_params(), n * sizeof(float)) == 0);
    REQUIRE(std::memcmp(off.critic_params(), on.critic_params(), on.critic_size() * sizeof(float)) == 0);
    REQUIRE(std::memcmp(off.target_params(), on.target_params(), on.critic_size() * sizeof(float)) == 0);
    double worst = 0, moved = 0;
    for (std::size_t i = 0; i < n; i++) {
        worst = std::max(worst, std::fabs(double(on.policy_params()[i]) - avg[i]));
        moved = std::max(moved, std::fabs(double(on.policy_params()[i]) - double(on.actor_params()[i])));
    }
    CHECK(worst <= 1e-6);
    CHECK(moved > 1e-4);  // the average lags the actor

    // the average is state: it resumes bit for bit, without allocating in the updates
    hr::Learner back(cfg);
    back.load_state(on.save_state());
    REQUIRE(std::memcmp(back.policy_params(), on.policy_params(), n * sizeof(float)) == 0);
    require_resume_without_allocation(on, cfg, batch, 3);

    // a blob of a run without the average, or with it, is refused by the other kind, which stays as it was
    const std::vector<float> before(back.policy_params(), back.policy_params() + n);
    REQUIRE_THROWS_WITH(back.load_state(off.save_state()), Catch::Matchers::Contains("averaged actor"));
    REQUIRE(std::memcmp(before.data(), back.policy_params(), n * sizeof(float)) == 0);
    REQUIRE_THROWS_WITH(off.load_state(on.save_state()), Catch::Matchers::Contains("actor_ema 0"));

    // rate 1: the average is the actor after every actor step
    cfg.actor_ema = 1.0;
    hr::Learner one(cfg);
    for (int k = 0; k < 4; k++) one.update(batch.view(), 4);
    REQUIRE(std::memcmp(one.policy_params(), one.actor_params(), n * sizeof(float)) == 0);

    // a periodic reset gives the average the actor's new last layer; the earlier layers stay averaged
    cfg.actor_ema = 0.1;
    cfg.reset_every = 3;
    cfg.reset_layers = 1;
    cfg.policy_delay = 1;
    hr::Learner reset(cfg);
    for (int k = 0; k < 3; k++) reset.update(batch.view(), 4);
    const hn::Mlp& net = reset.policy().net;
    const int last = net.layers() - 1;
    const std::size_t w0 = std::size_t(net.w[std::size_t(last)]),
                      nw = std::size_t(net.dims[std::size_t(last)]) *
                           std::size_t(net.dims[std::size_t(last) + 1]),
                      b0 = std::size_t(net.b[std::size_t(last)]),
                      nb = std::size_t(net.dims[std::size_t(last) + 1]);
    REQUIRE(std::memcmp(reset.policy_params() + w0, reset.actor_params() + w0, nw * sizeof(float)) == 0);
    REQUIRE(std::memcmp(reset.policy_params() + b0, reset.actor_params() + b0, nb * sizeof(float)) == 0);
    REQUIRE(std::memcmp(reset.policy_params(), reset.actor_params(),
                        std::size_t(net.w[0] + 8) * sizeof(float)) != 0);

    for (double bad : {-0.1, 1.5, std::nan("")}) {
        cfg.actor_ema = bad;
        REQUIRE_THROWS_WITH(hr::Learner(cfg), Catch::Matchers::Contains("actor_ema"));
    }
}
