// `hsac sweep`: one training per seed, as child processes of this binary, then the statistics over
// seeds that the paper's table reports (mean, std, 95% Student t confidence interval). Wiring
// only: the plan (which seeds are done, resume or start afresh; the sweep directory's
// configuration check and lock) is run/sweep_plan.h, the child processes run/sweep_pool.h, the
// report (sweep.json, table.md, the statistics) run/sweep_report.h; curve.svg is apps/curves.h's.
//
// - Protocol mpdqn (specs/evaluation.md §2–3) puts total_episodes=20000, total_env_steps=1e10,
//   final_eval_episodes=1000, eval_mode=deterministic, checkpoint_every=0 and checkpoint_every_s=60
//   before the user's --set list (the user's keys win); protocol preset leaves the preset's budget
//   alone. Checkpoints by wall time bound their cost whatever the env's speed: every 50,000 env steps
//   was every 14 s of an HFO seed, whose 110 MB checkpoint then took 27 % of the seed's wall time.
// - The learning curve (curve.svg): every seed's metrics.csv; the mean and 95% band over seeds of
//   each seed's latest evaluation at every evaluation step (a seed that ended keeps its final
//   evaluation: an episode budget ends seeds at different env steps), so the curve ends at the
//   table's numbers; the thin grey lines are the individual seeds.
// - Under mpirun (dist/sweep_mpi.h) rank 0 plans, trains its share and writes every output; the
//   other ranks train the seeds it hands them. --jobs is per rank.
#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <string>
#include <unistd.h>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/curves.h"
#include "apps/env_adapter.h"
#include "apps/train_config.h"
#include "rl/clock.h"
#include "run/dir_lock.h"
#include "run/files.h"
#include "run/sweep_plan.h"
#include "run/sweep_pool.h"
#include "run/sweep_report.h"
#include "run/sweep_stats.h"

#include "dist/sweep_mpi.h"
#include "dist/world.h"
#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

using rl::now_s;

Args sweep_args(int argc, char** argv, int first, int hw) {
    return Args(
        "sweep",
        {{"env", "NAME", envs::env_names() + " (required)"},
         {"seeds", "LIST", "seeds to train: ranges and lists, e.g. 0-29, 0,3,5 or 0-4,10", "0-29"},
         {"preset", "NAME", "the preset of every seed (see hsac train --help)", "default"},
         {"protocol", "NAME",
          "mpdqn: MP-DQN's protocol, 20,000 training episodes then 1000 deterministic evaluation "
          "episodes (--set total_episodes=20000 total_env_steps=10000000000 final_eval_episodes=1000 "
          "eval_mode=deterministic checkpoint_every=0 checkpoint_every_s=60, before yours); preset: the "
          "preset's own budget. Default: mpdqn for the tasks MP-DQN was published on (platform, goal, hfo), "
          "preset for the others",
          "mpdqn or preset"},
         {"set", "KEY=VALUE",
          "override one config key for every seed, after the protocol's (hsac train --help-keys)", "", true},
         {"out", "DIR", "sweep directory: DIR/seed-S/ per seed, sweep.json, table.md, curve.svg (required)"},
         {"jobs", "N", "trainings at once", std::to_string(hw) + ", the cores this process may use"},
         {"threads-per-job", "N", "worker threads of each training (--set threads wins)", "1"},
         {"rank-timeout", "S",
          "under mpirun: a rank silent this long is lost and its seeds go to other ranks (launch with "
          "mpirun --enable-recovery for the job to outlive it)",
          "60"},
         {"quiet", "", "no progress line"},
         {"json", "", "print the statistics as one JSON object on the last line"}},
        argc, argv, first);
}

