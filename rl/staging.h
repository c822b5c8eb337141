// Per-episode staging: the trainer holds each env's transitions until its episode ends, then writes
// the episode's rows into the replay with their n-step and Monte-Carlo soft returns (issue 14;
// algorithm.md §10). Enabled when nstep > 1 or mc_beta > 0; otherwise rows go straight to the ring.
//
// Definitions, for an episode of L steps t = 0 … L − 1 with rewards r_t, actions a_t and s'_t the
// state after step t (s'_{L−1} the true last state), discount γ and reward scale c:
//
//   per-step penalty   p_t = (p^d_t, p^c_t), the entropy bonus of eq. 3 owed for a_t, stored as
//                      ReturnEntropy::Update:  (log π_d(a_t), ℓ(a_t))       weighed by (α_d, α_c) at update
//                      ReturnEntropy::Collect: (α_d log π_d(a_t), α_c ℓ(a_t)) with the learner's
//                                              temperatures when the step was committed; weight (1, 1)
//                      ReturnEntropy::None:    (0, 0)
//                      Warm-up actions (uniform, not the policy's) carry p_t = 0.
//   n-step (m = min(n, L − t) steps to the bootstrap state s'_{t+m−1}):
//      reward    = Σ_{k<m} γ^k r_{t+k}              (raw; the learner applies c)
//      pen       = Σ_{1≤k<m} γ^k p_{t+k}            (a_t's own bonus is not part of Q(s_t, a_t))
//      discount  = γ^m, next_obs = s'_{t+m−1}, terminated = the episode terminated at t + m = L
//   Monte-Carlo (the rest of the episode; its first row included, unlike MP-DQN's return loop,
//   which never writes index 0 and leaves G = 0 on every episode's first transition):
//      mc_return = c Σ_{k<L−t} γ^k r_{t+k} + [truncated] γ^{L−t} V̄(s'_{L−1})
//      mc_pen    = Σ_{1≤k<L−t} γ^k p_{t+k}
//   V̄ is the learner's soft value with the target critics when the episode ends (Learner::soft_values),
//   so a cut episode's tail is bootstrapped exactly like a one-step target. The learner's target is
//   y = β(mc_return − w·mc_pen) + (1 − β)(c·reward − w·pen + discount·V̄(next_obs)) (losses.h).
//
// Memory: N × max_episode_steps rows per column, allocated once; push and finish allocate nothing.
// Sums run in double, rows are stored as float like the ring.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "nn/blob.h"
#include "rl/learner_config.h"
#include "rl/replay_ring.h"

namespace hsac::rl {

struct StagingSpec {
    int num_envs = 1;
    int max_steps = 0;  // the env's episode limit: rows held per env
    int obs_dim = 1, n_discrete = 1, cont_dim = 1;
    int nstep = 1;
    double gamma = 0.99, reward_scale = 1.0;
    ReturnEntropy entropy = ReturnEntropy::Update;
};

struct Staging {
    StagingSpec spec;
    std::vector<int> len;  // (N) rows staged per env
    // (N × max_steps) rows per column, env r's rows at [r · max_steps, r · max_steps + len[r])
    std::vector<float> obs, next_obs, ac, reward, logp_d, logp_c, pen_d, pen_c;
    std::vector<std::int32_t> ad;
    std::vector<std::int64_t> episode;
    std::unique_ptr<BatchStorage> out;  // one finished episode's rows (max_steps), ring layout
};

// throws std::invalid_argument for a spec outside its ranges (max_steps ≥ 1, nstep ≥ 1)
Staging staging_create(const StagingSpec& spec);

// the replay layout of staged rows (returns = 1)
ReplaySpec staging_replay_spec(const StagingSpec& spec, std::size_t capacity);

// one step of env r: s, s' (the true last state if the episode ended), its actions, reward, the
// behaviour log-probabilities (0 for warm-up actions), the temperatures now and the episode id.
// Throws std::logic_error if env r already holds max_steps rows (its episode outran the limit).
void staging_push(Staging& st, int r, const float* obs, const float* next_obs, const std::int32_t* ad,
                  const float* ac, float reward, float logp_d, float logp_c, double alpha_d, double alpha_c,
                  std::int64_t episode);

// Ends env r's episode (terminated, or else cut by its time limit with tail = V̄(s'_{L−1}) in
// critic units; the tail is ignored for a terminated one) and returns its rows with their returns,
// a view of st.out valid until the next call; env r holds no rows afterwards.
TransitionView staging_finish(Staging& st, int r, bool terminated, double tail);

// rows held across all envs
std::int64_t staging_rows(const Staging& st);

// checkpoint fields: every env's staged rows. read checks shapes and values (row counts within
// the limit, finite floats, actions within action_bounds (K_i per ad column), each env's rows of
// the one episode id ids[r]) and throws std::runtime_error naming the field.
void staging_write(nn::BlobWriter& w, const Staging& st);

// at least the bytes staging_write writes (every env's rows at their limit): a reservation size
std::size_t staging_blob_bytes(const Staging& st);
Staging staging_read(nn::BlobReader& rd, const StagingSpec& spec, std::span<const int> action_bounds,
                     std::span<const std::int64_t> ids);

}  // namespace hsac::rl
