#include "rl/learner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <type_traits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "kernels/categorical.h"
#include "kernels/optim.h"
#include "nn/blob.h"
#include "rl/config_range.h"
#include "rl/losses.h"

namespace hsac::rl {

namespace {

constexpr char kStateMagic[] = "hsac-learner";
constexpr std::uint32_t kStateVersion = 1;

template <class T>
constexpr bool kFast = std::is_same_v<T, float>;

inline std::ptrdiff_t at(int r, int c, int ld) {
    return static_cast<std::ptrdiff_t>(r) * ld + c;
}

template <class T>
void adam_any(T* p, T* m, T* v, const T* g, std::size_t n, const kernels::AdamConfig& c, std::int64_t t) {
    if constexpr (kFast<T>)
        kernels::adam_step(p, m, v, g, n, c, t);
    else
        kernels::adam_step_ref(p, m, v, g, n, c, t);
}

template <class T>
double clip_any(T* g, std::size_t n, float max_norm) {
    if constexpr (kFast<T>)
        return kernels::grad_clip_global_norm(g, n, max_norm);
    else
        return kernels::grad_clip_global_norm_ref(g, n, static_cast<T>(max_norm));
}

template <class T>
void polyak_any(T* target, const T* src, std::size_t n, double tau) {
    if constexpr (kFast<T>)
        kernels::polyak_blend(target, src, n, static_cast<float>(tau));
    else
        kernels::polyak_blend_ref(target, src, n, static_cast<T>(tau));
}

template <class T>
void zero_any(T* x, std::size_t n) {
    if constexpr (kFast<T>)
        kernels::vec_zero(x, n);
    else
        kernels::vec_zero_ref(x, n);
}

// how far update u is through a linear schedule of n > 0 updates from update start: 0 before, 1 after
double ramp(std::uint64_t u, std::int64_t start, std::int64_t n) {
    return std::clamp((double(u) - double(start)) / double(n), 0.0, 1.0);
}

}  // namespace

void critic_subset_draw(int* out, std::uint64_t seed, std::uint64_t u, int N, int M) {
    if (N < 1 || N > nn::kMaxCritics || M < 1 || M > N)
        throw std::invalid_argument("critic_subset_draw: " + std::to_string(M) + " of " + std::to_string(N));
    int all[nn::kMaxCritics];
    std::iota(all, all + N, 0);
    if (M < N) {
        // a partial Fisher–Yates shuffle driven by splitmix64 of (seed, u)
        std::uint64_t h = (seed + 0x243F6A8885A308D3ull) * 0x9E3779B97F4A7C15ull ^ u;
        for (int j = 0; j < M; j++)
            std::swap(all[j], all[j + int(splitmix64_next(h) % std::uint64_t(N - j))]);
        std::sort(all, all + M);
    }
    std::copy(all, all + M, out);
}

void learner_config_validate(const LearnerConfig& cfg) {
    auto bad = [](const std::string& what) { throw std::invalid_argument("learner config: " + what); };
    // the ranges of rl/config_range.h, by config key
    const auto range = [](const char* key, double v) { config_range_check(key, v, "learner config"); };
    nn::action_space_validate(cfg.space);
    if (cfg.space.discrete.size() > 1) {
        if (cfg.space.discrete.size() > 64) bad("at most 64 discrete components");
        for (const auto& c : cfg.space.continuous)
            if (c.mode != nn::ContinuousMode::Independent)
                bad("with several discrete components (case 6) continuous components must be independent "
                    "of the discrete choice");
    }
    if (cfg.obs_dim < 1) bad("obs_dim must be at least 1");
    if (cfg.max_batch < 1) bad("max_batch must be at least 1");
    for (const auto* widths : {&cfg.actor_hidden, &cfg.critic_hidden}) {
        const char* key = widths == &cfg.actor_hidden ? "actor_hidden" : "critic_hidden";
        if (widths->empty() || widths->size() > std::size_t(config_range_find("hidden_layers")->hi))
            bad("key '" + std::string(key) + "' needs 1 to " +
                config_number_text(config_range_find("hidden_layers")->hi, true) + " layers, got " +
                std::to_string(widths->size()));
        for (int h : *widths)
            if (h < 1 || h > config_range_find("hidden_width")->hi)
                bad("key '" + std::string(key) + "' has a width " + std::to_string(h) + " outside " +
                    config_range_text(*config_range_find("hidden_width")));
    }
    range("gamma", cfg.gamma);
    range("tau", cfg.tau);
    range("actor_ema", cfg.actor_ema);
    range("reward_scale", cfg.reward_scale);
    range("lr_actor", double(cfg.lr_actor));
    range("lr_critic", double(cfg.lr_critic));
    range("lr_alpha", double(cfg.lr_alpha));
    range("adam_eps", double(cfg.adam_eps));
    range("grad_clip", double(cfg.grad_clip));
    range("init_alpha_d", cfg.init_alpha_d);
    range("init_alpha_c", cfg.init_alpha_c);
    range("target_entropy_d_eps", cfg.target_entropy_d_eps);
    range("target_entropy_c", cfg.target_entropy_c);
    range("log_std_min", double(cfg.log_std_min));
    range("log_std_max", double(cfg.log_std_max));
    if (!(cfg.log_std_min < cfg.log_std_max)) bad("log_std_min must be below log_std_max");
    range("policy_delay", cfg.policy_delay);
    if (cfg.best_of_n < 1) bad("best_of_n must be at least 1");
    range("update_shards", cfg.update_shards);
    range("weighting_floor", cfg.weighting.floor);
    range("weighting_mix", cfg.weighting.mix);
    range("mc_beta", cfg.mc_beta);
    range("reset_every", double(cfg.reset_every));
    range("reset_layers", cfg.reset_layers);
    range("reset_count", double(cfg.reset_count));
    range("critics", cfg.critics);
    range("critic_subset", cfg.critic_subset);
    if (int(cfg.critic_actor) < 0 || int(cfg.critic_actor) > 1) bad("critic_actor is not a mode");
    // the initial parameter policies: one value per continuous column, or C × (obs + 1)
    const std::size_t C = std::size_t(nn::action_layout(cfg.space).C);
    if (!cfg.init_params.empty() && cfg.init_params.size() != C)
        bad("init_params has " + std::to_string(cfg.init_params.size()) + " values for " + std::to_string(C) +
            " continuous parameters");
    for (double v : cfg.init_params)
        if (!(v > -1 && v < 1)) bad("init_params values must lie in (-1, 1)");
    if (const std::size_t n = C * std::size_t(cfg.obs_dim + 1);
        !cfg.init_passthrough.empty() && cfg.init_passthrough.size() != n)
        bad("init_passthrough has " + std::to_string(cfg.init_passthrough.size()) +
            " values, C x (obs + 1) = " + std::to_string(n));
    range("target_entropy_d_eps_start", cfg.target_entropy_d_eps_start);
    range("entropy_anneal_updates", double(cfg.entropy_anneal_updates));
    range("lr_decay_start", double(cfg.lr_decay_start));
    range("lr_decay_updates", double(cfg.lr_decay_updates));
    range("lr_final", cfg.lr_final);
    if (int(cfg.return_entropy) < 0 || int(cfg.return_entropy) > 2) bad("return_entropy is not a mode");
    if (int(cfg.precision) < 0 || int(cfg.precision) > 1) bad("precision is not a mode");
    if (cfg.precision == Precision::Bf16 && cfg.critic_layer_norm)
        bad("precision=bf16 does not run critics with layer norm (critic_layer_norm)");
}

template <class T>
void LearnerT<T>::block_create(Block& blk, std::size_t n) {
    blk.n = n;
    nn::workspace_reserve(blk.mem, 4 * (n + nn::kArenaAlign));
    blk.p = nn::workspace_alloc(blk.mem, n);
    blk.g = nn::workspace_alloc(blk.mem, n);
    blk.m = nn::workspace_alloc(blk.mem, n);
    blk.v = nn::workspace_alloc(blk.mem, n);
    std::fill(blk.p, blk.p + n, T(0));
    std::fill(blk.g, blk.g + n, T(0));
    std::fill(blk.m, blk.m + n, T(0));
    std::fill(blk.v, blk.v + n, T(0));
}

template <class T>
void LearnerT<T>::adam(Block& blk, float lr) {
    blk.t++;
    const kernels::AdamConfig c{lr, 0.9f, 0.999f, cfg_.adam_eps};
    ranges(blk.n, [&](std::size_t b, std::size_t e) {
        adam_any(blk.p + b, blk.m + b, blk.v + b, blk.g + b, e - b, c, blk.t);
    });
}

template <class T>
void LearnerT<T>::invalidate_packs() {
    for (bool& ok : pack_ok_) ok = false;
}

template <class T>
void LearnerT<T>::prepack(bool actor, bool critic, bool target) {
    // one job per network to pack: the actor, then every member of the online and the target critics
    const bool want[3] = {actor && !pack_ok_[0], critic && !pack_ok_[1], target && !pack_ok_[2]};
    const int members = static_cast<int>(critic_net_.q.size());
    const int jobs = 1 + 2 * members;
    auto job = [&](int j) {
        const int which = j == 0 ? 0 : 1 + (j - 1) / members, i = j == 0 ? 0 : (j - 1) % members;
        if (!want[which]) return;
        if (bf16_) {
            // the bf16 packs stand in for the fp32 ones (packed() is null: the forwards read the caches'
            // bf16 packs; the thin layers that stay fp32 read the fp32 weights unpacked)
            if constexpr (kFast<T>) {
                if (which == 0) nn::mlp_bf16_pack(bf_actor_, actor_.p, policy_.net);
                if (which == 1)
                    nn::mlp_bf16_pack(bf_critic_[std::size_t(i)], critic_.p, critic_net_.q[std::size_t(i)]);
                if (which == 2)
                    nn::mlp_bf16_pack(bf_target_[std::size_t(i)], target_.data(),
                                      critic_net_.q[std::size_t(i)], false);  // forward only: no Wᵀ
            }
        } else if (which == 0) {
            nn::mlp_pack(packs_[0].data(), actor_.p, policy_.net);
        } else {
            const T* src = which == 1 ? critic_.p : target_.data();
            nn::mlp_pack(
                packs_[std::size_t(which)].data() + std::size_t(i) * nn::mlp_packed_size(critic_net_.q[0]),
                src, critic_net_.q[std::size_t(i)]);
        }
    };
    // a sharded update packs on every thread: the pack overwrites weights the other threads' caches
    // hold, and one thread alone waits on each of those lines in turn (with two update shards the
    // packs took 15 µs alone and 85 µs beside the other shard's thread, 2×128 networks)
    if (sh_.size() > 1 && (want[0] || want[1] || want[2]))
        tbb::parallel_for(0, jobs, 1, job);
    else
        for (int j = 0; j < jobs; j++) job(j);
    // stores only what changed: route_bf16 calls this from inside concurrent shard bodies, where
    // every pack is already valid and nothing may be written
    for (int k = 0; k < 3; k++)
        if (want[k]) pack_ok_[std::size_t(k)] = true;
}

template <class T>
void LearnerT<T>::route_bf16(Work& w, bool target) {
    if (!bf16_) return;
    prepack(true, !target, target);
    w.pc.mlp.bf16 = &bf_actor_;
    const std::vector<nn::MlpBf16>& packs = target ? bf_target_ : bf_critic_;
    for (std::size_t i = 0; i < w.cc.mlp.size(); i++) w.cc.mlp[i].bf16 = &packs[i];
}

template <class T>
void LearnerT<T>::route_fp32(Work& w) {
    w.pc.mlp.bf16 = nullptr;
    for (auto& m : w.cc.mlp) m.bf16 = nullptr;
}

template <class T>
double LearnerT<T>::shard_weight(int sh, int B) const {
    const int S = static_cast<int>(sh_.size());
    if (S == 1 || B < S) return sh == 0 ? 1.0 : 0.0;
    return double(shard_end(sh, B) - shard_end(sh - 1, B)) / B;
}

template <class T>
LearnerT<T>::LearnerT(const LearnerConfig& cfg) : cfg_(cfg), rng_(cfg.seed, 0x1ea7) {
    learner_config_validate(cfg_);
    // the policy
    nn::PolicySpec ps;
    ps.obs = cfg_.obs_dim;
    ps.hidden = cfg_.actor_hidden;
    ps.act = cfg_.hidden_act;
    ps.space = cfg_.space;
    ps.log_std_min = cfg_.log_std_min;
    ps.log_std_max = cfg_.log_std_max;
    ps.passthrough.assign(cfg_.init_passthrough.begin(), cfg_.init_passthrough.end());
    nn::ParamLayout la;
    policy_ = nn::policy_layout(la, ps);
    block_create(actor_, la.size);
    nn::policy_init(actor_.p, policy_, cfg_.seed * 3 + 1);
    const nn::ActionLayout& lay = policy_.lay;
    Kc_ = lay.Kc;
    C_ = lay.C;
    init_param_policy();  // sizes checked by learner_config_validate
    if (cfg_.actor_ema > 0) actor_avg_.assign(actor_.p, actor_.p + actor_.n);
    obs_ = cfg_.obs_dim;
    cc_ = lay.critic_cont;

    // the critics (the twins, or an ensemble) in one block, and their targets; conditioned heads
    // share a slot, so they need one pass per discrete action
    nn::CriticSpec cs;
    cs.ensemble = cfg_.critics;
    cs.obs = obs_;
    cs.hidden = cfg_.critic_hidden;
    cs.act = cfg_.hidden_act;
    cs.layer_norm = cfg_.critic_layer_norm;
    cs.multipass =
        lay.depends_on_discrete && lay.D == 1 && Kc_ > 1 && (cfg_.multipass || lay.has_conditioned);
    cs.heads = cfg_.critic_heads;
    nn::ParamLayout lc;
    critic_net_ = nn::critic_layout(lc, cs, cfg_.space);
    block_create(critic_, lc.size);
    nn::critic_init(critic_.p, critic_net_, cfg_.seed * 3 + 2);
    if (cfg_.reset_every > 0) reset_tmp_.assign(std::max(actor_.n, critic_.n), T(0));
    target_.assign(critic_.p, critic_.p + critic_.n);
    subset_.resize(std::size_t(std::min(cfg_.critic_subset, cfg_.critics)));
    draw_subset(0);
    D_ = lay.D;
    nd_ = std::max(D_, 1);
    md_k_ = lay.K;
    md_off_ = lay.logit_off;
    md_.D = D_;
    md_.K = md_k_.data();
    md_.off = md_off_.data();
    md_.joint = cfg_.critic_heads == nn::CriticHeads::Joint;
    md_.n_out = critic_net_.n_out;

    // temperatures and their targets: H̄_d = ε-greedy entropy, H̄_c = −scale · (dims an action uses)
    // (one α_d per discrete component: a single joint constraint lets one component collapse while
    // another stays uniform, §3.6)
    const bool per_action = cfg_.weighting.mode == ContWeighting::PerActionAlpha && D_ <= 1;
    const int n_ac = per_action ? Kc_ : 1;
    log_alpha_.assign(std::size_t(nd_ + n_ac), 0.0);
    for (int i = 0; i < nd_; i++) log_alpha_[std::size_t(i)] = std::log(cfg_.init_alpha_d);
    for (int k = 0; k < n_ac; k++) log_alpha_[std::size_t(nd_ + k)] = std::log(cfg_.init_alpha_c);
    alpha_m_.assign(log_alpha_.size(), 0.0);
    alpha_v_.assign(log_alpha_.size(), 0.0);
    alpha_g_.assign(log_alpha_.size(), 0.0);
    target_d_.assign(std::size_t(nd_), 0.0);
    discrete_targets(0);
    std::vector<double> dims_k(std::size_t(Kc_), 0.0);
    for (const auto& h : lay.heads)
        for (int k = 0; k < Kc_; k++)
            if (h.action < 0 || h.action == k) dims_k[std::size_t(k)] += h.dims;
    target_c_.assign(std::size_t(n_ac), 0.0);
    double mean_dims = 0;
    for (double d : dims_k) mean_dims += d / Kc_;
    for (int k = 0; k < n_ac; k++)
        target_c_[std::size_t(k)] =
            -cfg_.target_entropy_c * (per_action ? dims_k[std::size_t(k)] : mean_dims);

    // caches and scratch, once: shard 0 holds max_batch rows (the public pieces run on it), the
    // other shards their share of a split update
    const int B = cfg_.max_batch, S = cfg_.update_shards;
    const std::size_t sb = std::size_t(B), sk = std::size_t(std::max({Kc_, critic_net_.n_out, lay.n_logits}));
    for (int sh = 0; sh < S; sh++) {
        const int rows = sh == 0 ? B : (B + S - 1) / S;
        sh_.push_back(std::make_unique<Work>());
        work_create(*sh_.back(), rows, sh == 0);
    }
    shard_out_.assign(std::size_t(S), 0.0);
    // bf16 products: the packs and every shard's scratch, once
    if (cfg_.precision == Precision::Bf16) {
        if constexpr (!kFast<T>) {
            throw std::invalid_argument("learner config: precision=bf16 runs only in the float learner");
        } else if (!kernels::dense_bf16_available()) {
            precision_note_ = std::string("precision=bf16 cannot run: ") +
                              kernels::dense_bf16_unavailable_reason() + "; this run uses FP32";
        } else {
            bf16_ = true;
            bf_actor_ = nn::mlp_bf16_create(policy_.net);
            for (const nn::Mlp& q : critic_net_.q) {
                bf_critic_.push_back(nn::mlp_bf16_create(q));
                bf_target_.push_back(nn::mlp_bf16_create(q, true));  // run forward only
            }
            for (int sh = 0; sh < S; sh++) {
                Work& w = *sh_[std::size_t(sh)];
                const int rows = sh == 0 ? B : (B + S - 1) / S;
                std::size_t n = nn::mlp_bf16_scratch_size(policy_.net, rows);
                for (const nn::Mlp& q : critic_net_.q)
                    n = std::max(n, nn::mlp_bf16_scratch_size(q, rows * critic_net_.passes));
                w.bf_scratch.assign(n, 0);
                w.pc.mlp.bf16_scratch = w.bf_scratch.data();
                for (auto& m : w.cc.mlp) m.bf16_scratch = w.bf_scratch.data();
            }
        }
    }
    // pre-packed weights (actor, critic, target): packed once per parameter change and shared by
    // every forward and shard of an update
    packs_[0].assign(nn::mlp_packed_size(policy_.net), T(0));
    packs_[1].assign(nn::critic_packed_size(critic_net_), T(0));
    packs_[2].assign(packs_[1].size(), T(0));
    nn::workspace_reserve(scratch_,
                          2 * sb * sk + 2 * sb * std::size_t(std::max(C_, 1)) + 4 * nn::kArenaAlign);
    tmp_p_ = nn::workspace_alloc(scratch_, sb * sk);
    tmp_logp_ = nn::workspace_alloc(scratch_, sb * sk);
    eps_a_ = nn::workspace_alloc(scratch_, sb * std::size_t(std::max(C_, 1)));
    eps_b_ = nn::workspace_alloc(scratch_, sb * std::size_t(std::max(C_, 1)));
    tmp_ad_.assign(sb * std::size_t(nd_), 0);
    cand_.assign(sb + sb * std::size_t(nd_), 0);
    // without a discrete component the policy has p = 1, logp = 0 for its single "action"
    std::fill(tmp_p_, tmp_p_ + sb * sk, T(1));
    std::fill(tmp_logp_, tmp_logp_ + sb * sk, T(0));
}

template <class T>
void LearnerT<T>::work_create(Work& w, int rows, bool first) {
    const nn::ActionLayout& lay = policy_.lay;
    w.pc = nn::policy_cache_create<T>(policy_, rows);
    w.cc = nn::critic_cache_create<T>(critic_net_, rows);
    // per-action scratch is (B, Kc), or for several components (B, n_out) and (B, n_logits)
    const std::size_t sb = std::size_t(rows), sc = std::size_t(std::max(C_, 1)),
                      sk = std::size_t(std::max({Kc_, critic_net_.n_out, lay.n_logits}));
    const std::size_t own = first ? 0 : critic_.n + actor_.n;
    const std::size_t nq = std::size_t(cfg_.critics);
    const std::size_t need = sb * std::size_t(std::max(cc_, 1)) + sb * sk * (6 + nq) + sb * sc + sb * 3 + sk +
                             std::size_t(nd_) + own + (20 + nq) * nn::kArenaAlign;
    nn::workspace_reserve(w.mem, need);
    auto take = [&](std::size_t n) { return nn::workspace_alloc(w.mem, n); };
    w.slots = take(sb * std::size_t(std::max(cc_, 1)));
    w.dq.resize(nq);
    for (T*& d : w.dq) d = take(sb * sk);
    w.qmin = take(sb * sk);
    w.dqhat = take(sb * sk);
    w.dqnone = take(sb * sk);
    w.dp = take(sb * sk);
    w.dlogp = take(sb * sk);
    w.dellk = take(sb * sk);
    w.dsample = take(sb * sc);
    w.v = take(sb);
    w.y = take(sb);
    w.ell = take(sb);
    w.alpha_ck = take(sk);
    w.alpha_di = take(std::size_t(nd_));
    w.cg = first ? critic_.g : take(critic_.n);
    w.ag = first ? actor_.g : take(actor_.n);
    w.alpha_g.assign(log_alpha_.size(), 0.0);
}

template <class T>
double LearnerT<T>::critic_grads(const LearnerBatch<T>& batch, int B, const T* eps_next) {
    invalidate_packs();  // the caller may have changed parameters (finite differences do)
    return critic_grads_on(*sh_[0], batch, B, eps_next);
}

template <class T>
double LearnerT<T>::actor_grads(const LearnerBatch<T>& batch, int B, const T* eps) {
    invalidate_packs();
    return actor_grads_on(*sh_[0], batch, B, eps);
}

template <class T>
void LearnerT<T>::alpha_grads(int B) {
    alpha_grads_on(*sh_[0], B);
    alpha_g_ = sh_[0]->alpha_g;
}

// runs f(begin, end) over [0, n) in parallel chunks when the update is sharded
template <class T>
template <class F>
void LearnerT<T>::ranges(std::size_t n, F&& f) const {
    // below ~8k floats a pass takes a few µs: a parallel region would cost more than it saves. Above
    // it, split even passes a core alone would finish quickly: the shards' threads hold the weights and
    // gradients in their caches, so a pass on one thread waits on the other cores' lines (Adam, Polyak
    // and the gradient blend of two 2×128 critics: 3× slower serial beside a second shard than alone)
    if (sh_.size() == 1 || n < (std::size_t(1) << 13)) {
        f(std::size_t(0), n);
        return;
    }
    const std::size_t grain = std::max<std::size_t>(4096, n / (4 * sh_.size()));
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain),
                      [&](const tbb::blocked_range<std::size_t>& r) { f(r.begin(), r.end()); });
}

