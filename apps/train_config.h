// The resolved configuration of a training run: environment, seed, learner and trainer knobs, built
// from a preset, then a --config JSON file, then --set key=value overrides. Every key is declared
// once in a table with its type, range and help; unknown keys, bad values and out-of-range values
// are refused by name (UsageError: exit 2).
#pragma once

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
    rl::LearnerConfig learner;
    rl::TrainerConfig trainer;
};

// the presets an environment has (the first is its default)
std::vector<std::string> preset_names(const std::string& env);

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

// "key  type  [range]  help" lines for --help
std::string config_keys_help();

}  // namespace hsac::apps
