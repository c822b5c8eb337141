// `hsac train` and `hsac eval` (DESIGN.md §4): presets, config file and --set overrides, a run
// directory (config.json, metrics.csv, curve.svg, checkpoints/, summary.json) written atomically,
// a progress line, and resume from the last checkpoint.
#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/env_adapter.h"
#include "apps/plot.h"
#include "apps/train_config.h"
#include "nn/blob.h"
#include "rl/trainer.h"
#include "run/csv.h"
#include "run/files.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

constexpr char kCkptMagic[] = "hsac-checkpoint";
constexpr std::uint32_t kCkptVersion = 1;

std::string checkpoint_blob(const RunConfig& cfg, const std::string& trainer_state) {
    nn::BlobWriter w(kCkptMagic, kCkptVersion);
    w.put_string(config_to_json(cfg).dump());
    w.put_string(trainer_state);
    return w.finish();
}

// reads a checkpoint file: the run configuration and the trainer state
void checkpoint_read(const std::string& path, RunConfig& cfg, std::string& trainer_state) {
    std::string blob;
    try {
        blob = run::read_file(path);
    } catch (const std::runtime_error& e) {
        throw UsageError(e.what());
    }
    try {
        nn::BlobReader rd(blob, kCkptMagic, kCkptVersion, "checkpoint '" + path + "'");
        const nlohmann::json j = nlohmann::json::parse(rd.get_string());
        trainer_state = rd.get_string();
        rd.expect_end();
        cfg = preset_config(j.at("env").get<std::string>(), j.at("preset").get<std::string>());
        config_apply_json(cfg, j, "checkpoint '" + path + "' config");
        config_finalise(cfg);
    } catch (const UsageError&) {
        throw;
    } catch (const std::exception& e) {
        throw UsageError(e.what());
    }
}

std::unique_ptr<rl::Trainer> make_trainer(const RunConfig& cfg) {
    const envs::EnvInfo& env = env_info(cfg.env);
    return std::make_unique<rl::Trainer>(
        cfg.learner, cfg.trainer, env_create(env, cfg.trainer.num_envs, cfg.seed),
        [&env](std::uint64_t seed, int n) { return env_create(env, n, seed); });
}

std::string fmt_g(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.5g", v);
    return b;
}

class RunDir {
public:
    RunDir(std::string dir, const RunConfig& cfg) : dir_(std::move(dir)), cfg_(cfg) {
        success_ = env_info(cfg.env).success_label;
        header_ =
            "env_steps,updates,wall_s,eval_return_mean,eval_return_std,eval_goal_rate,eval_length_mean,"
            "train_return_mean,alpha_d,alpha_c,entropy_d,entropy_c,critic_loss,actor_loss,q_mean,"
            "env_steps_per_s,updates_per_s";
        // the collapse monitor: training choice frequency per discrete action, mean log-std per head
        const nn::ActionLayout lay = nn::action_layout(cfg.learner.space);
        // (component-major; with several components freq_<component>_<action>)
        for (int i = 0; i < lay.D; i++)
            for (int k = 0; k < lay.K[std::size_t(i)]; k++)
                header_.append(",freq_")
                    .append(lay.D > 1 ? std::to_string(i) + "_" : "")
                    .append(std::to_string(k));
        for (std::size_t h = 0; h < lay.heads.size(); h++)
            header_.append(",log_std_").append(std::to_string(h));
    }

    const std::string& dir() const { return dir_; }

    // keeps the rows of an earlier run (resume) up to the checkpoint's env steps
    void load_metrics(std::int64_t up_to) {
        const std::string path = dir_ + "/metrics.csv";
        if (!run::path_exists(path)) return;
        std::istringstream in(run::read_file(path));
        std::string line;
        std::getline(in, line);
        while (std::getline(in, line)) {
            if (line.empty()) continue;
            const double steps = std::strtod(line.c_str(), nullptr);
            if (steps > double(up_to)) continue;
            rows_.push_back(line);
        }
    }

