// Drift-drive (../shared/specs/drive.md): a top-down car follows a generated path as fast as it
// can, with two continuous actions (acceleration, steering) and one binary one (the hand brake), the
// stand-in for the Hybrid SAC paper's driving result. Everything here is the spec's design, not a
// port: the physics is §2's single-track model with its assists (traction control, ABS, EBD), so
// that hairpins tighter than the steering lock's turning circle can be driven only with the hand
// brake (§5).
//
// Conventions for the learner:
//   observation  §4.1's 59 values: 11 of the car, 3 of the path error, 15 look-ahead points
//                (car-frame x, y and curvature), each scaled to about [−1, 1]; cast to float.
//   actions      "discrete + independent continuous" (the paper's representation for this task):
//                one discrete component {hand brake off, on} and two independent parameter
//                columns in [−1, 1], acceleration (≥ 0 throttle, < 0 foot brake) and steering.
//   reward       progress along the path per step / (40 m/s · 50 ms) (so 40 m/s earns 1 a step),
//                plus −10 on leaving the road (|e_y| > W) or spinning (cos e_ψ < −0.5 for 20
//                steps), +10 at the finish; the terminal bonus or penalty is added to that step's
//                progress. A stall (under 2 m in 80 steps) ends the episode without a penalty.
//   episodes     training: a path of the training pool every episode (drawn from the env's
//                stream), a start anywhere but the last 300 m, on the centre line, aligned, at
//                U[0, 30] m/s (with the option train_mu_min < 1, then a road friction μ); truncated
//                after 600 steps. DriveMode::Evaluate: the path's start, at rest, 3600 steps, μ = 1.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string_view>

#include "envs/batch.h"
#include "envs/registry.h"
#include "envs/spec.h"

namespace hsac::envs {

// ---- the car (§2): plain double arithmetic, 10 sub-steps of 5 ms per 50 ms agent step ----

struct DriveCarParams {
    double m = 1200, iz = 1800;  // kg, kg m²
    double a = 1.2, b = 1.4;     // CG to front / rear axle (m)
    double h = 0.5;              // CG height (m)
    double g = 9.81;
    double mu = 1.0, mu_slide = 0.9;  // peak friction; the locked rear's sliding friction (× mu)
    double c_f = 80e3, c_r = 100e3;   // axle cornering stiffness (N/rad)
    double shape = 1.4;               // tyre curve C
    double drive_force = 6000, drive_power = 120e3;   // N, W (rear-wheel drive)
    double k_tc = 0.6, k_abs_f = 0.9, k_abs_r = 0.3;  // traction control, ABS, EBD (× mu F_z)
    double brake_front = 0.6;                         // foot-brake split (front share)
    double c_d = 0.55, c_rr = 0.015;                  // drag N/(m/s)², rolling resistance (× m g)
    double delta_max = 0.30, steer_rate = 3.0;        // rad, rad/s
    double u_eff_min = 2.0;                           // the slip angles' low-speed regulariser (m/s)
    // below this speed (m/s) the yaw rate and lateral velocity are the kinematic single-track model's
    // (no sideways slip at the rear axle, the front following the steering); over the next 1 m/s each
    // sub-step moves them a share 1 − w of the way there from the dynamic model's (w = speed − this),
    // so the car is close to kinematic up to about 2.9 m/s (w¹⁰ a step) and dynamic from 3 m/s on;
    // 0: off, the spec's model (the option kinematic_low_speed).
    // Under u_eff_min alone the slip angles see 2 m/s at any lower speed, so a crawling car at full lock
    // keeps the yaw rate of 2 m/s and pivots on a circle far inside its 8.5 m turning radius
    double kinematic_below = 0;
    double dt = 0.005;
    int substeps = 10;
};

// x, y in metres (relative to the path's start), ψ the heading, u forward and v left body-frame
// velocity, r the yaw rate, δ the front steering angle, a_x the last longitudinal acceleration
struct DriveCar {
    double x, y, psi, u, v, r, delta, ax;
};

// what the last sub-step's rear axle did (the observation's "rear sliding" flag)
struct DriveCarStep {
    double alpha_r;  // rear slip angle (rad)
    bool rear_sliding;
};

// one agent step: acceleration a and steering s in [−1, 1] (clipped), hand brake h held for
// p.substeps sub-steps of §2.3
DriveCarStep drive_car_step(DriveCar& c, const DriveCarParams& p, double a, double s, bool h);

// ---- paths (§3): curvature sampled every 0.5 m, integrated ----

inline constexpr double kDriveDs = 0.5;         // sample spacing (m)
inline constexpr int kDriveMaxSamples = 4000;   // 1999.5 m: the generator's paths end below 1800 m
inline constexpr double kDriveHalfWidth = 3.5;  // W
inline constexpr int kDriveTestPaths = 20;      // held-out generated paths: seeds 2^31 + i
inline constexpr std::uint64_t kDriveTestSeed0 = 1ull << 31;
inline constexpr std::uint64_t kDriveTestTrack = ~0ull;  // the hand-written test track's "seed"

// the pieces a path is built from, in the order the generator appended them (for the tests and
// the evaluation's per-corner statistics)
enum class DrivePiece : std::uint8_t { Straight, FastBend, Medium, Hairpin, Chicane };

struct DrivePath {
    int n;  // samples; sample i is at arc length 0.5 i
    std::uint64_t seed;
    int attempts;   // draws until one passed the self-intersection test (1: the first)
    int counts[5];  // pieces of each DrivePiece kind
    float x[kDriveMaxSamples], y[kDriveMaxSamples], heading[kDriveMaxSamples], curvature[kDriveMaxSamples];

