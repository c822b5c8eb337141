// `hsac train` and `hsac eval` (DESIGN.md §4): presets, config file and --set overrides, a run
// directory (config.json, metrics.csv, curve.svg, checkpoints/, summary.json) written atomically
// and locked while it trains, a progress line, and resume from the last checkpoint. The files
// themselves are the run library's (run/checkpoint.h, run/metrics.h, run/summary.h).
#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <unistd.h>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/curves.h"
#include "apps/env_adapter.h"
#include "apps/policy_eval.h"
#include "apps/run_select.h"
#include "apps/run_wiring.h"
#include "apps/train_config.h"
#include "rl/clock.h"
#include "rl/trainer.h"
#include "run/checkpoint.h"
#include "run/dir_lock.h"
#include "run/files.h"
#include "run/metrics.h"
#include "run/summary.h"

#include "dist/actors.h"
#include "dist/world.h"
#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

using rl::now_s;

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
        if (eq == std::string::npos) throw UsageError("train --set: '" + clip(s) + "' is not KEY=VALUE");
        config_set(cfg, s.substr(0, eq), s.substr(eq + 1));
    }
}

Args train_args(int argc, char** argv, int first) {
    return Args(
        "train",
        {{"env", "NAME", envs::env_names() + "; or the --config file's \"env\"", envs::env_default().name},
         {"preset", "NAME",
          "one of the env's presets (under environments); or the --config file's \"preset\"",
          "the preset named default"},
         {"config", "FILE",
          "JSON object of config keys (a run's config.json reproduces the run: its env, "
          "preset and seed too)"},
         {"set", "KEY=VALUE", "override one config key (see --help-keys)", "", true},
         {"seed", "N", "random seed; or the --config file's \"seed\"", "0"},
         {"out", "DIR", "run directory (refused if it holds a run)",
          "runs/<env>-s<seed>[-N], the first free"},
         {"resume", "DIR",
          "continue the run in DIR from its last checkpoint; only --set of a budget, interval or "
          "threads key, --stop-at, --quiet and --json go with it"},
         {"stop-at", "N",
          "stop after N env steps, with a checkpoint (a partial run that --resume "
          "continues)"},
         {"distributed", "",
          "under mpirun -n R: rank 0 learns, ranks 1..R-1 step the num_envs envs with policy copies "
          "(dist/actors.h)"},
         {"deterministic", "",
          "with --distributed: the same bits for the same ranks and seed (see --max-lag)"},
         {"max-lag", "K", "with --distributed: ticks an actor may run ahead of the learner", "0"},
         {"snapshot-every", "M", "with --distributed: updates between the policy copies sent to the actors",
          "1"},
         {"actor-timeout", "S", "with --distributed: an actor the learner waited on this long is dropped",
          "30"},
         {"quiet", "", "no progress line"},
         {"help-keys", "", "list every config key with its default for --env (and --preset)"},
         {"json", "", "print the summary as one JSON object on the last line"}},
        argc, argv, first);
}

