#include "apps/run_wiring.h"

#include <exception>

#include "apps/cli.h"
#include "apps/env_adapter.h"
#include "nn/blob.h"
#include "run/checkpoint.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

std::unique_ptr<rl::Trainer> trainer_create(const RunConfig& cfg) {
    return trainer_create(cfg,
                          env_create(env_info(cfg.env), cfg.trainer.num_envs, cfg.seed, cfg.env_options));
}

std::unique_ptr<rl::Trainer> trainer_create(const RunConfig& cfg, std::unique_ptr<rl::BatchEnv> train_env) {
    const envs::EnvInfo& env = env_info(cfg.env);
    const std::vector<double> options = cfg.env_options;
    return std::make_unique<rl::Trainer>(
        cfg.learner, cfg.trainer, std::move(train_env),
        [&env, options](std::uint64_t seed, int n) { return env_create(env, n, seed, options); });
}

std::string checkpoint_blob(const RunConfig& cfg, const std::string& trainer_state) {
    return run::checkpoint_encode({config_to_json(cfg).dump(), trainer_state});
}

std::string checkpoint_blob(const RunConfig& cfg, const rl::Trainer& trainer) {
    return run::checkpoint_encode_with(config_to_json(cfg).dump(),
                                       [&](nn::BlobWriter& w) { trainer.save_state_to(w); });
}

RunConfig checkpoint_load(const std::string& path, std::string& trainer_state) {
    // InputError (a usage error: exit 2) naming the file when it is unreadable or damaged
    const run::Checkpoint ckpt = run::checkpoint_read(path);
    RunConfig cfg = config_from_text(ckpt.config_json, "checkpoint '" + path + "' config");
    trainer_state = ckpt.trainer_state;
    return cfg;
}

RunConfig config_from_text(const std::string& text, const std::string& what) {
    RunConfig cfg;
    try {
        const nlohmann::json j = nlohmann::json::parse(text);
        cfg = preset_config(j.at("env").get<std::string>(), j.at("preset").get<std::string>());
        config_apply_json(cfg, j, what);
        config_finalise(cfg);
    } catch (const UsageError&) {
        throw;
    } catch (const std::exception& e) {
        throw UsageError(what + ": " + e.what());
    }
    return cfg;
}

run::MetricsSpec metrics_spec(const RunConfig& cfg, const rl::Learner& learner) {
    run::MetricsSpec s;
    const nn::ActionLayout& lay = learner.layout();
    s.discrete_actions = lay.K;
    s.heads = static_cast<int>(lay.heads.size());
    s.has_success = env_info(cfg.env).success_label != nullptr;
    s.target_entropy_d = learner.target_entropy_d();
    s.target_entropy_c = learner.target_entropy_c();
    s.start_alpha_d = learner.alpha_d();
    s.start_alpha_c = learner.alpha_c();
    s.total_env_steps = cfg.trainer.total_env_steps;
    s.total_episodes = cfg.trainer.total_episodes;
    return s;
}

run::RunInfo run_info(const RunConfig& cfg) {
    return {cfg.env, cfg.preset, cfg.seed, env_info(cfg.env).success_label != nullptr};
}

}  // namespace hsac::apps
