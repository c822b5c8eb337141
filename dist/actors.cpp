#include "dist/actors.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <vector>

#include "rl/acting.h"
#include "rl/learner.h"
#include "rl/policy_snapshot.h"
#include "run/input_error.h"

namespace hsac::dist {

namespace {

constexpr int kTagInit = 1, kTagRows = 2, kTagCredit = 3, kTagCtrl = 4;
constexpr std::uint64_t kStreamActor = 21;  // beside the trainer's acting, sampling and tail streams

double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// a waiting loop's sleep: 20 us at first (a lock-step tick waits on the other rank's work), doubling
// to 1 ms, so a rank that waits long leaves its core to the ranks that work
struct Backoff {
    useconds_t us = 20;

    void wait() {
        ::usleep(us);
        us = std::min<useconds_t>(1000, us * 2);
    }
};

struct CreditHead {
    std::int64_t tick;     // the learner committed this tick
    std::int64_t version;  // update count of the parameters that follow (when has_params)
    std::uint8_t warm;     // the learner's warm-up flag for the tick after it
    std::uint8_t has_params;
    std::uint8_t pad[6];
};

struct RowsHead {
    std::int64_t tick;
    std::int64_t version;  // update count of the parameters acted with
};

// appends n elements of p to a byte buffer
template <class T>
void put(std::vector<char>& b, const T* p, std::size_t n) {
    const std::size_t at = b.size();
    b.resize(at + n * sizeof(T));
    if (n) std::memcpy(b.data() + at, p, n * sizeof(T));
}

// reads n elements at the cursor (std::runtime_error on a short message)
template <class T>
void take(const std::vector<char>& b, std::size_t& at, T* p, std::size_t n) {
    if (at + n * sizeof(T) > b.size()) throw std::runtime_error("dist: a short actor message");
    if (n) std::memcpy(p, b.data() + at, n * sizeof(T));
    at += n * sizeof(T);
}

int ceil_cols(int n) {
    return std::max(n, 1);
}

// the learner's side: the trainer's env batch
class RemoteActors final : public rl::BatchEnv {
public:
    RemoteActors(const World& w, const rl::LearnerConfig& lcfg, const rl::TrainerConfig& tcfg, int max_steps,
                 const ActorsConfig& c)
        : w_(w),
          c_(c),
          N_(tcfg.num_envs),
          od_(lcfg.obs_dim),
          max_steps_(max_steps),
          alive_(std::size_t(w.size()), true) {
        rl::Learner probe(lcfg);  // the action layout and the actor's size, as the trainer's learner has them
        dd_ = ceil_cols(probe.layout().D);
        cd_ = ceil_cols(probe.layout().C);
        params_.resize(probe.actor_size());
        alive_[0] = false;
    }

    ~RemoteActors() override {
        // stop every actor and wait (briefly) for its goodbye, so no message is left in flight
        for (int r = 1; r < w_.size(); r++)
            if (alive_[std::size_t(r)]) {
                const char stop = 's';
                w_.send_bytes(r, kTagCtrl, &stop, 1);
            }
        std::vector<char> b;
        for (int r = 1; r < w_.size(); r++) {
            if (!alive_[std::size_t(r)]) continue;
            // the rows of ticks it ran ahead, until its goodbye, then those posted before it
            const double t0 = now_s();
            bool bye = false;
            while (!bye && now_s() - t0 < 5) {
                while (w_.poll_bytes(r, kTagRows, b)) {
                }
                bye = w_.poll_bytes(r, kTagCtrl, b);
                w_.progress();
                ::usleep(200);
            }
            while (w_.poll_bytes(r, kTagRows, b)) {
            }
        }
    }

    int num_envs() const override { return N_; }

    int obs_dim() const override { return od_; }

    int max_episode_steps() const override { return max_steps_; }

    bool acts() const override { return true; }

    void reset_range(int begin, int end, float* obs) override {
        if (begin != 0 || end != N_) throw std::logic_error("RemoteActors: resets the whole batch only");
        std::vector<char> b;
        for (int r = 1; r < w_.size(); r++) {
            const EnvShare s = actor_share(N_, w_.size() - 1, r);
            if (!wait(r, kTagInit, b)) {
                drop(r, "its first observations");
                std::fill(obs + std::size_t(s.first) * std::size_t(od_),
                          obs + std::size_t(s.first + s.count) * std::size_t(od_), 0.0f);
                continue;
            }
            std::size_t at = 0;
            take(b, at, obs + std::size_t(s.first) * std::size_t(od_),
                 std::size_t(s.count) * std::size_t(od_));
        }
    }

    void step_range(int, int, const std::int32_t*, const float*, const rl::EnvStepIO&) override {
        throw std::logic_error("RemoteActors: its envs act themselves (act_and_step)");
    }

