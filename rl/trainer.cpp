#include "rl/trainer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <oneapi/tbb/flow_graph.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>

#include "nn/blob.h"
#include "rl/clock.h"
#include "rl/config_range.h"

namespace hsac::rl {

namespace {

constexpr char kTrainerMagic[] = "hsac-trainer";
// 2: evaluation and checkpoint times, the last evaluation; 3: the replay as its own blob (every
// column by name, rl/replay_ring.h), episode book-keeping and the collapse monitor's accumulators
// 4: the last update's statistics; 5: staged episodes and the tails' stream (the replay has the
// staged-return columns)
constexpr std::uint32_t kTrainerVersion = 5;

// random streams by purpose (the learner has its own)
constexpr std::uint64_t kStreamAct = 11, kStreamSample = 12, kStreamTail = 13;

// env slices for parallel_for: at least 4 envs per task so the scheduling cost stays small
constexpr int kEnvGrain = 4;

// A critic loss this far above the squared reward scale is divergence even while finite. A reward
// of |r| ≤ R per step gives |Q| ≤ reward_scale · R · H, H = min(1 / (1 − γ), episode length), so the
// mean squared TD error is at most (2 · reward_scale · R · H)². Every registered env has R ≤ 1e3
// (Goal's 50 is the largest) and H ≤ 1e4, bounding the loss by 4e14 · reward_scale²: 1e20 ·
// reward_scale² is five orders of magnitude above anything a learning critic can reach. (For
// reward_scale ≳ 1e9 the bound passes float's range, and only non-finite values count.)
constexpr double kDivergedCriticLoss = 1e20;

// true if every p[0, n) is finite; otherwise false with the first non-finite value in *bad
template <class T>
bool all_finite(const T* p, std::size_t n, double* bad) {
    for (std::size_t i = 0; i < n; i++)
        if (!std::isfinite(p[i])) {
            *bad = double(p[i]);
            return false;
        }
    return true;
}

std::string number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

// refuses a checkpoint field by name
[[noreturn]] void refuse(const std::string& what) {
    throw std::runtime_error("checkpoint: " + what);
}

}  // namespace

DivergenceError::DivergenceError(std::string quantity, double value, std::int64_t update,
                                 std::int64_t env_steps)
    : std::runtime_error(quantity + " is " + number(value) + " at update " + std::to_string(update) +
                         " (env steps " + std::to_string(env_steps) + ")"),
      quantity_(std::move(quantity)),
      update_(update),
      env_steps_(env_steps) {}

void trainer_config_validate(const TrainerConfig& c) {
    auto bad = [](const std::string& what) { throw std::invalid_argument("trainer config: " + what); };
    // the ranges of rl/config_range.h, by config key
    const auto range = [](const char* key, double v) { config_range_check(key, v, "trainer config"); };
    range("num_envs", c.num_envs);
    range("total_env_steps", double(c.total_env_steps));
    range("total_episodes", double(c.total_episodes));
    range("warmup_steps", double(c.warmup_steps));
    range("learning_starts", double(c.learning_starts));
    range("utd", c.utd);
    range("batch", c.batch);
    range("buffer", double(c.buffer));
    if (c.buffer < std::size_t(c.batch)) bad("buffer must hold at least one batch");
    range("eval_every", double(c.eval_every));
    range("eval_episodes", c.eval_episodes);
    range("final_eval_episodes", c.final_eval_episodes);
    range("eval_envs", c.eval_envs);
    range("checkpoint_every", double(c.checkpoint_every));
    range("threads", c.threads);
    range("nstep", c.nstep);
    range("per_alpha", c.per_alpha);
    if (c.mirror && c.mirror_obs.empty() && c.mirror_params.empty())
        bad("mirror needs the task's mirror symmetry (the columns that change sign)");
    range("per_beta", c.per_beta);
    range("per_beta_updates", double(c.per_beta_updates));
    range("per_eps", c.per_eps);
    if (c.eval_mode == ActMode::BestOfN) bad("eval_mode must be stochastic or deterministic");
}

void mirror_rows(const BatchView& v, int rows, int obs_dim, int cont_dim, const std::vector<int>& obs_cols,
                 const std::vector<int>& param_cols, const std::uint8_t* which) {
    const std::size_t O = std::size_t(obs_dim), C = std::size_t(cont_dim);
    for (std::size_t b = which ? 0 : 1; b < std::size_t(rows); b += which ? 1 : 2) {
        if (which && !which[b]) continue;
        for (int i : obs_cols) {
            v.obs[b * O + std::size_t(i)] = -v.obs[b * O + std::size_t(i)];
            v.next_obs[b * O + std::size_t(i)] = -v.next_obs[b * O + std::size_t(i)];
        }
        for (int j : param_cols) v.action_c[b * C + std::size_t(j)] = -v.action_c[b * C + std::size_t(j)];
    }
}

void mirror_draw(std::uint8_t* which, int rows, std::uint64_t seed, std::uint64_t update) {
    std::uint64_t h = (seed + 0x13198A2E03707344ull) * 0x9E3779B97F4A7C15ull ^ update, bits = 0;
    for (int b = 0; b < rows; b++) {
        if (b % 64 == 0) bits = splitmix64_next(h);
        which[b] = std::uint8_t((bits >> (b % 64)) & 1);
    }
}

Trainer::Trainer(const LearnerConfig& lcfg, const TrainerConfig& tcfg, std::unique_ptr<BatchEnv> env,
                 EnvFactory make_eval)
    : lcfg_(lcfg), tcfg_(tcfg), env_(std::move(env)), make_eval_(std::move(make_eval)) {
    trainer_config_validate(tcfg_);
    lcfg_.max_batch =
        std::max(lcfg_.max_batch, std::max(tcfg_.batch, std::max(tcfg_.num_envs, tcfg_.eval_envs)));
    learner_ = std::make_unique<Learner>(lcfg_);
    N_ = env_->num_envs();
    obs_dim_ = env_->obs_dim();
    if (N_ != tcfg_.num_envs)
        throw std::invalid_argument("trainer: the env batch size differs from num_envs");
    if (obs_dim_ != lcfg_.obs_dim)
        throw std::invalid_argument("trainer: env and learner observation sizes differ");
    const nn::ActionLayout& lay = learner_->layout();
    if (tcfg_.mirror) {
        for (int i : tcfg_.mirror_obs)
            if (i < 0 || i >= obs_dim_)
                throw std::invalid_argument("trainer: mirror observation column " + std::to_string(i) +
                                            " is outside [0, " + std::to_string(obs_dim_) + ")");
        for (int j : tcfg_.mirror_params)
            if (j < 0 || j >= lay.C)
                throw std::invalid_argument("trainer: mirror parameter column " + std::to_string(j) +
                                            " is outside [0, " + std::to_string(lay.C) + ")");
    }
    // without discrete components the env and the replay still get one (zero) action per env
    cd_ = std::max(lay.C, 1);
    dd_ = std::max(lay.D, 1);
    action_bounds_ = lay.D > 0 ? lay.K : std::vector<int>{1};

    if (tcfg_.nstep > 1 || lcfg_.mc_beta > 0) {
        stage_.rows = std::make_unique<Staging>(staging_create(staging_spec()));
        stage_.tail_obs.assign(std::size_t(N_) * std::size_t(obs_dim_), 0.0f);
        stage_.tail_eps.assign(std::size_t(N_) * std::size_t(std::max(lay.C, 1)), 0.0f);
        stage_.tail_v.assign(std::size_t(N_), 0.0f);
        stage_.rng = RngStream(tcfg_.seed, kStreamTail);
    }
    ring_ = std::make_unique<ReplayRing>(replay_spec());
    learn_.batch = std::make_unique<BatchStorage>(replay_spec(), std::size_t(tcfg_.batch));
    learn_.rng = RngStream(tcfg_.seed, kStreamSample);
    if (tcfg_.per_alpha > 0) {
        learn_.tree = std::make_unique<PriorityTree>(tcfg_.buffer);
        learn_.seq.assign(std::size_t(tcfg_.batch), 0);
        learn_.weight.assign(std::size_t(tcfg_.batch), 0.0f);
        learn_.prio.assign(std::size_t(tcfg_.batch), 0.0);
        learn_.point.assign(std::size_t(tcfg_.batch), 0.0);
        learn_.leaf.assign(std::size_t(tcfg_.batch), 0);
        learn_.td.assign(std::size_t(tcfg_.batch), 0.0f);
        if (tcfg_.mirror) learn_.flip.assign(std::size_t(tcfg_.batch), 0);
    }
    snapshot_ = std::make_unique<PolicySnapshot>(learner_->actor_size(), learner_->actor_params(), 3);
    act_ = acting_create(learner_->policy(), learner_->actor_params(), learner_->actor_size(), N_,
                         RngStream(tcfg_.seed, kStreamAct));
    monitor_ = collapse_monitor_create(lay);
    book_ = episode_book_create(N_);

    const std::size_t n = std::size_t(N_), od = std::size_t(obs_dim_);
    tick_.obs.assign(n * od, 0.0f);
    tick_.next_obs = tick_.obs;
    tick_.final_obs = tick_.obs;
    tick_.ins_next_obs = tick_.obs;
    tick_.reward.assign(n, 0.0f);
    tick_.logp_d.assign(n, 0.0f);
    tick_.logp_c.assign(n, 0.0f);
    tick_.ac.assign(n * std::size_t(cd_), 0.0f);
    tick_.ad.assign(n * std::size_t(dd_), 0);
    tick_.term.assign(n, 0);
    tick_.trunc.assign(n, 0);
    tick_.success.assign(n, 0);
    tick_.ins_ep.assign(n, 0);
    tick_.live.assign(n, 1);
    tick_.live_rows = N_;
    env_->reset_range(0, N_, tick_.obs.data());
    count_.next_eval = tcfg_.eval_every > 0 ? tcfg_.eval_every : tcfg_.total_env_steps;
    count_.next_ckpt = tcfg_.checkpoint_every > 0 ? tcfg_.checkpoint_every : tcfg_.total_env_steps;
}

Trainer::~Trainer() = default;

namespace {

// n one-step rows of a tick (or its packed live rows) as the replay takes them
TransitionView rows_view(std::size_t n, const std::vector<float>& obs, const std::vector<float>& next_obs,
                         const std::vector<std::int32_t>& ad, const std::vector<float>& ac,
                         const std::vector<float>& reward, const std::vector<std::uint8_t>& term,
                         const std::vector<std::uint8_t>& trunc, const std::vector<float>& logp_d,
                         const std::vector<float>& logp_c, const std::vector<std::int64_t>& ep) {
    TransitionView tv;
    tv.rows = n;
    tv.obs = obs.data();
    tv.next_obs = next_obs.data();
    tv.action_d = ad.data();
    tv.action_c = ac.data();
    tv.reward = reward.data();
    tv.terminated = term.data();
    tv.truncated = trunc.data();
    tv.logp_d = logp_d.data();
    tv.logp_c = logp_c.data();
    tv.episode = ep.data();
    return tv;
}

}  // namespace

ReplaySpec Trainer::replay_spec() const {
    ReplaySpec rs;
    rs.capacity = tcfg_.buffer;
    rs.obs_dim = obs_dim_;
    rs.n_discrete = dd_;
    rs.cont_dim = cd_;
    rs.max_insert = std::size_t(N_);
    rs.returns = stage_.rows ? 1 : 0;
    return rs;
}

StagingSpec Trainer::staging_spec() const {
    StagingSpec s;
    s.num_envs = N_;
    s.max_steps = env_->max_episode_steps();
    s.obs_dim = obs_dim_;
    s.n_discrete = dd_;
    s.cont_dim = cd_;
    s.nstep = tcfg_.nstep;
    s.gamma = lcfg_.gamma;
    s.reward_scale = lcfg_.reward_scale;
    s.entropy = lcfg_.return_entropy;
    return s;
}

void Trainer::act_step() {
    commit_done_.load(std::memory_order_acquire);
    const double t0 = now_s();
    const nn::ActionLayout& lay = learner_->layout();
    if (env_->acts()) {
        // the envs act themselves with the newest published actor (dist/: MPI actors)
        const EnvStepIO io{tick_.next_obs.data(), tick_.final_obs.data(), tick_.reward.data(),
                           tick_.term.data(),     tick_.trunc.data(),     tick_.success.data()};
        env_->act_and_step(count_.ticks, count_.env_steps < tcfg_.warmup_steps, *snapshot_,
                           {tick_.ad.data(), tick_.ac.data(), tick_.logp_d.data(), tick_.logp_c.data(), io,
                            tick_.live.data()});
        tick_.live_rows = std::count(tick_.live.begin(), tick_.live.end(), std::uint8_t(1));
        time_.env_s += now_s() - t0;
        act_done_.fetch_add(1, std::memory_order_release);
        return;
    }
    if (count_.env_steps < tcfg_.warmup_steps) {
        // warm-up: uniform discrete actions and uniform parameters in [−1, 1] (not the policy's:
        // no behaviour log-probabilities, so staged returns give them no entropy bonus)
        acting_random(tick_.ad.data(), tick_.ac.data(), act_.rng, lay, cd_, N_);
        std::fill(tick_.logp_d.begin(), tick_.logp_d.end(), 0.0f);
        std::fill(tick_.logp_c.begin(), tick_.logp_c.end(), 0.0f);
    } else {
        // the newest published actor (one tick behind the learner at most)
        SnapshotRead info;
        if (snapshot_->read_if_newer(act_.params.data(), act_.version, &info)) act_.version = info.version;
        acting_policy(tick_.ad.data(), tick_.ac.data(), tick_.logp_d.data(), tick_.logp_c.data(), act_,
                      tick_.obs.data(), learner_->policy(), N_);
        // collapse monitor: choices and bounded log-stds of the policy's own actions
        collapse_monitor_add(monitor_, tick_.ad.data(), act_.cache.rho, lay, N_);
    }
    const EnvStepIO io{tick_.next_obs.data(), tick_.final_obs.data(), tick_.reward.data(),
                       tick_.term.data(),     tick_.trunc.data(),     tick_.success.data()};
    const int slices = (N_ + kEnvGrain - 1) / kEnvGrain;
    slices_done_.fetch_add(1, std::memory_order_release);  // this tick's actions → the slices
    tbb::parallel_for(
        0, slices,
        [&](int s) {
            slices_done_.load(std::memory_order_acquire);
            const int b = s * kEnvGrain, e = std::min(N_, b + kEnvGrain);
            env_->step_range(b, e, tick_.ad.data(), tick_.ac.data(), io);
            slices_done_.fetch_add(1, std::memory_order_release);
        },
        tbb::auto_partitioner());
    slices_done_.load(std::memory_order_acquire);
    time_.env_s += now_s() - t0;
    act_done_.fetch_add(1, std::memory_order_release);
}

void Trainer::learn() {
    commit_done_.load(std::memory_order_acquire);
    const double t0 = now_s();
    if (count_.committed < std::uint64_t(std::max<std::int64_t>(tcfg_.learning_starts, tcfg_.batch))) {
        learn_done_.fetch_add(1, std::memory_order_release);
        return;
    }
    // updates due so that updates / env steps = utd exactly (counted from the first learning tick)
    const std::int64_t due =
        static_cast<std::int64_t>(std::floor(tcfg_.utd * double(count_.env_steps))) - count_.updates;
    const BatchView v = learn_.batch->view();
    for (std::int64_t u = 0; u < due; u++) {
        if (learn_.tree)
            sample_prioritised(v, count_.committed);
        else if (!ring_->sample_at(v, std::size_t(tcfg_.batch), learn_.rng, count_.committed))
            throw std::logic_error("trainer: replay sample lapped while the writer was idle");
        if (tcfg_.mirror) {
            const std::uint8_t* which = nullptr;
            if (learn_.tree) {
                mirror_draw(learn_.flip.data(), tcfg_.batch, tcfg_.seed, std::uint64_t(count_.updates));
                which = learn_.flip.data();
            }
            mirror_rows(v, tcfg_.batch, obs_dim_, cd_, tcfg_.mirror_obs, tcfg_.mirror_params, which);
        }
        LearnerBatch<float> lb{v.obs, v.next_obs, v.action_d, v.action_c, v.reward, v.terminated};
        if (stage_.rows) lb.ret = {v.discount, v.pen_d, v.pen_c, v.mc_return, v.mc_pen_d, v.mc_pen_c};
        if (learn_.tree) {
            lb.weight = learn_.weight.data();
            lb.td = learn_.td.data();
        }
        learn_.last = learner_->update(lb, tcfg_.batch);
        count_.updates++;
        if (learn_.tree) prioritise_batch();
    }
    time_.learn_s += now_s() - t0;
    learn_done_.fetch_add(1, std::memory_order_release);
}

void Trainer::sample_prioritised(const BatchView& v, std::uint64_t end) {
    PriorityTree& tree = *learn_.tree;
    const std::uint64_t cap = tcfg_.buffer, first = end - std::min<std::uint64_t>(end - ring_->start(), cap);
    const int B = tcfg_.batch;
    const double total = tree.total(), seg = total / B;
    const double beta = per_beta(tcfg_.per_beta, tcfg_.per_beta_updates, count_.updates);
    double pmin = 0;
    // one point per segment of [0, total): stratified, as Schaul et al. sample
    for (int j = 0; j < B; j++)
        learn_.point[std::size_t(j)] = (double(j) + learn_.rng.uniform_double()) * seg;
    tree.find_many(learn_.point.data(), learn_.leaf.data(), std::size_t(B));
    for (int j = 0; j < B; j++) {
        const std::size_t leaf = learn_.leaf[std::size_t(j)];
        // the window's transition in that leaf: the one ≡ leaf (mod capacity) in [first, end)
        const std::uint64_t seq = first + (leaf + cap - first % cap) % cap;
        if (seq >= end) throw std::logic_error("trainer: a replay priority outside the window");
        learn_.seq[std::size_t(j)] = seq;
        learn_.prio[std::size_t(j)] = tree.get(leaf);
        pmin = j == 0 ? learn_.prio[0] : std::min(pmin, learn_.prio[std::size_t(j)]);
    }
    // w_j = (n·P_j)^−β / max_k (n·P_k)^−β = (p_min / p_j)^β, in (0, 1] whatever the priorities' scale
    for (int j = 0; j < B; j++)
        learn_.weight[std::size_t(j)] =
            static_cast<float>(std::pow(pmin / learn_.prio[std::size_t(j)], beta));
    if (!ring_->gather_at(v, learn_.seq.data(), std::size_t(B), end))
        throw std::logic_error("trainer: replay sample lapped while the writer was idle");
}

void Trainer::prioritise_new(std::uint64_t from, std::uint64_t to) {
    if (!learn_.tree) return;
    PriorityTree& tree = *learn_.tree;
    const double p = tree.max();
    for (std::uint64_t s = from; s < to; s++) tree.set(std::size_t(s % tcfg_.buffer), p);
}

void Trainer::prioritise_batch() {
    // in batch order: a row drawn twice keeps its later |δ|
    PriorityTree& tree = *learn_.tree;
    double max = tree.max();  // as it will be when row j is set, one by one
    for (std::size_t j = 0; j < learn_.seq.size(); j++) {
        const double d = double(learn_.td[j]);
        // a diverged update is caught by the commit's checks; its priorities must not poison the tree
        learn_.point[j] = std::isfinite(d) ? std::pow(d + tcfg_.per_eps, tcfg_.per_alpha) : max;
        max = std::max(max, learn_.point[j]);
        learn_.leaf[j] = std::size_t(learn_.seq[j] % tcfg_.buffer);
    }
    tree.set_many(learn_.leaf.data(), learn_.point.data(), learn_.seq.size());
}

TrainMetrics Trainer::metrics(double now) const {
    TrainMetrics m;
    m.env_steps = count_.env_steps;
    m.updates = count_.updates;
    m.episodes = book_.episodes;
    m.wall_s = time_.wall_offset + now - time_.wall0;
    m.train_return_mean = episode_book_recent_mean(book_);
    m.last = learn_.last;
    m.target_entropy_d = learner_->target_entropy_d();
    m.env_s = time_.env_s;
    m.learn_s = time_.learn_s;
    m.eval_s = time_.eval_s;
    m.ckpt_s = time_.ckpt_s;
    m.eval = last_metrics_.eval;
    return m;
}

void Trainer::commit(const TrainerHooks& hooks) {
    act_done_.load(std::memory_order_acquire);
    learn_done_.load(std::memory_order_acquire);
    // the tick's last update first: a diverged learner is never published, evaluated or checkpointed
    if (diverged_stats()) {
        commit_done_.fetch_add(1, std::memory_order_release);
        return;
    }
    Tick& t = tick_;
    const std::uint64_t before = count_.committed;
    insert_tick();
    prioritise_new(before, count_.committed);
    count_.env_steps += t.live_rows;
    count_.ticks++;
    std::swap(t.obs, t.next_obs);
    episode_book_step(book_, t.reward.data(), t.term.data(), t.trunc.data());
    snapshot_->publish(learner_->actor_params(), std::uint64_t(count_.updates));

    const double now = now_s();
    const bool final = finished();
    const bool eval_due = count_.env_steps >= count_.next_eval || final;
    const bool ckpt_due = count_.env_steps >= count_.next_ckpt || final;
    if ((eval_due || ckpt_due) && diverged_params(ckpt_due)) {
        commit_done_.fetch_add(1, std::memory_order_release);
        return;
    }
    if (eval_due) {
        TrainMetrics m = metrics(now);
        const double te = now_s();
        m.eval = evaluate(final ? tcfg_.final_eval_episodes : tcfg_.eval_episodes,
                          evaluation_seed(tcfg_.seed, count_.env_steps));
        time_.eval_s += now_s() - te;
        m.eval_s = time_.eval_s;
        // remote actors choose their actions where this monitor cannot see them: no cells, not zeros
        if (!env_->acts()) collapse_monitor_take(m.action_freq, m.head_log_std, monitor_, learner_->layout());
        m.remote_acting = env_->take_acting_lag(&m.acting);
        last_metrics_ = m;
        if (hooks.on_eval) hooks.on_eval(m);
        while (count_.next_eval <= count_.env_steps)
            count_.next_eval += tcfg_.eval_every > 0 ? tcfg_.eval_every : tcfg_.total_env_steps;
    }
    if (ckpt_due) {
        // the next checkpoint is scheduled before this one is saved, so a run resumed from it does
        // not take the same checkpoint again one tick later
        while (count_.next_ckpt <= count_.env_steps)
            count_.next_ckpt += tcfg_.checkpoint_every > 0 ? tcfg_.checkpoint_every : tcfg_.total_env_steps;
        const double tc = now_s();
        if (hooks.on_checkpoint) hooks.on_checkpoint(*this, count_.env_steps);
        time_.ckpt_s += now_s() - tc;
    }
    if (hooks.on_progress && now - time_.last_progress >= 1.0) {
        time_.last_progress = now;
        hooks.on_progress(metrics(now));
    }
    if (final || (stop_at_ > 0 && count_.env_steps >= stop_at_)) stop_ = true;
    commit_done_.fetch_add(1, std::memory_order_release);
}

void Trainer::insert_tick() {
    const std::size_t od = std::size_t(obs_dim_);
    Tick& t = tick_;
    // the transition's s' is the true last observation when the episode ended
    for (std::size_t r = 0; r < std::size_t(N_); r++) {
        const bool done = t.term[r] || t.trunc[r];
        const float* src = done ? &t.final_obs[r * od] : &t.next_obs[r * od];
        std::copy(src, src + od, &t.ins_next_obs[r * od]);
        t.ins_ep[r] = book_.id[r];
    }
    if (!stage_.rows && t.live_rows < N_) {
        insert_live_rows();
        return;
    }
    if (!stage_.rows) {
        ring_->insert(rows_view(std::size_t(N_), t.obs, t.ins_next_obs, t.ad, t.ac, t.reward, t.term, t.trunc,
                                t.logp_d, t.logp_c, t.ins_ep));
        count_.committed += std::uint64_t(N_);
        return;
    }
    // staged: every row waits for its episode's end; the envs' rows enter the ring in env order
    Staging& st = *stage_.rows;
    const std::size_t dd = std::size_t(dd_), cd = std::size_t(cd_);
    const bool cont = learner_->layout().C > 0;
    const double alpha_d = learner_->alpha_d(), alpha_c = cont ? learner_->alpha_c() : 0.0;
    int tails = 0;
    for (std::size_t r = 0; r < std::size_t(N_); r++) {
        if (!t.live[r]) continue;  // a lost env's episode never ends, and never enters the replay
        staging_push(st, int(r), &t.obs[r * od], &t.ins_next_obs[r * od], &t.ad[r * dd], &t.ac[r * cd],
                     t.reward[r], t.logp_d[r], t.logp_c[r], alpha_d, alpha_c, t.ins_ep[r]);
        if (t.trunc[r] && lcfg_.mc_beta > 0) {
            std::copy(&t.ins_next_obs[r * od], &t.ins_next_obs[r * od] + od,
                      &stage_.tail_obs[std::size_t(tails) * od]);
            tails++;
        }
    }
    // the cut episodes' Monte-Carlo tails V̄(s'), one learner call for the tick (the learner is idle
    // in commit)
    if (tails > 0) {
        const int C = learner_->layout().C;
        if (C > 0) rng_fill_normals(stage_.tail_eps.data(), std::size_t(tails) * std::size_t(C), stage_.rng);
        learner_->soft_values(stage_.tail_v.data(), stage_.tail_obs.data(), tails, stage_.tail_eps.data());
    }
    int tail = 0;
    for (std::size_t r = 0; r < std::size_t(N_); r++) {
        if (!t.live[r] || (!t.term[r] && !t.trunc[r])) continue;
        const bool cut = !t.term[r];
        const double v = cut && lcfg_.mc_beta > 0 ? double(stage_.tail_v[std::size_t(tail++)]) : 0.0;
        const TransitionView tv = staging_finish(st, int(r), !cut, v);
        ring_->insert(tv);
        count_.committed += tv.rows;
    }
}

void Trainer::insert_live_rows() {
    Tick& t = tick_;
    const std::size_t od = std::size_t(obs_dim_), dd = std::size_t(dd_), cd = std::size_t(cd_);
    const std::size_t n = std::size_t(t.live_rows);
    if (t.pk_reward.size() < std::size_t(N_)) {  // once, the first time a batch loses envs
        const std::size_t N = std::size_t(N_);
        t.pk_obs.resize(N * od), t.pk_next_obs.resize(N * od), t.pk_ac.resize(N * cd);
        t.pk_reward.resize(N), t.pk_logp_d.resize(N), t.pk_logp_c.resize(N), t.pk_ad.resize(N * dd);
        t.pk_term.resize(N), t.pk_trunc.resize(N), t.pk_ep.resize(N);
    }
    std::size_t k = 0;
    for (std::size_t r = 0; r < std::size_t(N_); r++) {
        if (!t.live[r]) continue;
        std::copy(&t.obs[r * od], &t.obs[r * od] + od, &t.pk_obs[k * od]);
        std::copy(&t.ins_next_obs[r * od], &t.ins_next_obs[r * od] + od, &t.pk_next_obs[k * od]);
        std::copy(&t.ad[r * dd], &t.ad[r * dd] + dd, &t.pk_ad[k * dd]);
        std::copy(&t.ac[r * cd], &t.ac[r * cd] + cd, &t.pk_ac[k * cd]);
        t.pk_reward[k] = t.reward[r], t.pk_logp_d[k] = t.logp_d[r], t.pk_logp_c[k] = t.logp_c[r];
        t.pk_term[k] = t.term[r], t.pk_trunc[k] = t.trunc[r], t.pk_ep[k] = t.ins_ep[r];
        k++;
    }
    if (n == 0) return;
    ring_->insert(rows_view(n, t.pk_obs, t.pk_next_obs, t.pk_ad, t.pk_ac, t.pk_reward, t.pk_term, t.pk_trunc,
                            t.pk_logp_d, t.pk_logp_c, t.pk_ep));
    count_.committed += std::uint64_t(n);
}

void BatchEnv::act_and_step(std::int64_t, bool, const PolicySnapshot&, const ActingIO&) {
    throw std::logic_error("BatchEnv::act_and_step called on a batch that does not act (acts() is false)");
}

bool Trainer::diverged_stats() {
    const UpdateStats& s = learn_.last;

    const struct {
        const char* name;
        double v;
    } q[] = {{"critic loss", s.critic_loss},
             {"actor loss", s.actor_loss},
             {"mean Q", s.q_mean},
             {"critic gradient norm", s.critic_grad_norm},
             {"actor gradient norm", s.actor_grad_norm}};

    for (const auto& x : q)
        if (!std::isfinite(x.v)) {
            diverged_ = std::make_unique<DivergenceError>(x.name, x.v, count_.updates, count_.env_steps);
            break;
        }
    const double rs = lcfg_.reward_scale;
    if (!diverged_ && s.critic_loss > kDivergedCriticLoss * rs * rs)
        diverged_ = std::make_unique<DivergenceError>("critic loss (above 1e20 · reward_scale²)",
                                                      s.critic_loss, count_.updates, count_.env_steps);
    if (diverged_) stop_ = true;
    return bool(diverged_);
}

bool Trainer::diverged_params(bool whole) {
    double bad = 0;
    if (!all_finite(learner_->actor_params(), learner_->actor_size(), &bad)) {
        diverged_ =
            std::make_unique<DivergenceError>("actor parameters", bad, count_.updates, count_.env_steps);
    } else if (whole) {
        // a checkpoint must load again: every parameter, target and Adam moment finite (a gradient
        // whose square overflows leaves an infinite second moment behind finite parameters)
        if (const std::string part = learner_->nonfinite_state(&bad); !part.empty())
            diverged_ = std::make_unique<DivergenceError>("learner state (" + part + ")", bad, count_.updates,
                                                          count_.env_steps);
    }
    if (diverged_) stop_ = true;
    return bool(diverged_);
}

bool Trainer::finished() const {
    return count_.env_steps >= tcfg_.total_env_steps ||
           (tcfg_.total_episodes > 0 && book_.episodes >= tcfg_.total_episodes);
}

TrainMetrics Trainer::run(const TrainerHooks& hooks, std::int64_t stop_at) {
    namespace flow = tbb::flow;
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(tcfg_.threads));
    time_.wall0 = now_s();
    time_.last_progress = time_.wall0;
    stop_at_ = stop_at;
    stop_ = finished();
    if (!stop_) {
        flow::graph g;
        flow::broadcast_node<std::int64_t> start(g);
        flow::function_node<std::int64_t, std::int64_t> act(g, flow::serial, [&](std::int64_t t) {
            act_step();
            return t;
        });
        flow::function_node<std::int64_t, std::int64_t> lrn(g, flow::serial, [&](std::int64_t t) {
            learn();
            return t;
        });
        flow::join_node<std::tuple<std::int64_t, std::int64_t>, flow::queueing> join(g);
        flow::function_node<std::tuple<std::int64_t, std::int64_t>, flow::continue_msg> done(
            g, flow::serial, [&](const std::tuple<std::int64_t, std::int64_t>& t) {
                commit(hooks);
                if (!stop_) start.try_put(std::get<0>(t) + 1);
                return flow::continue_msg();
            });
        flow::make_edge(start, act);
        flow::make_edge(start, lrn);
        flow::make_edge(act, flow::input_port<0>(join));
        flow::make_edge(lrn, flow::input_port<1>(join));
        flow::make_edge(join, done);
        commit_done_.fetch_add(1, std::memory_order_release);  // this thread's state → the first tick
        start.try_put(count_.ticks);
        g.wait_for_all();
        commit_done_.load(std::memory_order_acquire);  // the last tick's state → this thread
    }
    if (diverged_) throw DivergenceError(*diverged_);
    time_.wall_offset += now_s() - time_.wall0;
    time_.wall0 = now_s();
    // the counters and timers now, with the last evaluation and its collapse-monitor window
    TrainMetrics m = metrics(time_.wall0);
    m.action_freq = std::move(last_metrics_.action_freq);
    m.head_log_std = std::move(last_metrics_.head_log_std);
    last_metrics_ = std::move(m);
    return last_metrics_;
}