int sweep_help(const Args& args) {
    std::printf(
        "%s",
        args.usage(
                "Trains one agent per seed (hsac train in child processes, --jobs at once) and reports the\n"
                "evaluation metric over seeds: the env's success rate where it has one (Goal: P(goal)), else "
                "the return, with mean, sample\n"
                "std and a 95% Student t confidence interval, beside the paper's numbers. Writes\n"
                "DIR/seed-S/ (a run directory each, with train.log), DIR/sweep_config.json, DIR/sweep.json,\n"
                "DIR/table.md and DIR/curve.svg. Resumable: rerunning the same command skips finished "
                "seeds,\n"
                "resumes seeds that have a checkpoint and retrains the rest; a different configuration for\n"
                "the same DIR is refused. Exit 1 if a seed failed (the others still finish and are "
                "reported).\n"
                "--json: the last line has mean, std, ci95, ci95_low, ci95_high, n, min, max, median, "
                "metric,\n"
                "env, failed and wall_s.\n"
                "Under mpirun (a build with MPI): rank 0 hands seeds to every rank (--jobs trainings at once "
                "on each),\n"
                "gathers their results and writes the same outputs; DIR must be on a filesystem every rank "
                "sees.\n"
                "e.g. mpirun -n 4 --hostfile HOSTS --enable-recovery hsac sweep --env goal --out DIR")
            .c_str());
    return 0;
}

// the configuration of every seed, resolved here so a typo fails before any child starts
void resolve_config(run::SweepSpec& spec, const Args& args) {
    std::vector<std::string> protocol_sets, user_sets = args.all("set");
    if (spec.protocol == "mpdqn")
        protocol_sets = {"total_episodes=20000",    "total_env_steps=10000000000", "final_eval_episodes=1000",
                         "eval_mode=deterministic", "checkpoint_every=0",          "checkpoint_every_s=60"};
    spec.child_sets = {"threads=" + std::to_string(spec.threads)};
    spec.child_sets.insert(spec.child_sets.end(), protocol_sets.begin(), protocol_sets.end());
    spec.child_sets.insert(spec.child_sets.end(), user_sets.begin(), user_sets.end());
    RunConfig cfg = preset_config(spec.env, spec.preset);
    for (const auto& kv : spec.child_sets) {
        const auto eq = kv.find('=');
        if (eq == std::string::npos) throw UsageError("sweep --set: '" + clip(kv) + "' is not KEY=VALUE");
        try {
            config_set(cfg, kv.substr(0, eq), kv.substr(eq + 1));
        } catch (const UsageError& e) {
            throw UsageError(std::string("sweep: ") + e.what());
        }
    }
    try {
        config_finalise(cfg);
    } catch (const UsageError& e) {
        throw UsageError(std::string("sweep: ") + e.what());
    }
    spec.threads = cfg.trainer.threads;
    spec.trainer = cfg.trainer;
    spec.settings = {{"env", spec.env},           {"preset", spec.preset},
                     {"protocol", spec.protocol}, {"protocol_sets", protocol_sets},
                     {"sets", user_sets},         {"config", config_to_json(cfg)}};
    spec.settings["config"].erase("seed");
    RunConfig plain;
    plain.env = cfg.env;
    spec.config_defaults = config_to_json(plain);
}

// the sweep from its flags (UsageError for anything wrong), and the seeds it trains
run::SweepSpec sweep_spec(const Args& args, int hw, std::vector<std::uint64_t>& seeds) {
    if (!args.has("env")) throw UsageError("sweep: --env NAME is required (" + envs::env_names() + ")");
    if (!args.has("out")) throw UsageError("sweep: --out DIR is required");
    run::SweepSpec spec;
    spec.env = args.str("env", "");
    spec.preset = args.str("preset", "default");
    // MP-DQN's protocol (specs/evaluation.md) belongs to the tasks with its published results; 20,000
    // episodes of a lander or a walker would be millions of steps past the preset's budget
    spec.protocol = args.str("protocol", env_info(spec.env).published.empty() ? "preset" : "mpdqn");
    if (spec.protocol != "mpdqn" && spec.protocol != "preset")
        throw UsageError("sweep --protocol: '" + clip(spec.protocol) + "' is not one of: mpdqn, preset");
    spec.seeds_spec = args.str("seeds", "0-29");
    seeds = run::seed_spec_parse(spec.seeds_spec);
    spec.jobs = static_cast<int>(args.integer("jobs", hw, 1, 4096));
    spec.threads = static_cast<int>(args.integer("threads-per-job", 1, 1, 256));
    spec.dir = args.str("out", "");
    while (spec.dir.size() > 1 && spec.dir.back() == '/') spec.dir.pop_back();
    const envs::EnvInfo& env = env_info(spec.env);
    spec.metric = env.success_label ? "eval_goal_rate" : "eval_return_mean";
    spec.metric_label = env.success_label ? env.success_label : "return";
    spec.success_label = env.success_label ? env.success_label : "";
    for (const envs::PublishedResult& r : env.published) spec.paper.push_back({r.agent, r.mean, r.ci95});
    resolve_config(spec, args);
    return spec;
}

