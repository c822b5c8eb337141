#include "rl/staging.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hsac::rl {

namespace {

std::size_t row0(const Staging& st, int r) {
    return std::size_t(r) * std::size_t(st.spec.max_steps);
}

[[noreturn]] void refuse(const std::string& what) {
    throw std::runtime_error("checkpoint: staged episode " + what);
}

}  // namespace

ReplaySpec staging_replay_spec(const StagingSpec& s, std::size_t capacity) {
    ReplaySpec rs;
    rs.capacity = capacity;
    rs.obs_dim = s.obs_dim;
    rs.n_discrete = s.n_discrete;
    rs.cont_dim = s.cont_dim;
    rs.max_insert = std::size_t(s.num_envs);
    rs.returns = 1;
    return rs;
}

Staging staging_create(const StagingSpec& spec) {
    const auto bad = [](const std::string& what) { throw std::invalid_argument("staging: " + what); };
    if (spec.num_envs < 1) bad("num_envs must be at least 1");
    if (spec.max_steps < 1)
        bad("staged returns (nstep > 1 or mc_beta > 0) need the env's episode limit (max_episode_steps)");
    if (spec.nstep < 1) bad("nstep must be at least 1");
    if (spec.obs_dim < 1 || spec.n_discrete < 1 || spec.cont_dim < 1) bad("row widths must be at least 1");
    Staging st;
    st.spec = spec;
    const std::size_t rows = std::size_t(spec.num_envs) * std::size_t(spec.max_steps);
    st.len.assign(std::size_t(spec.num_envs), 0);
    st.obs.assign(rows * std::size_t(spec.obs_dim), 0.0f);
    st.next_obs = st.obs;
    st.ac.assign(rows * std::size_t(spec.cont_dim), 0.0f);
    st.ad.assign(rows * std::size_t(spec.n_discrete), 0);
    for (std::vector<float>* v : {&st.reward, &st.logp_d, &st.logp_c, &st.pen_d, &st.pen_c})
        v->assign(rows, 0.0f);
    st.episode.assign(rows, 0);
    st.out = std::make_unique<BatchStorage>(staging_replay_spec(spec, 1), std::size_t(spec.max_steps));
    return st;
}

void staging_push(Staging& st, int r, const float* obs, const float* next_obs, const std::int32_t* ad,
                  const float* ac, float reward, float logp_d, float logp_c, double alpha_d, double alpha_c,
                  std::int64_t episode) {
    const StagingSpec& s = st.spec;
    int& n = st.len[std::size_t(r)];
    if (n >= s.max_steps)
        throw std::logic_error("staging: an episode ran past the env's limit of " +
                               std::to_string(s.max_steps) + " steps");
    const std::size_t i = row0(st, r) + std::size_t(n);
    const std::size_t od = std::size_t(s.obs_dim), dd = std::size_t(s.n_discrete),
                      cd = std::size_t(s.cont_dim);
    std::copy(obs, obs + od, &st.obs[i * od]);
    std::copy(next_obs, next_obs + od, &st.next_obs[i * od]);
    std::copy(ad, ad + dd, &st.ad[i * dd]);
    std::copy(ac, ac + cd, &st.ac[i * cd]);
    st.reward[i] = reward;
    st.logp_d[i] = logp_d;
    st.logp_c[i] = logp_c;
    switch (s.entropy) {
        case ReturnEntropy::None:
            st.pen_d[i] = st.pen_c[i] = 0.0f;
            break;
        case ReturnEntropy::Collect:
            st.pen_d[i] = static_cast<float>(alpha_d * double(logp_d));
            st.pen_c[i] = static_cast<float>(alpha_c * double(logp_c));
            break;
        case ReturnEntropy::Update:
            st.pen_d[i] = logp_d;
            st.pen_c[i] = logp_c;
            break;
    }
    st.episode[i] = episode;
    n++;
}

