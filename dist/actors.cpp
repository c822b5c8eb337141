#include "dist/actors.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <sched.h>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <vector>

#include "nn/action_space.h"
#include "nn/blob.h"
#include "rl/acting.h"
#include "rl/clock.h"
#include "rl/learner.h"
#include "rl/policy_snapshot.h"
#include "run/input_error.h"

namespace hsac::dist {

namespace {

constexpr int kTagInit = 1, kTagRows = 2, kTagCredit = 3, kTagCtrl = 4, kTagState = 5, kTagConfig = 6,
              kTagBeat = 7;
constexpr std::uint64_t kStreamActor = 21;  // beside the trainer's acting, sampling and tail streams

// control bytes: learner → actor, then actor → learner
constexpr char kGo = 'g', kResume = 'r', kStop = 's', kQuery = 'q', kAbandon = 'x', kPark = 'p';
constexpr char kBye = 'b', kAck = 'a', kFail = 'e';

constexpr std::string_view kActorMagic = "hsac-actor-state";
constexpr std::uint32_t kActorVersion = 1, kRemoteVersion = 1;

using rl::now_s;

// a waiting loop's pause: 64 yields first (a lock-step tick waits microseconds for the other rank's
// work, and usleep(20) takes some 87 us here; a yield gives the core away only when
// another process wants it), then sleeps from 20 us doubling to 1 ms, so a rank that waits long
// leaves its core to the ranks that work
struct Backoff {
    int spins = 64;
    useconds_t us = 20;