EvalResult Trainer::evaluate(int episodes, std::uint64_t seed) {
    if (episodes < 1) throw std::invalid_argument("trainer: evaluation episodes must be positive");
    std::unique_ptr<BatchEnv> env = make_eval_(seed, evaluate_num_envs(tcfg_.eval_envs, episodes));
    return evaluate_policy(learner_->policy(), learner_->policy_params(), *env, episodes, seed,
                           tcfg_.eval_mode);
}

std::string Trainer::save_state() const {
    nn::BlobWriter w(kTrainerMagic, kTrainerVersion);
    write_state(w, true);
    return w.finish();
}

void Trainer::save_state_to(nn::BlobWriter& w) const {
    const std::size_t mark = w.begin_blob(kTrainerMagic, kTrainerVersion);
    write_state(w, true);
    w.end_blob(mark);
}

std::uint64_t Trainer::state_hash() const {
    nn::BlobWriter w(kTrainerMagic, kTrainerVersion);
    write_state(w, false);
    return nn::fnv1a64(w.finish());
}

void Trainer::write_state(nn::BlobWriter& w, bool timers) const {
    const std::string learner = learner_->save_state(), env = env_->save_state();
    // one allocation for the whole state: the replay (at most its capacity) and the staged episodes
    // dominate it, and a buffer grown by doubling after them would copy them again into fresh pages.
    // 64 KiB covers the small fields (episode book, counters, streams, monitor, statistics).
    w.reserve_more(learner.size() + env.size() + replay_blob_bytes(ring_->spec(), ring_->spec().capacity) +
                   (stage_.rows ? staging_blob_bytes(*stage_.rows) : 0) + tick_.obs.size() * sizeof(float) +
                   book_.ret.size() * 2 * sizeof(double) + (std::size_t(1) << 16));
    w.put_string(learner);
    w.put_string(env);
    replay_ring_put(w, *ring_);
    // whether the run stages episodes (it decides the replay's layout: checked before the replay)
    w.put<std::uint8_t>(stage_.rows ? 1 : 0);
    w.put_array(tick_.obs.data(), tick_.obs.size());
    episode_book_write(w, book_);
    for (std::int64_t v :
         {count_.env_steps, count_.updates, count_.ticks, count_.next_eval, count_.next_ckpt})
        w.put<std::int64_t>(v);
    w.put<std::uint64_t>(count_.committed);
    for (const RngStream* r : {&act_.rng, &learn_.rng}) {
        w.put<std::uint64_t>(r->seed());
        w.put<std::uint64_t>(r->stream());
        w.put<std::uint64_t>(r->position());
    }
    collapse_monitor_write(w, monitor_);
    w.put<double>(timers ? time_.wall_offset + (now_s() - time_.wall0) : 0.0);
    for (double v : {time_.env_s, time_.learn_s, time_.eval_s, time_.ckpt_s}) w.put<double>(timers ? v : 0.0);
    // the last evaluation, so a resumed finished run still reports it
    const EvalResult& le = last_metrics_.eval;
    w.put<std::int32_t>(le.episodes);
    for (double v : {le.return_mean, le.return_std, le.success_rate, le.length_mean}) w.put<double>(v);
    // the last update's statistics, so metrics rows after a resume equal an uninterrupted run's
    const UpdateStats& u = learn_.last;
    for (double v : {u.critic_loss, u.actor_loss, u.q_mean, u.alpha_d, u.alpha_c, u.entropy_d, u.entropy_c,
                     u.critic_grad_norm, u.actor_grad_norm})
        w.put<double>(v);
    w.put<std::uint8_t>(u.actor_stepped ? 1 : 0);
    // staged episodes and the tails' stream (version 5)
    if (stage_.rows) {
        staging_write(w, *stage_.rows);
        w.put<std::uint64_t>(stage_.rng.position());
    }
    // the replay's priorities, last and only with prioritised replay (checkpoints without it keep
    // the format they always had)
    if (learn_.tree) w.put_string(learn_.tree->save());
}