    double length() const { return kDriveDs * (n - 1); }
};

// a primitive of a hand-written path: a straight (radius 0) or an arc of radius R turning by
// `angle` radians (positive left), with §3.1's clothoid ramps
struct DriveSegment {
    double length;  // straight length (radius 0)
    double radius;
    double angle;
};

// §3.1: a generated path (training seeds 0 .. 2^31 − 1, test seeds 2^31 + i); kDriveTestTrack gives
// §3.3's hand-written test track
void drive_path_generate(DrivePath& p, std::uint64_t seed);

// training draws its paths from a fixed pool, the generated paths of seeds 0 .. kDriveTrainPaths − 1
// (§3.3's finite option: a draw costs about 1 ms, a step about 2 us), built once per process by the
// first batch that needs it; test seeds never enter it
inline constexpr int kDriveTrainPaths = 1000;

// p = the pool's path i (generating the pool first if no batch has)
void drive_train_path(DrivePath& p, int i);

// builds the pool (setup code; the batches' on_seed calls it)
void drive_train_pool_build();

// a path from a primitive list (the test track, the tests' corners); false if it is too long
bool drive_path_from_segments(DrivePath& p, const DriveSegment* segs, int count, std::uint64_t seed);

// true if two samples more than 20 m apart in arc length are closer than 2W + 0.5 m
bool drive_path_self_intersects(const DrivePath& p);

// §3.2: the closest sample within [s − 10 m, s + 30 m] of sample `index`, refined on its segment
struct DriveProjection {
    int index;     // the closest sample
    double s;      // progress (m)
    double e_y;    // signed lateral offset, left positive
    double e_psi;  // heading error ψ − path heading, (−π, π]
};

DriveProjection drive_project(const DrivePath& p, int index, double x, double y, double psi);

// ---- the task ----

enum class DriveMode : std::uint8_t { Train = 0, Evaluate = 1 };

inline constexpr int kDriveObsDim = 59;
inline constexpr int kDriveTrainSteps = 600;  // 30 s
inline constexpr int kDriveEvalSteps = 3600;  // 180 s
inline constexpr int kDriveLookahead = 15;
inline constexpr double kDriveLookaheadM[kDriveLookahead] = {5,  10,  15,  20,  30,  40,  50, 65,
                                                             80, 100, 125, 150, 175, 200, 250};

// §4.2's reward when leaving the road or spinning ends an episode (the crash_penalty option's default)
inline constexpr double kDriveCrashPenalty = -10;

// the largest train_margin (m); DriveState stores it in cm in a byte
inline constexpr double kDriveTrainMarginMax = 2;

// train_mu_min's lower bound; DriveState stores 1 − μ in units of 1e-4 in two 16-bit fields
inline constexpr double kDriveTrainMuMin = 0.5;
inline constexpr double kDriveMuDropUnit = 1e-4;

// how an episode ended
enum class DriveOutcome : std::uint8_t { Running = 0, Finished, OffRoad, Spun, Stalled, TimeLimit };

struct DriveState {
    DriveCar car;
    DrivePath path;
    int index;  // the projection's sample
    double s;   // progress (m)
    double e_y, e_psi;
    double prev_a, prev_steer;
    // the env options (kDriveOptions; set_options), here with their defaults: batches and the suite
    // value-initialise their states
    double stall_reward = 0;  // added when the stall rule ends an episode (option stall_penalty; spec: 0)
    // added when leaving the road or spinning ends an episode (option crash_penalty; spec: −10)
    double crash_reward = kDriveCrashPenalty;
    std::uint8_t prev_hb, rear_sliding;
    std::uint8_t no_hand_brake = 0;  // the ablation: the hand brake is never applied
    // look-ahead points past the path's end continue it straight along its last heading (option
    // lookahead_past_end = 1); 0 repeats its last point (spec §4.1)
    std::uint8_t straight_past_end = 0;
    DriveMode mode;
    DriveOutcome outcome;
    // the car is kinematic at low speed (option kinematic_low_speed = 1; DriveCarParams::
    // kinematic_below); 0 is the spec's model. Placed in what was padding: older checkpoints read 0
    std::uint8_t kinematic_low_speed = 0;
    // Train episodes leave the road this far inside its edge (option train_margin, stored in cm,
    // 0 .. 100 kDriveTrainMarginMax): |e_y| > W − margin ends them; Evaluate episodes keep the spec's W. 0 is
    // the spec. The last byte of the padding: older checkpoints read 0
    std::uint8_t train_margin_cm = 0;
    std::int32_t steps;      // steps this episode
    std::int32_t wrong_way;  // consecutive steps with cos e_ψ < −0.5
    std::int32_t hb_steps;   // steps with the hand brake on this episode
    // Train episodes draw the road's peak friction μ uniformly from [train_mu_min, 1] × the car's μ
    // (option train_mu_min, hidden from the policy); Evaluate episodes keep the spec's μ. Both in units
    // of kDriveMuDropUnit below 1: train_mu_drop = 1 − train_mu_min (the option), mu_drop this
    // episode's. 0 is the spec. They took the padding after hb_steps: older checkpoints read 0
    std::uint16_t train_mu_drop = 0;
    std::uint16_t mu_drop = 0;
    double s_hist[80];        // progress at the last 80 steps (ring, index steps % 80)
    std::uint64_t eval_seed;  // Evaluate: the path to drive
};

// kinematic_low_speed and train_margin_cm took the padding before steps: the layout, and so older
// checkpoints' bytes, did not move
static_assert(offsetof(DriveState, kinematic_low_speed) == offsetof(DriveState, outcome) + 1 &&
              offsetof(DriveState, train_margin_cm) == offsetof(DriveState, outcome) + 2 &&
              offsetof(DriveState, steps) == offsetof(DriveState, outcome) + 3);
// train_mu_drop and mu_drop took the padding after hb_steps: s_hist did not move
static_assert(offsetof(DriveState, mu_drop) + 2 == offsetof(DriveState, s_hist) &&
              offsetof(DriveState, train_mu_drop) == offsetof(DriveState, hb_steps) + 4);

// starts an episode: Train draws a path seed and a start from the stream (and, with train_mu_min
// < 1, its road's μ), Evaluate drives s.eval_seed from its start at rest
template <class Rng>
void drive_reset(DriveState& s, Rng& rng);

// puts the car on s.path's centre line at arc length s0, aligned, at `speed`, and clears the
// episode's counters (drive_reset's second half; the tests' corners start with it)
void drive_start(DriveState& s, double s0, double speed);

struct DriveStepResult {
    double reward;
    DriveOutcome outcome;  // Running while the episode goes on
};

// one 50 ms step: acceleration and steering in [−1, 1], hand brake 0 or 1
DriveStepResult drive_step(DriveState& s, double accel, double steer, int hand_brake);

// §4.1's 59 values
void drive_observe(float* obs, const DriveState& s);

bool drive_state_valid(const DriveState& s);

// the spec's hand-written controller family (§5.3): pure pursuit with a speed-dependent look-ahead,
// counter-steer on the slip angle, a curvature-based speed profile, and (hand_brake) a trigger that
// pulls the hand brake with full steering when the path heading hb_lookahead (3–28 m) ahead differs
// from the car's by more than hb_on, and releases it below hb_off
struct DriveControllerParams {
    double lookahead_s = 0.45;   // look-ahead time (s)
    double lookahead_min = 4.0;  // m
    double lat_acc = 8.0;        // the speed profile's lateral acceleration (m/s²)
    double brake_acc = 6.0;      // the speed profile's deceleration (m/s²)
    double counter_steer = 0.6;  // steering per rad of slip angle
    bool hand_brake = false;
    double hb_lookahead = 12;          // m
    double hb_on = 1.0, hb_off = 0.4;  // heading differences (rad)
    double hb_min_speed = 5.0;         // no hand brake below this speed (m/s)
};

struct DriveCommand {
    double accel, steer;
    int hand_brake;
};

DriveCommand drive_controller(const DriveState& s, const DriveControllerParams& c);

// the name of an outcome ("finished", "off_road", "spun", "stalled", "time_limit", "running")
const char* drive_outcome_name(DriveOutcome o);

// §4.3's evaluation of the paths `which` selects: "test" (the 20 held-out generated paths, seeds
// 2^31 + i, then the hand-written test track), "track" (the test track alone) or "A-B" (generated
// paths A..B, at most 10,000). Each path is driven once from its start at rest, the actor choosing
// every step (all paths step together, one actor call per step). Per path: finished, time_s (0 if
// not), mean_speed (progress over time driven), outcome (DriveOutcome), steps, hb_steps, hairpins
// (R ≤ 5 m hairpins the car reached), hairpins_hb (of those, taken with the hand brake on at some
// step from 25 m before the hairpin to its end), straight_steps and straight_hb_steps (steps on
// a straight: |κ| < 1/500 from 10 m behind to 50 m ahead). Summary: completion_rate and
// mean_completion_time_s over the generated paths, test_track_finished and test_track_time_s when
// the track is in, hairpin_hand_brake_rate and straight_hand_brake_rate over all paths, and hairpins
// (reached); a value with nothing to measure (no path finished, the track not finished, no hairpin
// or straight reached) is NaN, null in JSON. Throws std::invalid_argument naming a bad selector.
EnvSuiteReport drive_run_suite(std::string_view which, const EnvActor& actor,
                               std::span<const double> options = {});

// the learner's columns [acceleration, steering] are already in [−1, 1]: identity
void drive_unscale_params(double* params, const float* scaled);

// hand brake {off, on}; acceleration and steering, each independent of it; the evaluation's
// 3600-step limit (training episodes end at 600 by the task's own time limit)
inline constexpr EnvSpec kDriveSpec = {
    "drive",
    kDriveObsDim,
    {1,
     {2},
     2,
     {{1, ParamMode::Independent, 0, -1}, {1, ParamMode::Independent, 0, -1}},
     2,
     {-1, -1},
     {1, 1}},
    kDriveEvalSteps};

// the task of EnvBatch (envs/batch.h)
struct DriveTask {
    using State = DriveState;
    static constexpr const EnvSpec& spec = kDriveSpec;

