// `hsac sweep`: one training per seed, as child processes of this binary, then the statistics over
// seeds that the paper's table reports (mean, std, 95% Student t confidence interval).
//
// Design note.
//
//   hsac sweep --env E --seeds 0-29 --out DIR
//     │ validate everything (preset, --set keys, DIR/sweep_config.json) before spawning anything
//     │ classify DIR/seed-S:  summary.json of a met budget with the final evaluation → done
//     │                       checkpoints/latest.bin, budget not met (no summary, or
//     │                       that of a --stop-at part)                → hsac train --resume
//     │                       anything else                            → removed, trained afresh
//     ├─ fork/exec /proc/self/exe train ... --out DIR/seed-S --quiet   (at most --jobs at once;
//     │    stdout+stderr → DIR/seed-S/train.log; SIGKILLed if the sweep dies: PR_SET_PDEATHSIG)
//     ├─ waitpid → read DIR/seed-S/summary.json; a failure is reported with its log's tail and the
//     │    others go on (exit 1 at the end). A resume from the final checkpoint (the seed was killed
//     │    between it and summary.json) has no evaluation to report: that seed is trained again.
//     └─ after each finished seed and at the end: DIR/sweep.json, DIR/table.md, DIR/curve.svg
//
// - Same configuration or refusal: DIR/sweep_config.json keeps env, preset, protocol, the --set
//   list and the resolved configuration (keys that do not change results — threads,
//   checkpoint_every — aside); a rerun that resolves differently is refused (exit 2) naming the
//   differences, so seeds of two configurations are never mixed. A lock on DIR/.sweep.lock refuses
//   a second sweep in the same DIR while one runs.
// - Protocol mpdqn (specs/evaluation.md §2–3) puts total_episodes=20000, total_env_steps=1e10,
//   final_eval_episodes=1000, eval_mode=deterministic and checkpoint_every=50000 before the user's
//   --set list (the user's keys win); protocol preset leaves the preset's budget alone.
// - The learning curve (curve.svg): every seed's metrics.csv; the mean and 95% band over seeds of
//   each seed's latest evaluation at every evaluation step (a seed that ended keeps its final
//   evaluation: an episode budget ends seeds at different env steps), so the curve ends at the
//   table's numbers; the thin grey lines are the individual seeds.
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <map>
#include <sched.h>
#include <sstream>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/env_adapter.h"
#include "apps/svg.h"
#include "apps/sweep_stats.h"
#include "apps/train_config.h"
#include "run/files.h"

#include <nlohmann/json.hpp>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/wait.h>

namespace hsac::apps {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

// resolved keys that change how a run is executed or saved, not what it computes
const char* const kNeutralKeys[] = {"threads", "checkpoint_every"};

struct PaperRow {
    const char* agent;
    double mean, ci95;
};

double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// a number for the table, "–" for NaN
std::string fmt_num(double v, int digits = 4) {
    if (!std::isfinite(v)) return "–";
    char b[64];
    std::snprintf(b, sizeof b, "%.*f", digits, v);
    return b;
}

// the cores this process may run on (its affinity mask), else hardware_concurrency
int default_jobs() {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (::sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0) return CPU_COUNT(&set);
    return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

// the last n lines of a file (a failed seed's log)
std::string file_tail(const std::string& path, int n) {
    std::string text;
    try {
        text = run::read_file(path);
    } catch (const std::exception&) {
        return "  (no log at " + path + ")\n";
    }
    // a progress line is \r-separated; keep only what a terminal would show
    for (char& c : text)
        if (c == '\r') c = '\n';
    std::vector<std::string> lines;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);)
        if (line.find_first_not_of(" \t") != std::string::npos) lines.push_back(line);
    std::string out;
    for (std::size_t k = lines.size() > std::size_t(n) ? lines.size() - std::size_t(n) : 0; k < lines.size();
         k++)
        out += "  | " + lines[k] + "\n";
    return out.empty() ? "  (empty log)\n" : out;
}

// the resolved configuration that decides what a seed computes (no seed, no neutral keys)
Json comparable_config(const Json& full) {
    Json j = full;
    j.erase("seed");
    for (const char* k : kNeutralKeys) j.erase(k);
    return j;
}