template <class T>
template <class F>
double LearnerT<T>::sharded(const LearnerBatch<T>& batch, int B, const T* eps, bool critic, F&& piece) {
    const int S = static_cast<int>(sh_.size());
    if (S == 1 || B < S) return piece(*sh_[0], batch, B, eps);
    // shard s takes rows [s·B/S, (s+1)·B/S): each piece is a mean over its rows, so the batch mean is
    // the row-weighted sum of the shards' results
    std::vector<double>& out = shard_out_;
    const nn::ActionLayout& lay = policy_.lay;
    const int nd = std::max(lay.D, 1), cd = std::max(C_, 1);
    tbb::parallel_for(0, S, 1, [&](int sh) {
        const int r0 = shard_end(sh - 1, B), r1 = shard_end(sh, B);
        const auto o = [&](int ld) { return std::ptrdiff_t(r0) * ld; };
        LearnerBatch<T> part{batch.obs + o(obs_),
                             batch.next_obs + o(obs_),
                             batch.action_d ? batch.action_d + o(nd) : nullptr,
                             batch.action_c ? batch.action_c + o(cd) : nullptr,
                             batch.reward + r0,
                             batch.terminated + r0};
        if (batch.ret.discount) {
            const StagedReturns<T>& rt = batch.ret;
            part.ret = {rt.discount + r0,  rt.pen_d + r0,    rt.pen_c + r0,
                        rt.mc_return + r0, rt.mc_pen_d + r0, rt.mc_pen_c + r0};
        }
        // prioritised replay's row weights and |δ| output, the shard's rows of them
        if (batch.weight) part.weight = batch.weight + r0;
        if (batch.td) part.td = batch.td + r0;
        out[std::size_t(sh)] = piece(*sh_[std::size_t(sh)], part, r1 - r0, eps ? eps + o(C_) : nullptr);
    });
    // gradients: g_0 ← Σ_s (rows_s / B)·g_s, blended in shard order (a fixed order: the bits depend
    // on the number of shards, never on the threads that ran them)
    T* g0 = critic ? critic_.g : actor_.g;
    const std::size_t n = critic ? critic_.n : actor_.n;
    ranges(n, [&](std::size_t b, std::size_t e) {
        double wsum = double(shard_end(0, B));  // shard 0's rows
        for (int sh = 1; sh < S; sh++) {
            const double rows = double(shard_end(sh, B) - shard_end(sh - 1, B));
            wsum += rows;
            const T* gs = (critic ? sh_[std::size_t(sh)]->cg : sh_[std::size_t(sh)]->ag);
            polyak_any(g0 + b, gs + b, e - b, rows / wsum);
        }
    });
    double total = 0;
    for (int sh = 0; sh < S; sh++)
        total += out[std::size_t(sh)] * double(shard_end(sh, B) - shard_end(sh - 1, B)) / B;
    if (critic) {
        double q = 0;
        for (int sh = 0; sh < S; sh++)
            q += sh_[std::size_t(sh)]->q_mean * double(shard_end(sh, B) - shard_end(sh - 1, B)) / B;
        sh_[0]->q_mean = q;
    }
    return total;
}

