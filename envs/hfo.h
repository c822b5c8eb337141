// mini-HFO: Half Field Offense 1v0, "score on an empty goal" (../shared/specs/hfo.md), the task of
// Hausknecht & Stone 2016, MP-DQN's SoccerScoreGoal-v0 and the Hybrid SAC paper's third column.
// rcssserver's rules (one 100 ms cycle per step: accumulate acceleration, cap, noise, move, decay;
// ball-player separation with velocities times −0.1; elastic goal posts; stamina, effort, recovery)
// written as plain double arithmetic; the noise distributions are the server's, the streams are not
// (spec §9, §10). Every choice of the spec is followed; where it offers one, HfoOptions holds it.
//
// Conventions for the learner (MP-DQN's soccer wrappers):
//   observation  HFO's 59 low-level full-state features (spec §6), each in [−1, 1]; cast to float.
//                HfoTaskT<58> drops the last (Hausknecht & Stone's original set).
//   actions      K = 3: DASH(power, direction), TURN(direction), KICK(power, direction); five
//                parameter columns in [−1, 1] mapped to power = 50 (a + 1), angle = 180 a (degrees,
//                relative to the body); only the chosen action's columns are read.
//   reward       gym-soccer's shaped reward computed from the features (spec §7): move to the ball,
//                +1 the first time the ball is kickable, 3× the ball's approach to the goal once the
//                agent has touched it, +5 on a goal. success = the episode ended in GOAL.
//   episode end  GOAL and OUT_OF_BOUNDS (terminated), the ball untouched for more than 100 cycles
//                (terminated), and the 500-cycle trial (the batch's time limit: truncated).
#pragma once

#include <cstdint>

#include "envs/batch.h"
#include "envs/spec.h"