    void wait() {
        if (spins > 0) {
            spins--;
            ::sched_yield();
            return;
        }
        ::usleep(us);
        us = std::min<useconds_t>(1000, us * 2);
    }
};

struct CreditHead {
    std::int64_t tick;     // the learner consumed this actor's rows up to this tick of the actor's
    std::int64_t version;  // update count of the parameters that follow (when has_params)
    std::uint8_t warm;     // the learner's warm-up flag for the tick after it
    std::uint8_t has_params;
    std::uint8_t pad[6];
};

struct RowsHead {
    std::int64_t tick;     // the actor's tick
    std::int64_t version;  // update count of the parameters acted with (−1: warm-up, uniform actions)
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

// the bytes of one rows message of n envs
std::size_t rows_bytes(std::size_t n, std::size_t od, std::size_t dd, std::size_t cd) {
    return sizeof(RowsHead) + n * (dd * sizeof(std::int32_t) + (cd + 2 + 2 * od + 1) * sizeof(float) + 3);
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
          peer_(std::size_t(w.size())) {
        rl::Learner probe(lcfg);  // the action layout and the actor's size, as the trainer's learner has them
        dd_ = ceil_cols(probe.layout().D);
        choices_ = probe.layout().K;
        cd_ = ceil_cols(probe.layout().C);
        params_.resize(probe.actor_size());
        last_obs_.assign(std::size_t(N_) * std::size_t(od_), 0.0f);
        peer_[0].alive = false;
        for (int r = 1; r < w.size(); r++) peer_[std::size_t(r)].share = actor_share(N_, w.size() - 1, r);
    }

    ~RemoteActors() override {
        // stop every actor and wait (briefly) for its goodbye, so no message is left in flight; after
        // a lost actor, the others end without MPI_Finalize too (its fence would wait for the dead)
        const char stop[2] = {kStop, lost_ ? kAbandon : kStop};
        const auto stays = [](const Peer& p) { return p.alive || p.parked; };
        for (int r = 1; r < w_.size(); r++)
            if (stays(peer_[std::size_t(r)])) w_.send_bytes(r, kTagCtrl, stop, 2);
        std::vector<char> b;
        const auto drain = [&](int r) {
            while (w_.poll_bytes(r, kTagRows, b) || w_.poll_bytes(r, kTagBeat, b) ||
                   w_.poll_bytes(r, kTagState, b)) {
            }
        };
        for (int r = 1; r < w_.size(); r++) {
            if (!stays(peer_[std::size_t(r)])) continue;
            // the rows of ticks it ran ahead (and a state it posted), until its goodbye, then those
            // posted before it
            const double t0 = now_s();
            bool bye = false;
            while (!bye && now_s() - t0 < 5) {
                drain(r);
                bye = w_.poll_bytes(r, kTagCtrl, b) && !b.empty() && b[0] == kBye;
                w_.progress();
                ::usleep(200);
            }
            drain(r);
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
            const EnvShare s = peer_[std::size_t(r)].share;
            float* dst = obs + std::size_t(s.first) * std::size_t(od_);
            const std::size_t n = std::size_t(s.count) * std::size_t(od_);
            if (!wait(r, kTagInit, b)) {
                drop(r, "its first observations");
                std::fill(dst, dst + n, 0.0f);
                continue;
            }
            std::size_t at = 0;
            take(b, at, dst, n);
            std::copy(dst, dst + n, &last_obs_[std::size_t(s.first) * std::size_t(od_)]);
        }
    }

    void step_range(int, int, const std::int32_t*, const float*, const rl::EnvStepIO&) override {
        throw std::logic_error("RemoteActors: its envs act themselves (act_and_step)");
    }

    void act_and_step(std::int64_t tick, bool warmup, const rl::PolicySnapshot& snap,
                      const rl::ActingIO& io) override {
        if (tick != last_tick_ + 1)
            throw run::InputError("checkpoint: the trainer is at tick " + std::to_string(tick) +
                                  ", its distributed actors' state after tick " + std::to_string(last_tick_));
        start();
        credit(warmup, snap);
        drain_beats();
        if (c_.deterministic) {
            // rank order, each actor's rows of this very tick
            for (int r = 1; r < w_.size(); r++) {
                Peer& p = peer_[std::size_t(r)];
                if (p.alive && !next_rows(r, buf_, true)) drop(r, "tick " + std::to_string(tick));
                if (p.alive)
                    consume(r, buf_, io);
                else
                    idle(r, io);
            }
        } else {
            arrivals(io);
        }
        last_tick_ = tick;
        if (live_actors() == 0)
            throw std::runtime_error("train --distributed: every actor rank is lost; the run cannot go on");
    }

    // Called by the trainer only in commit (never beside act_and_step): it asks every actor for its
    // state and moves the rows it has posted since into the inbox, which changes nothing the run
    // computes, so the const method does it through a non-const this.
    std::string save_state() const override { return const_cast<RemoteActors*>(this)->gather_state(); }

    void load_state(const std::string& blob) override;

    bool take_acting_lag(rl::ActingLag* out) override {
        lag_.actors = w_.size() - 1;
        lag_.actors_live = live_actors();
        *out = lag_;
        lag_ = rl::ActingLag{};
        return true;
    }

private:
    struct Peer {
        bool alive = true;
        EnvShare share;
        std::int64_t next = 0;           // the actor's next tick to consume
        bool parked = false;             // lost before the checkpoint a run resumed from: idle until the end
        std::int64_t credited = -1;      // the tick its last credit acknowledged
        std::uint64_t sent_version = 0;  // the update count of the parameters it was last sent
        std::deque<std::vector<char>> inbox;  // its rows moved out of MPI by a state query
        double heard = 0;                     // when its rows or heartbeat last came (arrival order)
    };

    int live_actors() const {
        return int(std::count_if(peer_.begin(), peer_.end(), [](const Peer& p) { return p.alive; }));
    }

    // the first tick (or a state query before one) lets the actors go, unless a resume did
    void start() {
        if (started_) return;
        started_ = true;
        const double t = now_s();
        for (int r = 1; r < w_.size(); r++) {
            peer_[std::size_t(r)].heard = t;
            if (peer_[std::size_t(r)].alive) w_.send_bytes(r, kTagCtrl, &kGo, 1);
        }
    }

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

    // actor r's next rows message (from the inbox first), waiting for it or not
    bool next_rows(int r, std::vector<char>& b, bool block) {
        Peer& p = peer_[std::size_t(r)];
        if (!p.inbox.empty()) {
            b = std::move(p.inbox.front());
            p.inbox.pop_front();
            return true;
        }
        if (block ? wait(r, kTagRows, b) : w_.poll_bytes(r, kTagRows, b)) {
            p.heard = now_s();
            return true;
        }
        return false;
    }

    void drain_beats() {
        for (int r = 1; r < w_.size(); r++)
            while (peer_[std::size_t(r)].alive && w_.poll_bytes(r, kTagBeat, beat_))
                peer_[std::size_t(r)].heard = now_s();
    }

    // without --deterministic: the actors whose rows have come, in the order they come; the others'
    // rows are idle this tick (the learner never waits on a slow actor, only for a first arrival)
    void arrivals(const rl::ActingIO& io) {
        got_.assign(std::size_t(w_.size()), 0);
        Backoff nap;
        for (bool any = false;;) {
            for (int r = 1; r < w_.size(); r++) {
                if (!peer_[std::size_t(r)].alive || got_[std::size_t(r)] || !next_rows(r, buf_, false))
                    continue;
                consume(r, buf_, io);
                got_[std::size_t(r)] = 1;
                any = true;
            }
            if (any) break;
            drain_beats();
            silent_drops();
            if (live_actors() == 0) return;
            w_.progress();
            nap.wait();
        }
        silent_drops();
        for (int r = 1; r < w_.size(); r++)
            if (!got_[std::size_t(r)]) idle(r, io);
    }

    // arrival order: an actor neither rows nor heartbeat came from for the timeout is lost
    void silent_drops() {
        const double t = now_s();
        for (int r = 1; r < w_.size(); r++) {
            const Peer& p = peer_[std::size_t(r)];
            if (p.alive && (got_.empty() || !got_[std::size_t(r)]) && t - p.heard > c_.timeout_s)
                drop(r, "its rows or a heartbeat");
        }
    }

    // rank r's rows into the batch
    void consume(int r, const std::vector<char>& b, const rl::ActingIO& io) {
        Peer& p = peer_[std::size_t(r)];
        const std::size_t f = std::size_t(p.share.first), n = std::size_t(p.share.count),
                          od = std::size_t(od_);
        std::size_t at = 0;
        RowsHead h{};
        take(b, at, &h, 1);
        if (h.tick != p.next)
            throw std::runtime_error("dist: actor rank " + std::to_string(r) + " sent tick " +
                                     std::to_string(h.tick) + " for tick " + std::to_string(p.next));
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
        std::copy(io.step.obs + f * od, io.step.obs + (f + n) * od, &last_obs_[f * od]);
        p.next++;
        if (h.version < 0) return;  // warm-up rows: no policy to be stale
        const std::int64_t lag = std::max<std::int64_t>(0, std::int64_t(tag_now_) - h.version);
        lag_.batches++;
        lag_.lag_sum += double(lag);
        lag_.lag_max = std::max(lag_.lag_max, lag);
    }

    // rank r's rows take no step this tick: they keep the observation they hold
    void idle(int r, const rl::ActingIO& io) {
        const EnvShare s = peer_[std::size_t(r)].share;
        const std::size_t f = std::size_t(s.first), n = std::size_t(s.count), od = std::size_t(od_);
        std::fill(io.live + f, io.live + f + n, std::uint8_t(0));
        std::fill(io.step.reward + f, io.step.reward + f + n, 0.0f);
        std::fill(io.step.terminated + f, io.step.terminated + f + n, std::uint8_t(0));
        std::fill(io.step.truncated + f, io.step.truncated + f + n, std::uint8_t(0));
        std::fill(io.step.success + f, io.step.success + f + n, std::uint8_t(0));
        std::copy(&last_obs_[f * od], &last_obs_[(f + n) * od], io.step.obs + f * od);
    }

    void drop(int r, const std::string& what) {
        lost_ = true;
        peer_[std::size_t(r)].alive = false;
        peer_[std::size_t(r)].inbox.clear();
        w_.forget(r);
        w_.abandon();
        std::fprintf(stderr,
                     "\nhsac train: actor rank %d sent nothing for %.0f s (waiting for %s); dropped, the run "
                     "goes on with the other actors\n",
                     r, c_.timeout_s, what.c_str());
    }

    // An actor whose rows were consumed since its last credit gets one: its rows are consumed up to
    // its tick next − 1, the next tick's warm-up flag, and the actor's parameters when they are at
    // least M updates newer than the last ones it was sent. One credit per consumed rows message, so
    // an actor that has stopped consuming (dead, or slow) is never flooded: at most K + 1 credits
    // are ever in flight to it. In deterministic mode every actor is consumed every tick, so every
    // one gets every tick's credit, with the same parameters.
    void credit(bool warmup, const rl::PolicySnapshot& snap) {
        rl::SnapshotRead info;
        if (snap.read_if_newer(params_.data(), have_, &info)) {
            have_ = info.version;
            tag_now_ = info.tag;
        }
        CreditHead h{};
        h.warm = warmup ? 1 : 0;
        for (int r = 1; r < w_.size(); r++) {
            Peer& p = peer_[std::size_t(r)];
            if (!p.alive || p.next - 1 <= p.credited) continue;
            h.tick = p.credited = p.next - 1;
            h.has_params = std::int64_t(tag_now_) - std::int64_t(p.sent_version) >= c_.snapshot_every ? 1 : 0;
            if (h.has_params) p.sent_version = tag_now_;
            h.version = std::int64_t(p.sent_version);
            msg_.clear();
            put(msg_, &h, 1);
            if (h.has_params) put(msg_, params_.data(), params_.size());
            w_.post_bytes(r, kTagCredit, msg_);
        }
    }

    std::string gather_state();

    // a held rows message's content: discrete actions within the layout, finite numbers, flags 0 or 1
    bool rows_valid(const std::string& m, int n) const {
        const std::size_t N = std::size_t(n), dd = std::size_t(dd_), cd = std::size_t(cd_),
                          od = std::size_t(od_);
        std::size_t at = sizeof(RowsHead);
        std::vector<std::int32_t> ad(N * dd);
        std::memcpy(ad.data(), m.data() + at, ad.size() * sizeof(std::int32_t));
        at += ad.size() * sizeof(std::int32_t);
        for (std::size_t i = 0; i < N; i++)
            for (std::size_t k = 0; k < dd; k++) {
                const std::int32_t a = ad[i * dd + k], K = choices_.empty() ? 1 : choices_[k];
                if (a < 0 || a >= K) return false;
            }
        std::vector<float> f(N * (cd + 2 + 2 * od + 1));
        std::memcpy(f.data(), m.data() + at, f.size() * sizeof(float));
        at += f.size() * sizeof(float);
        for (float v : f)
            if (!std::isfinite(v)) return false;
        for (std::size_t k = at; k < m.size(); k++)
            if (static_cast<unsigned char>(m[k]) > 1) return false;
        return true;
    }

    const World& w_;
    ActorsConfig c_;
    int N_, od_, max_steps_, dd_ = 1, cd_ = 1;
    std::vector<Peer> peer_;
    std::vector<float> params_, last_obs_;
    std::vector<int> choices_;  // K_i of each discrete component
    std::uint64_t have_ = 0, tag_now_ = 0;
    std::int64_t last_tick_ = -1;
    bool started_ = false, lost_ = false;
    rl::ActingLag lag_;
    std::vector<char> buf_, msg_, beat_;
    std::vector<std::uint8_t> got_;
};

// The checkpoint's env state: the counters above, then per actor its state (after its tick
// last_tick + K in deterministic mode, so the blob is the same at any timing; its latest otherwise)
// and the rows it posted up to it, which the resumed learner consumes first.
std::string RemoteActors::gather_state() {
    start();
    // the tick after the last one the credits sent so far let an actor compute
    const std::int64_t target =
        c_.deterministic ? std::max<std::int64_t>(last_tick_, 0) + c_.max_lag + 1 : -1;
    // and the credit it must have read first (MPI keeps no order between the credit and query tags)
    std::vector<char> q(1 + 2 * sizeof target);
    q[0] = kQuery;
    std::memcpy(q.data() + 1, &target, sizeof target);
    for (int r = 1; r < w_.size(); r++) {
        const Peer& p = peer_[std::size_t(r)];
        if (!p.alive) continue;
        std::memcpy(q.data() + 1 + sizeof target, &p.credited, sizeof p.credited);
        w_.send_bytes(r, kTagCtrl, q.data(), q.size());
    }
    std::vector<std::string> state(std::size_t(w_.size()));
    std::vector<char> b;
    for (int r = 1; r < w_.size(); r++) {
        Peer& p = peer_[std::size_t(r)];
        if (!p.alive) continue;
        if (!wait(r, kTagState, b)) {
            drop(r, "its state for a checkpoint");
            continue;
        }
        std::int64_t tau = 0;
        std::size_t at = 0;
        take(b, at, &tau, 1);
        if (c_.deterministic && tau != target)
            throw std::logic_error("dist: actor rank " + std::to_string(r) + " saved its state at tick " +
                                   std::to_string(tau) + ", not " + std::to_string(target));
        state[std::size_t(r)].assign(b.data() + at, b.size() - at);
        // the rows it posted before its state
        while (p.alive && p.next + std::int64_t(p.inbox.size()) < tau) {
            if (!wait(r, kTagRows, b)) {
                drop(r, "its rows before a checkpoint");
                break;
            }
            p.heard = now_s();
            p.inbox.push_back(b);
        }
    }
    nn::BlobWriter bw(rl::kEnvStateRemoteMagic, kRemoteVersion);
    bw.put<std::int32_t>(w_.size());
    bw.put<std::int32_t>(N_);
    bw.put<std::int32_t>(c_.max_lag);
    bw.put<std::int64_t>(c_.snapshot_every);
    bw.put<std::uint8_t>(c_.deterministic ? 1 : 0);
    bw.put<std::int64_t>(last_tick_);
    bw.put<std::uint64_t>(tag_now_);
    bw.put<std::int64_t>(lag_.batches);
    bw.put<double>(lag_.lag_sum);
    bw.put<std::int64_t>(lag_.lag_max);
    bw.put_array(last_obs_.data(), last_obs_.size());
    for (int r = 1; r < w_.size(); r++) {
        const Peer& p = peer_[std::size_t(r)];
        bw.put<std::uint8_t>(p.alive ? 1 : 0);
        bw.put<std::int64_t>(p.next);
        bw.put<std::int64_t>(p.credited);
        bw.put<std::uint64_t>(p.sent_version);
        bw.put_string(p.alive ? state[std::size_t(r)] : std::string());
        bw.put<std::uint64_t>(p.alive ? p.inbox.size() : 0);
        if (p.alive)
            for (const auto& m : p.inbox) bw.put_string(std::string_view(m.data(), m.size()));
    }
    return bw.finish();
}

void RemoteActors::load_state(const std::string& blob) {
    nn::BlobReader rd(blob, rl::kEnvStateRemoteMagic, kRemoteVersion, "checkpoint (distributed actors)");
    const auto ranks = rd.get<std::int32_t>(), n_envs = rd.get<std::int32_t>(), lag = rd.get<std::int32_t>();
    const auto every = rd.get<std::int64_t>();
    const auto det = rd.get<std::uint8_t>();
    if (ranks != w_.size())
        throw std::runtime_error("checkpoint: the run had " + std::to_string(ranks) +
                                 " MPI ranks; resume it with mpirun -n " + std::to_string(ranks) + ", not " +
                                 std::to_string(w_.size()));
    if (n_envs != N_)
        throw std::runtime_error("checkpoint: the actors stepped " + std::to_string(n_envs) +
                                 " envs, this run " + std::to_string(N_));
    if (lag != c_.max_lag || every != c_.snapshot_every || (det != 0) != c_.deterministic)
        throw std::runtime_error("checkpoint: the run had --max-lag " + std::to_string(lag) +
                                 " --snapshot-every " + std::to_string(every) +
                                 (det ? " --deterministic" : " (not --deterministic)") +
                                 "; a resume keeps them");
    const auto last_tick = rd.get<std::int64_t>();
    const auto tag = rd.get<std::uint64_t>();
    rl::ActingLag lg;
    lg.batches = rd.get<std::int64_t>();
    lg.lag_sum = rd.get<double>();
    lg.lag_max = rd.get<std::int64_t>();
    std::vector<float> obs(last_obs_.size());
    rd.get_array(obs.data(), obs.size(), "observations");
    if (last_tick < -1 || last_tick > (std::int64_t(1) << 62) || lg.batches < 0 || !(lg.lag_sum >= 0) ||
        !std::isfinite(lg.lag_sum) || lg.lag_max < 0)
        throw std::runtime_error("checkpoint (distributed actors): a counter is out of range");
    for (float v : obs)
        if (!std::isfinite(v))
            throw std::runtime_error("checkpoint (distributed actors): an observation is not finite");
    std::vector<Peer> peers(peer_.size());
    peers[0].alive = false;
    std::vector<std::string> state(peer_.size());
    const std::size_t dd = std::size_t(dd_), cd = std::size_t(cd_), od = std::size_t(od_);
    for (int r = 1; r < w_.size(); r++) {
        Peer& p = peers[std::size_t(r)];
        p.share = peer_[std::size_t(r)].share;
        const auto alive = rd.get<std::uint8_t>();
        if (alive > 1)
            throw std::runtime_error("checkpoint (distributed actors): a live flag is " +
                                     std::to_string(alive));
        p.alive = alive == 1;
        // an actor this run already lost (no first observations) cannot take its state
        if (p.alive && !peer_[std::size_t(r)].alive)
            throw std::runtime_error("checkpoint: actor rank " + std::to_string(r) + " of this run is lost");
        p.next = rd.get<std::int64_t>();
        p.credited = rd.get<std::int64_t>();
        p.sent_version = rd.get<std::uint64_t>();
        state[std::size_t(r)] = rd.get_string();
        const auto held = rd.get<std::uint64_t>();
        if (p.next < 0 || p.next > last_tick + 1 || p.credited < -1 || p.credited >= p.next ||
            p.sent_version > tag || held > std::uint64_t(c_.max_lag) + 1 ||
            (p.alive && state[std::size_t(r)].empty()))
            throw std::runtime_error("checkpoint (distributed actors): rank " + std::to_string(r) +
                                     "'s tick, rows or state is out of range");
        // deterministic mode: every live actor was read every tick, credited up to the tick before,
        // and queried after its tick last_tick + K
        if (c_.deterministic && p.alive && last_tick >= 0 &&
            (p.next != last_tick + 1 || p.credited != last_tick - 1 || held != std::uint64_t(c_.max_lag)))
            throw std::runtime_error("checkpoint (distributed actors): rank " + std::to_string(r) +
                                     "'s ticks are not a deterministic run's");
        const std::size_t want = rows_bytes(std::size_t(p.share.count), od, dd, cd);
        for (std::uint64_t k = 0; k < held; k++) {
            const std::string m = rd.get_string();
            RowsHead h{};
            if (m.size() == want) std::memcpy(&h, m.data(), sizeof h);
            if (m.size() != want || h.tick != p.next + std::int64_t(k) || !rows_valid(m, p.share.count))
                throw std::runtime_error(
                    "checkpoint (distributed actors): rank " + std::to_string(r) +
                    "'s held rows are not its next ticks, or hold an action, number or flag "
                    "out of range");
            p.inbox.emplace_back(m.begin(), m.end());
        }
    }
    rd.expect_end();
    // every field checked: the actors load theirs (each checks its own), then this side applies
    std::vector<char> msg;
    for (int r = 1; r < w_.size(); r++) {
        if (!peers[std::size_t(r)].alive) {
            // lost in the original run: its rows stay idle, and the rank waits for the end with the others
            // (ended apart, its MPI_Finalize would wait for them, or mpirun would end the job)
            peers[std::size_t(r)].parked = true;
            w_.send_bytes(r, kTagCtrl, &kPark, 1);
            continue;
        }
        msg.assign(1, kResume);
        msg.insert(msg.end(), state[std::size_t(r)].begin(), state[std::size_t(r)].end());
        w_.send_bytes(r, kTagCtrl, msg.data(), msg.size());
    }
    std::vector<char> b;
    for (int r = 1; r < w_.size(); r++) {
        if (!peers[std::size_t(r)].alive) continue;
        if (!wait(r, kTagCtrl, b) || b.empty())
            throw std::runtime_error("checkpoint: actor rank " + std::to_string(r) +
                                     " did not load its state");
        if (b[0] != kAck)
            throw std::runtime_error("checkpoint: actor rank " + std::to_string(r) + ": " +
                                     std::string(b.begin() + 1, b.end()));
    }
    const double t = now_s();
    for (auto& p : peers) p.heard = t;
    peer_ = std::move(peers);
    last_obs_ = std::move(obs);
    last_tick_ = last_tick;
    tag_now_ = tag;
    have_ = 0;
    lag_ = lg;
    started_ = true;
}

// a credit an actor holds until its tick comes
struct Credit {
    std::int64_t apply_at = 0;
    bool warm = false;
    bool has_params = false;
    std::int64_t version = 0;
    std::vector<float> params;
};

// the actor's side: its envs, its policy copy and the credits it holds
class Actor {
public:
    Actor(const World& w, const rl::LearnerConfig& lcfg, const rl::TrainerConfig& tcfg,
          const rl::EnvFactory& make_env, const ActorsConfig& c)
        : w_(w),
          c_(c),
          share_(actor_share(tcfg.num_envs, w.size() - 1, w.rank())),
          seed_(actor_seed(tcfg.seed, w.rank())),
          learner_(lcfg),
          lay_(learner_.layout()),
          dd_(ceil_cols(lay_.D)),
          cd_(ceil_cols(lay_.C)),
          od_(lcfg.obs_dim),
          env_(make_env(seed_, share_.count)),
          act_(acting_create(learner_.policy(), learner_.actor_params(), learner_.actor_size(), share_.count,
                             rl::RngStream(seed_, kStreamActor))),
          warm_(tcfg.warmup_steps > 0) {
        const std::size_t N = std::size_t(share_.count);
        obs_.resize(N * std::size_t(od_));
        next_.resize(obs_.size());
        fin_.resize(obs_.size());
        reward_.resize(N), logp_d_.resize(N), logp_c_.resize(N), ac_.resize(N * std::size_t(cd_));
        ad_.resize(N * std::size_t(dd_));
        term_.resize(N), trunc_.resize(N), success_.resize(N);
    }