    template <class Rng>
    static void on_seed(State& s, Rng&) {
        drive_train_pool_build();
        s.mode = DriveMode::Train;
    }

    template <class Rng>
    static void reset(State& s, Rng& rng) {
        drive_reset(s, rng);
    }

    // kDriveOptions: hand_brake (1: the agent's hand brake acts; 0: never, the ablation),
    // stall_penalty (the reward of an episode's stall, ≤ 0), crash_penalty (that of leaving the road
    // or spinning, ≤ 0), lookahead_past_end (0: the last point repeated, 1: the path continued straight),
    // kinematic_low_speed (1: the car is kinematic below 2 m/s), train_margin (metres inside the
    // road's edge at which Train episodes leave the road, to the centimetre), train_mu_min (the least
    // friction, × the car's μ, a Train episode draws, to 1e-4)
    static void set_options(State& s, std::span<const double> v) {
        if (v.size() != 7) throw std::invalid_argument("drive takes 7 option values");
        if (!(v[5] >= 0 && v[5] <= kDriveTrainMarginMax))
            throw std::invalid_argument("drive: train_margin is outside [0, 2]");
        if (!(v[6] >= kDriveTrainMuMin && v[6] <= 1))
            throw std::invalid_argument("drive: train_mu_min is outside [0.5, 1]");
        s.no_hand_brake = v[0] == 0 ? 1 : 0;
        s.stall_reward = v[1];
        s.crash_reward = v[2];
        s.straight_past_end = v[3] != 0 ? 1 : 0;
        s.kinematic_low_speed = v[4] != 0 ? 1 : 0;
        s.train_margin_cm = static_cast<std::uint8_t>(std::lround(v[5] * 100));
        s.train_mu_drop = static_cast<std::uint16_t>(std::lround((1 - v[6]) / kDriveMuDropUnit));
    }

    template <class Rng>
    static TaskStep step(State& s, Rng&, const std::int32_t* ad, const double* params) {
        const DriveStepResult r = drive_step(s, params[0], params[1], ad[0]);
        const bool limit = r.outcome == DriveOutcome::TimeLimit;
        return {r.reward, r.outcome != DriveOutcome::Running && !limit, limit, 1,
                r.outcome == DriveOutcome::Finished};
    }

    static void observe(float* obs, const State& s) { drive_observe(obs, s); }

    static bool valid(const State& s) { return drive_state_valid(s); }

    static void unscale(double* params, const float* scaled) { drive_unscale_params(params, scaled); }
};

HSAC_ENV_BATCH_EXTERN(DriveTask, StreamRng)

// the registry row (envs/registry.h)
struct EnvInfo;
const EnvInfo& drive_env_info();

}  // namespace hsac::envs
