// Every knob of the Hybrid SAC learner (algorithm.md §2–§4, §7, §9), with the defaults the spec
// recommends for parameterised-action tasks. Plain data; learner_config_validate checks ranges.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "kernels/dense.h"
#include "nn/action_space.h"
#include "nn/critic.h"
#include "rl/losses.h"

namespace hsac::rl {

enum class UpdateOrder : int {
    Sequential = 0,    // critic step, then actor and temperatures on the just-updated critics (cleanRL)
    Simultaneous = 1,  // every loss from the same pre-update parameters (the original SAC code)
};

enum class ActMode : int {
    Stochastic = 0,     // sample the discrete action and the parameters (training)
    Deterministic = 1,  // argmax, then tanh of the mean through the flows (evaluation)
    BestOfN = 2,        // N stochastic candidates, the one with the largest min-Q
};

// which entropy bonuses a staged return (n-step and Monte-Carlo, rl/staging.h) carries for the
// steps after its first: eq. 3's −α_d log π_d − α_c ℓ of each later action
enum class ReturnEntropy : int {
    None = 0,     // rewards only
    Collect = 1,  // with the temperatures of the moment each action was taken
    Update = 2,   // with the temperatures at the update that reads the row
};

// what the actor step maximises over an ensemble of critics
enum class CriticActor : int {
    Min = 0,   // the smallest member (the twins' clipped double Q)
    Mean = 1,  // the ensemble mean (REDQ's policy objective)
};

// the update's dense products: fp32, or bf16 inputs and weights with fp32 sums (kernels/dense_bf16.h;
// fp32 master weights, Adam, losses and activations either way; acting stays fp32)
enum class Precision : int {
    Fp32 = 0,
    Bf16 = 1,
};

struct LearnerConfig {
    nn::ActionSpace space;
    int obs_dim = 0;
    std::vector<int> actor_hidden{256, 256};
    std::vector<int> critic_hidden{256, 256};
    kernels::Act hidden_act = kernels::Act::Relu;  // hidden layers of actor and critics
    int max_batch = 256;                           // largest update batch (workspaces are sized once for it)

    double gamma = 0.99;
    double tau = 0.005;  // Polyak rate of the target critics, every update
    // Polyak rate of an averaged copy of the actor, after every actor step (0: none). The average
    // never acts in training and never enters a loss: evaluations, model selection and the policy
    // files read it in place of the actor's own weights (Learner::policy_params), so it changes
    // which weights are judged and shipped, not how the run learns
    double actor_ema = 0.0;
    double reward_scale = 1.0;
    float lr_actor = 3e-4f;
    float lr_critic = 3e-4f;
    float lr_alpha = 3e-4f;
    float adam_eps = 1e-8f;
    float grad_clip = 0.0f;  // global-norm clip per network; 0 disables

    // temperatures: learned in log space against target entropies, or fixed
    bool learn_alpha_d = true;
    bool learn_alpha_c = true;
    double init_alpha_d = 0.2;
    double init_alpha_c = 0.2;
    double target_entropy_d_eps =
        0.1;  // discrete target: entropy of eps-greedy (per component, each its own α_d)
    // a schedule for it: ε falls linearly from target_entropy_d_eps_start to target_entropy_d_eps
    // over the first entropy_anneal_updates updates (0: no schedule)
    double target_entropy_d_eps_start = 0.5;
    std::int64_t entropy_anneal_updates = 0;
    double target_entropy_c = 1.0;  // continuous target = −target_entropy_c × mean head dims
    // a schedule for lr_actor and lr_critic (not lr_alpha): constant until update lr_decay_start,
    // then falling linearly to lr_final × their value over lr_decay_updates updates, and staying
    // there (lr_decay_updates 0: constant, the same bits as before the schedule existed). A
    // function of the update count, so a resumed run and any thread count follow it exactly.
    std::int64_t lr_decay_start = 0;
    std::int64_t lr_decay_updates = 0;
    double lr_final = 0.1;

    // MP-DQN's initial parameter policy: when not empty (one value per continuous column, in (−1, 1)),
    // the actor's mean outputs start with zero weights and the bias atanh(value), so every
    // parameter starts at that normalised value whatever the state
    std::vector<double> init_params;
    // MP-DQN's frozen passthrough layer (nn/policy.h PolicySpec::passthrough): empty, or
    // C × (obs_dim + 1) values [W | b], a linear initial parameter policy that stays as an offset
    std::vector<double> init_passthrough;

    float log_std_min = -5.0f;
    float log_std_max = 2.0f;

    bool critic_layer_norm = false;  // layer norm on the critics' hidden layers (nn/mlp.h)
    // the critic ensemble (REDQ, Chen et al. 2021): `critics` members, each regressed on the same
    // target; the target's soft value takes the min over a random subset of min(critic_subset,
    // critics) target members, a fresh subset each update (all members when the subset is all of
    // them: 2 and 2 are the twins); the actor maximises the min or the mean of every member
    int critics = 2;
    int critic_subset = 2;
    CriticActor critic_actor = CriticActor::Min;
    bool multipass = true;  // MP-DQN critic: pass k sees only action k's parameters
    // several discrete components (case 6): joint outputs (exact, Π K_i) or factored branching heads
    nn::CriticHeads critic_heads = nn::CriticHeads::Joint;
    bool discrete_target_includes_cont_entropy = false;
    ContWeightingConfig weighting;
    UpdateOrder order = UpdateOrder::Sequential;
    int policy_delay = 1;  // actor and temperature steps every N critic steps
    int best_of_n = 8;     // candidates for ActMode::BestOfN
    // the update's batch is split into this many row shards, computed in parallel (oneTBB) and
    // combined in a fixed order: the bits depend on the number of shards, not on the threads
    int update_shards = 1;

    // Monte-Carlo mixing: y = β·G + (1 − β)·y_n (G the soft discounted return of the rest of the
    // episode; the trainer stages whole episodes when β > 0 or nstep > 1)
    double mc_beta = 0.0;
    ReturnEntropy return_entropy = ReturnEntropy::Update;

    // periodic resets (Nikishin et al. 2022): every reset_every updates (0: never) the last
    // reset_layers layers of the actor and both critics are redrawn, their Adam moments zeroed and
    // the target critics given the new layers; the replay and temperatures stay
    std::int64_t reset_every = 0;
    int reset_layers = 1;
    // at most this many resets (0: no limit): they belong to the start of a run, since an evaluation
    // shortly after one sees a network that has not relearned yet (a run with an episode budget
    // cannot know which update will be its last)
    std::int64_t reset_count = 0;

    // bf16 needs AVX512-BF16 (else the learner runs FP32 and says so in precision_note()) and
    // critics without layer norm
    Precision precision = Precision::Fp32;

    std::uint64_t seed = 0;
};

// throws std::invalid_argument naming the first bad field
void learner_config_validate(const LearnerConfig& cfg);

}  // namespace hsac::rl
