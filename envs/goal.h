// Goal-v0, robot soccer (cycraig/gym-goal 8e142be, as used by MP-DQN and Hybrid SAC): a faithful
// double precision port of ../shared/specs/goal.md, quirks included (the KICK_TO (x, x) bug, the
// no-op 100th step, the 14.02 over-count of goal_distance, ...). It reproduces the Python environment
// bit for bit given the same random draws and glibc's cos, sin and atan2 (tests/envs/test_goal.cpp).
//
// Conventions for the learner (MP-DQN's wrappers, specs/evaluation.md §1, goal.md §7):
//   observation  17 features: the 14 raw values (goal.md §7) plus GoalObservationWrapper's unit vector
//                keeper→ball and the keeper's projection on the goal line, each scaled by
//                ScaledStateWrapper to 2·(s − low)/(high − low) − 1 with float32 bounds and a float32
//                range (high − low); about [−1, 1] (o_P is never wrapped, so feature 4 can leave it)
//   actions      K = 3: KICK_TO with 2 parameters (x ∈ [0, 40], y ∈ [−15, 15]; y has no effect),
//                SHOOT ("left") and SHOOT ("right") with one parameter each, y ∈ [−7.01, 7.01]; both
//                shots are the same action. The learner's parameters live in [−1, 1] and map to
//                range·(p + 1)/2 + low in float32; the environment clips in double.
//   reward       50 for a goal, −goal_distance on a catch, leaving the field or the time limit, else 0.
//                MP-DQN learns from reward/50 (kGoalRewardScale); returns are reported unscaled.
//   time limit   the environment's own: the 100th step simulates nothing and ends the episode with
//                −goal_distance. The batch reports it as `truncated` (a time limit, not a terminal
//                state of the task); the Python environment calls it done.
#pragma once

#include "envs/batch.h"
#include "envs/spec.h"

namespace hsac::envs {

// one entity: position, velocity, orientation (the ball's o is unused)
struct GoalBody {
    double x, y, vx, vy, o;
};  // 40 B

// full internal state: the 14 raw observation values and the step counter
struct GoalState {
    GoalBody p, g, b;  // player, goalie (keeper), ball
    int time;
};

inline constexpr int kGoalRawObsDim = 14;
inline constexpr int kGoalObsDim = 17;
inline constexpr int kGoalTimeLimit = 100;
inline constexpr int kGoalMaxFrames = 100000;
inline constexpr double kGoalRewardScale = 1.0 / 50.0;

inline constexpr float kGoalParamLow[] = {0, -15, -7.01f, -7.01f}, kGoalParamHigh[] = {40, 15, 7.01f, 7.01f};
inline constexpr int kGoalParamDims[] = {2, 1, 1};

// KICK_TO (x, y), SHOOT left (y), SHOOT right (y); the environment's own 100-step limit
inline constexpr EnvSpec kGoalSpec = {
    "goal", kGoalObsDim, action_parameterised(kGoalParamDims, kGoalParamLow, kGoalParamHigh), kGoalTimeLimit};

struct GoalFrame {
    double reward;
    bool end;
};

struct GoalStepResult {
    double reward;
    bool terminal;    // the episode ended (goal, catch, out of the field, or the time limit)
    bool time_limit;  // it ended through the 100-step limit (a step that simulated nothing)
    int frames;
};

// §2 reset: one uniform(−15, 15) draw for the player's y; time = 0
template <class Rng>
void goal_reset(GoalState& s, Rng& rng);

// the reset of §2 for a given player y (what goal_reset does after its draw)
void goal_reset_at(GoalState& s, double y0);

// one frame (§5) of action k with clipped parameters (target x for KICK_TO, y for the shots)
template <class Rng>
GoalFrame goal_frame(GoalState& s, Rng& rng, int k, double kick_x, double shoot_y);

// one step (§4); params = (kickto_x, kickto_y, shoot1_y, shoot2_y), clipped here; k ∈ {0, 1, 2}
// A step still running after kGoalMaxFrames frames (only from a non-finite input) ends the episode
// there, with the distance penalty, so no input can keep the loop running.
template <class Rng>
GoalStepResult goal_step(GoalState& s, Rng& rng, int k, const double* params);

// goal_distance(B) of §6.5, quirk included
double goal_distance(const GoalState& s);

// close(o, atan2(dy, dx)) of §1, as the original computes it
bool goal_close(double o, double dx, double dy);

// the step's shortcut for it: true only when goal_close is certainly true (tested against goal_close)
bool goal_surely_close(double o, double dx, double dy);

// the reward on a catch, leaving the field or the time limit: −goal_distance, and +0 (not −0.0) where
// the distance is the original's integer 0
double goal_penalty(const GoalState& s);

// the 14 raw values of §7: obs[0..14) =
void goal_observe(double* obs, const GoalState& s);

// MP-DQN's 17 scaled features in double: obs[0..17) = (goal.md §7)
void goal_observe_mpdqn(double* obs, const GoalState& s);

// the learner's observation: float of goal_observe_mpdqn
void goal_observe_mpdqn(float* obs, const GoalState& s);

// learner parameters in [−1, 1] → environment units (float32, as MP-DQN); params[0..4) =
void goal_unscale_params(double* params, const float* scaled);

// the task of EnvBatch (envs/batch.h): MP-DQN's observation and parameter conventions; success is
// a goal (the step pays 50)
struct GoalTask {
    using State = GoalState;
    static constexpr const EnvSpec& spec = kGoalSpec;

    // gym-goal's seed() calls reset(): the first episode's y is the second uniform after seeding
    template <class Rng>
    static void on_seed(State& s, Rng& rng) {
        goal_reset(s, rng);
    }

    template <class Rng>
    static void reset(State& s, Rng& rng) {
        goal_reset(s, rng);
    }

    template <class Rng>
    static TaskStep step(State& s, Rng& rng, const std::int32_t* ad, const double* params) {
        const GoalStepResult r = goal_step(s, rng, ad[0], params);
        const bool terminated = r.terminal && !r.time_limit;
        return {r.reward, terminated, r.time_limit, r.frames, terminated && r.reward >= 50.0};
    }

    static void observe(float* obs, const State& s) { goal_observe_mpdqn(obs, s); }

    // every value finite and loosely bounded (the field is 40 × 30; |o| ≤ 1000 also bounds the angle
    // normalisation's loops), the step counter in [0, 100)
    static bool valid(const State& s) {
        for (const GoalBody* b : {&s.p, &s.g, &s.b})
            if (!(within(b->x, -1e3, 1e3) && within(b->y, -1e3, 1e3) && within(b->vx, -1e3, 1e3) &&
                  within(b->vy, -1e3, 1e3) && within(b->o, -1e3, 1e3)))
                return false;
        return s.time >= 0 && s.time < kGoalTimeLimit;
    }

    static void unscale(double* params, const float* scaled) { goal_unscale_params(params, scaled); }
};

HSAC_ENV_BATCH_EXTERN(GoalTask, StreamRng)

// the registry row (envs/registry.h)
struct EnvInfo;
const EnvInfo& goal_env_info();
HSAC_ENV_BATCH_EXTERN(GoalTask, NumpyRng)

}  // namespace hsac::envs