    void act_and_step(std::int64_t tick, bool warmup, const rl::PolicySnapshot& snap,
                      const rl::ActingIO& io) override {
        if (tick > 0) credit(tick - 1, warmup, snap);
        std::vector<char>& b = buf_;
        for (int r = 1; r < w_.size(); r++) {
            const EnvShare s = actor_share(N_, w_.size() - 1, r);
            const std::size_t f = std::size_t(s.first), n = std::size_t(s.count), od = std::size_t(od_);
            if (alive_[std::size_t(r)] && !wait(r, kTagRows, b)) drop(r, "tick " + std::to_string(tick));
            if (!alive_[std::size_t(r)]) {
                std::fill(io.live + f, io.live + f + n, std::uint8_t(0));
                std::fill(io.step.reward + f, io.step.reward + f + n, 0.0f);
                std::fill(io.step.terminated + f, io.step.terminated + f + n, std::uint8_t(0));
                std::fill(io.step.truncated + f, io.step.truncated + f + n, std::uint8_t(0));
                std::fill(io.step.success + f, io.step.success + f + n, std::uint8_t(0));
                continue;
            }
            std::size_t at = 0;
            RowsHead h{};
            take(b, at, &h, 1);
            if (h.tick != tick)
                throw std::runtime_error("dist: actor rank " + std::to_string(r) + " sent tick " +
                                         std::to_string(h.tick) + " for tick " + std::to_string(tick));
            take(b, at, io.ad + f * std::size_t(dd_), n * std::size_t(dd_));
            take(b, at, io.ac + f * std::size_t(cd_), n * std::size_t(cd_));
            take(b, at, io.logp_d + f, n);
            take(b, at, io.logp_c + f, n);
            take(b, at, io.step.obs + f * od, n * od);
            take(b, at, io.step.final_obs + f * od, n * od);
            take(b, at, io.step.reward + f, n);
            take(b, at, io.step.terminated + f, n);
            take(b, at, io.step.truncated + f, n);
            take(b, at, io.step.success + f, n);
            std::fill(io.live + f, io.live + f + n, std::uint8_t(1));
        }
        if (std::none_of(alive_.begin(), alive_.end(), [](bool a) { return a; }))
            throw std::runtime_error("train --distributed: every actor rank is lost; the run cannot go on");
    }

    std::string save_state() const override { return rl::kEnvStateAbsent; }

    void load_state(const std::string&) override {
        throw std::logic_error("RemoteActors: a distributed run is never resumed");
    }

private:
    // the message of `tag` from rank r, waiting at most the timeout
    bool wait(int r, int tag, std::vector<char>& b) {
        const double t0 = now_s();
        Backoff nap;
        while (!w_.poll_bytes(r, tag, b)) {
            if (now_s() - t0 > c_.timeout_s) return false;
            w_.progress();
            nap.wait();
        }
        return true;
    }

    void drop(int r, const std::string& what) {
        alive_[std::size_t(r)] = false;
        w_.forget(r);
        w_.abandon();
        std::fprintf(stderr,
                     "\nhsac train: actor rank %d sent nothing for %.0f s (waiting for %s); dropped, the run "
                     "goes on with the other actors\n",
                     r, c_.timeout_s, what.c_str());
    }

    // tick t is committed: the next tick's warm-up flag, and the actor's parameters when they are
    // at least M updates newer than the last ones sent
    void credit(std::int64_t t, bool warmup, const rl::PolicySnapshot& snap) {
        CreditHead h{};
        h.tick = t;
        h.warm = warmup ? 1 : 0;
        rl::SnapshotRead info;
        if (snap.read_if_newer(params_.data(), have_, &info)) {
            have_ = info.version;
            if (std::int64_t(info.tag) - std::int64_t(sent_version_) >= c_.snapshot_every) {
                h.has_params = 1;
                sent_version_ = info.tag;
            }
        }
        h.version = std::int64_t(sent_version_);
        msg_.clear();
        put(msg_, &h, 1);
        if (h.has_params) put(msg_, params_.data(), params_.size());
        for (int r = 1; r < w_.size(); r++)
            if (alive_[std::size_t(r)]) w_.post_bytes(r, kTagCredit, msg_);
    }