template <class T>
double LearnerT<T>::alpha_d(int i) const {
    return std::exp(log_alpha_[std::size_t(i)]);
}

template <class T>
double LearnerT<T>::alpha_d() const {
    double s = 0;
    for (int i = 0; i < nd_; i++) s += alpha_d(i);
    return s / nd_;
}

template <class T>
double LearnerT<T>::alpha_c(int k) const {
    const std::size_t n_ac = log_alpha_.size() - std::size_t(nd_);
    return std::exp(log_alpha_[std::size_t(nd_) + (n_ac == 1 ? 0 : std::size_t(k))]);
}

template <class T>
double LearnerT<T>::alpha_c() const {
    double s = 0;
    for (std::size_t k = std::size_t(nd_); k < log_alpha_.size(); k++) s += std::exp(log_alpha_[k]);
    return s / double(log_alpha_.size() - std::size_t(nd_));
}

template <class T>
const T* LearnerT<T>::ell_column(Work& w, int B) {
    if (C_ == 0) return nullptr;
    for (int b = 0; b < B; b++) w.ell[b] = w.pc.ellk[at(b, 0, Kc_)];
    return w.ell;
}

template <class T>
void LearnerT<T>::draw_subset(std::uint64_t u) {
    critic_subset_draw(subset_.data(), cfg_.seed, u, cfg_.critics, int(subset_.size()));
}

