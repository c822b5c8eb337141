// The resolved configuration of a training run: environment, seed, learner and trainer knobs, built
// from a preset, then a --config JSON file, then --set key=value overrides. Every key is declared
// once in a table with its type, range and help; unknown keys, bad values and out-of-range values
// are refused by name (UsageError: exit 2).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "rl/learner_config.h"
#include "rl/trainer.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

struct RunConfig {
    std::string env;  // a registry name (envs/registry.h)
    std::string preset = "default";
    std::uint64_t seed = 0;
    int flows = 0;  // radial flows per parameter head
    // wall-time seconds between checkpoints (0: off), besides the trainer's checkpoint_every;
    // checkpoints only read the state, so this changes no result
    double checkpoint_every_s = 60;
    // model selection (apps/run_select.h): at every evaluation from env step select_from on, and at
    // the final one, the policy drives the env suite's validation set of select_paths generated
    // items from select_first (drive: paths select_first .. select_first + select_paths − 1), and the
    // best so far is the run's policy (DIR/selected.bin, summary.json's "suite"); 0 paths: off, the
    // run's policy is its final weights
    std::int64_t select_paths = 0;
    std::int64_t select_first = 1000000;
    std::int64_t select_from = 0;
    rl::LearnerConfig learner;
    rl::TrainerConfig trainer;
    // the env's option values, in its registry row's order (envs::EnvOption; `--set env.NAME=V`, the
    // JSON object "env_options"; empty for an env without options)
    std::vector<double> env_options;
};

// the presets an environment has (the first is its default)
std::vector<std::string> preset_names(const std::string& env);

// the env's option values by default (its registry row's order)
std::vector<double> env_option_defaults(const std::string& env);

// env + preset defaults (UsageError for an unknown preset); the action space is derived from env
RunConfig preset_config(const std::string& env, const std::string& preset);

// applies one key=value (UsageError naming the key for unknown keys, bad values, out of range)
void config_set(RunConfig& cfg, const std::string& key, const std::string& value);

// applies every key of a JSON object (values as JSON numbers, booleans, strings or arrays)
void config_apply_json(RunConfig& cfg, const nlohmann::json& j, const std::string& source);

// the full resolved configuration (every key), and the env/seed/preset header
nlohmann::json config_to_json(const RunConfig& cfg);

// re-derives what depends on env and flows (action space, obs size) and validates learner and
// trainer configs (UsageError with the learner's or trainer's message)
void config_finalise(RunConfig& cfg);

// "key  type  help  [range]  [default: value]" lines for --help, the defaults those of `defaults`
std::string config_keys_help(const RunConfig& defaults);

// the most bytes a --config file may have
inline constexpr std::size_t kConfigMaxBytes = std::size_t(1) << 20;

// the most replay memory a configuration may ask for (bytes): 8 GiB, or 3/4 of physical memory
std::size_t replay_memory_limit();

// the replay's memory of a finalised configuration (bytes): buffer x one transition's columns
double replay_memory_bytes(const RunConfig& cfg);

// JSON text as a value; refuses a duplicate key in an object and nesting deeper than 64, by name
nlohmann::json config_parse_text(const std::string& text);

}  // namespace hsac::apps