std::string json_short(const Json& v) {
    return v.is_null() ? "(none)" : v.dump();
}

// refuses (exit 2) a sweep directory started with a different configuration, naming what differs
void check_compatible(const std::string& path, const Json& now) {
    Json was;
    try {
        was = Json::parse(run::read_file(path));
    } catch (const std::exception& e) {
        throw UsageError("sweep: cannot read '" + path + "' (" + e.what() +
                         "); remove it or use another --out");
    }
    std::vector<std::string> diffs;
    for (const char* k : {"env", "preset", "protocol"}) {
        const Json a = was.value(k, Json()), b = now.value(k, Json());
        if (a != b)
            diffs.push_back(std::string("--") + k + " " + json_short(a) + " there, " + json_short(b) +
                            " now");
    }
    const Json ca = comparable_config(was.value("config", Json::object()));
    const Json cb = comparable_config(now.value("config", Json::object()));
    std::map<std::string, int> keys;
    for (auto it = ca.begin(); it != ca.end(); ++it) keys[it.key()] = 1;
    for (auto it = cb.begin(); it != cb.end(); ++it) keys[it.key()] = 1;
    for (const auto& [k, unused] : keys) {
        const Json a = ca.value(k, Json()), b = cb.value(k, Json());
        if (a != b) diffs.push_back(k + " = " + json_short(a) + " there, " + json_short(b) + " now");
    }
    if (diffs.empty()) return;
    std::string msg = "sweep: '" + path + "' was written for another configuration (seeds of two " +
                      "configurations are never mixed; use another --out):";
    for (const auto& d : diffs) msg += "\n  " + d;
    throw UsageError(msg);
}

enum class SeedStatus { Pending, Running, Done, Failed };

struct Seed {
    std::uint64_t seed = 0;
    std::string dir;
    SeedStatus status = SeedStatus::Pending;
    bool resume = false;  // a checkpoint without a summary: hsac train --resume
    bool retried = false;
    bool ran = false;  // trained (or resumed) by this invocation
    Json summary;
    std::string failure;
    pid_t pid = -1;
};

// the seed's summary.json, or null when it is missing or unreadable
Json read_summary(const std::string& dir) {
    const std::string path = dir + "/summary.json";
    if (!run::path_exists(path)) return nullptr;
    try {
        Json j = Json::parse(run::read_file(path));
        return j.is_object() ? j : Json(nullptr);
    } catch (const std::exception&) {
        return nullptr;
    }
}

// the summary says the training budget was met (Trainer::finished)
bool summary_trained(const Json& j, const rl::TrainerConfig& t) {
    if (!j.is_object()) return false;
    return j.value("env_steps", 0LL) >= t.total_env_steps ||
           (t.total_episodes > 0 && j.value("episodes", 0LL) >= t.total_episodes);
}

// ... and holds the final evaluation the sweep reports. A `--stop-at` part has a summary too, and
// a run resumed from its final checkpoint has none of its evaluation in the summary.
bool summary_complete(const Json& j, const rl::TrainerConfig& t, const std::string& metric) {
    return summary_trained(j, t) && j.contains(metric) && j[metric].is_number() &&
           j.value("eval_episodes", 0) == t.final_eval_episodes;
}

// a seed's learning curve from its metrics.csv (columns found by name)
SeedCurve read_curve(const std::string& dir, const std::string& metric) {
    SeedCurve c;
    std::string text;
    try {
        text = run::read_file(dir + "/metrics.csv");
    } catch (const std::exception&) {
        return c;
    }
    std::istringstream in(text);
    std::string line;
    if (!std::getline(in, line)) return c;
    auto split = [](const std::string& s) {
        std::vector<std::string> f;
        std::stringstream ss(s);
        for (std::string cell; std::getline(ss, cell, ',');) f.push_back(cell);
        if (!s.empty() && s.back() == ',') f.emplace_back();
        return f;
    };
    const auto head = split(line);
    const auto col = [&](const std::string& name) {
        const auto it = std::find(head.begin(), head.end(), name);
        return it == head.end() ? std::size_t(-1) : std::size_t(it - head.begin());
    };
    const std::size_t cx = col("env_steps"), cy = col(metric);
    if (cx == std::size_t(-1) || cy == std::size_t(-1)) return c;
    while (std::getline(in, line)) {
        const auto f = split(line);
        if (f.size() <= std::max(cx, cy) || f[cx].empty() || f[cy].empty()) continue;
        const double x = std::strtod(f[cx].c_str(), nullptr), y = std::strtod(f[cy].c_str(), nullptr);
        if (!c.x.empty() && x <= c.x.back()) continue;  // keep x increasing
        c.x.push_back(x);
        c.y.push_back(y);
    }
    return c;
}