template <class T>
void LearnerT<T>::ensemble_q(Work& w, std::size_t n) {
    const std::vector<T*>& q = w.cc.qsel;
    if (cfg_.critic_actor == CriticActor::Mean) {
        const T inv = T(1) / T(q.size());
        for (std::size_t i = 0; i < n; i++) {
            T sum = q[0][i];
            for (std::size_t m = 1; m < q.size(); m++) sum += q[m][i];
            w.qmin[i] = sum * inv;
        }
        return;
    }
    std::copy(q[0], q[0] + n, w.qmin);
    for (std::size_t m = 1; m < q.size(); m++)
        for (std::size_t i = 0; i < n; i++) w.qmin[i] = std::min(w.qmin[i], q[m][i]);
}

template <class T>
void LearnerT<T>::ensemble_dq(Work& w, std::size_t n) {
    const std::vector<T*>& q = w.cc.qsel;
    const std::size_t N = q.size();
    if (cfg_.critic_actor == CriticActor::Mean) {
        const T inv = T(1) / T(N);
        for (std::size_t m = 0; m < N; m++)
            for (std::size_t i = 0; i < n; i++) w.dq[m][i] = w.dqhat[i] * inv;
        return;
    }
    // the min's gradient goes to the first member that attains it
    for (std::size_t i = 0; i < n; i++) {
        std::size_t arg = 0;
        for (std::size_t m = 1; m < N; m++)
            if (q[m][i] < q[arg][i]) arg = m;
        for (std::size_t m = 0; m < N; m++) w.dq[m][i] = m == arg ? w.dqhat[i] : T(0);
    }
}

template <class T>
void LearnerT<T>::mean_td(T* td, int B) const {
    if (!td || cfg_.critics == 1) return;
    const T inv = T(1) / T(cfg_.critics);
    for (int b = 0; b < B; b++) td[b] *= inv;
}

template <class T>
double LearnerT<T>::entropy_sum(const Work& w, int b) const {
    double h = 0;
    for (int i = 0; i < D_; i++) h += double(w.pc.entropy[std::ptrdiff_t(i) * w.pc.B + b]);
    return h;
}

template <class T>
double LearnerT<T>::critic_grads_multi(Work& w, const LearnerBatch<T>& batch, int B, const T* eps_next) {
    target_values(w, batch.next_obs, B, eps_next);
    targets(w, batch, B);
    if (cc_ > 0) to_slots(w.slots, batch.action_c, tmp_ad_.data(), B);
    zero_any(w.cg, critic_.n);
    route_bf16(w, false);
    nn::critic_forward(w.cc, batch.obs, cc_ > 0 ? w.slots : static_cast<const T*>(nullptr), nullptr,
                       critic_.p, critic_net_, B, packed(1));
    double loss = 0;
    if (batch.td) std::fill(batch.td, batch.td + B, T(0));
    for (std::size_t i = 0; i < w.dq.size(); i++)
        loss += double(
            multi_critic_loss(w.dq[i], w.cc.q[i], batch.action_d, w.y, md_, B, batch.weight, batch.td));
    mean_td(batch.td, B);
    double qs = 0;
    for (int r = 0; r < B; r++) {
        const std::int32_t* a = batch.action_d + at(r, 0, D_);
        if (md_.joint) {
            qs += double(w.cc.q[0][at(r, multi_joint_index(md_, a), md_.n_out)]);
        } else {
            for (int i = 0; i < D_; i++)
                qs += double(w.cc.q[0][at(r, md_off_[std::size_t(i)] + a[i], md_.n_out)]) / D_;
        }
    }
    w.q_mean = qs / B;
    nn::critic_backward<T>(w.cg, nullptr, w.cc, w.dq, critic_.p, critic_net_);
    return loss;
}

template <class T>
double LearnerT<T>::actor_grads_multi(Work& w, const LearnerBatch<T>& batch, int B, const T* eps) {
    route_bf16(w, false);
    nn::policy_forward(w.pc, batch.obs, C_ > 0 ? eps : nullptr, actor_.p, policy_, B, packed(0));
    nn::critic_forward_actions(w.cc, batch.obs, w.pc.b, critic_.p, critic_net_, B, packed(1));
    for (int i = 0; i < D_; i++) w.alpha_di[i] = static_cast<T>(alpha_d(i));
    // dJ/dell goes to w.v (free in the actor step); dJ/dQhat to w.dqhat, then to the members
    const std::size_t nq = std::size_t(B) * std::size_t(md_.n_out);
    ensemble_q(w, nq);
    const double J = double(multi_actor_loss(w.dp, w.dlogp, C_ > 0 ? w.v : static_cast<T*>(nullptr), w.dqhat,
                                             w.dqnone, w.pc.p, w.pc.logp, ell_column(w, B), w.qmin, w.qmin,
                                             w.alpha_di, static_cast<T>(alpha_c(0)), md_, B));
    ensemble_dq(w, nq);
    zero_any(w.ag, actor_.n);
    nn::PolicyGrad<T> up;
    up.dp = w.dp;
    up.dlogp = w.dlogp;
    if (C_ > 0) {
        // the independent heads read dJ/dell from column 0 of dellk
        zero_any(w.dellk, std::size_t(B) * std::size_t(Kc_));
        for (int b = 0; b < B; b++) w.dellk[at(b, 0, Kc_)] = w.v[b];
        zero_any(w.dsample, std::size_t(B) * C_);
        nn::critic_backward_actions<T>(w.dsample, nullptr, w.cc, w.dq, critic_.p, critic_net_);
        up.dsample = w.dsample;
        up.dellk = w.dellk;
    }
    nn::policy_backward(static_cast<T*>(nullptr), w.ag, w.pc, up, batch.obs, actor_.p, policy_);
    return J;
}