TransitionView staging_finish(Staging& st, int r, bool terminated, double tail) {
    const StagingSpec& s = st.spec;
    const int L = st.len[std::size_t(r)];
    const std::size_t b = row0(st, r);
    const std::size_t od = std::size_t(s.obs_dim), dd = std::size_t(s.n_discrete),
                      cd = std::size_t(s.cont_dim);
    BatchStorage& o = *st.out;
    const double g = s.gamma, c = s.reward_scale;
    // Monte-Carlo, backwards: G_t = c r_t + γ G_{t+1}, P_t = γ (p_{t+1} + P_{t+1})
    double G = terminated ? 0.0 : tail, Pd = 0.0, Pc = 0.0;
    for (int t = L - 1; t >= 0; t--) {
        const std::size_t i = b + std::size_t(t);
        if (t < L - 1) {
            Pd = g * (double(st.pen_d[i + 1]) + Pd);
            Pc = g * (double(st.pen_c[i + 1]) + Pc);
        }
        G = c * double(st.reward[i]) + g * G;
        o.mc_return[std::size_t(t)] = static_cast<float>(G);
        o.mc_pen_d[std::size_t(t)] = static_cast<float>(Pd);
        o.mc_pen_c[std::size_t(t)] = static_cast<float>(Pc);
    }
    // n-step, forwards (n is small: O(L · n))
    for (int t = 0; t < L; t++) {
        const std::size_t i = b + std::size_t(t), row = std::size_t(t);
        const int m = std::min(s.nstep, L - t);
        double R = 0, pd = 0, pc = 0, gk = 1;
        for (int k = 0; k < m; k++) {
            const std::size_t j = i + std::size_t(k);
            if (k > 0) {
                pd += gk * double(st.pen_d[j]);
                pc += gk * double(st.pen_c[j]);
            }
            R += gk * double(st.reward[j]);
            gk *= g;
        }
        const std::size_t last = i + std::size_t(m) - 1;  // the row whose s' is the bootstrap state
        const bool ends = t + m == L;
        std::copy(&st.obs[i * od], &st.obs[i * od] + od, &o.obs[row * od]);
        std::copy(&st.next_obs[last * od], &st.next_obs[last * od] + od, &o.next_obs[row * od]);
        std::copy(&st.ad[i * dd], &st.ad[i * dd] + dd, &o.action_d[row * dd]);
        std::copy(&st.ac[i * cd], &st.ac[i * cd] + cd, &o.action_c[row * cd]);
        o.reward[row] = static_cast<float>(R);
        o.terminated[row] = ends && terminated ? 1 : 0;
        o.truncated[row] = ends && !terminated ? 1 : 0;
        o.logp_d[row] = st.logp_d[i];
        o.logp_c[row] = st.logp_c[i];
        o.episode[row] = st.episode[i];
        o.discount[row] = static_cast<float>(gk);
        o.pen_d[row] = static_cast<float>(pd);
        o.pen_c[row] = static_cast<float>(pc);
    }
    st.len[std::size_t(r)] = 0;
    return o.rows_view(std::size_t(L));
}

std::int64_t staging_rows(const Staging& st) {
    std::int64_t n = 0;
    for (int v : st.len) n += v;
    return n;
}

void staging_write(nn::BlobWriter& w, const Staging& st) {
    const StagingSpec& s = st.spec;
    const std::size_t od = std::size_t(s.obs_dim), dd = std::size_t(s.n_discrete),
                      cd = std::size_t(s.cont_dim);
    w.put<std::int32_t>(s.num_envs);
    for (int r = 0; r < s.num_envs; r++) {
        const std::size_t b = row0(st, r), n = std::size_t(st.len[std::size_t(r)]);
        w.put<std::int32_t>(st.len[std::size_t(r)]);
        w.put_array(&st.obs[b * od], n * od);
        w.put_array(&st.next_obs[b * od], n * od);
        w.put_array(&st.ad[b * dd], n * dd);
        w.put_array(&st.ac[b * cd], n * cd);
        for (const std::vector<float>* v : {&st.reward, &st.logp_d, &st.logp_c, &st.pen_d, &st.pen_c})
            w.put_array(v->data() + b, n);
        w.put_array(&st.episode[b], n);
    }
}

