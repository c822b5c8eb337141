#include "rl/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include <oneapi/tbb/flow_graph.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/parallel_for.h>

#include "nn/blob.h"

namespace hsac::rl {

namespace {

constexpr char kTrainerMagic[] = "hsac-trainer";
constexpr std::uint32_t kTrainerVersion = 2;  // 2: evaluation and checkpoint times, the last evaluation
constexpr std::size_t kRecent = 100;

// random streams by purpose (the learner has its own)
constexpr std::uint64_t kStreamAct = 11, kStreamSample = 12;

double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// env slices for parallel_for: at least 4 envs per task so the scheduling cost stays small
constexpr int kEnvGrain = 4;

}  // namespace

void trainer_config_validate(const TrainerConfig& c) {
    auto bad = [](const std::string& what) { throw std::invalid_argument("trainer config: " + what); };
    if (c.num_envs < 1 || c.num_envs > 4096) bad("num_envs must be in [1, 4096]");
    if (c.total_env_steps < 1) bad("total_env_steps must be positive");
    if (c.total_episodes < 0) bad("total_episodes must be ≥ 0");
    if (c.warmup_steps < 0 || c.learning_starts < 0) bad("warmup_steps and learning_starts must be ≥ 0");
    if (!(c.utd > 0 && c.utd <= 64)) bad("utd must be in (0, 64]");
    if (c.batch < 1) bad("batch must be positive");
    if (c.buffer < std::size_t(c.batch)) bad("buffer must hold at least one batch");
    if (c.eval_every < 0 || c.checkpoint_every < 0) bad("eval_every and checkpoint_every must be ≥ 0");
    if (c.eval_episodes < 1 || c.final_eval_episodes < 1) bad("eval episodes must be positive");
    if (c.eval_envs < 1 || c.eval_envs > 4096) bad("eval_envs must be in [1, 4096]");
    if (c.threads < 1 || c.threads > 256) bad("threads must be in [1, 256]");
}

Trainer::Trainer(const LearnerConfig& lcfg, const TrainerConfig& tcfg, std::unique_ptr<BatchEnv> env,
                 EnvFactory make_eval)
    : lcfg_(lcfg),
      tcfg_(tcfg),
      env_(std::move(env)),
      make_eval_(std::move(make_eval)),
      act_rng_(tcfg.seed, kStreamAct),
      sample_rng_(tcfg.seed, kStreamSample) {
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
    C_ = learner_->layout().C;
    // BatchEnv takes one discrete action per env (every env here has one component); the learner
    // itself handles several (case 6) for callers that feed it batches directly
    if (learner_->layout().D > 1)
        throw std::invalid_argument(
            "trainer: BatchEnv steps one discrete component per env, this action "
            "space has " +
            std::to_string(learner_->layout().D));
    K_ = learner_->layout().D > 0 ? learner_->layout().K[0] : 0;

    ReplaySpec rs;
    rs.capacity = tcfg_.buffer;
    rs.obs_dim = obs_dim_;
    rs.n_discrete = 1;
    rs.cont_dim = std::max(C_, 1);
    rs.max_insert = std::size_t(N_);
    ring_ = std::make_unique<ReplayRing>(rs);
    batch_ = std::make_unique<BatchStorage>(rs, std::size_t(tcfg_.batch));
    snapshot_ = std::make_unique<PolicySnapshot>(learner_->actor_size(), learner_->actor_params(), 3);
    act_params_.assign(learner_->actor_params(), learner_->actor_params() + learner_->actor_size());
    act_cache_ = nn::policy_cache_create<float>(learner_->policy(), N_);

    const std::size_t n = std::size_t(N_), od = std::size_t(obs_dim_), cd = std::size_t(std::max(C_, 1));
    obs_.assign(n * od, 0.0f);
    next_obs_ = obs_;
    final_obs_ = obs_;
    ins_next_obs_ = obs_;
    reward_.assign(n, 0.0f);
    logp_d_.assign(n, 0.0f);
    logp_c_.assign(n, 0.0f);
    ac_.assign(n * cd, 0.0f);
    ad_.assign(n, 0);
    term_.assign(n, 0);
    trunc_.assign(n, 0);
    success_.assign(n, 0);
    ep_return_.assign(n, 0.0);
    ep_id_.resize(n);
    for (int i = 0; i < N_; i++) ep_id_[std::size_t(i)] = i;
    ins_ep_.assign(n, 0);
    eps_.assign(n * cd, 0.0f);
    uni_.assign(n, 0.0f);
    sel_count_.assign(std::size_t(std::max(K_, 1)), 0.0);
    rho_sum_.assign(cd, 0.0);
    recent_returns_.reserve(kRecent);
    env_->reset_range(0, N_, obs_.data());
    next_eval_ = tcfg_.eval_every > 0 ? tcfg_.eval_every : tcfg_.total_env_steps;
    next_ckpt_ = tcfg_.checkpoint_every > 0 ? tcfg_.checkpoint_every : tcfg_.total_env_steps;
}

Trainer::~Trainer() = default;

void Trainer::act_step() {
    commit_done_.load(std::memory_order_acquire);
    const double t0 = now_s();
    const std::size_t cd = std::size_t(std::max(C_, 1));
    if (env_steps_ < tcfg_.warmup_steps) {
        // warm-up: uniform discrete actions and uniform parameters in [−1, 1]
        for (int i = 0; i < N_; i++) {
            ad_[std::size_t(i)] =
                K_ > 0 ? static_cast<std::int32_t>(act_rng_.uniform_below(std::uint32_t(K_))) : 0;
            for (std::size_t j = 0; j < cd; j++)
                ac_[std::size_t(i) * cd + j] = 2.0f * act_rng_.uniform_float() - 1.0f;
        }
    } else {
        // the newest published actor (one tick behind the learner at most)
        SnapshotRead info;
        if (snapshot_->read_if_newer(act_params_.data(), act_version_, &info)) act_version_ = info.version;
        if (C_ > 0) rng_fill_normals(eps_.data(), std::size_t(N_) * std::size_t(C_), act_rng_);
        for (int i = 0; i < N_; i++) uni_[std::size_t(i)] = act_rng_.uniform_float();
        nn::policy_act(ad_.data(), nullptr, act_cache_, obs_.data(), C_ > 0 ? eps_.data() : nullptr,
                       K_ > 0 ? uni_.data() : nullptr, act_params_.data(), learner_->policy(), N_);
        if (C_ > 0) std::copy(act_cache_.b, act_cache_.b + std::size_t(N_) * std::size_t(C_), ac_.begin());
        if (K_ == 0) std::fill(ad_.begin(), ad_.end(), 0);
        // collapse monitor: choices and bounded log-stds of the policy's own actions
        for (int i = 0; i < N_ && K_ > 0; i++) sel_count_[std::size_t(ad_[std::size_t(i)])] += 1;
        if (C_ > 0) {
            for (std::size_t j = 0; j < std::size_t(N_) * std::size_t(C_); j++)
                rho_sum_[j % std::size_t(C_)] += double(act_cache_.rho[j]);
            rho_rows_ += N_;
        }
        // behaviour log-probabilities of the taken action (kept in the replay for diagnostics)
        const int kc = learner_->layout().Kc;
        for (int i = 0; i < N_; i++) {
            const std::size_t a = std::size_t(ad_[std::size_t(i)]);
            logp_d_[std::size_t(i)] = K_ > 0 ? act_cache_.logp[std::size_t(i) * std::size_t(K_) + a] : 0.0f;
            logp_c_[std::size_t(i)] =
                C_ > 0 ? act_cache_.ellk[std::size_t(i) * std::size_t(kc) + (kc > 1 ? a : 0)] : 0.0f;
        }
    }
    const EnvStepIO io{next_obs_.data(), final_obs_.data(), reward_.data(),
                       term_.data(),     trunc_.data(),     success_.data()};
    const int slices = (N_ + kEnvGrain - 1) / kEnvGrain;
    slices_done_.fetch_add(1, std::memory_order_release);  // this tick's actions → the slices
    tbb::parallel_for(
        0, slices,
        [&](int s) {
            slices_done_.load(std::memory_order_acquire);
            const int b = s * kEnvGrain, e = std::min(N_, b + kEnvGrain);
            env_->step_range(b, e, ad_.data(), ac_.data(), io);
            slices_done_.fetch_add(1, std::memory_order_release);
        },
        tbb::auto_partitioner());
    slices_done_.load(std::memory_order_acquire);
    env_s_ += now_s() - t0;
    act_done_.fetch_add(1, std::memory_order_release);
}

void Trainer::learn() {
    commit_done_.load(std::memory_order_acquire);
    const double t0 = now_s();
    if (committed_ < std::uint64_t(std::max<std::int64_t>(tcfg_.learning_starts, tcfg_.batch))) {
        learn_done_.fetch_add(1, std::memory_order_release);
        return;
    }
    // updates due so that updates / env steps = utd exactly (counted from the first learning tick)
    const std::int64_t due = static_cast<std::int64_t>(std::floor(tcfg_.utd * double(env_steps_))) - updates_;
    const BatchView v = batch_->view();
    for (std::int64_t u = 0; u < due; u++) {
        if (!ring_->sample_at(v, std::size_t(tcfg_.batch), sample_rng_, committed_))
            throw std::logic_error("trainer: replay sample lapped while the writer was idle");
        const LearnerBatch<float> lb{v.obs, v.next_obs, v.action_d, v.action_c, v.reward, v.terminated};
        last_ = learner_->update(lb, tcfg_.batch);
        updates_++;
    }
    learn_s_ += now_s() - t0;
    learn_done_.fetch_add(1, std::memory_order_release);
}

void Trainer::commit(const TrainerHooks& hooks) {
    act_done_.load(std::memory_order_acquire);
    learn_done_.load(std::memory_order_acquire);
    const std::size_t od = std::size_t(obs_dim_);
    // the transition's s' is the true last observation when the episode ended
    for (int i = 0; i < N_; i++) {
        const std::size_t r = std::size_t(i);
        const bool done = term_[r] || trunc_[r];
        const float* src = done ? &final_obs_[r * od] : &next_obs_[r * od];
        std::copy(src, src + od, &ins_next_obs_[r * od]);
        ins_ep_[r] = ep_id_[r];
    }
    TransitionView tv;
    tv.rows = std::size_t(N_);
    tv.obs = obs_.data();
    tv.next_obs = ins_next_obs_.data();
    tv.action_d = ad_.data();
    tv.action_c = ac_.data();
    tv.reward = reward_.data();
    tv.terminated = term_.data();
    tv.truncated = trunc_.data();
    tv.logp_d = logp_d_.data();
    tv.logp_c = logp_c_.data();
    tv.episode = ins_ep_.data();
    ring_->insert(tv);
    committed_ += std::uint64_t(N_);
    env_steps_ += N_;
    ticks_++;
    std::swap(obs_, next_obs_);
    // episode book-keeping
    for (int i = 0; i < N_; i++) {
        const std::size_t r = std::size_t(i);
        ep_return_[r] += double(reward_[r]);
        if (!(term_[r] || trunc_[r])) continue;
        if (recent_returns_.size() < kRecent) {
            recent_returns_.push_back(ep_return_[r]);
        } else {
            recent_returns_[recent_pos_] = ep_return_[r];
        }
        recent_pos_ = (recent_pos_ + 1) % kRecent;
        ep_return_[r] = 0;
        ep_id_[r] = std::int64_t(episodes_) + N_;
        episodes_++;
    }
    snapshot_->publish(learner_->actor_params(), std::uint64_t(updates_));

    const double now = now_s();
    auto metrics = [&] {
        TrainMetrics m;
        m.env_steps = env_steps_;
        m.updates = updates_;
        m.episodes = episodes_;
        m.wall_s = wall_offset_ + now - wall0_;
        double s = 0;
        for (double x : recent_returns_) s += x;
        m.train_return_mean = recent_returns_.empty() ? 0 : s / double(recent_returns_.size());
        m.last = last_;
        m.env_s = env_s_;
        m.learn_s = learn_s_;
        m.eval_s = eval_s_;
        m.ckpt_s = ckpt_s_;
        m.eval = last_metrics_.eval;
        return m;
    };
    const bool final = finished();
    if (env_steps_ >= next_eval_ || final) {
        TrainMetrics m = metrics();
        const double te = now_s();
        m.eval = evaluate(final ? tcfg_.final_eval_episodes : tcfg_.eval_episodes,
                          tcfg_.seed * 1000003 + std::uint64_t(env_steps_));
        eval_s_ += now_s() - te;
        m.eval_s = eval_s_;
        collapse_monitor(m);
        last_metrics_ = m;
        if (hooks.on_eval) hooks.on_eval(m);
        while (next_eval_ <= env_steps_)
            next_eval_ += tcfg_.eval_every > 0 ? tcfg_.eval_every : tcfg_.total_env_steps;
    }
    if (env_steps_ >= next_ckpt_ || final) {
        const double tc = now_s();
        if (hooks.on_checkpoint) hooks.on_checkpoint(save_state(), env_steps_);
        ckpt_s_ += now_s() - tc;
        while (next_ckpt_ <= env_steps_)
            next_ckpt_ += tcfg_.checkpoint_every > 0 ? tcfg_.checkpoint_every : tcfg_.total_env_steps;
    }
    if (hooks.on_progress && now - last_progress_ >= 1.0) {
        last_progress_ = now;
        TrainMetrics m = metrics();
        hooks.on_progress(m);
    }
    if (final || (stop_at_ > 0 && env_steps_ >= stop_at_)) stop_ = true;
    commit_done_.fetch_add(1, std::memory_order_release);
}

void Trainer::collapse_monitor(TrainMetrics& m) {
    const nn::ActionLayout& lay = learner_->layout();
    double total = 0;
    for (double c : sel_count_) total += c;
    m.action_freq.assign(std::size_t(K_), 0.0);
    for (int k = 0; k < K_; k++)
        m.action_freq[std::size_t(k)] = total > 0 ? sel_count_[std::size_t(k)] / total : 0.0;
    m.head_log_std.assign(lay.heads.size(), 0.0);
    for (std::size_t h = 0; h < lay.heads.size() && rho_rows_ > 0; h++) {
        double s = 0;
        for (int j = 0; j < lay.heads[h].dims; j++) s += rho_sum_[std::size_t(lay.heads[h].col + j)];
        m.head_log_std[h] = s / (rho_rows_ * lay.heads[h].dims);
    }
    std::fill(sel_count_.begin(), sel_count_.end(), 0.0);
    std::fill(rho_sum_.begin(), rho_sum_.end(), 0.0);
    rho_rows_ = 0;
}

bool Trainer::finished() const {
    return env_steps_ >= tcfg_.total_env_steps ||
           (tcfg_.total_episodes > 0 && episodes_ >= tcfg_.total_episodes);
}

TrainMetrics Trainer::run(const TrainerHooks& hooks, std::int64_t stop_at) {
    namespace flow = tbb::flow;
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, std::size_t(tcfg_.threads));
    wall0_ = now_s();
    last_progress_ = wall0_;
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
        start.try_put(ticks_);
        g.wait_for_all();
        commit_done_.load(std::memory_order_acquire);  // the last tick's state → this thread
    }
    wall_offset_ += now_s() - wall0_;
    wall0_ = now_s();
    last_metrics_.env_steps = env_steps_;
    last_metrics_.updates = updates_;
    last_metrics_.episodes = episodes_;
    last_metrics_.wall_s = wall_offset_;
    last_metrics_.env_s = env_s_;
    last_metrics_.learn_s = learn_s_;
    last_metrics_.eval_s = eval_s_;
    last_metrics_.ckpt_s = ckpt_s_;
    last_metrics_.last = last_;
    return last_metrics_;
}