template <class T>
void LearnerT<T>::normals(T* dst, std::size_t n) {
    rng_fill_normals(dst, n, rng_);
}

template <class T>
void LearnerT<T>::to_slots(T* dst, const T* b, const std::int32_t* taken, int B) const {
    const nn::ActionLayout& lay = policy_.lay;
    for (int r = 0; r < B; r++) {
        T* row = dst + at(r, 0, cc_);
        for (const auto& h : lay.heads) {
            if (h.copy >= 0 && h.copy != taken[r]) continue;
            for (int j = 0; j < h.dims; j++) row[h.slot + j] = b[at(r, h.col + j, C_)];
        }
    }
}

template <class T>
void LearnerT<T>::target_values(Work& w, const T* next_obs, int B, const T* eps_next) {
    route_bf16(w, true);
    nn::policy_forward(w.pc, next_obs, C_ > 0 ? eps_next : nullptr, actor_.p, policy_, B, packed(0));
    nn::critic_forward_actions(w.cc, next_obs, w.pc.b, target_.data(), critic_net_, B, packed(2),
                               std::span<const int>(subset_));
    // the min over the target subset, folded in its (ascending) order
    const auto subset_min = [&](std::size_t n) {
        const T* q0 = w.cc.qsel[std::size_t(subset_[0])];
        if (subset_.size() == 1) {
            std::copy(q0, q0 + n, w.qmin);
            return;
        }
        const T* q1 = w.cc.qsel[std::size_t(subset_[1])];
        for (std::size_t i = 0; i < n; i++) w.qmin[i] = std::min(q0[i], q1[i]);
        for (std::size_t j = 2; j < subset_.size(); j++) {
            const T* qj = w.cc.qsel[std::size_t(subset_[j])];
            for (std::size_t i = 0; i < n; i++) w.qmin[i] = std::min(w.qmin[i], qj[i]);
        }
    };
    if (D_ > 1) {
        const std::size_t nq = std::size_t(B) * std::size_t(md_.n_out);
        subset_min(nq);
        for (int i = 0; i < D_; i++) w.alpha_di[i] = static_cast<T>(alpha_d(i));
        multi_soft_value(w.v, w.pc.p, w.pc.logp, w.qmin, ell_column(w, B), w.alpha_di,
                         static_cast<T>(alpha_c(0)), md_, B);
        return;
    }
    const nn::ActionLayout& lay = policy_.lay;
    const std::size_t nk = std::size_t(B) * Kc_;
    const T* p = lay.D > 0 ? w.pc.p : tmp_p_;
    const T* logp = lay.D > 0 ? w.pc.logp : tmp_logp_;
    subset_min(nk);
    for (int k = 0; k < Kc_; k++) w.alpha_ck[k] = static_cast<T>(alpha_c(k));
    soft_value(w.v, p, logp, w.qmin, C_ > 0 ? w.pc.ellk : static_cast<const T*>(nullptr),
               static_cast<T>(alpha_d()), w.alpha_ck, B, Kc_);
}

template <class T>
void LearnerT<T>::penalty_weights(T* w_d, T* w_c) const {
    switch (cfg_.return_entropy) {
        case ReturnEntropy::None:
            *w_d = *w_c = T(0);
            return;
        case ReturnEntropy::Collect:
            *w_d = *w_c = T(1);
            return;
        case ReturnEntropy::Update:
            // means over per-component / per-action temperatures: exact for the scalar ones of
            // every preset (staging.h)
            *w_d = static_cast<T>(alpha_d());
            *w_c = C_ > 0 ? static_cast<T>(alpha_c()) : T(0);
            return;
    }
}

template <class T>
void LearnerT<T>::targets(Work& w, const LearnerBatch<T>& batch, int B) {
    if (!batch.ret.discount) {
        td_targets(w.y, batch.reward, batch.terminated, w.v, static_cast<T>(cfg_.gamma),
                   static_cast<T>(cfg_.reward_scale), B);
        return;
    }
    T wd, wc;
    penalty_weights(&wd, &wc);
    staged_targets(w.y, batch.reward, batch.terminated, w.v, batch.ret, static_cast<T>(cfg_.reward_scale), wd,
                   wc, static_cast<T>(cfg_.mc_beta), B);
}

template <class T>
void LearnerT<T>::soft_values(T* v, const T* obs, int B, const T* eps) {
    if (B < 1 || B > cfg_.max_batch) throw std::invalid_argument("soft_values: B outside [1, max_batch]");
    Work& w = *sh_[0];
    draw_subset(updates_);  // the subset the next update will draw
    target_values(w, obs, B, eps);
    std::copy(w.v, w.v + B, v);
}

template <class T>
double LearnerT<T>::critic_grads_on(Work& w, const LearnerBatch<T>& batch, int B, const T* eps_next) {
    if (D_ > 1) return critic_grads_multi(w, batch, B, eps_next);
    const nn::ActionLayout& lay = policy_.lay;
    // target: the current actor at s', the target critics, exact over the discrete actions
    target_values(w, batch.next_obs, B, eps_next);
    targets(w, batch, B);

    // the online critics at the stored action, regressed at the taken discrete index
    const std::int32_t* ad = lay.D > 0 ? batch.action_d : tmp_ad_.data();
    if (cc_ > 0) to_slots(w.slots, batch.action_c, ad, B);
    zero_any(w.cg, critic_.n);
    route_bf16(w, false);
    nn::critic_forward(w.cc, batch.obs, cc_ > 0 ? w.slots : static_cast<const T*>(nullptr),
                       critic_net_.spec.multipass ? ad : nullptr, critic_.p, critic_net_, B, packed(1));
    double loss = 0;
    if (batch.td) std::fill(batch.td, batch.td + B, T(0));
    for (std::size_t i = 0; i < w.dq.size(); i++)
        loss += double(critic_loss(w.dq[i], w.cc.q[i], ad, w.y, B, Kc_, batch.weight, batch.td));
    mean_td(batch.td, B);
    double qs = 0;
    for (int r = 0; r < B; r++) qs += double(w.cc.q[0][at(r, ad[r], Kc_)]);
    w.q_mean = qs / B;
    nn::critic_backward<T>(w.cg, nullptr, w.cc, w.dq, critic_.p, critic_net_);
    return loss;
}

