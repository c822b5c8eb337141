// `hsac train` and `hsac eval` (DESIGN.md §4): presets, config file and --set overrides, a run
// directory (config.json, metrics.csv, curve.svg, checkpoints/, summary.json) written atomically
// and locked while it trains, a progress line, and resume from the last checkpoint. The files
// themselves are the run library's (run/checkpoint.h, run/metrics.h, run/summary.h).
#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <memory>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/curves.h"
#include "apps/env_adapter.h"
#include "apps/run_wiring.h"
#include "apps/train_config.h"
#include "rl/trainer.h"
#include "run/checkpoint.h"
#include "run/dir_lock.h"
#include "run/files.h"
#include "run/metrics.h"
#include "run/summary.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

// time left at the current rate, to whichever budget (env steps or episodes) is met first
double eta_s(const rl::TrainerConfig& t, const rl::TrainMetrics& m) {
    double done = double(m.env_steps) / double(t.total_env_steps);
    if (t.total_episodes > 0) done = std::max(done, double(m.episodes) / double(t.total_episodes));
    if (done <= 0) return -1;
    return m.wall_s * (1 - std::min(done, 1.0)) / done;
}

// every --set KEY=VALUE, in order
void apply_sets(RunConfig& cfg, const Args& args) {
    for (const auto& s : args.all("set")) {
        const auto eq = s.find('=');
        if (eq == std::string::npos) throw UsageError("train --set: '" + s + "' is not KEY=VALUE");
        config_set(cfg, s.substr(0, eq), s.substr(eq + 1));
    }
}

Args train_args(int argc, char** argv, int first) {
    return Args("train",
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
}

int train_help(const Args& args) {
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

// the run to train: its configuration, its directory (locked) and, when resuming, the state
struct TrainSetup {
    RunConfig cfg;
    std::string dir, resume_state;
    run::DirLock lock;
};

void setup_resume(TrainSetup& s, const Args& args) {
    s.dir = args.str("resume", "");
    const std::string ckpt = run::checkpoint_latest_path(s.dir);
    if (!run::path_exists(ckpt)) throw UsageError("train --resume: no checkpoint at '" + ckpt + "'");
    if (!s.lock.try_lock(s.dir, "train"))
        throw UsageError("train --resume: another hsac train is running in '" + s.dir + "'");
    s.cfg = checkpoint_load(ckpt, s.resume_state);
    apply_sets(s.cfg, args);
    config_finalise(s.cfg);
}

// preset, then --config, then --set, then the seed
RunConfig config_from_flags(const Args& args) {
    RunConfig cfg = preset_config(args.str("env", envs::env_default().name), args.str("preset", "default"));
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
    return cfg;
}

// creates and locks dir; false when another training holds it
bool claim_dir(run::DirLock& lock, const std::string& dir) {
    run::make_dirs(dir);
    return lock.try_lock(dir, "train");
}

void setup_fresh(TrainSetup& s, const Args& args) {
    s.cfg = config_from_flags(args);
    const std::string base = "runs/" + s.cfg.env + "-s" + std::to_string(s.cfg.seed);
    if (args.has("out")) {
        s.dir = args.str("out", "");
        if (!claim_dir(s.lock, s.dir))
            throw UsageError("train: another hsac train is running in '" + s.dir +
                             "' (wait for it or use another --out)");
        if (run::path_exists(run::checkpoint_latest_path(s.dir)))
            throw UsageError("train: '" + s.dir + "' already holds a run (use --resume " + s.dir +
                             " or another --out)");
    } else {
        // the default directory never refuses: a second run takes the next free suffix
        for (int n = 1;; n++) {
            s.dir = n == 1 ? base : base + "-" + std::to_string(n);
            if (run::path_exists(run::checkpoint_latest_path(s.dir))) continue;
            if (claim_dir(s.lock, s.dir) && !run::path_exists(run::checkpoint_latest_path(s.dir))) break;
        }
    }
    run::atomic_write(s.dir + "/config.json", config_to_json(s.cfg).dump(2) + "\n");
}

void print_progress(const RunConfig& cfg, const rl::TrainMetrics& m) {
    const char* success = env_info(cfg.env).success_label;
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
                 cfg.env.c_str(), m.env_steps, cfg.trainer.total_env_steps, m.episodes, sps,
                 double(m.updates) / w, ev.c_str(), m.train_return_mean,
                 fmt_duration(eta_s(cfg.trainer, m)).c_str());
    std::fflush(stderr);
}

void print_result(const RunConfig& cfg, const std::string& dir, const rl::TrainMetrics& m,
                  const nlohmann::json& summary) {
    const char* success = env_info(cfg.env).success_label;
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
}

}  // namespace

int cmd_train(int argc, char** argv, int first) {
    const Args args = train_args(argc, argv, first);
    if (args.help() || args.flag("help-keys")) return train_help(args);
    TrainSetup s;
    if (args.has("resume")) {
        setup_resume(s, args);
    } else {
        setup_fresh(s, args);
    }
    const RunConfig& cfg = s.cfg;
    const bool quiet = args.flag("quiet");
    const std::int64_t stop_at = args.integer("stop-at", 0, 0, (1LL << 62));

    auto trainer = trainer_create(cfg);
    if (!s.resume_state.empty()) {
        try {
            trainer->load_state(s.resume_state);
        } catch (const std::exception& e) {
            throw UsageError(std::string("train --resume: ") + e.what());
        }
        if (!quiet)
            std::fprintf(stderr, "resuming %s at %" PRId64 " env steps\n", s.dir.c_str(),
                         trainer->env_steps());
    }
    // after load_state: the learner's temperatures now are those of rows before its next update
    run::MetricsWriter metrics(s.dir + "/metrics.csv", metrics_spec(cfg, trainer->learner()));
    if (!s.resume_state.empty()) metrics.resume(trainer->env_steps());
    rl::TrainerHooks hooks;
    hooks.on_eval = [&](const rl::TrainMetrics& m) {
        metrics.append(m);
        run::atomic_write(s.dir + "/curve.svg", run_curve_svg(metrics.table(), cfg.env, cfg.seed));
    };
    hooks.on_checkpoint = [&](const std::string& state, std::int64_t steps) {
        run::checkpoint_write(s.dir, checkpoint_blob(cfg, state), steps);
    };
    if (!quiet) hooks.on_progress = [&](const rl::TrainMetrics& m) { print_progress(cfg, m); };
    const rl::TrainMetrics m = trainer->run(hooks, stop_at);
    if (!quiet) std::fprintf(stderr, "\n");
    const nlohmann::json summary = run::summary_json(run_info(cfg), m);
    run::atomic_write(s.dir + "/summary.json", summary.dump(2) + "\n");
    print_result(cfg, s.dir, m, summary);
    if (args.flag("json")) std::printf("%s\n", summary.dump().c_str());
    return 0;
}

}  // namespace hsac::apps