Json stats_json(const SampleStats& s) {
    return {{"n", s.n},
            {"mean", s.mean},
            {"std", s.std},
            {"ci95", s.ci95},
            {"ci95_low", s.mean - s.ci95},
            {"ci95_high", s.mean + s.ci95},
            {"min", s.min},
            {"max", s.max},
            {"median", s.median}};
}

// the sweep: its settings, seeds and outputs
struct Sweep {
    std::string env, preset, protocol, dir, metric, metric_label, seeds_spec;
    int jobs = 1, threads = 1;
    bool quiet = false;
    Json settings;  // what sweep_config.json holds
    RunConfig cfg;  // the resolved configuration (seed 0)
    std::vector<std::string> child_sets;
    std::vector<Seed> seeds;
    double t0 = 0;

    std::vector<PaperRow> paper() const {
        std::vector<PaperRow> rows;
        for (const envs::PublishedResult& r : env_info(env).published)
            rows.push_back({r.agent, r.mean, r.ci95});
        return rows;
    }

    std::vector<double> values(const char* key) const {
        std::vector<double> v;
        for (const auto& s : seeds)
            if (s.status == SeedStatus::Done) v.push_back(s.summary.value(key, std::nan("")));
        return v;
    }

    std::string budget_text() const {
        const rl::TrainerConfig& t = cfg.trainer;
        std::string b;
        if (t.total_episodes > 0) b = std::to_string(t.total_episodes) + " training episodes";
        if (t.total_episodes == 0 || t.total_env_steps < 1000000000)
            b += (b.empty() ? "" : " or ") + std::to_string(t.total_env_steps) + " env steps";
        if (t.total_episodes > 0 && t.total_env_steps < 1000000000) b += ", whichever comes first";
        b += "; final evaluation: " + std::to_string(t.final_eval_episodes) +
             (t.eval_mode == rl::ActMode::Deterministic ? " deterministic" : " stochastic") + " episodes";
        return b;
    }

    Json result_json() const {
        const SampleStats m = sample_stats(values(metric.c_str()));
        Json j = {{"env", env}, {"preset", preset}, {"protocol", protocol}, {"metric", metric}};
        j.update(stats_json(m));
        Json failed = Json::array();
        for (const auto& s : seeds)
            if (s.status == SeedStatus::Failed) failed.push_back(s.seed);
        j["seeds"] = seeds.size();
        j["failed"] = failed;
        j["wall_s"] = now_s() - t0;
        j["dir"] = dir;
        return j;
    }

    void write_outputs() const {
        const SampleStats ms = sample_stats(values(metric.c_str()));
        const SampleStats ws = sample_stats(values("wall_s"));
        double wall_sum = 0;
        for (double w : values("wall_s")) wall_sum += w;
        // sweep.json
        Json rows = Json::array(), failed = Json::array();
        for (const auto& s : seeds) {
            if (s.status == SeedStatus::Failed) failed.push_back({{"seed", s.seed}, {"reason", s.failure}});
            if (s.status != SeedStatus::Done) continue;
            Json r = {{"seed", s.seed}, {"metric", s.summary[metric]}};
            for (const char* k : {"eval_return_mean", "eval_goal_rate", "eval_episodes", "env_steps",
                                  "episodes", "updates", "wall_s"})
                if (s.summary.contains(k)) r[k] = s.summary[k];
            rows.push_back(r);
        }
        Json paper_rows = Json::array();
        for (const auto& p : paper())
            paper_rows.push_back({{"agent", p.agent}, {"mean", p.mean}, {"ci95", p.ci95}});
        Json cfg_json = settings;
        cfg_json["seeds"] = seeds_spec;
        cfg_json["jobs"] = jobs;
        cfg_json["threads_per_job"] = threads;
        const Json out = {{"config", cfg_json},
                          {"metric", metric},
                          {"seeds", rows},
                          {"failed", failed},
                          {"stats", {{metric, stats_json(ms)}, {"wall_s", stats_json(ws)}}},
                          {"seed_wall_s_sum", wall_sum},
                          {"sweep_wall_s", now_s() - t0},
                          {"paper", paper_rows}};
        run::atomic_write(dir + "/sweep.json", out.dump(2) + "\n");
        run::atomic_write(dir + "/table.md", table_md(ms, ws));
        run::atomic_write(dir + "/curve.svg", curve_svg());
    }