template <class T>
double LearnerT<T>::actor_grads_on(Work& w, const LearnerBatch<T>& batch, int B, const T* eps) {
    if (D_ > 1) return actor_grads_multi(w, batch, B, eps);
    route_bf16(w, false);
    const nn::ActionLayout& lay = policy_.lay;
    nn::policy_forward(w.pc, batch.obs, C_ > 0 ? eps : nullptr, actor_.p, policy_, B, packed(0));
    const T* p = lay.D > 0 ? w.pc.p : tmp_p_;
    const T* logp = lay.D > 0 ? w.pc.logp : tmp_logp_;
    nn::critic_forward_actions(w.cc, batch.obs, w.pc.b, critic_.p, critic_net_, B, packed(1));
    for (int k = 0; k < Kc_; k++) w.alpha_ck[k] = static_cast<T>(alpha_c(k));
    // Qhat (the min or mean of the members) in w.qmin, passed as both "twins": the loss's dJ/dQhat
    // lands in w.dqhat (ties go to the first) and ensemble_dq spreads it over the members
    const std::size_t nk = std::size_t(B) * Kc_;
    ensemble_q(w, nk);
    const double J = double(actor_loss(w.dp, w.dlogp, C_ > 0 ? w.dellk : static_cast<T*>(nullptr), w.dqhat,
                                       w.dqnone, p, logp, C_ > 0 ? w.pc.ellk : static_cast<const T*>(nullptr),
                                       w.qmin, w.qmin, static_cast<T>(alpha_d()), w.alpha_ck,
                                       cfg_.discrete_target_includes_cont_entropy, cfg_.weighting, B, Kc_));
    ensemble_dq(w, nk);
    zero_any(w.ag, actor_.n);
    if (C_ > 0) {
        // the critics' input gradients at the sampled parameters (their parameter gradients land
        // in a scratch block and are discarded: the critics are held fixed in the actor step)
        zero_any(w.dsample, std::size_t(B) * C_);
        nn::critic_backward_actions<T>(w.dsample, nullptr, w.cc, w.dq, critic_.p, critic_net_);
    }
    nn::PolicyGrad<T> up;
    if (lay.D > 0) {
        up.dp = w.dp;
        up.dlogp = w.dlogp;
    }
    if (C_ > 0) {
        up.dsample = w.dsample;
        up.dellk = w.dellk;
    }
    nn::policy_backward(static_cast<T*>(nullptr), w.ag, w.pc, up, batch.obs, actor_.p, policy_);
    return J;
}

template <class T>
void LearnerT<T>::alpha_grads_on(Work& w, int B) {
    const nn::ActionLayout& lay = policy_.lay;
    std::fill(w.alpha_g.begin(), w.alpha_g.end(), 0.0);
    if (cfg_.learn_alpha_d)
        for (int i = 0; i < lay.D; i++)
            w.alpha_g[std::size_t(i)] =
                alpha_d_grad(w.pc.entropy + std::ptrdiff_t(i) * w.pc.B, target_d_[std::size_t(i)], B);
    if (C_ > 0 && cfg_.learn_alpha_c) {
        if (D_ > 1) {
            // one independent sample: L = log α_c · (mean_b(−ell) − H̄_c)
            double acc = 0;
            for (int b = 0; b < B; b++) acc -= double(w.pc.ellk[at(b, 0, Kc_)]);
            w.alpha_g[std::size_t(nd_)] = acc / B - target_c_[0];
        } else {
            alpha_c_grad(w.alpha_g.data() + nd_, lay.D > 0 ? w.pc.p : tmp_p_, w.pc.ellk, target_c_.data(),
                         cfg_.weighting, B, Kc_);
        }
    }
}

template <class T>
double LearnerT<T>::target_eps(std::uint64_t u) const {
    if (cfg_.entropy_anneal_updates <= 0) return cfg_.target_entropy_d_eps;
    const double left = 1.0 - ramp(u, 0, cfg_.entropy_anneal_updates);
    return cfg_.target_entropy_d_eps + (cfg_.target_entropy_d_eps_start - cfg_.target_entropy_d_eps) * left;
}

template <class T>
float LearnerT<T>::scheduled_lr(float lr, std::uint64_t u) const {
    if (cfg_.lr_decay_updates <= 0) return lr;
    const double frac = ramp(u, cfg_.lr_decay_start, cfg_.lr_decay_updates);
    return static_cast<float>(double(lr) * (1.0 - (1.0 - cfg_.lr_final) * frac));
}

template <class T>
void LearnerT<T>::discrete_targets(std::uint64_t u) {
    const double eps = target_eps(u);
    for (int i = 0; i < D_; i++)
        target_d_[std::size_t(i)] = epsgreedy_entropy(policy_.lay.K[std::size_t(i)], eps);
}

template <class T>
UpdateStats LearnerT<T>::update(const LearnerBatch<T>& batch, int B) {
    UpdateStats st;
    // the discrete target entropy of this update (annealed from target_entropy_d_eps_start)
    if (cfg_.entropy_anneal_updates > 0) discrete_targets(updates_);
    draw_subset(updates_);
    const bool actor_turn = updates_ % std::uint64_t(cfg_.policy_delay) == 0;
    const bool simultaneous = cfg_.order == UpdateOrder::Simultaneous;
    if (C_ > 0) {
        normals(eps_b_, std::size_t(B) * C_);
        normals(eps_a_, std::size_t(B) * C_);
    }
    // the learner's own parameters may have been changed from outside since the last update
    invalidate_packs();
    auto actor_step = [&] {
        prepack(true, true, false);
        st.actor_loss =
            sharded(batch, B, eps_a_, false, [&](Work& w, const LearnerBatch<T>& part, int n, const T* e) {
                const double J = actor_grads_on(w, part, n, e);
                alpha_grads_on(w, n);
                double h = 0, hc = 0;
                const T* p = policy_.lay.D > 0 ? w.pc.p : tmp_p_;
                for (int r = 0; r < n; r++) {
                    h += entropy_sum(w, r);
                    if (C_ > 0 && D_ > 1) hc -= double(w.pc.ellk[at(r, 0, Kc_)]);
                    if (C_ > 0 && D_ <= 1)
                        for (int k = 0; k < Kc_; k++)
                            hc -= double(p[at(r, k, Kc_)]) * double(w.pc.ellk[at(r, k, Kc_)]);
                }
                w.entropy_d = h / n;
                w.entropy_c = hc / n;
                return J;
            });
        std::fill(alpha_g_.begin(), alpha_g_.end(), 0.0);
        st.entropy_d = st.entropy_c = 0;
        for (std::size_t sh = 0; sh < sh_.size(); sh++) {
            const double wt = shard_weight(static_cast<int>(sh), B);
            if (wt == 0) continue;
            for (std::size_t k = 0; k < alpha_g_.size(); k++) alpha_g_[k] += wt * sh_[sh]->alpha_g[k];
            st.entropy_d += wt * sh_[sh]->entropy_d;
            st.entropy_c += wt * sh_[sh]->entropy_c;
        }
        st.actor_grad_norm = clip_any(actor_.g, actor_.n, cfg_.grad_clip);
        adam(actor_, scheduled_lr(cfg_.lr_actor, updates_));
        pack_ok_[0] = false;
        if (!actor_avg_.empty())
            ranges(actor_.n, [&](std::size_t b, std::size_t e) {
                polyak_any(actor_avg_.data() + b, actor_.p + b, e - b, cfg_.actor_ema);
            });
        // temperatures: Adam on log α
        alpha_t_++;
        const kernels::AdamConfig ac{cfg_.lr_alpha, 0.9f, 0.999f, 1e-8f};
        kernels::adam_step_ref(log_alpha_.data(), alpha_m_.data(), alpha_v_.data(), alpha_g_.data(),
                               log_alpha_.size(), ac, alpha_t_);
        // guard against a runaway temperature (an unreachable target): α stays in [1e-6, 1e3]
        for (double& la : log_alpha_) la = std::clamp(la, std::log(1e-6), std::log(1e3));
        st.actor_stepped = true;
    };
    if (simultaneous && actor_turn) actor_step();
    prepack(true, true, true);
    st.critic_loss = sharded(batch, B, eps_b_, true,
                             [&](Work& w, const LearnerBatch<T>& part, int n, const T* e) {
                                 return critic_grads_on(w, part, n, e);
                             }) /
                     double(cfg_.critics);
    st.q_mean = sh_[0]->q_mean;
    // each member clipped on its own, as the twins always were
    double sq = 0;
    for (const nn::Mlp& q : critic_net_.q) {
        const double n = clip_any(critic_.g + q.begin, q.end - q.begin, cfg_.grad_clip);
        sq += n * n;
    }
    st.critic_grad_norm = std::sqrt(sq);
    adam(critic_, scheduled_lr(cfg_.lr_critic, updates_));
    pack_ok_[1] = false;
    if (!simultaneous && actor_turn) actor_step();
    ranges(critic_.n, [&](std::size_t b, std::size_t e) {
        polyak_any(target_.data() + b, critic_.p + b, e - b, cfg_.tau);
    });
    // the target pack is now stale: soft_values between updates (staged tails) must not read it
    pack_ok_[2] = false;
    updates_++;
    if (cfg_.reset_every > 0 && updates_ % std::uint64_t(cfg_.reset_every) == 0 &&
        (cfg_.reset_count == 0 ||
         updates_ / std::uint64_t(cfg_.reset_every) <= std::uint64_t(cfg_.reset_count)))
        reset_layers();
    st.alpha_d = alpha_d();
    st.alpha_c = alpha_c();
    return st;
}