    void on_eval(const rl::TrainMetrics& m) {
        char buf[1024];
        const double w = std::max(m.wall_s, 1e-9);
        std::snprintf(buf, sizeof buf,
                      "%" PRId64 ",%" PRId64
                      ",%.3f,%.6g,%.6g,%s,%.4g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.1f,%.1f",
                      m.env_steps, m.updates, m.wall_s, m.eval.return_mean, m.eval.return_std,
                      success_ ? std::to_string(m.eval.success_rate).c_str() : "", m.eval.length_mean,
                      m.train_return_mean, m.last.alpha_d, m.last.alpha_c, m.last.entropy_d, m.last.entropy_c,
                      m.last.critic_loss, m.last.actor_loss, m.last.q_mean, double(m.env_steps) / w,
                      double(m.updates) / w);
        std::string row = buf;
        for (double f : m.action_freq) row.append(",").append(fmt_g(f));
        for (double l : m.head_log_std) row.append(",").append(fmt_g(l));
        rows_.push_back(row);
        std::string csv = header_ + "\n";
        for (const auto& r : rows_) csv += r + "\n";
        run::atomic_write(dir_ + "/metrics.csv", csv);
        // the panels of `hsac plot`, from the table just written
        const std::string title =
            cfg_.env + ", preset " + cfg_.preset + ", seed " + std::to_string(cfg_.seed);
        run::atomic_write(dir_ + "/curve.svg",
                          plot_run_svg(run::csv_parse(csv, dir_ + "/metrics.csv"), title));
    }

    void on_checkpoint(const std::string& state, std::int64_t steps) {
        run::make_dirs(dir_ + "/checkpoints");
        const std::string blob = checkpoint_blob(cfg_, state);
        const std::string numbered = dir_ + "/checkpoints/ckpt-" + std::to_string(steps) + ".bin";
        run::atomic_write(numbered, blob);
        run::atomic_write(dir_ + "/checkpoints/latest.bin", blob);
        // keep the three newest numbered checkpoints
        written_.push_back(numbered);
        while (written_.size() > 3) {
            std::remove(written_.front().c_str());
            written_.erase(written_.begin());
        }
    }

private:
    std::string dir_;
    RunConfig cfg_;
    const char* success_ = nullptr;  // the env's success metric, if it has one
    std::string header_;
    std::vector<std::string> rows_, written_;
};

// time left at the current rate, to whichever budget (env steps or episodes) is met first
double eta_s(const rl::TrainerConfig& t, const rl::TrainMetrics& m) {
    double done = double(m.env_steps) / double(t.total_env_steps);
    if (t.total_episodes > 0) done = std::max(done, double(m.episodes) / double(t.total_episodes));
    if (done <= 0) return -1;
    return m.wall_s * (1 - std::min(done, 1.0)) / done;
}

nlohmann::json summary_json(const RunConfig& cfg, const rl::TrainMetrics& m) {
    const double w = std::max(m.wall_s, 1e-9);
    nlohmann::json j = {{"env", cfg.env},
                        {"preset", cfg.preset},
                        {"seed", cfg.seed},
                        {"env_steps", m.env_steps},
                        {"episodes", m.episodes},
                        {"updates", m.updates},
                        {"wall_s", m.wall_s},
                        {"env_steps_per_s", double(m.env_steps) / w},
                        {"updates_per_s", double(m.updates) / w},
                        {"eval_episodes", m.eval.episodes},
                        {"eval_return_mean", m.eval.return_mean},
                        {"eval_return_std", m.eval.return_std},
                        {"eval_length_mean", m.eval.length_mean},
                        {"train_return_mean", m.train_return_mean},
                        {"alpha_d", m.last.alpha_d},
                        {"alpha_c", m.last.alpha_c},
                        {"env_s", m.env_s},
                        {"learn_s", m.learn_s},
                        {"eval_s", m.eval_s},
                        {"checkpoint_s", m.ckpt_s},
                        // the training ticks alone (evaluations and checkpoints are serial)
                        {"train_loop_s", std::max(0.0, m.wall_s - m.eval_s - m.ckpt_s)},
                        {"overlap_ratio", (m.env_s + m.learn_s) / w}};
    if (env_info(cfg.env).success_label) j["eval_goal_rate"] = m.eval.success_rate;
    return j;
}

// every --set KEY=VALUE, in order
void apply_sets(RunConfig& cfg, const Args& args) {
    for (const auto& s : args.all("set")) {
        const auto eq = s.find('=');
        if (eq == std::string::npos) throw UsageError("train --set: '" + s + "' is not KEY=VALUE");
        config_set(cfg, s.substr(0, eq), s.substr(eq + 1));
    }
}

}  // namespace