std::size_t staging_blob_bytes(const Staging& st) {
    // per env its length and ten array counts, then the columns' rows (all of them, at most)
    std::size_t bytes = sizeof(std::int32_t) +
                        std::size_t(st.spec.num_envs) * (sizeof(std::int32_t) + 10 * sizeof(std::uint64_t));
    for (const std::vector<float>* v :
         {&st.obs, &st.next_obs, &st.ac, &st.reward, &st.logp_d, &st.logp_c, &st.pen_d, &st.pen_c})
        bytes += v->size() * sizeof(float);
    return bytes + st.ad.size() * sizeof(std::int32_t) + st.episode.size() * sizeof(std::int64_t);
}

Staging staging_read(nn::BlobReader& rd, const StagingSpec& spec, std::span<const int> action_bounds,
                     std::span<const std::int64_t> ids) {
    Staging st = staging_create(spec);
    const StagingSpec& s = st.spec;
    const std::size_t od = std::size_t(s.obs_dim), dd = std::size_t(s.n_discrete),
                      cd = std::size_t(s.cont_dim);
    if (const auto n = rd.get<std::int32_t>(); n != s.num_envs)
        refuse("rows for " + std::to_string(n) + " envs, this run has " + std::to_string(s.num_envs));
    for (int r = 0; r < s.num_envs; r++) {
        const auto L = rd.get<std::int32_t>();
        // an episode is finished (and leaves staging) at its last step, so at most max_steps − 1 wait
        if (L < 0 || L >= s.max_steps)
            refuse("of env " + std::to_string(r) + " holds " + std::to_string(L) + " rows (limit " +
                   std::to_string(s.max_steps - 1) + ")");
        st.len[std::size_t(r)] = L;
        const std::size_t b = row0(st, r), n = std::size_t(L);
        rd.get_array(&st.obs[b * od], n * od, "staged obs");
        rd.get_array(&st.next_obs[b * od], n * od, "staged next_obs");
        rd.get_array(&st.ad[b * dd], n * dd, "staged action_d");
        rd.get_array(&st.ac[b * cd], n * cd, "staged action_c");
        for (std::vector<float>* v : {&st.reward, &st.logp_d, &st.logp_c, &st.pen_d, &st.pen_c})
            rd.get_array(v->data() + b, n, "staged returns");
        rd.get_array(&st.episode[b], n, "staged episode ids");
        for (const std::vector<float>* v :
             {&st.obs, &st.next_obs, &st.ac, &st.reward, &st.logp_d, &st.logp_c, &st.pen_d, &st.pen_c}) {
            const std::size_t w = v->size() / st.len.size() / std::size_t(s.max_steps);
            for (std::size_t k = b * w; k < (b + n) * w; k++)
                if (!std::isfinite((*v)[k]))
                    refuse("of env " + std::to_string(r) + " holds a non-finite value");
        }
        for (std::size_t k = 0; k < n * dd; k++) {
            const std::int32_t a = st.ad[b * dd + k];
            if (a < 0 || a >= action_bounds[k % dd])
                refuse("of env " + std::to_string(r) + " has action " + std::to_string(a) + " out of range");
        }
        for (std::size_t k = 0; k < n; k++)
            if (st.episode[b + k] != ids[std::size_t(r)])
                refuse("of env " + std::to_string(r) + " mixes episode ids (" +
                       std::to_string(st.episode[b + k]) + ", running " +
                       std::to_string(ids[std::size_t(r)]) + ")");
    }
    return st;
}

}  // namespace hsac::rl