namespace hsac::envs {

inline constexpr int kHfoObsDim = 59;
inline constexpr int kHfoTrialCycles = 500;  // --frames-per-trial 500
inline constexpr int kHfoUntouchedLimit = 100;

inline constexpr float kHfoParamLow[] = {0, -180, -180, 0, -180}, kHfoParamHigh[] = {100, 180, 180, 100, 180};
inline constexpr int kHfoParamDims[] = {2, 1, 2};

// DASH, TURN, KICK with 2, 1 and 2 parameters; the 500-cycle trial
inline constexpr EnvSpec kHfoSpec = {
    "hfo", kHfoObsDim, action_parameterised(kHfoParamDims, kHfoParamLow, kHfoParamHigh), kHfoTrialCycles};
inline constexpr EnvSpec kHfo58Spec = {
    "hfo58", 58, action_parameterised(kHfoParamDims, kHfoParamLow, kHfoParamHigh), kHfoTrialCycles};

// the spec's switches; the defaults are "exact HFO" (spec §9)
struct HfoOptions {
    bool noise = true;                  // player_rand, ball_rand, kick_rand (false: HFO --deterministic)
    bool conserve_dash_power = true;    // librcsc lowers a dash that would exceed player_speed_max (§3.1.6)
    bool oob_lag = true;                // OUT_OF_BOUNDS tests the previous ball position (§5.2.2)
    bool random_body_angle = false;     // draw the body angle at reset instead of carrying it over (§5.1)
    bool zero_terminal_deltas = false;  // dqn-hfo: no shaping deltas on the terminal step (§7)
};

// how a cycle ended the trial (HFO's status)
enum class HfoStatus : std::uint8_t { InGame = 0, Goal, OutOfBounds, OutOfTime };

// one environment: positions in metres, velocities in metres per cycle, the body angle in radians
struct HfoState {
    double bx, by, bvx, bvy;  // ball centre and velocity (stored, post-decay)
    double px, py, pvx, pvy;  // player centre and velocity
    double body;              // global body angle, (−π, π]
    double stamina, effort, recovery;
    double old_ball_prox, old_kickable, old_ball_dist_goal;  // the reward's previous features
    std::int32_t cycle;                                      // cycles since the trial started
    std::int32_t untouched;           // cycles since the ball was last within the kickable area
    std::uint8_t holder;              // the agent has had the ball (HFO's playerOnBall)
    std::uint8_t col_ball, col_post;  // this cycle's collision flags (features 9, 11)
    std::uint8_t kick_refused;        // the last action was a kick the client did not send (feature 58)
    std::uint8_t first_step;          // the reward only stores its features on a trial's first step
    std::uint8_t got_kickable;        // the +1 for becoming kickable was paid this trial
    HfoStatus status;
    HfoOptions opt;
};

// the parameters of one command in environment units (degrees), as the learner's columns map them
struct HfoCommand {
    int action;  // 0 dash, 1 turn, 2 kick
    double power, direction;
};

// action k with its columns of the five in environment units (any other k: a no-op command)
inline HfoCommand hfo_command(int k, const double* params) {
    switch (k) {
        case 0:
            return {0, params[0], params[1]};
        case 1:
            return {1, 0, params[2]};
        case 2:
            return {2, params[3], params[4]};
        default:
            return {k, 0, 0};
    }
}

// learner columns [dash power, dash direction, turn direction, kick power, kick direction] in [−1, 1]
// → environment units: power = 50 (a + 1) in [0, 100], angle = 180 a in [−180, 180]
void hfo_unscale_params(double* params, const float* scaled);

// the trial's start state (§5.1): ball and agent drawn from the stream, stamina reset; the body
// angle carried over from s (or drawn, with opt.random_body_angle)
template <class Rng>
void hfo_reset(HfoState& s, Rng& rng);

// what one step returns
struct HfoStepResult {
    double reward;
    HfoStatus status;  // InGame while the trial goes on
    bool trial_over;   // OutOfTime because the trial's kHfoTrialCycles ran out (not the untouched rule)
};

// one cycle (§3, §4, §5.2) of command c, then the reward of §7. The caller stops at a status other
// than InGame; the 500-cycle limit is reported here too (OutOfTime with trial_over once cycle reaches
// kHfoTrialCycles). Parameters are clipped; non-finite ones act as 0; an action outside 0..2 is a
// no-op cycle.
template <class Rng>
HfoStepResult hfo_step(HfoState& s, Rng& rng, const HfoCommand& c);

// the 59 features of §6 in double, from the state after a cycle
void hfo_features(double* f, const HfoState& s);

// the bounds of HfoTaskT::valid
bool hfo_state_valid(const HfoState& s);

// the spec's scripted baseline (move to the ball, turn to face it, kick at the goal centre with full
// power) from the learner's float observation; writes the action and the five learner columns
void hfo_heuristic(std::int32_t* action, float* params, const float* obs);

// the task of EnvBatch (envs/batch.h) with the first Features features (59, or 58)
template <int Features>
struct HfoTaskT {
    static_assert(Features == 58 || Features == 59);
    using State = HfoState;
    static constexpr const EnvSpec& spec = Features == 59 ? kHfoSpec : kHfo58Spec;

    template <class Rng>
    static void on_seed(State&, Rng&) {}

    template <class Rng>
    static void reset(State& s, Rng& rng) {
        hfo_reset(s, rng);
    }

    template <class Rng>
    static TaskStep step(State& s, Rng& rng, const std::int32_t* ad, const double* params) {
        const HfoStepResult r = hfo_step(s, rng, hfo_command(ad[0], params));
        const bool ended = r.status != HfoStatus::InGame;
        return {r.reward, ended && !r.trial_over, r.trial_over, 1, r.status == HfoStatus::Goal};
    }

    static void observe(float* obs, const State& s) {
        double f[kHfoObsDim];
        hfo_features(f, s);
        for (int i = 0; i < Features; i++) obs[i] = static_cast<float>(f[i]);
    }

    // a checkpointed state can be stepped: every double finite and physical (the player is not
    // confined, but 500 cycles at 1.05 m bound it; the ball ends its trial a few metres outside the
    // area at most),
    // counters and flags in range
    static bool valid(const State& s) { return hfo_state_valid(s); }

    static void unscale(double* params, const float* scaled) { hfo_unscale_params(params, scaled); }
};

using HfoTask = HfoTaskT<59>;
HSAC_ENV_BATCH_EXTERN(HfoTask, StreamRng)

// the registry row (envs/registry.h)
struct EnvInfo;
const EnvInfo& hfo_env_info();

}  // namespace hsac::envs