    const World& w_;
    ActorsConfig c_;
    int N_, od_, max_steps_, dd_ = 1, cd_ = 1;
    std::vector<bool> alive_;
    std::vector<float> params_;
    std::uint64_t have_ = 0, sent_version_ = 0;
    std::vector<char> buf_, msg_;
};

// a credit an actor holds until its tick comes
struct Credit {
    std::int64_t apply_at = 0;
    bool warm = false;
    bool has_params = false;
    std::int64_t version = 0;
    std::vector<float> params;
};

}  // namespace

EnvShare actor_share(int num_envs, int actors, int rank) {
    const int base = num_envs / actors, extra = num_envs % actors, k = rank - 1;
    return {k * base + std::min(k, extra), base + (k < extra ? 1 : 0)};
}

std::uint64_t actor_seed(std::uint64_t seed, int rank) {
    // splitmix64 of (seed, rank): far from every training seed's own streams
    std::uint64_t z = seed * 0x9E3779B97F4A7C15ull + std::uint64_t(rank) * 0xD1B54A32D192ED03ull + 0x51ED27u;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

std::unique_ptr<rl::BatchEnv> remote_actors(const World& w, const rl::LearnerConfig& lcfg,
                                            const rl::TrainerConfig& tcfg, int max_episode_steps,
                                            const ActorsConfig& c) {
    if (w.size() < 2)
        throw run::InputError("train --distributed: needs at least 2 MPI ranks (1 learner, 1 actor)");
    if (tcfg.num_envs < w.size() - 1)
        throw run::InputError("train --distributed: num_envs " + std::to_string(tcfg.num_envs) +
                              " is fewer than the " + std::to_string(w.size() - 1) + " actor ranks");
    return std::make_unique<RemoteActors>(w, lcfg, tcfg, max_episode_steps, c);
}

int actor_run(const World& w, const rl::LearnerConfig& lcfg, const rl::TrainerConfig& tcfg,
              const rl::EnvFactory& make_env, const ActorsConfig& c) {
    const EnvShare share = actor_share(tcfg.num_envs, w.size() - 1, w.rank());
    const int n = share.count;
    const std::uint64_t seed = actor_seed(tcfg.seed, w.rank());
    rl::Learner learner(lcfg);  // the policy and its initial parameters, as rank 0's
    const nn::ActionLayout& lay = learner.layout();
    const int dd = ceil_cols(lay.D), cd = ceil_cols(lay.C), od = lcfg.obs_dim;
    auto env = make_env(seed, n);
    const std::size_t N = std::size_t(n);
    std::vector<float> obs(N * std::size_t(od)), next(obs.size()), fin(obs.size()), reward(N), logp_d(N),
        logp_c(N), ac(N * std::size_t(cd));
    std::vector<std::int32_t> ad(N * std::size_t(dd));
    std::vector<std::uint8_t> term(N), trunc(N), success(N);
    env->reset_range(0, n, obs.data());
    w.send_bytes(0, kTagInit, obs.data(), obs.size() * sizeof(float));
    rl::ActingState act = acting_create(learner.policy(), learner.actor_params(), learner.actor_size(), n,
                                        rl::RngStream(seed, kStreamActor));
    std::deque<Credit> pending;
    std::int64_t have = -1, version = 0;
    bool warm = tcfg.warmup_steps > 0;
    double heard = now_s();
    std::vector<char> b, out;
    Backoff nap;
    auto apply = [&](const Credit& k) {
        warm = k.warm;
        if (k.has_params) {
            act.params = k.params;
            version = k.version;
        }
    };
    for (std::int64_t tau = 0;;) {
        if (w.poll_bytes(0, kTagCtrl, b)) {
            const char bye = 'b';
            w.send_bytes(0, kTagCtrl, &bye, 1);
            return 0;
        }
        while (w.poll_bytes(0, kTagCredit, b)) {
            heard = now_s();
            std::size_t at = 0;
            CreditHead h{};
            take(b, at, &h, 1);
            Credit k;
            k.apply_at = h.tick + c.max_lag + 1;
            k.warm = h.warm != 0;
            k.has_params = h.has_params != 0;
            k.version = h.version;
            if (k.has_params) {
                k.params.resize(act.params.size());
                take(b, at, k.params.data(), k.params.size());
            }
            have = h.tick;
            if (c.deterministic)
                pending.push_back(std::move(k));
            else
                apply(k);
        }
        if (have < tau - c.max_lag - 1) {
            // the learner may be waiting out a lost actor (timeout_s each) or evaluating: patience
            if (now_s() - heard > 3 * c.timeout_s + 60) {
                std::fprintf(stderr,
                             "hsac train: actor rank %d: the learner sent nothing for %.0f s; stopping\n",
                             w.rank(), now_s() - heard);
                w.abandon();
                return 1;
            }
            w.progress();
            nap.wait();
            continue;
        }
        nap = Backoff{};
        while (!pending.empty() && pending.front().apply_at <= tau) {
            apply(pending.front());
            pending.pop_front();
        }
        if (warm) {
            rl::acting_random(ad.data(), ac.data(), act.rng, lay, cd, n);
            std::fill(logp_d.begin(), logp_d.end(), 0.0f);
            std::fill(logp_c.begin(), logp_c.end(), 0.0f);
        } else {
            rl::acting_policy(ad.data(), ac.data(), logp_d.data(), logp_c.data(), act, obs.data(),
                              learner.policy(), n);
        }
        env->step_range(0, n, ad.data(), ac.data(),
                        {next.data(), fin.data(), reward.data(), term.data(), trunc.data(), success.data()});
        out.clear();
        const RowsHead h{tau, version};
        put(out, &h, 1);
        put(out, ad.data(), ad.size());
        put(out, ac.data(), ac.size());
        put(out, logp_d.data(), N);
        put(out, logp_c.data(), N);
        put(out, next.data(), next.size());
        put(out, fin.data(), fin.size());
        put(out, reward.data(), N);
        put(out, term.data(), N);
        put(out, trunc.data(), N);
        put(out, success.data(), N);
        w.post_bytes(0, kTagRows, out);
        std::swap(obs, next);
        tau++;
    }
}

}  // namespace hsac::dist