template <class T>
void LearnerT<T>::reset_layers() {
    // a fresh draw of every network from a seed of (seed, update count), of which the last
    // reset_layers layers are kept, with zero Adam moments; the targets take the new critic layers
    const std::uint64_t s = cfg_.seed * 0x9E3779B97F4A7C15ull + updates_;
    // f(offset, count) over the weights and biases of net's last reset_layers layers
    const auto reset_ranges = [&](const nn::Mlp& net, auto&& f) {
        const int L = net.layers();
        for (int l = std::max(0, L - cfg_.reset_layers); l < L; l++) {
            const std::size_t I = std::size_t(net.dims[std::size_t(l)]),
                              O = std::size_t(net.dims[std::size_t(l) + 1]);
            f(net.w[std::size_t(l)], O * I);
            f(net.b[std::size_t(l)], O);
        }
    };
    const auto keep_last = [&](Block& blk, const nn::Mlp& net, T* also) {
        reset_ranges(net, [&](std::size_t off, std::size_t n) {
            std::copy(reset_tmp_.data() + off, reset_tmp_.data() + off + n, blk.p + off);
            std::fill(blk.m + off, blk.m + off + n, T(0));
            std::fill(blk.v + off, blk.v + off + n, T(0));
            if (also) std::copy(blk.p + off, blk.p + off + n, also + off);
        });
    };
    nn::policy_init(reset_tmp_.data(), policy_, s * 3 + 1);
    keep_last(actor_, policy_.net, nullptr);
    init_param_policy();
    // the averaged actor takes the new layers too: a blend of the old and the new ones is no policy
    if (!actor_avg_.empty())
        reset_ranges(policy_.net, [&](std::size_t off, std::size_t n) {
            std::copy(actor_.p + off, actor_.p + off + n, actor_avg_.data() + off);
        });
    nn::critic_init(reset_tmp_.data(), critic_net_, s * 3 + 2);
    for (const nn::Mlp& q : critic_net_.q) keep_last(critic_, q, target_.data());
    invalidate_packs();
}

template <class T>
void LearnerT<T>::init_param_policy() {
    if (cfg_.init_params.empty()) return;
    // the head's outputs are [logits | mean | raw log-std]: mean j is output n_logits + j of the last
    // layer, whose W is (outputs, inputs) row-major
    const nn::Mlp& net = policy_.net;
    const int last = net.layers() - 1, in = net.dims[std::size_t(last)];
    for (int j = 0; j < C_; j++) {
        const std::size_t o = std::size_t(policy_.lay.n_logits + j);
        T* w = actor_.p + net.w[std::size_t(last)] + o * std::size_t(in);
        std::fill(w, w + in, T(0));
        actor_.p[net.b[std::size_t(last)] + o] = static_cast<T>(std::atanh(cfg_.init_params[std::size_t(j)]));
    }
}

template <class T>
void LearnerT<T>::act(std::int32_t* a_d, T* b, T* a_env, const T* obs, int B, ActMode mode, RngStream& rng) {
    const nn::ActionLayout& lay = policy_.lay;
    Work& w = *sh_[0];
    route_fp32(w);  // acting is fp32 whatever the update's precision
    const std::size_t bc = std::size_t(B) * C_;
    // the discrete choice of every component from the policy cache: sampled with the uniforms in
    // w.v (one per row and component, drawn per component) or the argmax; ad is (B, D)
    auto pick = [&](std::int32_t* ad, bool sample) {
        if (lay.D == 0) {
            std::fill(ad, ad + B, 0);
            return;
        }
        for (int i = 0; i < lay.D; i++) {
            const int K = lay.K[std::size_t(i)];
            const T* p = w.pc.p + std::ptrdiff_t(B) * lay.logit_off[std::size_t(i)];
            std::int32_t* out = lay.D == 1 ? ad : cand_.data();
            if (sample) {
                for (int r = 0; r < B; r++) w.v[r] = static_cast<T>(rng.uniform_float());
                if constexpr (kFast<T>)
                    kernels::categorical_sample(out, p, w.v, B, K);
                else
                    kernels::categorical_sample_ref(out, p, w.v, B, K);
            } else {
                if constexpr (kFast<T>)
                    kernels::categorical_argmax(out, p, B, K);
                else
                    kernels::categorical_argmax_ref(out, p, B, K);
            }
            if (lay.D > 1)
                for (int r = 0; r < B; r++) ad[at(r, i, lay.D)] = out[std::size_t(r)];
        }
    };
    auto sample_into = [&](std::int32_t* ad) {
        // fresh noise: eps for the parameters, uniforms for the discrete choice
        rng_fill_normals(eps_a_, bc, rng);
        nn::policy_forward(w.pc, obs, C_ > 0 ? eps_a_ : nullptr, actor_.p, policy_, B);
        pick(ad, true);
    };
    std::int32_t* ad = a_d ? a_d : tmp_ad_.data();
    if (mode == ActMode::Deterministic) {
        nn::policy_forward(w.pc, obs, static_cast<const T*>(nullptr), actor_.p, policy_, B);
        pick(ad, false);
    } else if (mode == ActMode::Stochastic) {
        sample_into(ad);
    } else {
        // best of N: keep, per row, the candidate with the largest min-Q (or ensemble mean, as the
        // actor step uses) at its own discrete action (several components: the joint entry, or the
        // mean of the factored heads' entries)
        std::int32_t* cand = tmp_ad_.data() == ad ? cand_.data() + std::size_t(B) : tmp_ad_.data();
        const int nd = std::max(lay.D, 1), no = critic_net_.n_out;
        for (int r = 0; r < B; r++) w.y[r] = -std::numeric_limits<T>::infinity();
        for (int n = 0; n < cfg_.best_of_n; n++) {
            sample_into(cand);
            if (cc_ > 0) to_slots(w.slots, w.pc.b, cand, B);
            nn::critic_forward(w.cc, obs, cc_ > 0 ? w.slots : static_cast<const T*>(nullptr),
                               critic_net_.spec.multipass ? cand : nullptr, critic_.p, critic_net_, B);
            const bool mean = cfg_.critic_actor == CriticActor::Mean;
            for (int r = 0; r < B; r++) {
                const std::int32_t* c = cand + at(r, 0, nd);
                // member m's Q of the candidate
                const auto member = [&](std::size_t m) {
                    const T* o = w.cc.q[m];
                    if (lay.D <= 1 || md_.joint)
                        return o[at(r, lay.D <= 1 ? c[0] : multi_joint_index(md_, c), no)];
                    T sum = 0;
                    for (int i = 0; i < lay.D; i++) sum += o[at(r, lay.logit_off[std::size_t(i)] + c[i], no)];
                    return sum;
                };
                T q = member(0);
                for (std::size_t m = 1; m < w.cc.q.size(); m++)
                    q = mean ? q + member(m) : std::min(q, member(m));
                if (mean) q /= T(w.cc.q.size());
                if (lay.D > 1 && !md_.joint) q /= T(lay.D);
                if (q <= w.y[r]) continue;
                w.y[r] = q;
                std::copy(c, c + nd, ad + at(r, 0, nd));
                if (b) std::copy(w.pc.b + at(r, 0, C_), w.pc.b + at(r + 1, 0, C_), b + at(r, 0, C_));
                if (a_env)
                    std::copy(w.pc.a_env + at(r, 0, C_), w.pc.a_env + at(r + 1, 0, C_), a_env + at(r, 0, C_));
            }
        }
        return;
    }
    if (b) std::copy(w.pc.b, w.pc.b + bc, b);
    if (a_env) std::copy(w.pc.a_env, w.pc.a_env + bc, a_env);
}