// sweep.json, table.md and curve.svg, as they stand
void write_outputs(const run::SweepSpec& spec, const std::vector<run::SweepSeed>& seeds, double t0) {
    run::sweep_report_write(spec, seeds, now_s() - t0);
    run::atomic_write(spec.dir + "/curve.svg", sweep_curve_svg(spec, run::sweep_curves(spec, seeds)));
}

// the progress line: redrawn in place on a terminal, a plain line as each seed ends on a pipe or file
// (slots: the trainings at once over every rank)
void print_progress(const run::SweepSpec& spec, const std::vector<run::SweepSeed>& seeds,
                    const run::SweepSeed* last, double t0, bool in_place, int slots) {
    int done = 0, running = 0, failed = 0;
    for (const auto& s : seeds) {
        done += s.status == run::SeedStatus::Done;
        running += s.status == run::SeedStatus::Running;
        failed += s.status == run::SeedStatus::Failed;
    }
    const run::SampleStats m = run::sample_stats(run::sweep_values(seeds, spec.metric));
    const run::SampleStats w = run::sample_stats(run::sweep_values(seeds, "wall_s"));
    const int left = static_cast<int>(seeds.size()) - done - failed;
    const double eta = done == 0 ? -1 : w.mean * left / std::max(1, slots);
    std::string lastv = "-";
    if (last)
        lastv = "seed " + std::to_string(last->seed) + " " +
                run::fmt_fixed(last->summary.value(spec.metric, std::nan("")));
    std::fprintf(stderr, "%s[sweep %s] %d/%zu done  %d running%s  last %s  mean %s  elapsed %s  ETA %s%s",
                 in_place ? "\r" : "", spec.env.c_str(), done, seeds.size(), running,
                 failed ? ("  " + std::to_string(failed) + " failed").c_str() : "", lastv.c_str(),
                 run::fmt_fixed(m.mean).c_str(), fmt_duration(now_s() - t0).c_str(),
                 fmt_duration(eta).c_str(), in_place ? "   " : "\n");
    std::fflush(stderr);
}

// trains the pending seeds, reporting each as it ends
// (over every rank when ranks has more than one entry)
void train_seeds(const run::SweepSpec& spec, std::vector<run::SweepSeed>& seeds, bool quiet, double t0,
                 const dist::World& world, const std::vector<dist::RankInfo>& ranks, double rank_timeout) {
    const run::SweepSeed* last = nullptr;
    int slots = ranks.empty() ? spec.jobs : 0;
    for (const auto& r : ranks) slots += r.slots;
    const bool tty = ::isatty(STDERR_FILENO) == 1;
    const char* nl = tty ? "\n" : "";  // ends a progress line drawn in place
    run::PoolHooks hooks;
    hooks.on_exit = [&](run::SweepSeed& s, int status) {
        const bool retry = run::seed_finish(s, spec, status);
        if (retry) {
            if (!quiet)
                std::fprintf(stderr, "%sseed %" PRIu64 ": resumed run has no final evaluation; retraining\n",
                             nl, s.seed);
            return;
        }
        if (s.status == run::SeedStatus::Done) {
            last = &s;
        } else {
            std::fprintf(stderr, "%sseed %" PRIu64 " failed (%s); the end of %s/train.log:\n%s", nl, s.seed,
                         s.failure.c_str(), s.dir.c_str(), run::file_tail(s.dir + "/train.log", 12).c_str());
        }
        write_outputs(spec, seeds, t0);
        if (!quiet && !tty) print_progress(spec, seeds, last, t0, false, slots);
    };
    hooks.on_progress = [&] {
        if (!quiet && tty) print_progress(spec, seeds, last, t0, true, slots);
    };
    if (ranks.size() > 1)
        dist::sweep_coordinate(seeds, spec, hooks, world, ranks, rank_timeout);
    else
        run::sweep_pool_run(seeds, spec, hooks);
    if (!quiet && tty) std::fprintf(stderr, "\n");
}