EvalResult Trainer::evaluate(int episodes, std::uint64_t seed) {
    // each eval env runs a fixed quota of episodes (env i: episodes i, i + M, ...), so short
    // episodes are not over-represented and the result does not depend on scheduling
    const int M = std::min(tcfg_.eval_envs, episodes);
    std::unique_ptr<BatchEnv> env = make_eval_(seed, M);
    const std::size_t od = std::size_t(obs_dim_), cd = std::size_t(std::max(C_, 1));
    const std::size_t m = static_cast<std::size_t>(M);
    std::vector<float> obs(m * od), nobs(obs.size()), fobs(obs.size()), rew(m);
    std::vector<float> ac(m * cd, 0.0f);
    std::vector<std::int32_t> ad(m, 0);
    std::vector<std::uint8_t> term(m), trunc(m), succ(m);
    std::vector<int> quota(m), len(m, 0);
    std::vector<double> ret(m, 0.0), returns;
    for (int i = 0; i < M; i++) quota[std::size_t(i)] = episodes / M + (i < episodes % M ? 1 : 0);
    env->reset_range(0, M, obs.data());
    nn::PolicyCache<float> cache = nn::policy_cache_create<float>(learner_->policy(), M);
    RngStream rng(seed, 77);
    std::vector<float> eps(m * cd), uni(m);
    const float* params = learner_->actor_params();
    int successes = 0;
    double length_sum = 0;
    int active = M;
    while (active > 0) {
        const bool stochastic = tcfg_.eval_mode == ActMode::Stochastic;
        if (stochastic) {
            rng_fill_normals(eps.data(), eps.size(), rng);
            for (auto& u : uni) u = rng.uniform_float();
        }
        nn::policy_act(ad.data(), nullptr, cache, obs.data(), stochastic && C_ > 0 ? eps.data() : nullptr,
                       stochastic && K_ > 0 ? uni.data() : nullptr, params, learner_->policy(), M);
        if (C_ > 0) std::copy(cache.b, cache.b + std::size_t(M) * std::size_t(C_), ac.begin());
        if (K_ == 0) std::fill(ad.begin(), ad.end(), 0);
        // built each step: obs and nobs swap buffers below
        const EnvStepIO io{nobs.data(), fobs.data(), rew.data(), term.data(), trunc.data(), succ.data()};
        env->step_range(0, M, ad.data(), ac.data(), io);
        for (int i = 0; i < M; i++) {
            const std::size_t r = std::size_t(i);
            if (quota[r] == 0) continue;
            ret[r] += double(rew[r]);
            len[r]++;
            if (term[r] || trunc[r]) {
                returns.push_back(ret[r]);
                successes += succ[r] ? 1 : 0;
                length_sum += len[r];
                ret[r] = 0;
                len[r] = 0;
                if (--quota[r] == 0) active--;
            }
        }
        std::swap(obs, nobs);
    }
    EvalResult e;
    e.episodes = static_cast<int>(returns.size());
    double s = 0, s2 = 0;
    for (double x : returns) s += x;
    e.return_mean = s / e.episodes;
    for (double x : returns) s2 += (x - e.return_mean) * (x - e.return_mean);
    e.return_std = e.episodes > 1 ? std::sqrt(s2 / (e.episodes - 1)) : 0;
    e.success_rate = double(successes) / e.episodes;
    e.length_mean = length_sum / e.episodes;
    return e;
}