    int run();

private:
    void apply(const Credit& k) {
        warm_ = k.warm;
        if (k.has_params) {
            act_.params = k.params;
            version_ = k.version;
        }
    }

    bool silent() {
        if (now_s() - heard_ <= 3 * c_.timeout_s + 60) return false;
        // the learner may be waiting out a lost actor (timeout_s each) or evaluating: patience, then this
        std::fprintf(stderr, "hsac train: actor rank %d: the learner sent nothing for %.0f s; stopping\n",
                     w_.rank(), now_s() - heard_);
        w_.abandon();
        return true;
    }

    // the learner's stop b: without MPI_Finalize when it says so (a rank was lost), after the
    // credits in flight (so the learner's posted sends complete), then the goodbye
    int stop(std::vector<char>& b) {
        if (b.size() > 1 && b[1] == kAbandon) w_.abandon();
        read_credits(b);
        w_.send_bytes(0, kTagCtrl, &kBye, 1);
        return 0;
    }

    // a rank the resumed run has no place for: waits for the learner's stop (no time limit: it is
    // the learner's to end it, and mpirun ends it if the learner dies)
    int park() {
        std::vector<char> b;
        Backoff nap;
        for (;;) {
            if (w_.poll_bytes(0, kTagCtrl, b) && !b.empty() && b[0] == kStop) return stop(b);
            nap.wait();
        }
    }