template <class T>
std::string LearnerT<T>::nonfinite_state(double* value) const {
    const auto finite = [value](const auto* p, std::size_t n) {
        for (std::size_t i = 0; i < n; i++)
            if (!std::isfinite(p[i])) {
                *value = double(p[i]);
                return false;
            }
        return true;
    };

    const struct {
        const char* name;
        bool ok;
    } parts[] = {{"actor params", finite(actor_.p, actor_.n)},
                 {"actor adam m", finite(actor_.m, actor_.n)},
                 {"actor adam v", finite(actor_.v, actor_.n)},
                 {"critic params", finite(critic_.p, critic_.n)},
                 {"critic adam m", finite(critic_.m, critic_.n)},
                 {"critic adam v", finite(critic_.v, critic_.n)},
                 {"target critics", finite(target_.data(), target_.size())},
                 {"averaged actor", finite(actor_avg_.data(), actor_avg_.size())},
                 {"temperatures", finite(log_alpha_.data(), log_alpha_.size())},
                 {"temperature adam m", finite(alpha_m_.data(), alpha_m_.size())},
                 {"temperature adam v", finite(alpha_v_.data(), alpha_v_.size())}};

    for (const auto& p : parts)
        if (!p.ok) return p.name;
    return "";
}

template <class T>
std::string LearnerT<T>::save_state() const {
    nn::BlobWriter w(kStateMagic, kStateVersion);
    w.put<std::uint32_t>(sizeof(T));
    w.put<std::int32_t>(obs_);
    w.put<std::int32_t>(C_);
    w.put<std::int32_t>(Kc_);
    for (const Block* blk : {&actor_, &critic_}) {
        w.put_array(blk->p, blk->n);
        w.put_array(blk->m, blk->n);
        w.put_array(blk->v, blk->n);
        w.put<std::int64_t>(blk->t);
    }
    w.put_array(target_.data(), target_.size());
    w.put_array(log_alpha_.data(), log_alpha_.size());
    w.put_array(alpha_m_.data(), alpha_m_.size());
    w.put_array(alpha_v_.data(), alpha_v_.size());
    w.put<std::int64_t>(alpha_t_);
    w.put<std::uint64_t>(updates_);
    w.put<std::uint64_t>(rng_.seed());
    w.put<std::uint64_t>(rng_.stream());
    w.put<std::uint64_t>(rng_.position());
    // only with actor_ema > 0, so a blob of a run without it is the same bytes as before the average
    if (!actor_avg_.empty()) w.put_array(actor_avg_.data(), actor_avg_.size());
    return w.finish();
}

template <class T>
void LearnerT<T>::load_state(std::string_view blob) {
    nn::BlobReader rd(blob, kStateMagic, kStateVersion, "learner state");
    auto expect = [&](long long got, long long want, const char* what) {
        if (got != want)
            throw std::runtime_error("learner state: " + std::string(what) + " is " + std::to_string(got) +
                                     ", this learner has " + std::to_string(want));
    };
    expect(rd.get<std::uint32_t>(), sizeof(T), "float size");
    expect(rd.get<std::int32_t>(), obs_, "observation size");
    expect(rd.get<std::int32_t>(), C_, "continuous columns");
    expect(rd.get<std::int32_t>(), Kc_, "discrete actions");
    // read everything into temporaries first, so a failure leaves the learner untouched
    std::vector<T> ap(actor_.n), am(actor_.n), av(actor_.n), cp(critic_.n), cm(critic_.n), cv(critic_.n),
        tg(target_.size());
    rd.get_array(ap.data(), ap.size(), "actor params");
    rd.get_array(am.data(), am.size(), "actor adam m");
    rd.get_array(av.data(), av.size(), "actor adam v");
    const auto at_ = rd.get<std::int64_t>();
    rd.get_array(cp.data(), cp.size(), "critic params");
    rd.get_array(cm.data(), cm.size(), "critic adam m");
    rd.get_array(cv.data(), cv.size(), "critic adam v");
    const auto ct = rd.get<std::int64_t>();
    rd.get_array(tg.data(), tg.size(), "target critics");
    std::vector<double> la(log_alpha_.size()), lm(la.size()), lv(la.size());
    rd.get_array(la.data(), la.size(), "temperatures");
    rd.get_array(lm.data(), lm.size(), "temperature adam m");
    rd.get_array(lv.data(), lv.size(), "temperature adam v");
    const auto lt = rd.get<std::int64_t>();
    const auto upd = rd.get<std::uint64_t>();
    const auto seed = rd.get<std::uint64_t>(), stream = rd.get<std::uint64_t>(),
               pos = rd.get<std::uint64_t>();
    // the averaged actor, present exactly when this learner keeps one (actor_ema > 0)
    std::vector<T> avg(actor_avg_.size());
    if (!avg.empty() && rd.at_end())
        throw std::runtime_error(
            "learner state: it has no averaged actor, and this learner keeps one (actor_ema)");
    if (avg.empty() && !rd.at_end())
        throw std::runtime_error(
            "learner state: it has more than this learner's state (an averaged actor, and this learner keeps "
            "none: actor_ema 0)");
    if (!avg.empty()) rd.get_array(avg.data(), avg.size(), "averaged actor");
    rd.expect_end();
    // values: parameters, targets and Adam moments finite (second moments ≥ 0), step counts ≥ 0,
    // temperatures within the clamp of the update, the stream this learner's
    const auto refuse = [](const std::string& what) { throw std::runtime_error("learner state: " + what); };
    const auto finite = [&](const auto& v, const char* what, bool nonneg) {
        for (const auto x : v)
            if (!std::isfinite(x) || (nonneg && x < 0))
                refuse(std::string(what) +
                       (nonneg ? " has a negative or non-finite value" : " is not finite"));
    };
    finite(ap, "actor params", false);
    finite(am, "actor adam m", false);
    finite(av, "actor adam v", true);
    finite(cp, "critic params", false);
    finite(cm, "critic adam m", false);
    finite(cv, "critic adam v", true);
    finite(tg, "target critics", false);
    finite(avg, "averaged actor", false);
    finite(lm, "temperature adam m", false);
    finite(lv, "temperature adam v", true);
    for (double x : la)
        if (!(x >= std::log(1e-6) && x <= std::log(1e3)))
            refuse("a log-temperature is not finite or outside [log 1e-6, log 1e3]");
    constexpr std::int64_t kMaxSteps = std::int64_t(1) << 62;
    if (at_ < 0 || at_ > kMaxSteps) refuse("actor adam step " + std::to_string(at_) + " is out of range");
    if (ct < 0 || ct > kMaxSteps) refuse("critic adam step " + std::to_string(ct) + " is out of range");
    if (lt < 0 || lt > kMaxSteps) refuse("temperature adam step " + std::to_string(lt) + " is out of range");
    if (upd > std::uint64_t(kMaxSteps)) refuse("update count " + std::to_string(upd) + " is out of range");
    if (stream != rng_.stream()) refuse("the stream " + std::to_string(stream) + " is not the learner's");
    std::copy(ap.begin(), ap.end(), actor_.p);
    std::copy(am.begin(), am.end(), actor_.m);
    std::copy(av.begin(), av.end(), actor_.v);
    actor_.t = at_;
    std::copy(cp.begin(), cp.end(), critic_.p);
    std::copy(cm.begin(), cm.end(), critic_.m);
    std::copy(cv.begin(), cv.end(), critic_.v);
    critic_.t = ct;
    target_ = std::move(tg);
    if (!avg.empty()) actor_avg_ = std::move(avg);
    log_alpha_ = std::move(la);
    alpha_m_ = std::move(lm);
    alpha_v_ = std::move(lv);
    alpha_t_ = lt;
    updates_ = upd;
    rng_ = RngStream(seed, stream, pos);
    // the targets of the last update, as an uninterrupted learner holds them (its metrics report them)
    if (cfg_.entropy_anneal_updates > 0 && updates_ > 0) discrete_targets(updates_ - 1);
}

template class LearnerT<float>;
template class LearnerT<double>;

}  // namespace hsac::rl
