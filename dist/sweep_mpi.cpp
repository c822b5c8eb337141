#include "dist/sweep_mpi.h"

#include <algorithm>
#include <cinttypes>
#include <csignal>
#include <cstdio>
#include <map>
#include <set>
#include <stdexcept>
#include <unistd.h>

#include "rl/clock.h"
#include "run/files.h"
#include "run/input_error.h"

#include <sys/wait.h>

namespace hsac::dist {

namespace {

using Json = nlohmann::json;

using rl::now_s;

constexpr double kBeat = 1.0;        // seconds between heartbeats
constexpr useconds_t kIdle = 20000;  // the loops' sleep when nothing happened

// a worker as rank 0 sees it
struct Rank {
    int slots = 0;
    bool alive = false;
    double heard = 0;
    std::string host;
    std::set<std::size_t> running;  // seed indices
};

struct Coordinator {
    std::vector<run::SweepSeed>& seeds;
    const run::SweepSpec& spec;
    const run::PoolHooks& hooks;
    const World& w;
    double timeout;
    std::vector<Rank> ranks;
    std::vector<std::set<int>> lost_on;  // per seed: ranks its training was lost on
    run::SeedPool pool;

    Coordinator(std::vector<run::SweepSeed>& s, const run::SweepSpec& sp, const run::PoolHooks& h,
                const World& ww, double t)
        : seeds(s),
          spec(sp),
          hooks(h),
          w(ww),
          timeout(t),
          ranks(std::size_t(ww.size())),
          lost_on(s.size()),
          pool(sp) {}

    std::string name(int r) const {
        return "rank " + std::to_string(r) + " (" + ranks[std::size_t(r)].host + ")";
    }

    // a seed's training ended on rank r with this waitpid status
    void finished(std::size_t k, int status, int r) {
        run::SweepSeed& s = seeds[k];
        ranks[std::size_t(r)].running.erase(k);
        if (WIFSIGNALED(status) && lost_on[k].empty() && alive_ranks() > 1) {
            std::fprintf(stderr, "hsac sweep: seed %" PRIu64 " was %s on %s; retrying it on another rank\n",
                         s.seed, run::exit_text(status).c_str(), name(r).c_str());
            requeue(k, r);
            return;
        }
        hooks.on_exit(s, status);
    }

    // the seed goes back to Pending, planned again from what its lost training left
    void requeue(std::size_t k, int r) {
        lost_on[k].insert(r);
        run::SweepSeed& s = seeds[k];
        run::SweepSeed fresh = run::seed_plan(spec, s.seed);
        if (fresh.status == run::SeedStatus::Done) {
            s.status = run::SeedStatus::Running;
            hooks.on_exit(s, 0);  // the summary is there: seed_finish takes it
            return;
        }
        s.status = run::SeedStatus::Pending;
        s.resume = fresh.resume;
        s.pid = -1;
    }

    int alive_ranks() const {
        int n = 0;
        for (const Rank& x : ranks) n += x.alive;
        return n;
    }

    // the rank that takes seed k now, or -1: one with a free slot, preferring ranks it was not lost on
    int pick(std::size_t k) const {
        int fallback = -1;
        for (int r = 0; r < w.size(); r++) {
            const Rank& x = ranks[std::size_t(r)];
            if (!x.alive || int(x.running.size()) >= x.slots) continue;
            if (!lost_on[k].count(r)) return r;
            if (fallback < 0) fallback = r;
        }
        // a seed lost on every live rank may go back to one of them
        for (int r = 0; r < w.size(); r++)
            if (ranks[std::size_t(r)].alive && !lost_on[k].count(r)) return -1;
        return fallback;
    }

    void assign() {
        for (std::size_t k = 0; k < seeds.size(); k++) {
            if (seeds[k].status != run::SeedStatus::Pending) continue;
            const int r = pick(k);
            if (r < 0) continue;
            run::SweepSeed& s = seeds[k];
            if (r == 0) {
                pool.start(s);
            } else {
                w.send(r, Json{{"type", "assign"}, {"k", k}, {"seed", s.seed}, {"resume", s.resume}});
                s.status = run::SeedStatus::Running;
                s.ran = true;
            }
            ranks[std::size_t(r)].running.insert(k);
        }
    }