    std::string table_md(const SampleStats& ms, const SampleStats& ws) const {
        std::ostringstream os;
        const char* success = env_info(env).success_label;
        os << "# hsac sweep: " << env << ", preset " << preset << ", protocol " << protocol << "\n\n";
        os << "Budget per seed: " << budget_text() << ". Metric: " << metric_label << " (`" << metric
           << "` of each seed's final evaluation); " << ms.n << " of " << seeds.size()
           << " seeds finished.\n\n";
        os << "| agent | " << metric_label
           << " | ± 95% CI | std | 95% CI | seeds |\n|---|---|---|---|---|---|\n";
        os << "| Hybrid SAC (hsac, this sweep) | " << fmt_num(ms.mean) << " | " << fmt_num(ms.ci95) << " | "
           << fmt_num(ms.std) << " | [" << fmt_num(ms.mean - ms.ci95) << ", " << fmt_num(ms.mean + ms.ci95)
           << "] | " << ms.n << " |\n";
        for (const auto& p : paper())
            os << "| " << p.agent << " | " << fmt_num(p.mean, 3) << " | " << fmt_num(p.ci95, 3) << " | – | ["
               << fmt_num(p.mean - p.ci95, 3) << ", " << fmt_num(p.mean + p.ci95, 3) << "] | 30 |\n";
        if (!paper().empty())
            os << "\nThe paper's rows are Table 1 of Delalleau et al. 2019 (`paper/hybrid_sac.tex`): mean "
                  "with the "
                  "half-width of a 95% confidence interval over 30 seeds. Ours: sample std (n − 1) and "
                  "t_{0.975, n−1} · std / √n.\n";
        os << "\n## Per seed\n\n| seed | " << (success ? std::string(success) + " | " : "")
           << "return | eval episodes | env steps | "
           << "episodes | updates | wall s |\n|---|" << (success ? "---|" : "")
           << "---|---|---|---|---|---|\n";
        for (const auto& s : seeds) {
            if (s.status != SeedStatus::Done) continue;
            const Json& j = s.summary;
            os << "| " << s.seed << " | ";
            if (success) os << fmt_num(j.value("eval_goal_rate", std::nan(""))) << " | ";
            os << fmt_num(j.value("eval_return_mean", std::nan(""))) << " | " << j.value("eval_episodes", 0)
               << " | " << j.value("env_steps", 0LL) << " | " << j.value("episodes", 0LL) << " | "
               << j.value("updates", 0LL) << " | " << fmt_num(j.value("wall_s", std::nan("")), 1) << " |\n";
        }
        std::string failed;
        for (const auto& s : seeds)
            if (s.status == SeedStatus::Failed)
                failed += (failed.empty() ? "" : ", ") + std::to_string(s.seed);
        if (!failed.empty()) os << "\nFailed seeds (see `seed-S/train.log`): " << failed << ".\n";
        os << "\nWall time per seed: mean " << fmt_num(ws.mean, 1) << " s, median " << fmt_num(ws.median, 1)
           << " s, range [" << fmt_num(ws.min, 1) << ", " << fmt_num(ws.max, 1)
           << "] s; this sweep invocation " << fmt_num(now_s() - t0, 1) << " s with " << jobs << " jobs.\n";
        return os.str();
    }