// the closing lines; returns the exit code (1 when a seed failed)
int print_result(const run::SweepSpec& spec, const std::vector<run::SweepSeed>& seeds, double t0, bool json) {
    int ran = 0, resumed = 0;
    std::string failed;
    for (const auto& s : seeds) {
        ran += s.ran && s.status == run::SeedStatus::Done;
        resumed += s.ran && s.resume && s.status == run::SeedStatus::Done;
        if (s.status == run::SeedStatus::Failed)
            failed += (failed.empty() ? "" : ", ") + std::to_string(s.seed);
    }
    const run::SampleStats m = run::sample_stats(run::sweep_values(seeds, spec.metric));
    std::printf("sweep %s (preset %s, protocol %s): %d/%zu seeds, %s %s ± %s (95%% CI [%s, %s]), std %s\n",
                spec.env.c_str(), spec.preset.c_str(), spec.protocol.c_str(), m.n, seeds.size(),
                spec.metric_label.c_str(), run::fmt_fixed(m.mean).c_str(), run::fmt_fixed(m.ci95).c_str(),
                run::fmt_fixed(m.mean - m.ci95).c_str(), run::fmt_fixed(m.mean + m.ci95).c_str(),
                run::fmt_fixed(m.std).c_str());
    std::printf("  trained %d (%d resumed), %d finished before; %s; wall %s\n", ran, resumed, m.n - ran,
                failed.empty() ? "none failed" : ("failed: " + failed).c_str(),
                fmt_duration(now_s() - t0).c_str());
    std::printf("  %s/table.md, sweep.json, curve.svg\n", spec.dir.c_str());
    if (json) std::printf("%s\n", run::sweep_result_json(spec, seeds, now_s() - t0).dump().c_str());
    if (failed.empty()) return 0;
    std::fprintf(stderr, "hsac sweep: %zu seed(s) failed: %s\n",
                 std::size_t(std::count(failed.begin(), failed.end(), ',') + 1), failed.c_str());
    return 1;
}

}  // namespace

int cmd_sweep(int argc, char** argv, int first) {
    const int hw = run::default_jobs();
    const Args args = sweep_args(argc, argv, first, hw);
    if (args.help()) return sweep_help(args);
    std::vector<std::uint64_t> seed_list;
    const run::SweepSpec spec = sweep_spec(args, hw, seed_list);
    const bool quiet = args.flag("quiet");
    const double rank_timeout = args.real("rank-timeout", 60, 1, 86400);
    dist::World world;  // MPI under mpirun, else one rank
    if (world.rank() > 0) return dist::sweep_work(spec, world, rank_timeout);

    // the sweep directory: same configuration or refusal, and one sweep at a time
    run::DirLock lock;
    std::vector<run::SweepSeed> seeds;
    std::vector<dist::RankInfo> ranks;
    try {
        run::sweep_dir_claim(spec, lock);
        seeds = run::sweep_plan(spec, seed_list);
    } catch (...) {
        if (world.size() > 1) dist::sweep_abort_workers(world);
        throw;
    }
    if (world.size() > 1) ranks = dist::sweep_start_workers(world, spec, rank_timeout);
    if (!quiet) {
        std::size_t done = 0, resume = 0;
        for (const auto& s : seeds) {
            done += s.status == run::SeedStatus::Done;
            resume += s.resume;
        }
        std::string where = std::to_string(spec.jobs) + " jobs";
        if (ranks.size() > 1) {
            int slots = 0;
            for (const auto& r : ranks) slots += r.slots;
            where = std::to_string(ranks.size()) + " MPI ranks, " + std::to_string(slots) + " jobs in all";
        }
        std::fprintf(stderr, "sweep %s: %zu seeds, %zu finished already, %zu to resume, %zu to train; %s\n",
                     spec.env.c_str(), seeds.size(), done, resume, seeds.size() - done - resume,
                     where.c_str());
    }
    const double t0 = now_s();
    train_seeds(spec, seeds, quiet, t0, world, ranks, rank_timeout);
    write_outputs(spec, seeds, t0);
    return print_result(spec, seeds, t0, args.flag("json"));
}

}  // namespace hsac::apps
