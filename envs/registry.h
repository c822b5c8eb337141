// The env registry (STYLE.md B.7): one row per environment, and everything in apps/ that lists,
// names, creates, presets or scores an environment reads these rows. Adding an environment is one
// new file pair in envs/ (its task and its EnvInfo) plus its name on the registry line in
// envs/registry.cpp; nothing in apps/ names an env.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "envs/batch.h"
#include "envs/reference.h"
#include "envs/spec.h"

namespace hsac::envs {

// a named set of training settings: space-separated `key=value` config settings (the keys of
// `hsac train --help-keys`), applied in order over the trainer's defaults
struct EnvPreset {
    const char* name;
    const char* help;
    const char* settings;
};

// a published result on the env (specs/evaluation.md: the paper's Table 1), for sweep tables
struct PublishedResult {
    const char* agent;
    double mean, ci95;
};

// a hand-written controller (`hsac rollout --policy heuristic`) with per-env state of at most
// kHeuristicStateBytes (the walker's gait machine)
inline constexpr std::size_t kHeuristicStateBytes = 64;

struct EnvHeuristic {
    void (*begin)(void* state);  // a new episode starts (the storage is max-aligned)
    // one env's action row in the learner's units (discrete: max(D, 1) choices, params: C columns in
    // [−1, 1]) from the observation it is to act on
    void (*act)(void* state, std::int32_t* discrete, float* params, const float* obs);
};

// a policy as an env's own evaluation loops call it (EnvSuite): actions for n rows of observations,
// discrete rows (n × max(D, 1)) and parameter rows (n × C) in [−1, 1], as EnvBatch takes them
struct EnvActor {
    void* ctx;
    void (*act)(void* ctx, int n, const float* obs, std::int32_t* discrete, float* params);
};

// what one suite item's episode looked like, for `hsac plot`: the course (a centre line and its
// half-width, in metres) and the driven points, one per step, each with a value (drawn as colour)
// and a flag (drawn as a mark)
struct EnvSuiteTrace {
    std::vector<float> course_x, course_y;
    double course_half_width = 0;
    std::vector<float> x, y, value;
    std::vector<std::uint8_t> flag;
};

// what an evaluation suite measured: one row of `columns` per item, and the suite's summary; with
// traces (one per item, or none) labelled by value_label and flag_label
struct EnvSuiteReport {
    std::vector<std::string> columns;
    std::vector<std::string> item_names;
    std::vector<std::string> outcomes;  // per item, how its episode ended in words (or none)
    std::vector<std::vector<double>> rows;
    std::vector<std::pair<std::string, double>> summary;
    std::vector<EnvSuiteTrace> traces;
    std::string value_label, flag_label;
};

// held-out evaluation items beyond the training distribution (`hsac eval --paths`: drive's test
// paths), run by the env itself so that it can measure what only it knows (a hairpin, a straight)
struct EnvSuite {
    const char* help;  // what the selector accepts
    // one episode per item of `which`, each under the suite's own protocol, with the env's option
    // values (EnvInfo::options order); throws std::invalid_argument naming a selector it does not know
    EnvSuiteReport (*run)(std::string_view which, const EnvActor& actor, std::span<const double> options);
    // the selector `hsac train` runs on a finished run's final policy (summary.json's "suite", the
    // sweep's held-out table), or null for none
    const char* train_which;
    // model selection (`hsac train --set select_paths=N`): the summary value a validation set of
    // generated items maximises (drive: "completion_rate"), or null when the suite offers none; a
    // validation set "A-B" must lie in [select_lo, select_hi), clear of the items training draws
    // from and of the held-out ones
    const char* select_key = nullptr;
    std::uint64_t select_lo = 0, select_hi = 0;
};

// a setting of an env that a run's configuration changes (`--set env.NAME=VALUE`): a number in
// [lo, hi] (a switch is 0 or 1), kept in config.json, checkpoints and policy files, applied to the
// training, evaluation and suite envs alike (AnyBatch::set_options)
struct EnvOption {
    const char* name;
    const char* help;
    double lo, hi, def;
};

// A mirror symmetry of a task (drive: left and right): reflecting the world changes the sign of these
// observation columns and of these parameter columns (of the row EnvBatch::step_range reads) and
// leaves everything else, the reward and the discrete action included; the reflected transition is
// one the task could have produced. The trainer's `mirror` augmentation reads it.
struct EnvMirror {
    std::span<const int> obs;
    std::span<const int> params;
};

struct EnvInfo {
    const char* name;  // what --env takes
    const char* help;  // one line for `hsac --help` and `hsac train --help`
    const EnvSpec* spec;
    double reward_scale;        // multiplier of the reward the critic learns from (Goal: 1/50)
    const char* success_label;  // the success metric's name ("P(goal)"), or null when the task has none
    std::span<const EnvPreset> presets;          // the first is the default
    std::optional<RefEnv> reference;             // the recorded trajectories `hsac replay` checks it against
    std::span<const PublishedResult> published;  // success rate (or return) of published agents
    std::unique_ptr<AnyBatch> (*create)(int n, std::uint64_t seed);  // training envs from (seed, env id)
    const EnvHeuristic* heuristic = nullptr;                         // a hand-written controller, or null
    const EnvSuite* suite = nullptr;                                 // held-out evaluation items, or null
    std::span<const EnvOption> options = {};                         // its settings (none for most envs)
    const EnvMirror* mirror = nullptr;                               // its mirror symmetry, or null
};

// the option's index in env.options, or −1
int env_option_index(const EnvInfo& env, std::string_view name);

// "hand_brake" (the env's option names joined by ", "; "none" when it has none)
std::string env_option_names(const EnvInfo& env);

// every environment, in the registry's order
std::span<const EnvInfo* const> env_registry();

// the env a command uses when none is named: the registry's first row
const EnvInfo& env_default();

// the row for a name, or null
const EnvInfo* env_find(std::string_view name);

// the row for a name; throws std::invalid_argument "unknown environment 'x' (known: a, b, ...)"
const EnvInfo& env_get(std::string_view name);

// "platform, goal, ..." (the registry's names joined by sep)
std::string env_names(std::string_view sep = ", ");

// the preset of an env by name, or null
const EnvPreset* env_preset_find(const EnvInfo& env, std::string_view name);

// "default, paper" (the env's preset names joined by ", ")
std::string env_preset_names(const EnvInfo& env);

}  // namespace hsac::envs