int cmd_train(int argc, char** argv, int first) {
    Args args("train",
              {{"env", "NAME", envs::env_names(), envs::env_default().name},
               {"preset", "NAME",
                "the env's presets (hsac train --help lists them); the first is its default", "default"},
               {"config", "FILE", "JSON object of config keys, applied after the preset"},
               {"set", "KEY=VALUE", "override one config key (see --help-keys)", "", true},
               {"seed", "N", "random seed", "0"},
               {"out", "DIR", "run directory (refused if it holds a run)",
                "runs/<env>-s<seed>[-N], the first free"},
               {"resume", "DIR", "continue the run in DIR from its last checkpoint"},
               {"stop-at", "N", "stop after N env steps (a partial run that --resume continues)"},
               {"quiet", "", "no progress line"},
               {"help-keys", "", "list every config key"},
               {"json", "", "print the summary as one JSON object on the last line"}},
              argc, argv, first);
    if (args.help() || args.flag("help-keys")) {
        if (args.flag("help-keys")) {
            std::printf("config keys (--set KEY=VALUE or a --config JSON object):\n%s",
                        config_keys_help().c_str());
        } else {
            std::printf(
                "%s",
                args.usage("Trains a Hybrid SAC agent. Writes DIR/config.json, metrics.csv, curve.svg,\n"
                           "checkpoints/ and summary.json; --resume DIR continues a run bit-identically.\n\n"
                           "environments:\n" +
                           env_help_lines())
                    .c_str());
        }
        return 0;
    }
    RunConfig cfg;
    std::string dir, resume_state;
    if (args.has("resume")) {
        dir = args.str("resume", "");
        const std::string ckpt = dir + "/checkpoints/latest.bin";
        if (!run::path_exists(ckpt)) throw UsageError("train --resume: no checkpoint at '" + ckpt + "'");
        checkpoint_read(ckpt, cfg, resume_state);
        apply_sets(cfg, args);
        config_finalise(cfg);
    } else {
        cfg = preset_config(args.str("env", envs::env_default().name), args.str("preset", "default"));
        if (args.has("config")) {
            const std::string path = args.str("config", "");
            nlohmann::json j;
            try {
                j = nlohmann::json::parse(run::read_file(path));
            } catch (const std::exception& e) {
                throw UsageError("train --config '" + path + "': " + e.what());
            }
            if (j.contains("env") && j["env"] != cfg.env)
                throw UsageError("train --config '" + path + "': written for env '" + j["env"].dump() +
                                 "', not '" + cfg.env + "'");
            config_apply_json(cfg, j, path);
        }
        apply_sets(cfg, args);
        cfg.seed = std::uint64_t(args.integer("seed", 0, 0, (1LL << 62)));
        config_finalise(cfg);
        dir = args.str("out", "runs/" + cfg.env + "-s" + std::to_string(cfg.seed));
        // the default directory never refuses: a second run takes the next free suffix
        if (!args.has("out"))
            for (int n = 2; run::path_exists(dir + "/checkpoints/latest.bin"); n++)
                dir = "runs/" + cfg.env + "-s" + std::to_string(cfg.seed) + "-" + std::to_string(n);
        if (run::path_exists(dir + "/checkpoints/latest.bin"))
            throw UsageError("train: '" + dir + "' already holds a run (use --resume " + dir +
                             " or another --out)");
        run::make_dirs(dir);
        run::atomic_write(dir + "/config.json", config_to_json(cfg).dump(2) + "\n");
    }
    const bool quiet = args.flag("quiet");
    const std::int64_t stop_at = args.integer("stop-at", 0, 0, (1LL << 62));

    auto trainer = make_trainer(cfg);
    RunDir run(dir, cfg);
    if (!resume_state.empty()) {
        try {
            trainer->load_state(resume_state);
        } catch (const std::exception& e) {
            throw UsageError(std::string("train --resume: ") + e.what());
        }
        run.load_metrics(trainer->env_steps());
        if (!quiet)
            std::fprintf(stderr, "resuming %s at %" PRId64 " env steps\n", dir.c_str(), trainer->env_steps());
    }
    const std::int64_t total = cfg.trainer.total_env_steps;
    const char* success = env_info(cfg.env).success_label;
    rl::TrainerHooks hooks;
    hooks.on_eval = [&](const rl::TrainMetrics& m) { run.on_eval(m); };
    hooks.on_checkpoint = [&](const std::string& s, std::int64_t steps) { run.on_checkpoint(s, steps); };
    if (!quiet)
        hooks.on_progress = [&](const rl::TrainMetrics& m) {
            const double w = std::max(m.wall_s, 1e-9), sps = double(m.env_steps) / w;
            std::string ev = "-";
            if (m.eval.episodes > 0) {
                char b[64];
                if (success)
                    std::snprintf(b, sizeof b, "%s %.3f", success, m.eval.success_rate);
                else
                    std::snprintf(b, sizeof b, "return %.3f", m.eval.return_mean);
                ev = b;
            }
            std::fprintf(stderr,
                         "\r[%s] %" PRId64 "/%" PRId64 " steps  %" PRId64
                         " episodes  %.0f steps/s  %.0f updates/s  eval %s  train %.3f  ETA %s   ",
                         cfg.env.c_str(), m.env_steps, total, m.episodes, sps, double(m.updates) / w,
                         ev.c_str(), m.train_return_mean, fmt_duration(eta_s(cfg.trainer, m)).c_str());
            std::fflush(stderr);
        };
    const rl::TrainMetrics m = trainer->run(hooks, stop_at);
    if (!quiet) std::fprintf(stderr, "\n");
    const nlohmann::json summary = summary_json(cfg, m);
    run::atomic_write(dir + "/summary.json", summary.dump(2) + "\n");
    std::printf("%s: %" PRId64 " env steps, %" PRId64 " updates, %" PRId64
                " episodes in %.1f s (%.0f steps/s, %.0f updates/s)\n",
                cfg.env.c_str(), m.env_steps, m.updates, m.episodes, m.wall_s,
                summary["env_steps_per_s"].get<double>(), summary["updates_per_s"].get<double>());
    if (m.eval.episodes > 0) {
        std::printf("evaluation over %d episodes (%s): return %.4f ± %.4f", m.eval.episodes,
                    cfg.trainer.eval_mode == rl::ActMode::Stochastic ? "stochastic" : "deterministic",
                    m.eval.return_mean, m.eval.return_std);
        if (success) std::printf(", %s %.4f", success, m.eval.success_rate);
        std::printf("\n");
    }
    std::printf("run directory: %s (config.json, metrics.csv, curve.svg, checkpoints/, summary.json)\n",
                dir.c_str());
    if (args.flag("json")) std::printf("%s\n", summary.dump().c_str());
    return 0;
}

