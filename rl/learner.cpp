#include "rl/learner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <type_traits>

#include "kernels/categorical.h"
#include "kernels/optim.h"
#include "rl/blob.h"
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

}  // namespace

void learner_config_validate(const LearnerConfig& cfg) {
    auto bad = [](const std::string& what) { throw std::invalid_argument("learner config: " + what); };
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
    for (int h : cfg.actor_hidden)
        if (h < 1) bad("actor_hidden widths must be positive");
    for (int h : cfg.critic_hidden)
        if (h < 1) bad("critic_hidden widths must be positive");
    if (!(cfg.gamma >= 0 && cfg.gamma <= 1)) bad("gamma must be in [0, 1]");
    if (!(cfg.tau > 0 && cfg.tau <= 1)) bad("tau must be in (0, 1]");
    if (!(cfg.reward_scale > 0) || !std::isfinite(cfg.reward_scale)) bad("reward_scale must be positive");
    if (!(cfg.lr_actor > 0 && cfg.lr_critic > 0 && cfg.lr_alpha > 0)) bad("learning rates must be positive");
    if (!(cfg.adam_eps > 0)) bad("adam_eps must be positive");
    if (!(cfg.grad_clip >= 0)) bad("grad_clip must be ≥ 0 (0 disables)");
    if (!(cfg.init_alpha_d > 0 && cfg.init_alpha_c > 0)) bad("initial temperatures must be positive");
    if (!(cfg.target_entropy_d_eps > 0 && cfg.target_entropy_d_eps < 1))
        bad("target_entropy_d_eps must be in (0, 1)");
    if (!std::isfinite(cfg.target_entropy_c)) bad("target_entropy_c must be finite");
    if (!(cfg.log_std_min < cfg.log_std_max)) bad("log_std_min must be below log_std_max");
    if (cfg.policy_delay < 1) bad("policy_delay must be at least 1");
    if (cfg.best_of_n < 1) bad("best_of_n must be at least 1");
    if (!(cfg.weighting.floor >= 0 && cfg.weighting.floor <= 1)) bad("weighting floor must be in [0, 1]");
    if (!(cfg.weighting.mix >= 0 && cfg.weighting.mix <= 1)) bad("weighting mix must be in [0, 1]");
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
void LearnerT<T>::adam(Block& blk, float lr, std::size_t begin, std::size_t end) {
    blk.t++;
    const kernels::AdamConfig c{lr, 0.9f, 0.999f, cfg_.adam_eps};
    adam_any(blk.p + begin, blk.m + begin, blk.v + begin, blk.g + begin, end - begin, c, blk.t);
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
    nn::ParamLayout la;
    policy_ = nn::policy_layout(la, ps);
    block_create(actor_, la.size);
    nn::policy_init(actor_.p, policy_, cfg_.seed * 3 + 1);
    const nn::ActionLayout& lay = policy_.lay;
    Kc_ = lay.Kc;
    C_ = lay.C;
    obs_ = cfg_.obs_dim;
    cc_ = lay.critic_cont;

    // twin critics in one block, and their targets; conditioned heads share a slot, so they need
    // one pass per discrete action
    nn::CriticSpec cs;
    cs.obs = obs_;
    cs.hidden = cfg_.critic_hidden;
    cs.act = cfg_.hidden_act;
    cs.multipass =
        lay.depends_on_discrete && lay.D == 1 && Kc_ > 1 && (cfg_.multipass || lay.has_conditioned);
    cs.heads = cfg_.critic_heads;
    nn::ParamLayout lc;
    critic_net_ = nn::critic_layout(lc, cs, cfg_.space);
    block_create(critic_, lc.size);
    nn::critic_init(critic_.p, critic_net_, cfg_.seed * 3 + 2);
    target_.assign(critic_.p, critic_.p + critic_.n);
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
    for (int i = 0; i < D_; i++)
        target_d_[std::size_t(i)] = epsgreedy_entropy(lay.K[std::size_t(i)], cfg_.target_entropy_d_eps);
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

    // caches and scratch, once
    const int B = cfg_.max_batch;
    pc_ = nn::policy_cache_create<T>(policy_, B);
    ccache_ = nn::critic_cache_create<T>(critic_net_, B);
    // per-action scratch is (B, Kc), or for several components (B, n_out) and (B, n_logits)
    const std::size_t sb = std::size_t(B), sc = std::size_t(std::max(C_, 1)),
                      sk = std::size_t(std::max({Kc_, critic_net_.n_out, lay.n_logits}));
    const std::size_t need = sb * std::size_t(std::max(cc_, 1)) + sb * sk * 8 + sb * sc * 3 + sb * 3 + sk +
                             std::size_t(nd_) + critic_.n + 20 * nn::kArenaAlign;
    nn::workspace_reserve(scratch_, need);
    auto take = [&](std::size_t n) { return nn::workspace_alloc(scratch_, n); };
    slots_ = take(sb * std::size_t(std::max(cc_, 1)));
    dq1_ = take(sb * sk);
    dq2_ = take(sb * sk);
    qmin_ = take(sb * sk);
    dp_ = take(sb * sk);
    dlogp_ = take(sb * sk);
    dellk_ = take(sb * sk);
    tmp_p_ = take(sb * sk);
    tmp_logp_ = take(sb * sk);
    eps_a_ = take(sb * sc);
    eps_b_ = take(sb * sc);
    dsample_ = take(sb * sc);
    v_ = take(sb);
    y_ = take(sb);
    alpha_ck_ = take(sk);
    alpha_di_ = take(std::size_t(nd_));
    ell_ = take(sb);
    cgrad_scratch_ = take(critic_.n);
    tmp_ad_.assign(sb * std::size_t(nd_), 0);
    cand_.assign(sb + sb * std::size_t(nd_), 0);
    // without a discrete component the policy has p = 1, logp = 0 for its single "action"
    std::fill(tmp_p_, tmp_p_ + sb * sk, T(1));
    std::fill(tmp_logp_, tmp_logp_ + sb * sk, T(0));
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
const T* LearnerT<T>::ell_column(int B) {
    if (C_ == 0) return nullptr;
    for (int b = 0; b < B; b++) ell_[b] = pc_.ellk[at(b, 0, Kc_)];
    return ell_;
}

template <class T>
double LearnerT<T>::entropy_sum(int b) const {
    double h = 0;
    for (int i = 0; i < D_; i++) h += double(pc_.entropy[std::ptrdiff_t(i) * pc_.B + b]);
    return h;
}

template <class T>
double LearnerT<T>::critic_grads_multi(const LearnerBatch<T>& batch, int B, const T* eps_next) {
    const std::size_t nq = std::size_t(B) * std::size_t(md_.n_out);
    nn::policy_forward(pc_, batch.next_obs, C_ > 0 ? eps_next : nullptr, actor_.p, policy_, B);
    nn::critic_forward_actions(ccache_, batch.next_obs, pc_.b, target_.data(), critic_net_, B);
    for (std::size_t i = 0; i < nq; i++) qmin_[i] = std::min(ccache_.qsel[0][i], ccache_.qsel[1][i]);
    for (int i = 0; i < D_; i++) alpha_di_[i] = static_cast<T>(alpha_d(i));
    multi_soft_value(v_, pc_.p, pc_.logp, qmin_, ell_column(B), alpha_di_, static_cast<T>(alpha_c(0)), md_,
                     B);
    td_targets(y_, batch.reward, batch.terminated, v_, static_cast<T>(cfg_.gamma),
               static_cast<T>(cfg_.reward_scale), B);
    if (cc_ > 0) to_slots(slots_, batch.action_c, tmp_ad_.data(), B);
    zero_any(critic_.g, critic_.n);
    nn::critic_forward(ccache_, batch.obs, cc_ > 0 ? slots_ : static_cast<const T*>(nullptr), nullptr,
                       critic_.p, critic_net_, B);
    const double loss = double(multi_critic_loss(dq1_, ccache_.q[0], batch.action_d, y_, md_, B)) +
                        double(multi_critic_loss(dq2_, ccache_.q[1], batch.action_d, y_, md_, B));
    double qs = 0;
    for (int r = 0; r < B; r++) {
        const std::int32_t* a = batch.action_d + at(r, 0, D_);
        if (md_.joint) {
            qs += double(ccache_.q[0][at(r, multi_joint_index(md_, a), md_.n_out)]);
        } else {
            for (int i = 0; i < D_; i++)
                qs += double(ccache_.q[0][at(r, md_off_[std::size_t(i)] + a[i], md_.n_out)]) / D_;
        }
    }
    q_mean_ = qs / B;
    nn::critic_backward(critic_.g, static_cast<T*>(nullptr), ccache_, dq1_, dq2_, critic_.p, critic_net_);
    return loss;
}

template <class T>
double LearnerT<T>::actor_grads_multi(const LearnerBatch<T>& batch, int B, const T* eps) {
    nn::policy_forward(pc_, batch.obs, C_ > 0 ? eps : nullptr, actor_.p, policy_, B);
    nn::critic_forward_actions(ccache_, batch.obs, pc_.b, critic_.p, critic_net_, B);
    for (int i = 0; i < D_; i++) alpha_di_[i] = static_cast<T>(alpha_d(i));
    // dJ/dell goes to v_ (free in the actor step)
    const double J = double(multi_actor_loss(dp_, dlogp_, C_ > 0 ? v_ : static_cast<T*>(nullptr), dq1_, dq2_,
                                             pc_.p, pc_.logp, ell_column(B), ccache_.qsel[0], ccache_.qsel[1],
                                             alpha_di_, static_cast<T>(alpha_c(0)), md_, B));
    zero_any(actor_.g, actor_.n);
    nn::PolicyGrad<T> up;
    up.dp = dp_;
    up.dlogp = dlogp_;
    if (C_ > 0) {
        // the independent heads read dJ/dell from column 0 of dellk
        zero_any(dellk_, std::size_t(B) * std::size_t(Kc_));
        for (int b = 0; b < B; b++) dellk_[at(b, 0, Kc_)] = v_[b];
        zero_any(dsample_, std::size_t(B) * C_);
        zero_any(cgrad_scratch_, critic_.n);
        nn::critic_backward_actions(dsample_, cgrad_scratch_, ccache_, dq1_, dq2_, critic_.p, critic_net_);
        up.dsample = dsample_;
        up.dellk = dellk_;
    }
    nn::policy_backward(static_cast<T*>(nullptr), actor_.g, pc_, up, batch.obs, actor_.p, policy_);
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
double LearnerT<T>::critic_grads(const LearnerBatch<T>& batch, int B, const T* eps_next) {
    if (D_ > 1) return critic_grads_multi(batch, B, eps_next);
    const nn::ActionLayout& lay = policy_.lay;
    const std::size_t nk = std::size_t(B) * Kc_;
    // target: the current actor at s', the target critics, exact over the discrete actions
    nn::policy_forward(pc_, batch.next_obs, C_ > 0 ? eps_next : nullptr, actor_.p, policy_, B);
    const T* p = lay.D > 0 ? pc_.p : tmp_p_;
    const T* logp = lay.D > 0 ? pc_.logp : tmp_logp_;
    nn::critic_forward_actions(ccache_, batch.next_obs, pc_.b, target_.data(), critic_net_, B);
    for (std::size_t i = 0; i < nk; i++) qmin_[i] = std::min(ccache_.qsel[0][i], ccache_.qsel[1][i]);
    for (int k = 0; k < Kc_; k++) alpha_ck_[k] = static_cast<T>(alpha_c(k));
    soft_value(v_, p, logp, qmin_, C_ > 0 ? pc_.ellk : static_cast<const T*>(nullptr),
               static_cast<T>(alpha_d()), alpha_ck_, B, Kc_);
    td_targets(y_, batch.reward, batch.terminated, v_, static_cast<T>(cfg_.gamma),
               static_cast<T>(cfg_.reward_scale), B);

    // the online critics at the stored action, regressed at the taken discrete index
    const std::int32_t* ad = lay.D > 0 ? batch.action_d : tmp_ad_.data();
    if (cc_ > 0) to_slots(slots_, batch.action_c, ad, B);
    zero_any(critic_.g, critic_.n);
    nn::critic_forward(ccache_, batch.obs, cc_ > 0 ? slots_ : static_cast<const T*>(nullptr),
                       critic_net_.spec.multipass ? ad : nullptr, critic_.p, critic_net_, B);
    const double loss = double(critic_loss(dq1_, ccache_.q[0], ad, y_, B, Kc_)) +
                        double(critic_loss(dq2_, ccache_.q[1], ad, y_, B, Kc_));
    double qs = 0;
    for (int r = 0; r < B; r++) qs += double(ccache_.q[0][at(r, ad[r], Kc_)]);
    q_mean_ = qs / B;
    nn::critic_backward(critic_.g, static_cast<T*>(nullptr), ccache_, dq1_, dq2_, critic_.p, critic_net_);
    return loss;
}

template <class T>
double LearnerT<T>::actor_grads(const LearnerBatch<T>& batch, int B, const T* eps) {
    if (D_ > 1) return actor_grads_multi(batch, B, eps);
    const nn::ActionLayout& lay = policy_.lay;
    nn::policy_forward(pc_, batch.obs, C_ > 0 ? eps : nullptr, actor_.p, policy_, B);
    const T* p = lay.D > 0 ? pc_.p : tmp_p_;
    const T* logp = lay.D > 0 ? pc_.logp : tmp_logp_;
    nn::critic_forward_actions(ccache_, batch.obs, pc_.b, critic_.p, critic_net_, B);
    for (int k = 0; k < Kc_; k++) alpha_ck_[k] = static_cast<T>(alpha_c(k));
    const double J = double(actor_loss(dp_, dlogp_, C_ > 0 ? dellk_ : static_cast<T*>(nullptr), dq1_, dq2_, p,
                                       logp, C_ > 0 ? pc_.ellk : static_cast<const T*>(nullptr),
                                       ccache_.qsel[0], ccache_.qsel[1], static_cast<T>(alpha_d()), alpha_ck_,
                                       cfg_.discrete_target_includes_cont_entropy, cfg_.weighting, B, Kc_));
    zero_any(actor_.g, actor_.n);
    if (C_ > 0) {
        // the critics' input gradients at the sampled parameters (their parameter gradients land
        // in a scratch block and are discarded: the critics are held fixed in the actor step)
        zero_any(dsample_, std::size_t(B) * C_);
        zero_any(cgrad_scratch_, critic_.n);
        nn::critic_backward_actions(dsample_, cgrad_scratch_, ccache_, dq1_, dq2_, critic_.p, critic_net_);
    }
    nn::PolicyGrad<T> up;
    if (lay.D > 0) {
        up.dp = dp_;
        up.dlogp = dlogp_;
    }
    if (C_ > 0) {
        up.dsample = dsample_;
        up.dellk = dellk_;
    }
    nn::policy_backward(static_cast<T*>(nullptr), actor_.g, pc_, up, batch.obs, actor_.p, policy_);
    return J;
}

template <class T>
void LearnerT<T>::alpha_grads(int B) {
    const nn::ActionLayout& lay = policy_.lay;
    std::fill(alpha_g_.begin(), alpha_g_.end(), 0.0);
    if (cfg_.learn_alpha_d)
        for (int i = 0; i < lay.D; i++)
            alpha_g_[std::size_t(i)] =
                alpha_d_grad(pc_.entropy + std::ptrdiff_t(i) * pc_.B, target_d_[std::size_t(i)], B);
    if (C_ > 0 && cfg_.learn_alpha_c) {
        if (D_ > 1) {
            // one independent sample: L = log α_c · (mean_b(−ell) − H̄_c)
            double acc = 0;
            for (int b = 0; b < B; b++) acc -= double(pc_.ellk[at(b, 0, Kc_)]);
            alpha_g_[std::size_t(nd_)] = acc / B - target_c_[0];
        } else {
            alpha_c_grad(alpha_g_.data() + nd_, lay.D > 0 ? pc_.p : tmp_p_, pc_.ellk, target_c_.data(),
                         cfg_.weighting, B, Kc_);
        }
    }
}

template <class T>
UpdateStats LearnerT<T>::update(const LearnerBatch<T>& batch, int B) {
    UpdateStats st;
    const bool actor_turn = updates_ % std::uint64_t(cfg_.policy_delay) == 0;
    const bool simultaneous = cfg_.order == UpdateOrder::Simultaneous;
    if (C_ > 0) {
        normals(eps_b_, std::size_t(B) * C_);
        normals(eps_a_, std::size_t(B) * C_);
    }
    auto actor_step = [&] {
        st.actor_loss = actor_grads(batch, B, eps_a_);
        alpha_grads(B);
        st.actor_grad_norm = clip_any(actor_.g, actor_.n, cfg_.grad_clip);
        adam(actor_, cfg_.lr_actor, 0, actor_.n);
        // temperatures: Adam on log α
        alpha_t_++;
        const kernels::AdamConfig ac{cfg_.lr_alpha, 0.9f, 0.999f, 1e-8f};
        kernels::adam_step_ref(log_alpha_.data(), alpha_m_.data(), alpha_v_.data(), alpha_g_.data(),
                               log_alpha_.size(), ac, alpha_t_);
        // guard against a runaway temperature (an unreachable target): α stays in [1e-6, 1e3]
        for (double& la : log_alpha_) la = std::clamp(la, std::log(1e-6), std::log(1e3));
        st.actor_stepped = true;
        double h = 0, hc = 0;
        const T* p = policy_.lay.D > 0 ? pc_.p : tmp_p_;
        for (int r = 0; r < B; r++) {
            h += entropy_sum(r);
            if (C_ > 0 && D_ > 1) hc -= double(pc_.ellk[at(r, 0, Kc_)]);
            if (C_ > 0 && D_ <= 1)
                for (int k = 0; k < Kc_; k++)
                    hc -= double(p[at(r, k, Kc_)]) * double(pc_.ellk[at(r, k, Kc_)]);
        }
        st.entropy_d = h / B;
        st.entropy_c = hc / B;
    };
    if (simultaneous && actor_turn) actor_step();
    st.critic_loss = critic_grads(batch, B, eps_b_) / 2;
    st.q_mean = q_mean_;
    const nn::Mlp& q1 = critic_net_.q[0];
    const nn::Mlp& q2 = critic_net_.q[1];
    const double n1 = clip_any(critic_.g + q1.begin, q1.end - q1.begin, cfg_.grad_clip);
    const double n2 = clip_any(critic_.g + q2.begin, q2.end - q2.begin, cfg_.grad_clip);
    st.critic_grad_norm = std::sqrt(n1 * n1 + n2 * n2);
    adam(critic_, cfg_.lr_critic, 0, critic_.n);
    if (!simultaneous && actor_turn) actor_step();
    polyak_any(target_.data(), critic_.p, critic_.n, cfg_.tau);
    updates_++;
    st.alpha_d = alpha_d();
    st.alpha_c = alpha_c();
    return st;
}

template <class T>
void LearnerT<T>::act(std::int32_t* a_d, T* b, T* a_env, const T* obs, int B, ActMode mode, RngStream& rng) {
    const nn::ActionLayout& lay = policy_.lay;
    const std::size_t bc = std::size_t(B) * C_;
    // the discrete choice of every component from the policy cache: sampled with the uniforms in
    // v_ (one per row and component, drawn per component) or the argmax; ad is (B, D)
    auto pick = [&](std::int32_t* ad, bool sample) {
        if (lay.D == 0) {
            std::fill(ad, ad + B, 0);
            return;
        }
        for (int i = 0; i < lay.D; i++) {
            const int K = lay.K[std::size_t(i)];
            const T* p = pc_.p + std::ptrdiff_t(B) * lay.logit_off[std::size_t(i)];
            std::int32_t* out = lay.D == 1 ? ad : cand_.data();
            if (sample) {
                for (int r = 0; r < B; r++) v_[r] = static_cast<T>(rng.uniform_float());
                if constexpr (kFast<T>)
                    kernels::categorical_sample(out, p, v_, B, K);
                else
                    kernels::categorical_sample_ref(out, p, v_, B, K);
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
        nn::policy_forward(pc_, obs, C_ > 0 ? eps_a_ : nullptr, actor_.p, policy_, B);
        pick(ad, true);
    };
    std::int32_t* ad = a_d ? a_d : tmp_ad_.data();
    if (mode == ActMode::Deterministic) {
        nn::policy_forward(pc_, obs, static_cast<const T*>(nullptr), actor_.p, policy_, B);
        pick(ad, false);
    } else if (mode == ActMode::Stochastic) {
        sample_into(ad);
    } else {
        // best of N: keep, per row, the candidate with the largest min-Q at its own discrete action
        // (several components: the joint entry, or the mean of the factored heads' entries)
        std::int32_t* cand = tmp_ad_.data() == ad ? cand_.data() + std::size_t(B) : tmp_ad_.data();
        const int nd = std::max(lay.D, 1), no = critic_net_.n_out;
        for (int r = 0; r < B; r++) y_[r] = -std::numeric_limits<T>::infinity();
        for (int n = 0; n < cfg_.best_of_n; n++) {
            sample_into(cand);
            if (cc_ > 0) to_slots(slots_, pc_.b, cand, B);
            nn::critic_forward(ccache_, obs, cc_ > 0 ? slots_ : static_cast<const T*>(nullptr),
                               critic_net_.spec.multipass ? cand : nullptr, critic_.p, critic_net_, B);
            const T* o1 = ccache_.q[0];
            const T* o2 = ccache_.q[1];
            for (int r = 0; r < B; r++) {
                const std::int32_t* c = cand + at(r, 0, nd);
                T q;
                if (lay.D <= 1 || md_.joint) {
                    const int j = lay.D <= 1 ? c[0] : multi_joint_index(md_, c);
                    q = std::min(o1[at(r, j, no)], o2[at(r, j, no)]);
                } else {
                    T s1 = 0, s2 = 0;
                    for (int i = 0; i < lay.D; i++) {
                        s1 += o1[at(r, lay.logit_off[std::size_t(i)] + c[i], no)];
                        s2 += o2[at(r, lay.logit_off[std::size_t(i)] + c[i], no)];
                    }
                    q = std::min(s1, s2) / T(lay.D);
                }
                if (q <= y_[r]) continue;
                y_[r] = q;
                std::copy(c, c + nd, ad + at(r, 0, nd));
                if (b) std::copy(pc_.b + at(r, 0, C_), pc_.b + at(r + 1, 0, C_), b + at(r, 0, C_));
                if (a_env)
                    std::copy(pc_.a_env + at(r, 0, C_), pc_.a_env + at(r + 1, 0, C_), a_env + at(r, 0, C_));
            }
        }
        return;
    }
    if (b) std::copy(pc_.b, pc_.b + bc, b);
    if (a_env) std::copy(pc_.a_env, pc_.a_env + bc, a_env);
}

template <class T>
std::string LearnerT<T>::save_state() const {
    BlobWriter w(kStateMagic, kStateVersion);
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
    return w.finish();
}

template <class T>
void LearnerT<T>::load_state(std::string_view blob) {
    BlobReader rd(blob, kStateMagic, kStateVersion, "learner state");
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
    rd.expect_end();
    std::copy(ap.begin(), ap.end(), actor_.p);
    std::copy(am.begin(), am.end(), actor_.m);
    std::copy(av.begin(), av.end(), actor_.v);
    actor_.t = at_;
    std::copy(cp.begin(), cp.end(), critic_.p);
    std::copy(cm.begin(), cm.end(), critic_.m);
    std::copy(cv.begin(), cv.end(), critic_.v);
    critic_.t = ct;
    target_ = std::move(tg);
    log_alpha_ = std::move(la);
    alpha_m_ = std::move(lm);
    alpha_v_ = std::move(lv);
    alpha_t_ = lt;
    updates_ = upd;
    rng_ = RngStream(seed, stream, pos);
}

template class LearnerT<float>;
template class LearnerT<double>;

}  // namespace hsac::rl