void Trainer::load_state(const std::string& blob) {
    nn::BlobReader rd(blob, kTrainerMagic, kTrainerVersion, "checkpoint");
    if (rd.version() < kTrainerVersion)
        throw std::runtime_error("checkpoint: trainer state version " + std::to_string(rd.version()) +
                                 " was written by an older hsac (the replay format changed in version " +
                                 std::to_string(kTrainerVersion) + "); it cannot be resumed");
    const std::string lstate = rd.get_string(), estate = rd.get_string(), rstate = rd.get_string();
    const auto staged = rd.get<std::uint8_t>();
    if (staged > 1) refuse("the staging flag is " + std::to_string(staged));
    if (staged != (stage_.rows ? 1 : 0))
        refuse(staged ? "it stages episodes (nstep > 1 or mc_beta > 0) and this run does not"
                      : "it does not stage episodes and this run does (nstep > 1 or mc_beta > 0)");
    // every discrete action in the ring must be one the learner can index (a checkpoint of another
    // action space is refused here, by the replay's action_d)
    std::unique_ptr<ReplayRing> ring = replay_ring_load(replay_spec(), rstate, action_bounds_);
    std::vector<float> obs(tick_.obs.size());
    rd.get_array(obs.data(), obs.size(), "observations");
    EpisodeBook book = episode_book_read(rd, N_);
    Counters c;
    for (std::int64_t* v : {&c.env_steps, &c.updates, &c.ticks, &c.next_eval, &c.next_ckpt})
        *v = rd.get<std::int64_t>();
    c.committed = rd.get<std::uint64_t>();
    std::uint64_t rs[6];
    for (auto& v : rs) v = rd.get<std::uint64_t>();
    CollapseMonitor monitor = collapse_monitor_read(rd, learner_->layout());
    Timers tm;
    tm.wall_offset = rd.get<double>();
    for (double* v : {&tm.env_s, &tm.learn_s, &tm.eval_s, &tm.ckpt_s}) *v = rd.get<double>();
    EvalResult le;
    le.episodes = rd.get<std::int32_t>();
    for (double* v : {&le.return_mean, &le.return_std, &le.success_rate, &le.length_mean})
        *v = rd.get<double>();
    UpdateStats last;
    for (double* v : {&last.critic_loss, &last.actor_loss, &last.q_mean, &last.alpha_d, &last.alpha_c,
                      &last.entropy_d, &last.entropy_c, &last.critic_grad_norm, &last.actor_grad_norm})
        *v = rd.get<double>();
    const auto stepped = rd.get<std::uint8_t>();
    std::unique_ptr<Staging> stage;
    std::uint64_t tail_pos = 0;
    if (staged) {
        stage = std::make_unique<Staging>(staging_read(rd, staging_spec(), action_bounds_, book.id));
        tail_pos = rd.get<std::uint64_t>();
    }
    std::unique_ptr<PriorityTree> tree;
    if (learn_.tree) {
        if (rd.at_end()) refuse("it does not use prioritised replay and this run does (per_alpha > 0)");
        tree = std::make_unique<PriorityTree>(tcfg_.buffer);
        tree->load(rd.get_string());
    } else if (!rd.at_end()) {
        refuse("it uses prioritised replay (per_alpha > 0) and this run does not");
    }
    rd.expect_end();
    if (stepped > 1) refuse("the last update's actor flag is " + std::to_string(stepped));
    last.actor_stepped = stepped == 1;
    for (double v : {last.critic_loss, last.actor_loss, last.q_mean, last.alpha_d, last.alpha_c,
                     last.entropy_d, last.entropy_c, last.critic_grad_norm, last.actor_grad_norm})
        if (!std::isfinite(v)) refuse("the last update's statistics hold " + number(v));
    if (last.alpha_d < 0 || last.alpha_c < 0) refuse("the last update's temperatures are negative");
    double bad = 0;
    if (!all_finite(obs.data(), obs.size(), &bad)) refuse("an observation is " + number(bad));
    // the counters: every tick adds N env steps and N replay rows, so env_steps = committed =
    // N · ticks; updates stay within what utd allows (a resume may lower utd: one update per env step
    // of slack); the next evaluation and checkpoint lie ahead, at most one interval behind (a resume
    // may change the interval); 2^62 keeps every sum below overflow
    const std::int64_t N = N_, kMax = std::int64_t(1) << 62;
    const auto counter = [&](const char* name, std::int64_t v, std::int64_t lo, std::int64_t hi) {
        if (v < lo || v > hi)
            refuse(std::string(name) + " = " + std::to_string(v) + " is outside [" + std::to_string(lo) +
                   ", " + std::to_string(hi) + "]");
    };
    counter("env_steps", c.env_steps, 0, kMax);
    // envs in other processes (dist/) step only the rows that are live: at most N a tick
    const bool remote = estate == kEnvStateAbsent || is_remote_env_state(estate);
    if (remote) {
        counter("ticks", c.ticks, (c.env_steps + N - 1) / N, kMax);
    } else {
        if (c.env_steps % N != 0)
            refuse("env_steps = " + std::to_string(c.env_steps) +
                   " is not a multiple of num_envs = " + std::to_string(N));
        counter("ticks", c.ticks, c.env_steps / N, c.env_steps / N);
    }
    const std::int64_t waiting = stage ? staging_rows(*stage) : 0;
    if (c.committed + std::uint64_t(waiting) != std::uint64_t(c.env_steps))
        refuse("committed = " + std::to_string(c.committed) + " plus " + std::to_string(waiting) +
               " staged rows differs from env_steps = " + std::to_string(c.env_steps) +
               " (one replay row per env step)");
    const auto max_updates = static_cast<std::int64_t>(
        std::min(std::floor(tcfg_.utd * double(c.env_steps)) + double(c.env_steps), double(kMax)));
    counter("updates", c.updates, 0, max_updates);
    const std::int64_t eval_iv = tcfg_.eval_every > 0 ? tcfg_.eval_every : tcfg_.total_env_steps;
    const std::int64_t ckpt_iv = tcfg_.checkpoint_every > 0 ? tcfg_.checkpoint_every : tcfg_.total_env_steps;
    counter("next_eval", c.next_eval, c.env_steps - eval_iv + 1, kMax);
    counter("next_ckpt", c.next_ckpt, c.env_steps - ckpt_iv + 1, kMax);
    if (ring->total_inserted() != c.committed)
        throw std::runtime_error("checkpoint: the replay ends at transition " +
                                 std::to_string(ring->total_inserted()) + ", the counters say " +
                                 std::to_string(c.committed));
    // the learn node samples the ring's window ending at committed once it holds a batch
    if (ring->size() < std::min<std::uint64_t>(c.committed, std::uint64_t(tcfg_.batch)))
        refuse("the replay holds " + std::to_string(ring->size()) + " rows of the " +
               std::to_string(c.committed) + " committed (fewer than a batch)");
    // priorities: positive on the replay's window, 0 elsewhere (rl/priority_tree.h), so every draw
    // lands on a held row
    if (tree) {
        const std::uint64_t cap = tcfg_.buffer, n = ring->size(), first = c.committed - n;
        for (std::size_t i = 0; i < cap; i++) {
            const bool held = first + (i + cap - first % cap) % cap < c.committed;
            if (held != (tree->get(i) > 0))
                refuse("replay priority " + std::to_string(i) +
                       (held ? " is 0 for a held row" : " is set for a row the replay does not hold"));
        }
    }
    // episode ids: the running episodes' ids are below episodes + N
    for (std::size_t r = 0; r < book.id.size(); r++)
        counter("episode id", book.id[r], 0, book.episodes + N - 1);
    // the streams are this run's, keyed by (seed, purpose); any position is a valid one
    if (rs[0] != tcfg_.seed || rs[1] != kStreamAct || rs[3] != tcfg_.seed || rs[4] != kStreamSample)
        refuse("the acting or sampling stream is not this run's (seed " + std::to_string(tcfg_.seed) + ")");
    if (!(tm.wall_offset >= 0 && tm.env_s >= 0 && tm.learn_s >= 0 && tm.eval_s >= 0 && tm.ckpt_s >= 0 &&
          std::isfinite(tm.wall_offset + tm.env_s + tm.learn_s + tm.eval_s + tm.ckpt_s)))
        refuse("a timer is negative or not finite");
    if (le.episodes < 0 || !std::isfinite(le.return_mean) || !std::isfinite(le.return_std) ||
        !std::isfinite(le.success_rate) || !std::isfinite(le.length_mean))
        refuse("the last evaluation has a negative episode count or a non-finite value");
    // everything parsed and checked: now apply (the learner and env check their own blobs; a
    // failure of the env's leaves the learner loaded, so keep a copy to restore)
    const std::string before = learner_->save_state();
    learner_->load_state(lstate);
    if (const std::uint64_t lu = learner_->updates(); lu != std::uint64_t(c.updates)) {
        learner_->load_state(before);
        refuse("the learner made " + std::to_string(lu) + " updates, the counters say " +
               std::to_string(c.updates));
    }
    try {
        // a distributed run's envs: restored only into a batch of remote actors; a trainer with envs
        // of its own (hsac eval, export) keeps its fresh ones
        if (env_->acts() && !is_remote_env_state(estate))
            throw std::runtime_error(
                estate == kEnvStateAbsent
                    ? "checkpoint: it holds no actor envs (written before distributed "
                      "runs could resume); hsac eval and hsac export read it"
                    : "checkpoint: it is a single-process run's, not a distributed run's");
        env_restored_ = env_->acts() || !remote;
        if (env_restored_) env_->load_state(estate);
    } catch (...) {
        learner_->load_state(before);
        throw;
    }
    ring_ = std::move(ring);
    if (tree) learn_.tree = std::move(tree);
    tick_.obs = std::move(obs);
    book_ = std::move(book);
    book_.recent.reserve(kRecentReturns);
    // checkpoints are written in commit, right after the actor was published: the next tick of the
    // original run acts with exactly the learner's parameters, and so does the resumed one
    snapshot_ = std::make_unique<PolicySnapshot>(learner_->actor_size(), learner_->actor_params(), 3);
    // published as the original run's commit did: tagged with the update count (remote actors read it)
    snapshot_->publish(learner_->actor_params(), std::uint64_t(c.updates));
    act_.params.assign(learner_->actor_params(), learner_->actor_params() + learner_->actor_size());
    act_.version = 0;
    act_.rng = RngStream(rs[0], rs[1], rs[2]);
    learn_.rng = RngStream(rs[3], rs[4], rs[5]);
    monitor_ = std::move(monitor);
    if (stage) {
        stage_.rows = std::move(stage);
        stage_.rng = RngStream(tcfg_.seed, kStreamTail, tail_pos);
    }
    count_ = c;
    // an interval of 0 means "only at the end": the end of this run's budget, which a resume may
    // have raised (the saved schedule points at the old end)
    if (tcfg_.eval_every == 0) count_.next_eval = std::max(count_.next_eval, tcfg_.total_env_steps);
    if (tcfg_.checkpoint_every == 0) count_.next_ckpt = std::max(count_.next_ckpt, tcfg_.total_env_steps);
    tm.wall0 = time_.wall0;
    tm.last_progress = time_.last_progress;
    time_ = tm;
    last_metrics_.eval = le;
    learn_.last = last;
}

}  // namespace hsac::rl