int cmd_eval(int argc, char** argv, int first) {
    Args args("eval",
              {{"checkpoint", "PATH", "a checkpoint file (DIR/checkpoints/latest.bin)"},
               {"episodes", "N", "evaluation episodes", "1000"},
               {"seed", "N", "evaluation seed", "12345"},
               {"stochastic", "", "sample actions instead of the deterministic policy"},
               {"json", "", "print one JSON object as the last line"}},
              argc, argv, first);
    if (args.help()) {
        std::printf("%s",
                    args.usage("Evaluates a checkpoint: argmax discrete action, tanh of the mean parameters.")
                        .c_str());
        return 0;
    }
    if (!args.has("checkpoint")) throw UsageError("eval: --checkpoint PATH is required");
    RunConfig cfg;
    std::string state;
    checkpoint_read(args.str("checkpoint", ""), cfg, state);
    if (args.flag("stochastic")) cfg.trainer.eval_mode = rl::ActMode::Stochastic;
    auto trainer = make_trainer(cfg);
    try {
        trainer->load_state(state);
    } catch (const std::exception& e) {
        throw UsageError(std::string("eval: ") + e.what());
    }
    const int episodes = static_cast<int>(args.integer("episodes", 1000, 1, 100000000));
    const std::uint64_t seed = std::uint64_t(args.integer("seed", 12345, 0, (1LL << 62)));
    const rl::EvalResult e = trainer->evaluate(episodes, seed);
    std::printf("%s: %d episodes, return %.4f ± %.4f, length %.2f", cfg.env.c_str(), e.episodes,
                e.return_mean, e.return_std, e.length_mean);
    const char* success = env_info(cfg.env).success_label;
    if (success) std::printf(", %s %.4f", success, e.success_rate);
    std::printf("\n");
    if (args.flag("json")) {
        nlohmann::json j = {{"env", cfg.env},
                            {"episodes", e.episodes},
                            {"eval_return_mean", e.return_mean},
                            {"eval_return_std", e.return_std},
                            {"eval_length_mean", e.length_mean},
                            {"env_steps", trainer->env_steps()}};
        if (success) j["eval_goal_rate"] = e.success_rate;
        std::printf("%s\n", j.dump().c_str());
    }
    return 0;
}

}  // namespace hsac::apps