    void receive() {
        int from = -1;
        while (auto msg = w.poll(from)) {
            if (from <= 0 || from >= w.size()) continue;
            Rank& x = ranks[std::size_t(from)];
            if (!x.alive) continue;  // a rank given up on stays given up on
            x.heard = now_s();
            if (msg->value("type", "") != "result") continue;
            const std::size_t k = msg->value("k", std::size_t(0));
            if (k < seeds.size() && x.running.count(k)) finished(k, msg->value("status", 0), from);
        }
    }

    void check_lost() {
        const double t = now_s();
        for (int r = 1; r < w.size(); r++) {
            Rank& x = ranks[std::size_t(r)];
            if (!x.alive || t - x.heard < timeout) continue;
            x.alive = false;
            std::string list;
            for (std::size_t k : x.running)
                list += (list.empty() ? "" : ", ") + std::to_string(seeds[k].seed);
            std::fprintf(stderr, "hsac sweep: %s lost (no word for %.0f s)%s\n", name(r).c_str(), t - x.heard,
                         list.empty() ? "" : ("; its seeds " + list + " go to other ranks").c_str());
            const std::set<std::size_t> was = x.running;
            x.running.clear();
            for (std::size_t k : was) requeue(k, r);
        }
    }

    bool busy() const {
        for (const auto& s : seeds)
            if (s.status == run::SeedStatus::Pending || s.status == run::SeedStatus::Running) return true;
        return false;
    }

