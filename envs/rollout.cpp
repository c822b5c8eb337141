#include "envs/rollout.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "envs/batch.h"
#include "envs/rng.h"

namespace hsac::envs {

bool rollout_policy_parse(std::string_view name, RolloutPolicy& out) {
    if (name == "heuristic")
        out = RolloutPolicy::Heuristic;
    else if (name == "random")
        out = RolloutPolicy::Random;
    else if (name == "noop")
        out = RolloutPolicy::Noop;
    else
        return false;
    return true;
}

RolloutStats rollout(const EnvInfo& env, RolloutPolicy policy, long episodes, std::uint64_t seed,
                     int num_envs) {
    if (episodes < 1 || num_envs < 1) throw std::invalid_argument("rollout: episodes and envs must be >= 1");
    if (policy == RolloutPolicy::Heuristic && !env.heuristic)
        throw std::invalid_argument(std::string("rollout: ") + env.name + " has no heuristic controller");
    const int n = static_cast<int>(std::min<long>(num_envs, episodes));
    const EnvSpec& spec = *env.spec;
    const int od = spec.obs_dim, np = spec.action.num_params, dw = action_discrete_width(spec.action);
    std::unique_ptr<AnyBatch> batch = env.create(n, seed);
    BatchBuffers buf = batch_buffers(spec, n);
    std::vector<std::int32_t> ad(std::size_t(n) * dw, 0);
    std::vector<float> ap(std::size_t(n) * std::max(np, 1), 0.0f);
    // env i's quota of episodes, what it has done, and its running episode
    std::vector<long> quota(std::size_t(n), episodes / n), done(std::size_t(n), 0), len(std::size_t(n), 0);
    for (int i = 0; i < int(episodes % n); i++) quota[std::size_t(i)]++;
    std::vector<double> ret(std::size_t(n), 0.0);
    std::vector<double> returns, lengths;
    returns.reserve(std::size_t(episodes));
    lengths.reserve(std::size_t(episodes));
    long success = 0, terminated = 0, truncated = 0, steps = 0;
    StreamRng prng = stream_rng(seed, 0x726f6c6c6f7574ull);  // "rollout"

    // the controller's state per env, restarted with each episode
    struct alignas(std::max_align_t) Slot {
        unsigned char bytes[kHeuristicStateBytes];
    };

    std::vector<Slot> ctl(static_cast<std::size_t>(n));
    if (policy == RolloutPolicy::Heuristic)
        for (Slot& c : ctl) env.heuristic->begin(c.bytes);
    batch->reset_range(0, n, buf.obs.data());
    const BatchOutputs out = buf.view();
    for (long active = n; active > 0;) {
        for (int i = 0; i < n; i++) {
            if (done[std::size_t(i)] == quota[std::size_t(i)]) continue;
            std::int32_t* d = ad.data() + std::size_t(i) * dw;
            float* p = ap.data() + std::size_t(i) * np;
            switch (policy) {
                case RolloutPolicy::Heuristic:
                    env.heuristic->act(ctl[std::size_t(i)].bytes, d, p, buf.obs.data() + std::size_t(i) * od);
                    break;
                case RolloutPolicy::Random:
                    for (int c = 0; c < spec.action.num_discrete; c++)
                        d[c] = static_cast<std::int32_t>(prng.integers(0, spec.action.choices[c]));
                    for (int j = 0; j < np; j++) p[j] = static_cast<float>(prng.uniform(-1.0, 1.0));
                    break;
                case RolloutPolicy::Noop:
                    std::fill(d, d + dw, 0);
                    std::fill(p, p + np, 0.0f);
                    break;
            }
            batch->step_range(i, i + 1, BatchActions{ad.data(), ap.data()}, out);
            steps++;
            ret[std::size_t(i)] += double(buf.reward[std::size_t(i)]);
            len[std::size_t(i)]++;
            const bool term = buf.terminated[std::size_t(i)] != 0, trunc = buf.truncated[std::size_t(i)] != 0;
            if (!term && !trunc) continue;
            if (buf.success[std::size_t(i)])
                success++;
            else if (term)
                terminated++;
            else
                truncated++;
            returns.push_back(ret[std::size_t(i)]);
            lengths.push_back(double(len[std::size_t(i)]));
            ret[std::size_t(i)] = 0;
            len[std::size_t(i)] = 0;
            if (policy == RolloutPolicy::Heuristic) env.heuristic->begin(ctl[std::size_t(i)].bytes);
            if (++done[std::size_t(i)] == quota[std::size_t(i)]) active--;
        }
    }
    RolloutStats s;
    s.episodes = long(returns.size());
    s.steps = steps;
    auto mean_std = [](const std::vector<double>& v, double& mean, double& sd) {
        double m = 0;
        for (double x : v) m += x;
        m /= double(v.size());
        double ss = 0;
        for (double x : v) ss += (x - m) * (x - m);
        mean = m;
        sd = std::sqrt(ss / double(v.size()));
    };
    mean_std(returns, s.return_mean, s.return_std);
    mean_std(lengths, s.length_mean, s.length_std);
    s.return_min = *std::min_element(returns.begin(), returns.end());
    s.return_max = *std::max_element(returns.begin(), returns.end());
    s.success = double(success) / double(s.episodes);
    s.terminated = double(terminated) / double(s.episodes);
    s.truncated = double(truncated) / double(s.episodes);
    return s;
}

}  // namespace hsac::envs