std::string Trainer::save_state() const {
    nn::BlobWriter w(kTrainerMagic, kTrainerVersion);
    w.put_string(learner_->save_state());
    w.put_string(env_->save_state());
    // the ring's valid rows, oldest first
    const std::uint64_t rows = std::uint64_t(ring_->size()), first = ring_->total_inserted() - rows;
    w.put<std::uint64_t>(first);
    w.put<std::uint64_t>(rows);
    BatchStorage all(ReplaySpec{tcfg_.buffer, obs_dim_, 1, std::max(C_, 1), std::size_t(N_)},
                     std::size_t(rows));
    if (rows > 0 && !ring_->read_range(all.view(), first, std::size_t(rows)))
        throw std::runtime_error("trainer: replay rows changed while being saved");
    const std::size_t n = std::size_t(rows), od = std::size_t(obs_dim_), cd = std::size_t(std::max(C_, 1));
    w.put_array(all.obs.data(), n * od);
    w.put_array(all.next_obs.data(), n * od);
    w.put_array(all.action_d.data(), n);
    w.put_array(all.action_c.data(), n * cd);
    w.put_array(all.reward.data(), n);
    w.put_array(all.terminated.data(), n);
    w.put_array(all.truncated.data(), n);
    w.put_array(all.episode.data(), n);
    w.put_array(all.logp_d.data(), n);
    w.put_array(all.logp_c.data(), n);
    w.put_array(obs_.data(), obs_.size());
    w.put_array(ep_return_.data(), ep_return_.size());
    w.put_array(ep_id_.data(), ep_id_.size());
    for (std::int64_t v : {env_steps_, updates_, episodes_, ticks_, next_eval_, next_ckpt_})
        w.put<std::int64_t>(v);
    w.put<std::uint64_t>(committed_);
    for (const RngStream* r : {&act_rng_, &sample_rng_}) {
        w.put<std::uint64_t>(r->seed());
        w.put<std::uint64_t>(r->stream());
        w.put<std::uint64_t>(r->position());
    }
    w.put<std::uint64_t>(recent_returns_.size());
    w.put_array(recent_returns_.data(), recent_returns_.size());
    w.put<std::uint64_t>(recent_pos_);
    w.put<double>(wall_offset_ + (now_s() - wall0_));
    w.put<double>(env_s_);
    w.put<double>(learn_s_);
    w.put<double>(eval_s_);
    w.put<double>(ckpt_s_);
    // the last evaluation, so a resumed finished run still reports it
    const EvalResult& le = last_metrics_.eval;
    w.put<std::int32_t>(le.episodes);
    for (double v : {le.return_mean, le.return_std, le.success_rate, le.length_mean}) w.put<double>(v);
    return w.finish();
}