    std::string curve_svg() const {
        std::vector<SeedCurve> curves;
        for (const auto& s : seeds)
            if (s.status == SeedStatus::Done) curves.push_back(read_curve(s.dir, metric));
        SvgPanel p;
        p.title =
            env + ": " + metric_label + " over " + std::to_string(curves.size()) + " seeds (mean, 95% CI)";
        p.xlabel = "env steps";
        p.ylabel = "evaluation " + metric_label;
        for (const auto& c : curves) {
            SvgSeries s;
            s.x = c.x;
            s.y = c.y;
            s.color = "#c8c8c8";
            p.series.push_back(s);
        }
        const BandCurve b = curve_band(curves);
        SvgSeries mean;
        mean.label = "hsac, mean ± CI";
        mean.color = "#1f77b4";
        mean.x = b.x;
        mean.y = b.mean;
        mean.lo = b.lo;
        mean.hi = b.hi;
        p.series.push_back(mean);
        if (!b.x.empty()) {
            // the paper's final numbers as dashed levels (the legend has room for short names)
            const char* names[] = {"MP-DQN (paper)", "HSAC (paper)"};
            const char* colors[] = {"#d62728", "#2ca02c"};
            const auto rows = paper();
            for (std::size_t k = 0; k < rows.size() && k < 2; k++) {
                SvgSeries s;
                s.label = names[k];
                s.color = colors[k];
                s.dashed = true;
                s.x = {b.x.front(), b.x.back()};
                s.y = {rows[k].mean, rows[k].mean};
                p.series.push_back(s);
            }
        }
        return svg_render({p}, 1, 640, 380);
    }

    void progress(const Seed* last) const {
        if (quiet) return;
        int done = 0, running = 0, failed = 0;
        for (const auto& s : seeds) {
            done += s.status == SeedStatus::Done;
            running += s.status == SeedStatus::Running;
            failed += s.status == SeedStatus::Failed;
        }
        const SampleStats m = sample_stats(values(metric.c_str()));
        const SampleStats w = sample_stats(values("wall_s"));
        const int left = static_cast<int>(seeds.size()) - done - failed;
        const double eta = done == 0 ? -1 : w.mean * left / jobs;
        std::string lastv = "-";
        if (last)
            lastv = "seed " + std::to_string(last->seed) + " " +
                    fmt_num(last->summary.value(metric, std::nan("")));
        std::fprintf(stderr,
                     "\r[sweep %s] %d/%zu done  %d running%s  last %s  mean %s  elapsed %s  ETA %s   ",
                     env.c_str(), done, seeds.size(), running,
                     failed ? ("  " + std::to_string(failed) + " failed").c_str() : "", lastv.c_str(),
                     fmt_num(m.mean).c_str(), fmt_duration(now_s() - t0).c_str(), fmt_duration(eta).c_str());
        std::fflush(stderr);
    }
};

// starts `hsac train` for one seed; returns its pid
pid_t spawn_seed(const Sweep& sw, Seed& s, int devnull) {
    std::vector<std::string> a = {"hsac", "train"};
    if (s.resume) {
        a.insert(a.end(), {"--resume", s.dir, "--quiet", "--set", "threads=" + std::to_string(sw.threads)});
    } else {
        run::make_dirs(s.dir);
        a.insert(a.end(), {"--env", sw.env, "--preset", sw.preset, "--seed", std::to_string(s.seed), "--out",
                           s.dir, "--quiet"});
        for (const auto& kv : sw.child_sets) a.insert(a.end(), {"--set", kv});
    }
    std::vector<char*> argv;
    for (auto& x : a) argv.push_back(x.data());
    argv.push_back(nullptr);
    const std::string log = s.dir + "/train.log";
    // a resumed seed keeps the log of its first part
    const int fd =
        ::open(log.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC | (s.resume ? O_APPEND : O_TRUNC), 0644);
    if (fd < 0) throw std::runtime_error("cannot create '" + log + "': " + std::strerror(errno));
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid < 0) {
        const int err = errno;
        ::close(fd);
        throw std::runtime_error(std::string("fork: ") + std::strerror(err));
    }
    if (pid == 0) {
        // the child: only async-signal-safe calls until exec
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (::getppid() != parent) ::_exit(127);
        ::dup2(devnull, 0);
        ::dup2(fd, 1);
        ::dup2(fd, 2);
        ::execv("/proc/self/exe", argv.data());
        const char msg[] = "hsac sweep: cannot exec /proc/self/exe\n";
        [[maybe_unused]] const ssize_t n = ::write(2, msg, sizeof msg - 1);
        ::_exit(127);
    }
    ::close(fd);
    return pid;
}

