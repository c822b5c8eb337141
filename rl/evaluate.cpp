#include "rl/evaluate.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "rl/rng.h"

namespace hsac::rl {

namespace {

// the evaluation noise's stream (the trainer's streams are 11 and 12, the learner's its own)
constexpr std::uint64_t kStreamEval = 77;

}  // namespace

EvalResult evaluate_policy(const nn::Policy& pol, const float* params, BatchEnv& env, int episodes,
                           std::uint64_t seed, ActMode mode) {
    if (episodes < 1) throw std::invalid_argument("evaluate_policy: episodes must be positive");
    if (env.obs_dim() != pol.spec.obs)
        throw std::invalid_argument("evaluate_policy: the env's observations have " +
                                    std::to_string(env.obs_dim()) + " values, the policy takes " +
                                    std::to_string(pol.spec.obs));
    if (mode == ActMode::BestOfN)
        throw std::invalid_argument("evaluate_policy: best-of-n acting needs the critics; use deterministic");
    const nn::ActionLayout& lay = pol.lay;
    const int M = env.num_envs(), C = lay.C, D = lay.D;
    const std::size_t m = std::size_t(M), od = std::size_t(env.obs_dim());
    const std::size_t cd = std::size_t(std::max(C, 1)), dd = std::size_t(std::max(D, 1));
    std::vector<float> obs(m * od), nobs(obs.size()), fobs(obs.size()), rew(m);
    std::vector<float> ac(m * cd, 0.0f);
    std::vector<std::int32_t> ad(m * dd, 0);
    std::vector<std::uint8_t> term(m), trunc(m), succ(m);
    std::vector<int> quota(m), len(m, 0);
    std::vector<double> ret(m, 0.0), returns;
    int active = 0;
    for (int i = 0; i < M; i++) {
        quota[std::size_t(i)] = episodes / M + (i < episodes % M ? 1 : 0);
        active += quota[std::size_t(i)] > 0 ? 1 : 0;
    }
    env.reset_range(0, M, obs.data());
    nn::PolicyCache<float> cache = nn::policy_cache_create<float>(pol, M);
    // pre-packed weights: every row acts as it would alone (the C API's hsac_policy_act gives the
    // same bits on the same state), whatever the number of envs
    std::vector<float> packed(nn::mlp_packed_size(pol.net));
    nn::mlp_pack(packed.data(), params, pol.net);
    RngStream rng(seed, kStreamEval);
    // eps is drawn even without continuous columns and u even without discrete components: the
    // stream's use per step stays that of the one-component evaluation
    std::vector<float> eps(m * cd), uni(m * dd);
    const bool stochastic = mode == ActMode::Stochastic;
    int successes = 0;
    double length_sum = 0;
    while (active > 0) {
        if (stochastic) {
            rng_fill_normals(eps.data(), eps.size(), rng);
            for (auto& u : uni) u = rng.uniform_float();
        }
        nn::policy_act(ad.data(), nullptr, cache, obs.data(), stochastic && C > 0 ? eps.data() : nullptr,
                       stochastic && D > 0 ? uni.data() : nullptr, params, pol, M, packed.data());
        if (C > 0) std::copy(cache.b, cache.b + m * std::size_t(C), ac.begin());
        if (D == 0) std::fill(ad.begin(), ad.end(), 0);
        // built each step: obs and nobs swap buffers below
        const EnvStepIO io{nobs.data(), fobs.data(), rew.data(), term.data(), trunc.data(), succ.data()};
        env.step_range(0, M, ad.data(), ac.data(), io);
        for (std::size_t r = 0; r < m; r++) {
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

}  // namespace hsac::rl