    void run() {
        double last_beat = 0, last_progress = 0;
        while (true) {
            receive();
            int status = 0;
            while (run::SweepSeed* s = pool.reap(status)) finished(std::size_t(s - seeds.data()), status, 0);
            check_lost();
            assign();
            if (!busy()) break;
            const double t = now_s();
            if (t - last_beat >= kBeat) {
                for (int r = 1; r < w.size(); r++)
                    if (ranks[std::size_t(r)].alive) w.send(r, Json{{"type", "beat"}});
                last_beat = t;
            }
            if (t - last_progress >= 1.0 && hooks.on_progress) {
                hooks.on_progress();
                last_progress = t;
            }
            ::usleep(kIdle);
        }
        const bool lost = alive_ranks() < w.size();
        if (lost) w.abandon();
        for (int r = 1; r < w.size(); r++)
            if (ranks[std::size_t(r)].alive) w.send(r, Json{{"type", "stop"}, {"finalize", !lost}});
    }
};

// the next message from rank 0, waiting at most `timeout` seconds
std::optional<Json> wait_from_root(const World& w, double timeout) {
    const double t0 = now_s();
    while (now_s() - t0 < timeout) {
        int from = -1;
        if (auto msg = w.poll(from))
            if (from == 0) return msg;
        ::usleep(kIdle);
    }
    return std::nullopt;
}

}  // namespace

std::vector<RankInfo> sweep_start_workers(const World& w, const run::SweepSpec& spec, double rank_timeout_s) {
    std::vector<RankInfo> info(std::size_t(w.size()));
    info[0] = {spec.jobs, w.host()};
    for (int r = 1; r < w.size(); r++) w.send(r, Json{{"type", "go"}});
    std::vector<std::string> problems;
    std::vector<bool> heard(std::size_t(w.size()), false);
    int left = w.size() - 1;
    const double t0 = now_s();
    while (left > 0 && now_s() - t0 < rank_timeout_s) {
        int from = -1;
        auto msg = w.poll(from);
        if (!msg) {
            ::usleep(kIdle);
            continue;
        }
        if (from <= 0 || from >= w.size() || heard[std::size_t(from)] || msg->value("type", "") != "hello")
            continue;
        heard[std::size_t(from)] = true;
        left--;
        info[std::size_t(from)] = {std::max(1, msg->value("jobs", 1)), msg->value("host", "?")};
        if (!msg->value("ok", false))
            problems.push_back("rank " + std::to_string(from) + " (" + msg->value("host", "?") +
                               "): " + msg->value("error", "?"));
    }
    for (int r = 1; r < w.size(); r++)
        if (!heard[std::size_t(r)])
            problems.push_back("rank " + std::to_string(r) + ": no answer in " +
                               std::to_string(int(rank_timeout_s)) + " s");
    if (problems.empty()) return info;
    sweep_abort_workers(w);
    std::string msg =
        "sweep: not every rank can take part (the sweep directory must be on a filesystem "
        "every rank sees):";
    for (const auto& p : problems) msg += "\n  " + p;
    throw run::InputError(msg);
}

void sweep_abort_workers(const World& w) {
    for (int r = 1; r < w.size(); r++) w.send(r, Json{{"type", "abort"}});
}

void sweep_coordinate(std::vector<run::SweepSeed>& seeds, const run::SweepSpec& spec,
                      const run::PoolHooks& hooks, const World& w, const std::vector<RankInfo>& ranks,
                      double rank_timeout_s) {
    Coordinator c(seeds, spec, hooks, w, rank_timeout_s);
    for (std::size_t r = 0; r < ranks.size() && r < c.ranks.size(); r++)
        c.ranks[r] = {ranks[r].slots, true, now_s(), ranks[r].host, {}};
    c.run();
}

int sweep_work(const run::SweepSpec& spec, const World& w, double rank_timeout_s) {
    auto go = wait_from_root(w, 1e9);
    if (!go || go->value("type", "") != "go") return 2;  // rank 0 reported why
    Json hello = {{"type", "hello"}, {"jobs", spec.jobs}, {"host", w.host()}, {"ok", true}};
    try {
        run::sweep_config_check(spec.dir + "/sweep_config.json", spec.settings, spec.config_defaults);
    } catch (const std::exception& e) {
        hello["ok"] = false;
        hello["error"] = e.what();
    }
    w.send(0, hello);
    if (!hello["ok"].get<bool>()) {
        wait_from_root(w, rank_timeout_s);  // the abort
        return 2;
    }
    run::SeedPool pool(spec);
    std::map<std::size_t, run::SweepSeed> mine;  // by seed index; stable addresses while running
    double heard = now_s(), last_beat = 0;
    while (true) {
        int from = -1;
        while (auto msg = w.poll(from)) {
            if (from != 0) continue;
            heard = now_s();
            const std::string type = msg->value("type", "");
            if (type == "stop") {
                if (!msg->value("finalize", true)) w.abandon();
                return 0;
            }
            if (type == "abort") return 2;
            if (type != "assign") continue;
            const std::size_t k = msg->value("k", std::size_t(0));
            run::SweepSeed& s = mine[k];
            s = run::SweepSeed{};
            s.seed = msg->value("seed", std::uint64_t(0));
            s.dir = spec.dir + "/seed-" + std::to_string(s.seed);
            s.resume = msg->value("resume", false);
            pool.start(s);
        }
        int status = 0;
        while (run::SweepSeed* s = pool.reap(status)) {
            for (auto it = mine.begin(); it != mine.end(); ++it)
                if (&it->second == s) {
                    w.send(0, Json{{"type", "result"}, {"k", it->first}, {"status", status}});
                    mine.erase(it);
                    break;
                }
        }
        const double t = now_s();
        if (t - heard > rank_timeout_s) {
            std::fprintf(stderr,
                         "hsac sweep: rank %d: rank 0 silent for %.0f s; stopping this rank's trainings\n",
                         w.rank(), t - heard);
            w.abandon();
            return 1;  // the pool's destructor kills them
        }
        if (t - last_beat >= kBeat) {
            w.send(0, Json{{"type", "beat"}});
            last_beat = t;
        }
        ::usleep(kIdle);
    }
}

}  // namespace hsac::dist