int train_help(const Args& args) {
    if (args.flag("help-keys")) {
        const RunConfig defaults =
            preset_config(args.str("env", envs::env_default().name), args.str("preset", "default"));
        std::printf("config keys (--set KEY=VALUE or a --config JSON object); defaults of %s, preset %s:\n%s",
                    defaults.env.c_str(), defaults.preset.c_str(), config_keys_help(defaults).c_str());
    } else {
        std::printf("%s",
                    args.usage("Trains a Hybrid SAC agent. Writes DIR/config.json, metrics.csv, curve.svg,\n"
                               "checkpoints/ and summary.json (with select_paths also select.csv, selected/\n"
                               "and selected.bin: the policy chosen on validation paths); --resume DIR\n"
                               "continues a run bit-identically.\n"
                               "A configuration is built in this order, each step over the one before: the\n"
                               "preset < the --config file < the flags (--env, --preset, --seed) < --set.\n\n"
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
    std::vector<std::string> warnings;  // also in summary.json
};

// keys a resumed run may change: budgets, intervals and threads, none of which changes what has
// been learned or what the next update computes
bool resumable_key(const std::string& key) {
    static const char* const keys[] = {
        "total_env_steps",     "total_episodes",   "eval_every",         "eval_episodes",
        "final_eval_episodes", "checkpoint_every", "checkpoint_every_s", "threads"};
    for (const char* k : keys)
        if (key == k) return true;
    return false;
}

void setup_resume(TrainSetup& s, const Args& args) {
    for (const char* flag : {"seed", "env", "preset", "out", "config"})
        if (args.has(flag))
            throw UsageError(std::string("train --resume: --") + flag +
                             " cannot change on resume (the run's own is in its config.json)");
    for (const auto& kv : args.all("set")) {
        const std::string key = kv.substr(0, kv.find('='));
        if (!resumable_key(key))
            throw UsageError("train --resume: --set " + clip(key) +
                             " would change the run mid-way; only budgets, intervals and threads may "
                             "change on resume");
    }
    s.dir = args.str("resume", "");
    const std::string ckpt = run::checkpoint_latest_path(s.dir);
    if (!run::path_exists(ckpt)) throw UsageError("train --resume: no checkpoint at '" + ckpt + "'");
    if (!s.lock.try_lock(s.dir, "train"))
        throw UsageError("train --resume: another hsac train is running in '" + s.dir + "'");
    s.cfg = checkpoint_load(ckpt, s.resume_state);
    apply_sets(s.cfg, args);
    config_finalise(s.cfg);
    run::checkpoint_clean_stale(s.dir);
    // what --set changed (a budget) is the run's configuration from now on
    if (!args.all("set").empty())
        run::atomic_write(s.dir + "/config.json", config_to_json(s.cfg).dump(2) + "\n");
}

// the --config file as a JSON object (bounded, duplicate keys refused)
nlohmann::json read_config_file(const std::string& path) {
    try {
        return config_parse_text(run::read_file(path, kConfigMaxBytes));
    } catch (const std::exception& e) {
        throw UsageError("train --config '" + path + "': " + e.what());
    }
}

// preset < --config < flags (--env, --preset, --seed) < --set
RunConfig config_from_flags(const Args& args) {
    nlohmann::json file = nlohmann::json::object();
    const std::string path = args.str("config", "");
    if (args.has("config")) file = read_config_file(path);
    if (!file.is_object()) throw UsageError("train --config '" + path + "': must be a JSON object");
    for (const char* k : {"env", "preset"})
        if (file.contains(k) && !file[k].is_string())
            throw UsageError("train --config '" + path + "': key '" + k + "' must be a string");
    std::string env = args.str("env", file.value("env", envs::env_default().name));
    if (file.contains("env") && file["env"] != env)
        throw UsageError("train --config '" + path + "': written for env " + clip(file["env"].dump()) +
                         ", not '" + env + "'");
    RunConfig cfg = preset_config(env, args.str("preset", file.value("preset", "default")));
    config_apply_json(cfg, file, "train --config '" + path + "'");
    apply_sets(cfg, args);
    cfg.seed = std::uint64_t(args.integer("seed", std::int64_t(cfg.seed), 0, (1LL << 62)));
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
        if (run::path_exists(s.dir) && !run::is_directory(s.dir))
            throw UsageError("train --out '" + s.dir + "': exists and is not a directory");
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
    run::checkpoint_clean_stale(s.dir);
    run::atomic_write(s.dir + "/config.json", config_to_json(s.cfg).dump(2) + "\n");
}

// the progress line: redrawn in place on a terminal, one plain line per evaluation on a pipe or file
void print_progress(const RunConfig& cfg, const rl::TrainMetrics& m, bool in_place, const Selector& sel) {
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
    if (sel.has_best()) {
        char b[96];
        std::snprintf(b, sizeof b, "  select %.3f (best %.3f at %" PRId64 ")", sel.last_value(),
                      sel.best_value(), sel.best_steps());
        ev += b;
    }
    std::fprintf(stderr,
                 "%s[%s] %" PRId64 "/%" PRId64 " steps  %" PRId64
                 " episodes  %.0f steps/s  %.0f updates/s  eval %s  train %.3f  ETA %s%s",
                 in_place ? "\r" : "", cfg.env.c_str(), m.env_steps, cfg.trainer.total_env_steps, m.episodes,
                 sps, double(m.updates) / w, ev.c_str(), m.train_return_mean,
                 fmt_duration(eta_s(cfg.trainer, m)).c_str(), in_place ? "   " : "\n");
    std::fflush(stderr);
}

// what the budget means before training: rounded up to whole ticks; ending before learning starts
std::vector<std::string> budget_warnings(const RunConfig& cfg, std::int64_t done_steps) {
    std::vector<std::string> w;
    const rl::TrainerConfig& t = cfg.trainer;
    const std::int64_t n = t.num_envs, ticks = (t.total_env_steps + n - 1) / n, total = ticks * n;
    if (total != t.total_env_steps)
        w.push_back("total_env_steps=" + std::to_string(t.total_env_steps) + " is rounded up to " +
                    std::to_string(total) + ", a multiple of num_envs=" + std::to_string(n));
    // learn(t) sees the rows committed before tick t: the last tick learns on total - num_envs rows
    if (total - n < t.learning_starts && done_steps < total)
        w.push_back("the budget of " + std::to_string(total) + " env steps ends before learning starts (" +
                    "learning_starts=" + std::to_string(t.learning_starts) +
                    "): no update will be made, the evaluation is of the initial policy");
    return w;
}

void print_result(const RunConfig& cfg, const std::string& dir, const rl::TrainMetrics& m,
                  const nlohmann::json& summary, const std::string& suite_line) {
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
    if (!suite_line.empty()) std::printf("%s\n", suite_line.c_str());
    std::printf("run directory: %s (config.json, metrics.csv, curve.svg, checkpoints/, summary.json)\n",
                dir.c_str());
}

// the checkpoints of a run: the trainer's own (checkpoint_every, the end), every checkpoint_every_s
// of wall time (from the progress hook, which runs in commit where the state is whole) and at --stop-at
struct Checkpointer {
    const RunConfig& cfg;
    const std::string& dir;
    rl::Trainer& trainer;
    std::int64_t last_steps = -1;
    double last_s = now_s();  // this process's clock: a resumed run waits a whole interval too

    void write(std::int64_t steps) {
        run::checkpoint_write(dir, checkpoint_blob(cfg, trainer), steps);
        last_steps = steps;
        last_s = now_s();
    }

    void maybe_timed(const rl::TrainMetrics& m) {
        if (cfg.checkpoint_every_s <= 0 || trainer.finished() || m.env_steps == last_steps) return;
        if (now_s() - last_s >= cfg.checkpoint_every_s) write(m.env_steps);
    }
};

// --distributed's settings
dist::ActorsConfig actors_config(const Args& args) {
    dist::ActorsConfig c;
    c.deterministic = args.flag("deterministic");
    c.max_lag = static_cast<int>(args.integer("max-lag", 0, 0, 1000));
    c.snapshot_every = args.integer("snapshot-every", 1, 1, 1000000000);
    c.timeout_s = args.real("actor-timeout", 30, 0.1, 86400);
    return c;
}

}  // namespace

int cmd_train(int argc, char** argv, int first) {
    const Args args = train_args(argc, argv, first);
    if (args.help() || args.flag("help-keys")) return train_help(args);
    const bool distributed = args.flag("distributed");
    for (const char* f : {"deterministic", "max-lag", "snapshot-every", "actor-timeout"})
        if (args.has(f) && !distributed)
            throw UsageError(std::string("train --") + f + ": needs --distributed");
    dist::World world;  // MPI under mpirun; it outlives the trainer and its actors' batch
    if (world.size() > 1 && !distributed)
        throw UsageError("train: launched on " + std::to_string(world.size()) +
                         " MPI ranks without --distributed (every rank would train into the same directory)");
    dist::ActorsConfig actors;
    if (distributed) {
        if (world.size() < 2)
            throw UsageError(
                "train --distributed: run it under mpirun with at least 2 ranks (1 learner, 1 actor)");
        actors = actors_config(args);
        if (world.rank() > 0) {
            // the learner's configuration (a fresh run's or the resumed one's) and its --distributed
            // settings, so every rank has the same
            const std::optional<std::string> text =
                dist::receive_run_config(world, 3 * actors.timeout_s + 60);
            if (!text) {
                std::fprintf(stderr, "hsac train: actor rank %d: no configuration came from rank 0\n",
                             world.rank());
                return 1;
            }
            const char* what = "train --distributed: rank 0's configuration";
            nlohmann::json j;
            try {
                j = nlohmann::json::parse(*text);
                actors.max_lag = j.at("max_lag").get<int>();
                actors.snapshot_every = j.at("snapshot_every").get<std::int64_t>();
                actors.deterministic = j.at("deterministic").get<bool>();
                actors.timeout_s = j.at("actor_timeout").get<double>();
            } catch (const std::exception& e) {
                throw UsageError(std::string(what) + ": " + e.what());
            }
            const RunConfig cfg = config_from_text(j["config"].dump(), what);
            const envs::EnvInfo& env = env_info(cfg.env);
            return dist::actor_run(
                world, cfg.learner, cfg.trainer,
                [&](std::uint64_t seed, int n) { return env_create(env, n, seed, cfg.env_options); }, actors);
        }
    }
    const bool quiet = args.flag("quiet"), tty = ::isatty(STDERR_FILENO) == 1;
    const std::int64_t stop_at = args.integer("stop-at", 0, 0, (1LL << 62));  // before anything is made
    TrainSetup s;
    if (args.has("resume")) {
        setup_resume(s, args);
    } else {
        setup_fresh(s, args);
    }
    const RunConfig& cfg = s.cfg;

    std::unique_ptr<rl::Trainer> trainer;
    if (distributed) {
        const nlohmann::json run = {{"config", config_to_json(cfg)},
                                    {"max_lag", actors.max_lag},
                                    {"snapshot_every", actors.snapshot_every},
                                    {"deterministic", actors.deterministic},
                                    {"actor_timeout", actors.timeout_s}};
        dist::send_run_config(world, run.dump());
        const int max_steps = env_create(env_info(cfg.env), 1, 0, cfg.env_options)->max_episode_steps();
        trainer =
            trainer_create(cfg, dist::remote_actors(world, cfg.learner, cfg.trainer, max_steps, actors));
    } else {
        trainer = trainer_create(cfg);
    }
    // precision=bf16 on a CPU without AVX512-BF16: the run goes on in FP32, and says so
    if (const std::string& note = trainer->learner().precision_note(); !note.empty())
        std::fprintf(stderr, "hsac train: %s\n", note.c_str());
    if (!s.resume_state.empty()) {
        try {
            trainer->load_state(s.resume_state);
        } catch (const std::exception& e) {
            throw UsageError(std::string("train --resume: ") + e.what());
        }
        if (!trainer->env_state_restored())
            throw UsageError(
                "train --resume: '" + s.dir +
                "' is a distributed run (hsac train --distributed): resume it under mpirun with "
                "--distributed and the ranks it had (hsac eval and hsac export read it as it is)");
        if (!quiet)
            std::fprintf(stderr, "resuming %s at %" PRId64 " env steps\n", s.dir.c_str(),
                         trainer->env_steps());
    }
    s.warnings = budget_warnings(cfg, trainer->env_steps());
    const bool no_learning_warned = std::any_of(
        s.warnings.begin(), s.warnings.end(),
        [](const std::string& w) { return w.find("before learning starts") != std::string::npos; });
    for (const auto& w : s.warnings) std::fprintf(stderr, "hsac train: warning: %s\n", w.c_str());
    // after load_state: the learner's temperatures now are those of rows before its next update
    run::MetricsSpec mspec = metrics_spec(cfg, trainer->learner());
    mspec.remote_acting = distributed;
    run::MetricsWriter metrics(s.dir + "/metrics.csv", mspec);
    if (!s.resume_state.empty()) metrics.resume(trainer->env_steps());
    Checkpointer ckpt{cfg, s.dir, *trainer};
    Selector select{cfg, s.dir};
    if (!s.resume_state.empty()) select.resume(trainer->env_steps());
    rl::TrainerHooks hooks;
    hooks.on_eval = [&](const rl::TrainMetrics& m) {
        metrics.append(m);
        run::atomic_write(s.dir + "/curve.svg", run_curve_svg(metrics.table(), cfg.env, cfg.seed));
        // the learner is between ticks here: the policy is whole
        select.evaluate(*trainer, m.env_steps, trainer->finished());
        if (!quiet && !tty) print_progress(cfg, m, false, select);
    };
    hooks.on_checkpoint = [&](const rl::Trainer&, std::int64_t steps) { ckpt.write(steps); };
    hooks.on_progress = [&](const rl::TrainMetrics& m) {
        ckpt.maybe_timed(m);
        if (!quiet && tty) print_progress(cfg, m, true, select);
    };
    rl::TrainMetrics m;
    try {
        m = trainer->run(hooks, stop_at);
    } catch (const rl::DivergenceError& e) {
        // nothing of the diverged state was written: the newest checkpoint is the last good one
        const std::string latest = run::checkpoint_latest_path(s.dir);
        std::fprintf(
            stderr, "%shsac train: diverged: %s; %s\n", !quiet && tty ? "\n" : "", e.what(),
            run::path_exists(latest)
                ? ("last good checkpoint: " + latest + " (resume with --resume " + s.dir + ")").c_str()
                : "no checkpoint was written before it");
        return 3;
    }
    if (!trainer->finished() && ckpt.last_steps != m.env_steps) ckpt.write(m.env_steps);
    if (!quiet && tty) std::fprintf(stderr, "\n");
    if (m.updates == 0 && trainer->finished() && !no_learning_warned) {
        // another budget (total_episodes) ended the run first
        s.warnings.push_back(
            "the run ended before learning started: no update was made, the evaluation is of "
            "the initial policy");
        std::fprintf(stderr, "hsac train: warning: %s\n", s.warnings.back().c_str());
    }
    nlohmann::json summary = run::summary_json(run_info(cfg), m);
    // a finished run's policy on the env's held-out suite (drive: the test paths), which its own
    // evaluation episodes never reach
    std::string suite_line;
    const envs::EnvInfo& info = env_info(cfg.env);
    if (trainer->finished() && info.suite && info.suite->train_which) {
        const std::string which = info.suite->train_which;
        try {
            const nn::PolicyFile last = policy_of_trainer(cfg, *trainer);
            if (select.on() && !select.has_best()) {
                // only a validation score that was NaN at every row, or a select.csv whose rows were
                // lost, leaves no best: say so rather than pass the final weights off as selected
                s.warnings.push_back("model selection found no best policy on paths " + select.which() +
                                     ": the held-out suite is of the final weights");
                std::fprintf(stderr, "hsac train: warning: %s\n", s.warnings.back().c_str());
            }
            const envs::EnvSuiteReport rep =
                suite_run(select.has_best() ? select.best() : last, which, "the held-out suite");
            summary["suite"] = suite_summary_json(rep, which);
            suite_line = "held-out suite (" + which + "):" + suite_summary_text(rep);
            if (select.has_best()) {
                // the selected policy is the run's; the final weights' numbers beside it
                const envs::EnvSuiteReport fin = suite_run(last, which, "the held-out suite");
                summary["suite_final"] = suite_summary_json(fin, which);
                summary["selected"] = {{"paths", select.which()},
                                       {"env_steps", select.best_steps()},
                                       {info.suite->select_key, select.best_value()},
                                       {"select_s", select.seconds()}};
                char b[160];
                std::snprintf(
                    b, sizeof b, "selected the policy of env step %" PRId64 " (%s %.4g on paths %s; ",
                    select.best_steps(), info.suite->select_key, select.best_value(), select.which().c_str());
                suite_line = std::string(b) + s.dir + "/selected.bin)\n" + suite_line +
                             "\nthe final weights (" + which + "):" + suite_summary_text(fin);
            }
        } catch (const std::exception& e) {
            // the run itself is whole: its summary is written, with the reason the suite is missing
            s.warnings.push_back(std::string("no held-out suite: ") + e.what());
            std::fprintf(stderr, "hsac train: warning: %s\n", s.warnings.back().c_str());
        }
    }
    summary["warnings"] = s.warnings;
    // the final training state, timers aside: a resumed run and an uninterrupted one agree on it
    char hash[24];
    std::snprintf(hash, sizeof hash, "%016" PRIx64, trainer->state_hash());
    summary["state_hash"] = hash;
    run::atomic_write(s.dir + "/summary.json", summary.dump(2) + "\n");
    print_result(cfg, s.dir, m, summary, suite_line);
    if (args.flag("json")) std::printf("%s\n", summary.dump().c_str());
    return 0;
}

}  // namespace hsac::apps