void Trainer::load_state(const std::string& blob) {
    nn::BlobReader rd(blob, kTrainerMagic, kTrainerVersion, "checkpoint");
    const std::string lstate = rd.get_string(), estate = rd.get_string();
    const auto first = rd.get<std::uint64_t>(), rows = rd.get<std::uint64_t>();
    if (rows > tcfg_.buffer)
        throw std::runtime_error("checkpoint: more replay rows than this run's buffer holds");
    const std::size_t n = std::size_t(rows), od = std::size_t(obs_dim_), cd = std::size_t(std::max(C_, 1));
    std::vector<float> o(n * od), no(n * od), acv(n * cd), rw(n), lpd(n), lpc(n);
    std::vector<std::int32_t> a(n);
    std::vector<std::uint8_t> te(n), tr(n);
    std::vector<std::int64_t> ep(n);
    rd.get_array(o.data(), o.size(), "replay obs");
    rd.get_array(no.data(), no.size(), "replay next_obs");
    rd.get_array(a.data(), a.size(), "replay action_d");
    rd.get_array(acv.data(), acv.size(), "replay action_c");
    rd.get_array(rw.data(), rw.size(), "replay reward");
    rd.get_array(te.data(), te.size(), "replay terminated");
    rd.get_array(tr.data(), tr.size(), "replay truncated");
    rd.get_array(ep.data(), ep.size(), "replay episode");
    rd.get_array(lpd.data(), lpd.size(), "replay logp_d");
    rd.get_array(lpc.data(), lpc.size(), "replay logp_c");
    std::vector<float> obs(obs_.size());
    std::vector<double> epr(ep_return_.size());
    std::vector<std::int64_t> epi(ep_id_.size());
    rd.get_array(obs.data(), obs.size(), "observations");
    rd.get_array(epr.data(), epr.size(), "episode returns");
    rd.get_array(epi.data(), epi.size(), "episode ids");
    std::int64_t c[6];
    for (auto& v : c) v = rd.get<std::int64_t>();
    const auto committed = rd.get<std::uint64_t>();
    std::uint64_t rs[6];
    for (auto& v : rs) v = rd.get<std::uint64_t>();
    const auto nrec = rd.get<std::uint64_t>();
    if (nrec > kRecent) throw std::runtime_error("checkpoint: corrupt recent-return count");
    std::vector<double> rec(nrec);
    rd.get_array(rec.data(), rec.size(), "recent returns");
    const auto rpos = rd.get<std::uint64_t>();
    const double wall = rd.get<double>(), es = rd.get<double>(), ls = rd.get<double>();
    const double evs = rd.get<double>(), cks = rd.get<double>();
    EvalResult le;
    le.episodes = rd.get<std::int32_t>();
    le.return_mean = rd.get<double>();
    le.return_std = rd.get<double>();
    le.success_rate = rd.get<double>();
    le.length_mean = rd.get<double>();
    rd.expect_end();
    // everything parsed and shape-checked: now apply (the learner and env check their own blobs)
    learner_->load_state(lstate);
    env_->load_state(estate);
    ReplaySpec spec{tcfg_.buffer, obs_dim_, 1, std::max(C_, 1), std::size_t(N_)};
    ring_ = std::make_unique<ReplayRing>(spec);
    ring_->restore_start(first);
    for (std::size_t r0 = 0; r0 < n; r0 += std::size_t(N_)) {
        const std::size_t m = std::min(std::size_t(N_), n - r0);
        TransitionView tv;
        tv.rows = m;
        tv.obs = o.data() + r0 * od;
        tv.next_obs = no.data() + r0 * od;
        tv.action_d = a.data() + r0;
        tv.action_c = acv.data() + r0 * cd;
        tv.reward = rw.data() + r0;
        tv.terminated = te.data() + r0;
        tv.truncated = tr.data() + r0;
        tv.episode = ep.data() + r0;
        tv.logp_d = lpd.data() + r0;
        tv.logp_c = lpc.data() + r0;
        ring_->insert(tv);
    }
    obs_ = std::move(obs);
    ep_return_ = std::move(epr);
    ep_id_ = std::move(epi);
    // checkpoints are written in commit, right after the actor was published: the next tick of the
    // original run acts with exactly the learner's parameters, and so does the resumed one
    snapshot_ = std::make_unique<PolicySnapshot>(learner_->actor_size(), learner_->actor_params(), 3);
    act_params_.assign(learner_->actor_params(), learner_->actor_params() + learner_->actor_size());
    act_version_ = 0;
    env_steps_ = c[0];
    updates_ = c[1];
    episodes_ = c[2];
    ticks_ = c[3];
    next_eval_ = c[4];
    next_ckpt_ = c[5];
    committed_ = committed;
    act_rng_ = RngStream(rs[0], rs[1], rs[2]);
    sample_rng_ = RngStream(rs[3], rs[4], rs[5]);
    recent_returns_ = std::move(rec);
    recent_returns_.reserve(kRecent);
    recent_pos_ = std::size_t(rpos);
    wall_offset_ = wall;
    env_s_ = es;
    learn_s_ = ls;
    eval_s_ = evs;
    ckpt_s_ = cks;
    last_metrics_.eval = le;
}

}  // namespace hsac::rl
