#include "apps/policy_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "apps/cli.h"
#include "apps/env_adapter.h"
#include "apps/run_wiring.h"
#include "nn/mlp.h"
#include "nn/policy.h"
#include "rl/evaluate.h"
#include "rl/rng.h"

namespace hsac::apps {

namespace {

// the policy of a file as an env suite's actor, pre-packed: deterministic actions (argmax, mean), in
// which each row acts as it would alone, or sampled ones with every call's normals and uniforms drawn
// in turn from one stream of the seed (eps (n, C), then u (D, n) component-major), so a row's draws
// depend on its position and on how many items the suite drives together (the same selector and seed
// give the same bits; another selector draws otherwise for the same path)
constexpr std::uint64_t kStreamSuite = 78;

struct SuiteActor {
    const nn::Policy* pol;
    const float* params;
    std::vector<float> packed;
    nn::PolicyCache<float> cache;
    int rows = 0;
    bool stochastic = false;
    rl::RngStream rng{0, kStreamSuite};
    std::vector<float> eps, uni;

    static void act(void* ctx, int n, const float* obs, std::int32_t* ad, float* ac) {
        auto& a = *static_cast<SuiteActor*>(ctx);
        const int C = a.pol->lay.C, D = a.pol->lay.D;
        if (n > a.rows) {
            a.cache = nn::policy_cache_create<float>(*a.pol, n);
            a.eps.resize(std::size_t(n) * std::size_t(C));
            a.uni.resize(std::size_t(n) * std::size_t(D));
            a.rows = n;
        }
        const float *e = nullptr, *u = nullptr;
        if (a.stochastic) {
            rl::rng_fill_normals(a.eps.data(), std::size_t(n) * std::size_t(C), a.rng);
            for (std::size_t i = 0; i < std::size_t(n) * std::size_t(D); i++)
                a.uni[i] = a.rng.uniform_float();
            e = C > 0 ? a.eps.data() : nullptr;
            u = D > 0 ? a.uni.data() : nullptr;
        }
        nn::policy_act(ad, nullptr, a.cache, obs, e, u, a.params, *a.pol, n, a.packed.data());
        if (C > 0) std::copy(a.cache.b, a.cache.b + std::size_t(n) * std::size_t(C), ac);
        if (D == 0) std::fill(ad, ad + n, 0);
    }
};

}  // namespace

nn::PolicyFile policy_of_trainer(const RunConfig& cfg, rl::Trainer& trainer) {
    rl::Learner& learner = trainer.learner();
    nn::PolicyFile f;
    f.env = cfg.env;
    f.eval.envs = cfg.trainer.eval_envs;
    f.eval.episodes = cfg.trainer.final_eval_episodes;
    f.eval.seed = rl::evaluation_seed(cfg.seed, trainer.env_steps());
    f.spec = learner.policy().spec;
    // the averaged actor when the run keeps one (actor_ema), as the run's evaluations read
    f.params.assign(learner.policy_params(), learner.policy_params() + learner.actor_size());
    const nlohmann::json j = config_to_json(cfg);
    if (j.contains("env_options")) f.env_options = j["env_options"].dump();
    return f;
}

nn::PolicyFile policy_of_checkpoint(const std::string& path, std::int64_t& env_steps) {
    std::string state;
    const RunConfig cfg = checkpoint_load(path, state);
    auto trainer = trainer_create(cfg);
    try {
        trainer->load_state(state);
    } catch (const std::exception& e) {
        throw UsageError("checkpoint '" + path + "': " + e.what());
    }
    env_steps = trainer->env_steps();
    return policy_of_trainer(cfg, *trainer);
}

const envs::EnvInfo& policy_env(const nn::PolicyFile& f) {
    const envs::EnvInfo& env = env_info(f.env);
    const nn::ActionSpace want = env_action_space(env, 0);
    bool same = f.spec.obs == env.spec->obs_dim && f.spec.space.discrete == want.discrete &&
                f.spec.space.continuous.size() == want.continuous.size();
    for (std::size_t j = 0; same && j < want.continuous.size(); j++) {
        const nn::ContinuousComponent &a = f.spec.space.continuous[j], &b = want.continuous[j];
        same = a.dims == b.dims && a.mode == b.mode && a.discrete == b.discrete && a.action == b.action;
    }
    if (!same)
        throw UsageError("policy file: its observation or action space is not that of env '" + f.env + "' (" +
                         nn::action_space_describe(f.spec.space) + ")");
    return env;
}

std::vector<double> policy_env_options(const nn::PolicyFile& f) {
    RunConfig c;
    c.env = f.env;
    c.env_options = env_option_defaults(f.env);
    if (f.env_options.empty()) return c.env_options;
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(f.env_options);
    } catch (const std::exception& e) {
        throw UsageError(std::string("policy file: field 'env_options' is not JSON: ") + e.what());
    }
    config_apply_json(c, nlohmann::json{{"env_options", j}}, "policy file");
    return c.env_options;
}

envs::EnvSuiteReport suite_run(const nn::PolicyFile& f, const std::string& which, const std::string& what,
                               std::optional<std::uint64_t> stochastic_seed) {
    const envs::EnvInfo& env = policy_env(f);
    if (!env.suite) throw UsageError(what + ": env '" + f.env + "' has no held-out evaluation suite");
    nn::ParamLayout layout;
    const nn::Policy pol = nn::policy_layout(layout, f.spec);
    SuiteActor a{&pol, f.params.data(), std::vector<float>(nn::mlp_packed_size(pol.net)), {}, 0};
    nn::mlp_pack(a.packed.data(), f.params.data(), pol.net);
    if (stochastic_seed) {
        a.stochastic = true;
        a.rng = rl::RngStream(*stochastic_seed, kStreamSuite);
    }
    try {
        return env.suite->run(which, envs::EnvActor{&a, &SuiteActor::act}, policy_env_options(f));
    } catch (const std::invalid_argument& e) {
        throw UsageError(what + ": " + e.what());
    }
}

nlohmann::json suite_summary_json(const envs::EnvSuiteReport& rep, const std::string& which) {
    nlohmann::json j = {{"paths", which}};
    for (const auto& [k, v] : rep.summary)
        j[k] = std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
    return j;
}

std::string suite_summary_text(const envs::EnvSuiteReport& rep) {
    std::string text;
    char b[64];
    for (const auto& [k, v] : rep.summary) {
        if (std::isnan(v))
            std::snprintf(b, sizeof b, "n/a");
        else
            std::snprintf(b, sizeof b, "%.4g", v);
        text += " " + k + " " + b;
    }
    return text;
}

}  // namespace hsac::apps