    // while waiting: a heartbeat a second, so a learner that reads in arrival order knows it lives
    void beat() {
        const double t = now_s();
        if (t - beat_at_ < 1.0) return;
        beat_at_ = t;
        w_.post_bytes(0, kTagBeat, std::vector<char>(1, 'h'));
    }

    void read_credits(std::vector<char>& b);
    void step();
    std::string save() const;
    std::string load(const std::string& blob);  // an error message, empty when loaded

    const World& w_;
    ActorsConfig c_;
    EnvShare share_;
    std::uint64_t seed_;
    rl::Learner learner_;  // the policy and its initial parameters, as rank 0's
    const nn::ActionLayout& lay_;
    int dd_, cd_, od_;
    std::unique_ptr<rl::BatchEnv> env_;
    rl::ActingState act_;
    std::deque<Credit> pending_;
    std::int64_t tau_ = 0, have_ = -1, version_ = 0;
    bool warm_;
    double heard_ = now_s(), beat_at_ = 0;
    std::vector<float> obs_, next_, fin_, reward_, logp_d_, logp_c_, ac_;
    std::vector<std::int32_t> ad_;
    std::vector<std::uint8_t> term_, trunc_, success_;
    std::vector<char> out_;
};

void Actor::read_credits(std::vector<char>& b) {
    while (w_.poll_bytes(0, kTagCredit, b)) {
        heard_ = now_s();
        std::size_t at = 0;
        CreditHead h{};
        take(b, at, &h, 1);
        Credit k;
        k.apply_at = h.tick + c_.max_lag + 1;
        k.warm = h.warm != 0;
        k.has_params = h.has_params != 0;
        k.version = h.version;
        if (k.has_params) {
            k.params.resize(act_.params.size());
            take(b, at, k.params.data(), k.params.size());
        }
        have_ = std::max(have_, h.tick);
        if (c_.deterministic)
            pending_.push_back(std::move(k));
        else
            apply(k);
    }
}

void Actor::step() {
    const int n = share_.count;
    const std::size_t N = std::size_t(n);
    while (!pending_.empty() && pending_.front().apply_at <= tau_) {
        apply(pending_.front());
        pending_.pop_front();
    }
    if (warm_) {
        rl::acting_random(ad_.data(), ac_.data(), act_.rng, lay_, cd_, n);
        std::fill(logp_d_.begin(), logp_d_.end(), 0.0f);
        std::fill(logp_c_.begin(), logp_c_.end(), 0.0f);
    } else {
        rl::acting_policy(ad_.data(), ac_.data(), logp_d_.data(), logp_c_.data(), act_, obs_.data(),
                          learner_.policy(), n);
    }
    env_->step_range(
        0, n, ad_.data(), ac_.data(),
        {next_.data(), fin_.data(), reward_.data(), term_.data(), trunc_.data(), success_.data()});
    out_.clear();
    const RowsHead h{tau_, warm_ ? -1 : version_};
    put(out_, &h, 1);
    put(out_, ad_.data(), ad_.size());
    put(out_, ac_.data(), ac_.size());
    put(out_, logp_d_.data(), N);
    put(out_, logp_c_.data(), N);
    put(out_, next_.data(), next_.size());
    put(out_, fin_.data(), fin_.size());
    put(out_, reward_.data(), N);
    put(out_, term_.data(), N);
    put(out_, trunc_.data(), N);
    put(out_, success_.data(), N);
    w_.post_bytes(0, kTagRows, out_);
    std::swap(obs_, next_);
    tau_++;
}

// everything the actor's next ticks depend on, after tick tau − 1
std::string Actor::save() const {
    nn::BlobWriter bw(kActorMagic, kActorVersion);
    bw.put<std::int32_t>(w_.rank());
    bw.put<std::int32_t>(share_.count);
    for (std::int64_t v : {tau_, have_, version_}) bw.put<std::int64_t>(v);
    bw.put<std::uint8_t>(warm_ ? 1 : 0);
    bw.put_array(act_.params.data(), act_.params.size());
    bw.put<std::uint64_t>(act_.rng.position());
    bw.put_array(obs_.data(), obs_.size());
    bw.put_string(env_->save_state());
    bw.put<std::uint64_t>(pending_.size());
    for (const Credit& k : pending_) {
        bw.put<std::int64_t>(k.apply_at);
        bw.put<std::uint8_t>(k.warm ? 1 : 0);
        bw.put<std::uint8_t>(k.has_params ? 1 : 0);
        bw.put<std::int64_t>(k.version);
        if (k.has_params) bw.put_array(k.params.data(), k.params.size());
    }
    return bw.finish();
}

std::string Actor::load(const std::string& blob) {
    try {
        nn::BlobReader rd(blob, kActorMagic, kActorVersion, "actor state");
        const auto rank = rd.get<std::int32_t>(), count = rd.get<std::int32_t>();
        if (rank != w_.rank() || count != share_.count)
            return "its state is rank " + std::to_string(rank) + "'s with " + std::to_string(count) + " envs";
        const auto tau = rd.get<std::int64_t>(), have = rd.get<std::int64_t>(),
                   version = rd.get<std::int64_t>();
        const auto warm = rd.get<std::uint8_t>();
        std::vector<float> params(act_.params.size()), obs(obs_.size());
        rd.get_array(params.data(), params.size(), "parameters");
        const auto pos = rd.get<std::uint64_t>();
        rd.get_array(obs.data(), obs.size(), "observations");
        const std::string env = rd.get_string();
        const auto held = rd.get<std::uint64_t>();
        if (tau < 0 || have < -1 || have >= tau || version < 0 || warm > 1 ||
            held > std::uint64_t(c_.max_lag) + 2)
            return "its tick, credit, version or held credits are out of range";
        std::deque<Credit> pending;
        for (std::uint64_t i = 0; i < held; i++) {
            Credit k;
            k.apply_at = rd.get<std::int64_t>();
            const auto kw = rd.get<std::uint8_t>(), kp = rd.get<std::uint8_t>();
            k.version = rd.get<std::int64_t>();
            // held credits apply in order, each at a tick from tau to the newest credit's tick + K + 1
            const std::int64_t first = pending.empty() ? tau : pending.back().apply_at;
            if (kw > 1 || kp > 1 || k.apply_at < first || k.apply_at > have + c_.max_lag + 1 || k.version < 0)
                return "a held credit is out of range";
            k.warm = kw == 1;
            k.has_params = kp == 1;
            if (k.has_params) {
                k.params.resize(params.size());
                rd.get_array(k.params.data(), k.params.size(), "credit parameters");
                for (float v : k.params)
                    if (!std::isfinite(v)) return "a held credit's parameter is not finite";
            }
            pending.push_back(std::move(k));
        }
        rd.expect_end();
        for (float v : obs)
            if (!std::isfinite(v)) return "an observation is not finite";
        for (float v : params)
            if (!std::isfinite(v)) return "a policy parameter is not finite";
        env_->load_state(env);  // checks its own blob; the last thing that can fail
        tau_ = tau, have_ = have, version_ = version, warm_ = warm == 1;
        act_.params = std::move(params);
        act_.rng = rl::RngStream(seed_, kStreamActor, pos);
        obs_ = std::move(obs);
        pending_ = std::move(pending);
        return {};
    } catch (const std::exception& e) {
        return e.what();
    }
}

int Actor::run() {
    env_->reset_range(0, share_.count, obs_.data());
    w_.send_bytes(0, kTagInit, obs_.data(), obs_.size() * sizeof(float));
    std::vector<char> b;
    Backoff nap;
    // the learner starts the actors afresh, or resumes them from its checkpoint
    for (bool go = false; !go;) {
        if (w_.poll_bytes(0, kTagCtrl, b) && !b.empty()) {
            heard_ = now_s();
            if (b[0] == kStop) return stop(b);
            if (b[0] == kGo) go = true;
            if (b[0] == kPark) return park();
            if (b[0] == kResume) {
                const std::string err = load(std::string(b.begin() + 1, b.end()));
                std::vector<char> reply(1, err.empty() ? kAck : kFail);
                reply.insert(reply.end(), err.begin(), err.end());
                w_.send_bytes(0, kTagCtrl, reply.data(), reply.size());
                go = err.empty();  // a refused state: the learner stops this rank
            }
            continue;
        }
        if (silent()) return 1;
        nap.wait();
    }
    std::int64_t save_at = -2, save_credit = -1;  // a state query's tick (−1: now; −2: none), its credit
    nap = Backoff{};
    for (;;) {
        if (w_.poll_bytes(0, kTagCtrl, b) && !b.empty()) {
            heard_ = now_s();
            if (b[0] == kStop) return stop(b);
            if (b[0] == kQuery && b.size() == 1 + 2 * sizeof save_at) {
                std::memcpy(&save_at, b.data() + 1, sizeof save_at);
                std::memcpy(&save_credit, b.data() + 1 + sizeof save_at, sizeof save_credit);
            }
        }
        read_credits(b);
        if (save_at != -2 && tau_ >= save_at && have_ >= save_credit) {
            const std::string s = save();
            std::vector<char> m(sizeof tau_);
            std::memcpy(m.data(), &tau_, sizeof tau_);
            m.insert(m.end(), s.begin(), s.end());
            w_.post_bytes(0, kTagState, std::move(m));  // posted: a learner that gave up never blocks it
            save_at = -2;
        }
        if (have_ < tau_ - c_.max_lag - 1) {
            if (silent()) return 1;
            beat();
            w_.progress();
            nap.wait();
            continue;
        }
        nap = Backoff{};
        step();
    }
}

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
    Actor a(w, lcfg, tcfg, make_env, c);
    return a.run();
}

std::size_t actor_rows_bytes(const rl::LearnerConfig& lcfg, int n) {
    const nn::ActionLayout lay = nn::action_layout(lcfg.space);
    return rows_bytes(std::size_t(n), std::size_t(lcfg.obs_dim), std::size_t(ceil_cols(lay.D)),
                      std::size_t(ceil_cols(lay.C)));
}

std::size_t actor_credit_bytes(const rl::LearnerConfig& lcfg, bool with_params) {
    return sizeof(CreditHead) + (with_params ? rl::Learner(lcfg).actor_size() * sizeof(float) : 0);
}

void send_run_config(const World& w, const std::string& text) {
    for (int r = 1; r < w.size(); r++) w.send_bytes(r, kTagConfig, text.data(), text.size());
}

std::optional<std::string> receive_run_config(const World& w, double timeout_s) {
    std::vector<char> b;
    const double t0 = now_s();
    Backoff nap;
    while (!w.poll_bytes(0, kTagConfig, b)) {
        if (now_s() - t0 > timeout_s) return std::nullopt;
        nap.wait();
    }
    return std::string(b.begin(), b.end());
}

}  // namespace hsac::dist
