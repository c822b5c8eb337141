#include "rl/acting.h"

#include <algorithm>

namespace hsac::rl {

ActingState acting_create(const nn::Policy& pol, const float* params, std::size_t n_params, int N,
                          RngStream rng) {
    const std::size_t n = std::size_t(N);
    ActingState st{std::vector<float>(params, params + n_params),
                   0,
                   nn::policy_cache_create<float>(pol, N),
                   std::vector<float>(n * std::size_t(std::max(pol.lay.C, 1)), 0.0f),
                   std::vector<float>(n * std::size_t(std::max(pol.lay.D, 1)), 0.0f),
                   rng};
    return st;
}

void acting_random(std::int32_t* ad, float* ac, RngStream& rng, const nn::ActionLayout& lay, int cd, int N) {
    const std::size_t dd = std::size_t(std::max(lay.D, 1));
    for (int i = 0; i < N; i++) {
        const std::size_t r = std::size_t(i);
        for (std::size_t c = 0; c < dd; c++)
            ad[r * dd + c] =
                lay.D > 0 ? static_cast<std::int32_t>(rng.uniform_below(std::uint32_t(lay.K[c]))) : 0;
        for (std::size_t j = 0; j < std::size_t(cd); j++)
            ac[r * std::size_t(cd) + j] = 2.0f * rng.uniform_float() - 1.0f;
    }
}

void acting_policy(std::int32_t* ad, float* ac, float* logp_d, float* logp_c, ActingState& st,
                   const float* obs, const nn::Policy& pol, int N) {
    const nn::ActionLayout& lay = pol.lay;
    const int C = lay.C, D = lay.D;
    const std::size_t n = std::size_t(N), dd = std::size_t(std::max(D, 1));
    if (C > 0) rng_fill_normals(st.eps.data(), n * std::size_t(C), st.rng);
    // drawn even without discrete components, so the stream advances as it always has
    for (std::size_t k = 0; k < n * dd; k++) st.uni[k] = st.rng.uniform_float();
    nn::policy_act(ad, nullptr, st.cache, obs, C > 0 ? st.eps.data() : nullptr,
                   D > 0 ? st.uni.data() : nullptr, st.params.data(), pol, N);
    if (C > 0) std::copy(st.cache.b, st.cache.b + n * std::size_t(C), ac);
    if (D == 0) std::fill(ad, ad + n, 0);
    // behaviour log-probabilities of the taken action (kept in the replay for diagnostics); logp
    // is component-major, component c a (N, K_c) block at N·logit_off[c]
    const std::size_t kc = std::size_t(lay.Kc);
    for (std::size_t r = 0; r < n; r++) {
        float lp = 0.0f;
        for (int c = 0; c < D; c++) {
            const std::size_t K = std::size_t(lay.K[std::size_t(c)]);
            const float l = st.cache.logp[n * std::size_t(lay.logit_off[std::size_t(c)]) + r * K +
                                          std::size_t(ad[r * dd + std::size_t(c)])];
            // the first term as it is (not 0 + l), so one component stores exactly its log p
            lp = c == 0 ? l : lp + l;
        }
        logp_d[r] = lp;
        // ellk has one column per action of the conditioning component (one column when Kc = 1)
        const std::size_t a = D > 0 ? std::size_t(ad[r * dd + std::size_t(lay.cond)]) : 0;
        logp_c[r] = C > 0 ? st.cache.ellk[r * kc + (kc > 1 ? a : 0)] : 0.0f;
    }
}

}  // namespace hsac::rl