std::string exit_text(int status) {
    if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
    if (WIFSIGNALED(status)) return std::string("killed by signal ") + strsignal(WTERMSIG(status));
    return "status " + std::to_string(status);
}

}  // namespace

int cmd_sweep(int argc, char** argv, int first) {
    const int hw = default_jobs();
    Args args(
        "sweep",
        {{"env", "NAME", envs::env_names() + " (required)"},
         {"seeds", "LIST", "seeds to train: ranges and lists, e.g. 0-29, 0,3,5 or 0-4,10", "0-29"},
         {"preset", "NAME", "the preset of every seed (see hsac train --help)", "default"},
         {"protocol", "NAME",
          "mpdqn: MP-DQN's protocol, 20,000 training episodes then 1000 deterministic evaluation "
          "episodes (--set total_episodes=20000 total_env_steps=10000000000 final_eval_episodes=1000 "
          "eval_mode=deterministic checkpoint_every=50000, before yours); preset: the preset's own budget",
          "mpdqn"},
         {"set", "KEY=VALUE",
          "override one config key for every seed, after the protocol's (hsac train --help-keys)", "", true},
         {"out", "DIR", "sweep directory: DIR/seed-S/ per seed, sweep.json, table.md, curve.svg (required)"},
         {"jobs", "N", "trainings at once", std::to_string(hw) + ", the cores this process may use"},
         {"threads-per-job", "N", "worker threads of each training (--set threads wins)", "1"},
         {"quiet", "", "no progress line"},
         {"json", "", "print the statistics as one JSON object on the last line"}},
        argc, argv, first);
    if (args.help()) {
        std::printf(
            "%s",
            args.usage("Trains one agent per seed (hsac train in child processes, --jobs at once) and "
                       "reports the\n"
                       "evaluation metric over seeds: the env's success rate where it has one (Goal: "
                       "P(goal)), else the return, with "
                       "mean, sample\n"
                       "std and a 95% Student t confidence interval, beside the paper's numbers. Writes\n"
                       "DIR/seed-S/ (a run directory each, with train.log), DIR/sweep_config.json, "
                       "DIR/sweep.json,\n"
                       "DIR/table.md and DIR/curve.svg. Resumable: rerunning the same command skips finished "
                       "seeds,\n"
                       "resumes seeds that have a checkpoint and retrains the rest; a different "
                       "configuration for\n"
                       "the same DIR is refused. Exit 1 if a seed failed (the others still finish and are "
                       "reported).\n"
                       "--json: the last line has mean, std, ci95, ci95_low, ci95_high, n, min, max, median, "
                       "metric,\n"
                       "env, failed and wall_s.")
                .c_str());
        return 0;
    }
    Sweep sw;
    if (!args.has("env")) throw UsageError("sweep: --env NAME is required (" + envs::env_names() + ")");
    if (!args.has("out")) throw UsageError("sweep: --out DIR is required");
    sw.env = args.str("env", "");
    sw.preset = args.str("preset", "default");
    sw.protocol = args.str("protocol", "mpdqn");
    if (sw.protocol != "mpdqn" && sw.protocol != "preset")
        throw UsageError("sweep --protocol: '" + sw.protocol + "' is not one of: mpdqn, preset");
    sw.seeds_spec = args.str("seeds", "0-29");
    const std::vector<std::uint64_t> seeds = seed_spec_parse(sw.seeds_spec);
    sw.jobs = static_cast<int>(args.integer("jobs", hw, 1, 4096));
    sw.threads = static_cast<int>(args.integer("threads-per-job", 1, 1, 256));
    sw.quiet = args.flag("quiet");
    sw.dir = args.str("out", "");
    while (sw.dir.size() > 1 && sw.dir.back() == '/') sw.dir.pop_back();
    const char* success = env_info(sw.env).success_label;
    sw.metric = success ? "eval_goal_rate" : "eval_return_mean";
    sw.metric_label = success ? success : "return";

    // the configuration of every seed, resolved here so a typo fails before any child starts
    std::vector<std::string> protocol_sets, user_sets = args.all("set");
    if (sw.protocol == "mpdqn")
        protocol_sets = {"total_episodes=20000", "total_env_steps=10000000000", "final_eval_episodes=1000",
                         "eval_mode=deterministic", "checkpoint_every=50000"};
    sw.child_sets = {"threads=" + std::to_string(sw.threads)};
    sw.child_sets.insert(sw.child_sets.end(), protocol_sets.begin(), protocol_sets.end());
    sw.child_sets.insert(sw.child_sets.end(), user_sets.begin(), user_sets.end());
    sw.cfg = preset_config(sw.env, sw.preset);
    for (const auto& kv : sw.child_sets) {
        const auto eq = kv.find('=');
        if (eq == std::string::npos) throw UsageError("sweep --set: '" + kv + "' is not KEY=VALUE");
        try {
            config_set(sw.cfg, kv.substr(0, eq), kv.substr(eq + 1));
        } catch (const UsageError& e) {
            throw UsageError(std::string("sweep: ") + e.what());
        }
    }
    try {
        config_finalise(sw.cfg);
    } catch (const UsageError& e) {
        throw UsageError(std::string("sweep: ") + e.what());
    }
    sw.threads = sw.cfg.trainer.threads;
    sw.settings = {{"env", sw.env},           {"preset", sw.preset},
                   {"protocol", sw.protocol}, {"protocol_sets", protocol_sets},
                   {"sets", user_sets},       {"config", config_to_json(sw.cfg)}};
    sw.settings["config"].erase("seed");

    // the sweep directory: same configuration or refusal, and one sweep at a time
    const std::string settings_path = sw.dir + "/sweep_config.json";
    if (run::path_exists(settings_path)) {
        check_compatible(settings_path, sw.settings);
    } else if (run::path_exists(sw.dir)) {
        for (const auto& e : fs::directory_iterator(sw.dir))
            if (e.path().filename().string().rfind("seed-", 0) == 0)
                throw UsageError("sweep: '" + sw.dir + "' holds seed directories but no sweep_config.json; " +
                                 "use another --out");
    }
    run::make_dirs(sw.dir);
    const std::string lock_path = sw.dir + "/.sweep.lock";
    const int lock = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock < 0) throw std::runtime_error("cannot create '" + lock_path + "': " + std::strerror(errno));
    if (::flock(lock, LOCK_EX | LOCK_NB) != 0)
        throw UsageError("sweep: another hsac sweep is running in '" + sw.dir + "'");
    if (!run::path_exists(settings_path)) run::atomic_write(settings_path, sw.settings.dump(2) + "\n");

    // what each seed needs
    int n_done = 0, n_resume = 0;
    for (std::uint64_t s : seeds) {
        Seed e;
        e.seed = s;
        e.dir = sw.dir + "/seed-" + std::to_string(s);
        const Json summary = read_summary(e.dir);
        if (summary_complete(summary, sw.cfg.trainer, sw.metric)) {
            e.status = SeedStatus::Done;
            e.summary = summary;
            n_done++;
        } else if (!summary_trained(summary, sw.cfg.trainer) &&
                   run::path_exists(e.dir + "/checkpoints/latest.bin")) {
            e.resume = true;
            n_resume++;
        } else if (run::path_exists(e.dir)) {
            // no checkpoint, or trained without its final evaluation on record: start again
            fs::remove_all(e.dir);
        }
        sw.seeds.push_back(std::move(e));
    }
    if (!sw.quiet)
        std::fprintf(stderr,
                     "sweep %s: %zu seeds, %d finished already, %d to resume, %zu to train; %d jobs\n",
                     sw.env.c_str(), seeds.size(), n_done, n_resume,
                     seeds.size() - std::size_t(n_done + n_resume), sw.jobs);

    // run: at most `jobs` children, polled so the progress line keeps ticking
    sw.t0 = now_s();
    const int devnull = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    std::map<pid_t, std::size_t> running;
    std::size_t next = 0;
    const Seed* last = nullptr;
    double last_print = 0;
    auto pending = [&] {
        while (next < sw.seeds.size() && sw.seeds[next].status != SeedStatus::Pending) next++;
        return next < sw.seeds.size();
    };
    try {
        while (true) {
            while (int(running.size()) < sw.jobs && pending()) {
                Seed& s = sw.seeds[next];
                s.pid = spawn_seed(sw, s, devnull);
                s.status = SeedStatus::Running;
                s.ran = true;
                running[s.pid] = next;
            }
            if (running.empty()) break;
            int status = 0;
            const pid_t pid = ::waitpid(-1, &status, WNOHANG);
            if (pid < 0 && errno != EINTR)
                throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
            if (pid <= 0) {
                if (now_s() - last_print >= 1.0) {
                    sw.progress(last);
                    last_print = now_s();
                }
                ::usleep(20000);
                continue;
            }
            const auto it = running.find(pid);
            if (it == running.end()) continue;
            Seed& s = sw.seeds[it->second];
            running.erase(it);
            s.pid = -1;
            const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
            const Json summary = ok ? read_summary(s.dir) : Json(nullptr);
            if (summary_complete(summary, sw.cfg.trainer, sw.metric)) {
                s.status = SeedStatus::Done;
                s.summary = summary;
                last = &s;
                sw.write_outputs();
            } else if (ok && s.resume && !s.retried && summary_trained(summary, sw.cfg.trainer)) {
                // the checkpoint was the final one (killed before its summary was written): a resumed
                // run has no final evaluation to report, so train the seed again from the start
                if (!sw.quiet)
                    std::fprintf(stderr,
                                 "\nseed %" PRIu64 ": resumed run has no final evaluation; retraining\n",
                                 s.seed);
                fs::remove_all(s.dir);
                s.resume = false;
                s.retried = true;
                s.status = SeedStatus::Pending;
                next = std::min(next, std::size_t(&s - sw.seeds.data()));
            } else {
                s.status = SeedStatus::Failed;
                s.failure =
                    ok ? "exited 0 without a summary.json holding its final evaluation" : exit_text(status);
                std::fprintf(stderr, "\nseed %" PRIu64 " failed (%s); the end of %s/train.log:\n%s", s.seed,
                             s.failure.c_str(), s.dir.c_str(), file_tail(s.dir + "/train.log", 12).c_str());
                sw.write_outputs();
            }
            sw.progress(last);
            last_print = now_s();
        }
    } catch (...) {
        // leave no orphans behind: they would keep writing into DIR
        for (const auto& [pid, k] : running) ::kill(pid, SIGKILL);
        for (const auto& [pid, k] : running) ::waitpid(pid, nullptr, 0);
        throw;
    }
    if (devnull >= 0) ::close(devnull);
    if (!sw.quiet) std::fprintf(stderr, "\n");
    sw.write_outputs();

    // the summary
    const Json r = sw.result_json();
    int ran = 0, resumed = 0;
    std::string failed;
    for (const auto& s : sw.seeds) {
        ran += s.ran && s.status == SeedStatus::Done;
        resumed += s.ran && s.resume && s.status == SeedStatus::Done;
        if (s.status == SeedStatus::Failed) failed += (failed.empty() ? "" : ", ") + std::to_string(s.seed);
    }
    const SampleStats m = sample_stats(sw.values(sw.metric.c_str()));
    std::printf("sweep %s (preset %s, protocol %s): %d/%zu seeds, %s %s ± %s (95%% CI [%s, %s]), std %s\n",
                sw.env.c_str(), sw.preset.c_str(), sw.protocol.c_str(), m.n, sw.seeds.size(),
                sw.metric_label.c_str(), fmt_num(m.mean).c_str(), fmt_num(m.ci95).c_str(),
                fmt_num(m.mean - m.ci95).c_str(), fmt_num(m.mean + m.ci95).c_str(), fmt_num(m.std).c_str());
    std::printf("  trained %d (%d resumed), %d finished before; %s; wall %s\n", ran, resumed, m.n - ran,
                failed.empty() ? "none failed" : ("failed: " + failed).c_str(),
                fmt_duration(now_s() - sw.t0).c_str());
    std::printf("  %s/table.md, sweep.json, curve.svg\n", sw.dir.c_str());
    if (args.flag("json")) std::printf("%s\n", r.dump().c_str());
    ::close(lock);
    if (!failed.empty()) {
        std::fprintf(stderr, "hsac sweep: %zu seed(s) failed: %s\n",
                     std::size_t(std::count(failed.begin(), failed.end(), ',') + 1), failed.c_str());
        return 1;
    }
    return 0;
}

}  // namespace hsac::apps
