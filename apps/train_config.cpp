#include "apps/train_config.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

#include "apps/cli.h"
#include "apps/env_adapter.h"
#include "rl/config_range.h"

namespace hsac::apps {

namespace {

enum class Kind { Int, Real, Bool, Enum, IntList, RealList };

struct Key {
    const char* name;
    Kind kind;
    double lo, hi;
    std::vector<std::string> choices;  // Enum
    const char* help;
    std::function<nlohmann::json(const RunConfig&)> get;
    std::function<void(RunConfig&, const nlohmann::json&)> set;
};

template <class F>
Key real_key(const char* name, const char* help, F field) {
    return {name,
            Kind::Real,
            -std::numeric_limits<double>::infinity(),
            std::numeric_limits<double>::infinity(),
            {},
            help,
            [field](const RunConfig& c) {
                // the value as the user gave it (a float field's 0.001 is written 0.001)
                using T = std::remove_reference_t<decltype(*field(const_cast<RunConfig&>(c)))>;
                const double v = double(*field(const_cast<RunConfig&>(c)));
                return nlohmann::json(
                    std::strtod(rl::config_shortest_text(v, std::is_same_v<T, float>).c_str(), nullptr));
            },
            [field](RunConfig& c, const nlohmann::json& v) {
                using T = std::remove_reference_t<decltype(*field(c))>;
                // beyond a float's range is ±inf, which the range check refuses (no undefined cast)
                const double d = v.get<double>();
                const double m = double(std::numeric_limits<T>::max());
                *field(c) = d > m    ? std::numeric_limits<T>::infinity()
                            : d < -m ? -std::numeric_limits<T>::infinity()
                                     : static_cast<T>(d);
            }};
}

// the limits of an integer field's type (what it can hold, not what is sensible: rl/config_range.h)
template <class T>
constexpr double type_lo = double(std::numeric_limits<T>::lowest());

template <class T>
constexpr double type_hi = std::min(double(std::numeric_limits<T>::max()), 9e15);

template <class F>
Key int_key(const char* name, const char* help, F field) {
    using Field = std::remove_pointer_t<decltype(field(std::declval<RunConfig&>()))>;
    return {name,
            Kind::Int,
            type_lo<Field>,
            type_hi<Field>,
            {},
            help,
            [field](const RunConfig& c) {
                return nlohmann::json(static_cast<long long>(*field(const_cast<RunConfig&>(c))));
            },
            [field](RunConfig& c, const nlohmann::json& v) {
                using T = std::remove_reference_t<decltype(*field(c))>;
                *field(c) = static_cast<T>(v.get<long long>());
            }};
}

template <class F>
Key bool_key(const char* name, const char* help, F field) {
    return {name,
            Kind::Bool,
            0,
            1,
            {},
            help,
            [field](const RunConfig& c) { return nlohmann::json(bool(*field(const_cast<RunConfig&>(c)))); },
            [field](RunConfig& c, const nlohmann::json& v) { *field(c) = v.get<bool>(); }};
}

template <class E, class F>
Key enum_key(const char* name, std::vector<std::string> choices, const char* help, F field) {
    return {name,
            Kind::Enum,
            0,
            0,
            choices,
            help,
            [field, choices](const RunConfig& c) {
                return nlohmann::json(
                    choices.at(std::size_t(static_cast<int>(*field(const_cast<RunConfig&>(c))))));
            },
            [field, choices](RunConfig& c, const nlohmann::json& v) {
                const std::string s = v.get<std::string>();
                for (std::size_t k = 0; k < choices.size(); k++)
                    if (choices[k] == s) *field(c) = static_cast<E>(k);
            }};
}

template <class F>
Key list_key(const char* name, const char* help, F field) {
    return {name,
            Kind::IntList,
            1,
            4096,
            {},
            help,
            [field](const RunConfig& c) { return nlohmann::json(*field(const_cast<RunConfig&>(c))); },
            [field](RunConfig& c, const nlohmann::json& v) { *field(c) = v.get<std::vector<int>>(); }};
}

template <class F>
Key real_list_key(const char* name, const char* help, F field) {
    return {name,
            Kind::RealList,
            -1,
            1,
            {},
            help,
            [field](const RunConfig& c) { return nlohmann::json(*field(const_cast<RunConfig&>(c))); },
            [field](RunConfig& c, const nlohmann::json& v) { *field(c) = v.get<std::vector<double>>(); }};
}

const std::vector<Key>& keys() {
    using L = RunConfig;
    static const std::vector<Key> k = {
        // learner
        list_key("actor_hidden", "actor torso widths", [](L& c) { return &c.learner.actor_hidden; }),
        list_key("critic_hidden", "critic widths", [](L& c) { return &c.learner.critic_hidden; }),
        enum_key<kernels::Act>("hidden_act", {"identity", "relu", "leaky_relu", "tanh"}, "hidden activation",
                               [](L& c) { return &c.learner.hidden_act; }),
        int_key("flows", "radial flows per parameter head", [](L& c) { return &c.flows; }),
        real_list_key("init_params",
                      "initial parameter policy: each parameter's mean in [-1, 1] at the start, output "
                      "weights zero (MP-DQN's initialise_params; empty: off)",
                      [](L& c) { return &c.learner.init_params; }),
        real_list_key("init_passthrough",
                      "MP-DQN's frozen passthrough: C x (obs + 1) values [W | b], a linear parameter policy "
                      "added to the means (empty: off)",
                      [](L& c) { return &c.learner.init_passthrough; }),
        real_key("gamma", "discount", [](L& c) { return &c.learner.gamma; }),
        real_key("tau", "Polyak rate of the target critics", [](L& c) { return &c.learner.tau; }),
        real_key("actor_ema",
                 "Polyak rate of an averaged actor, after every actor step (0: off); evaluations, model "
                 "selection and the policy files read the average, training acts with the actor",
                 [](L& c) { return &c.learner.actor_ema; }),
        real_key("reward_scale", "reward multiplier seen by the critic",
                 [](L& c) { return &c.learner.reward_scale; }),
        real_key("lr_actor", "actor Adam learning rate", [](L& c) { return &c.learner.lr_actor; }),
        real_key("lr_critic", "critic Adam learning rate", [](L& c) { return &c.learner.lr_critic; }),
        real_key("lr_alpha", "temperature Adam learning rate", [](L& c) { return &c.learner.lr_alpha; }),
        real_key("adam_eps", "Adam epsilon", [](L& c) { return &c.learner.adam_eps; }),
        real_key("grad_clip", "global gradient-norm clip per network (0: off)",
                 [](L& c) { return &c.learner.grad_clip; }),
        bool_key("learn_alpha_d", "learn the discrete temperature",
                 [](L& c) { return &c.learner.learn_alpha_d; }),
        bool_key("learn_alpha_c", "learn the continuous temperature",
                 [](L& c) { return &c.learner.learn_alpha_c; }),
        real_key("init_alpha_d", "initial (or fixed) discrete temperature",
                 [](L& c) { return &c.learner.init_alpha_d; }),
        real_key("init_alpha_c", "initial (or fixed) continuous temperature",
                 [](L& c) { return &c.learner.init_alpha_c; }),
        real_key("target_entropy_d_eps", "discrete target entropy: that of eps-greedy with this eps",
                 [](L& c) { return &c.learner.target_entropy_d_eps; }),
        real_key("target_entropy_d_eps_start", "annealed discrete target: eps at update 0",
                 [](L& c) { return &c.learner.target_entropy_d_eps_start; }),
        int_key("entropy_anneal_updates",
                "updates over which the discrete target's eps falls to target_entropy_d_eps (0: fixed)",
                [](L& c) { return &c.learner.entropy_anneal_updates; }),
        int_key("lr_decay_start", "update at which lr_actor and lr_critic start to fall (lr_decay_updates)",
                [](L& c) { return &c.learner.lr_decay_start; }),
        int_key(
            "lr_decay_updates",
            "updates over which lr_actor and lr_critic fall linearly to lr_final x their value (0: constant)",
            [](L& c) { return &c.learner.lr_decay_updates; }),
        real_key("lr_final", "the learning rates' final fraction under lr_decay_updates",
                 [](L& c) { return &c.learner.lr_final; }),
        real_key("target_entropy_c", "continuous target entropy = -this x mean parameter dims",
                 [](L& c) { return &c.learner.target_entropy_c; }),
        real_key("log_std_min", "lower bound of the smooth log-std rescale",
                 [](L& c) { return &c.learner.log_std_min; }),
        real_key("log_std_max", "upper bound of the smooth log-std rescale",
                 [](L& c) { return &c.learner.log_std_max; }),
        bool_key("critic_layer_norm", "layer norm on every hidden layer of the critics",
                 [](L& c) { return &c.learner.critic_layer_norm; }),
        int_key("critics", "critics in the ensemble (2: the twins; more: REDQ)",
                [](L& c) { return &c.learner.critics; }),
        int_key("critic_subset", "the target's min runs over a random subset of this many target critics",
                [](L& c) { return &c.learner.critic_subset; }),
        enum_key<rl::CriticActor>("critic_actor", {"min", "mean"},
                                  "what the actor maximises: the smallest critic or the ensemble mean",
                                  [](L& c) { return &c.learner.critic_actor; }),
        enum_key<rl::Precision>("precision", {"fp32", "bf16"},
                                "the update's dense products: fp32, or bf16 with fp32 sums (AVX512-BF16)",
                                [](L& c) { return &c.learner.precision; }),
        bool_key("multipass", "MP-DQN critic: pass k sees only action k's parameters",
                 [](L& c) { return &c.learner.multipass; }),
        bool_key("discrete_target_includes_cont_entropy", "keep alpha_c*ell_k in the discrete step's target",
                 [](L& c) { return &c.learner.discrete_target_includes_cont_entropy; }),
        enum_key<rl::ContWeighting>("weighting", {"paper", "floor", "mixture", "uniform", "per_action_alpha"},
                                    "continuous-entropy weighting (algorithm.md 7.7)",
                                    [](L& c) { return &c.learner.weighting.mode; }),
        real_key("weighting_floor", "floor weighting: w_min",
                 [](L& c) { return &c.learner.weighting.floor; }),
        real_key("weighting_mix", "mixture weighting: lambda", [](L& c) { return &c.learner.weighting.mix; }),
        enum_key<rl::UpdateOrder>("update_order", {"sequential", "simultaneous"},
                                  "critic then actor, or both from the same parameters",
                                  [](L& c) { return &c.learner.order; }),
        int_key("policy_delay", "actor and temperature steps every N critic steps",
                [](L& c) { return &c.learner.policy_delay; }),
        int_key(
            "update_shards",
            "split each update's batch into N row shards run in parallel (bits depend on N, not on threads)",
            [](L& c) { return &c.learner.update_shards; }),
        real_key("mc_beta", "Monte-Carlo mixing: target = beta*G + (1-beta)*TD (stages whole episodes)",
                 [](L& c) { return &c.learner.mc_beta; }),
        enum_key<rl::ReturnEntropy>("return_entropy", {"none", "collect", "update"},
                                    "entropy bonuses in n-step and Monte-Carlo returns: none, alphas when "
                                    "collected, or alphas at the update",
                                    [](L& c) { return &c.learner.return_entropy; }),
        int_key("reset_every", "periodic resets: every N updates redraw the last layers (0: never)",
                [](L& c) { return &c.learner.reset_every; }),
        int_key("reset_layers", "layers (from the output) a periodic reset redraws",
                [](L& c) { return &c.learner.reset_layers; }),
        int_key("reset_count", "at most this many periodic resets, the first ones (0: no limit)",
                [](L& c) { return &c.learner.reset_count; }),
        // trainer
        int_key("nstep", "n-step returns (1: one-step TD; > 1 stages whole episodes)",
                [](L& c) { return &c.trainer.nstep; }),
        bool_key("mirror",
                 "mirror augmentation: every second row of each batch reflected by the env's mirror "
                 "symmetry (drive: left and right) before the update",
                 [](L& c) { return &c.trainer.mirror; }),
        real_key("per_alpha", "prioritised replay: priority exponent (0: uniform replay)",
                 [](L& c) { return &c.trainer.per_alpha; }),
        real_key("per_beta", "prioritised replay: importance-weight exponent at the start",
                 [](L& c) { return &c.trainer.per_beta; }),
        int_key("per_beta_updates", "prioritised replay: updates over which beta rises to 1 (0: fixed)",
                [](L& c) { return &c.trainer.per_beta_updates; }),
        real_key("per_eps", "prioritised replay: added to |TD error| before the exponent",
                 [](L& c) { return &c.trainer.per_eps; }),
        int_key("num_envs", "training environments stepped per tick",
                [](L& c) { return &c.trainer.num_envs; }),
        int_key("total_env_steps", "training budget in env steps",
                [](L& c) { return &c.trainer.total_env_steps; }),
        int_key("total_episodes", "a second budget in training episodes (0: none; first met ends)",
                [](L& c) { return &c.trainer.total_episodes; }),
        int_key("warmup_steps", "uniformly random actions for the first N env steps",
                [](L& c) { return &c.trainer.warmup_steps; }),
        int_key("learning_starts", "no updates before the replay holds N transitions",
                [](L& c) { return &c.trainer.learning_starts; }),
        real_key("utd", "updates per env step (held exactly)", [](L& c) { return &c.trainer.utd; }),
        int_key("batch", "minibatch rows", [](L& c) { return &c.trainer.batch; }),
        int_key("buffer", "replay capacity (transitions)", [](L& c) { return &c.trainer.buffer; }),
        int_key("eval_every", "env steps between evaluations (0: final only)",
                [](L& c) { return &c.trainer.eval_every; }),
        int_key("eval_episodes", "episodes per periodic evaluation",
                [](L& c) { return &c.trainer.eval_episodes; }),
        int_key("final_eval_episodes", "episodes of the final evaluation",
                [](L& c) { return &c.trainer.final_eval_episodes; }),
        int_key("eval_envs", "environments stepped together during evaluation",
                [](L& c) { return &c.trainer.eval_envs; }),
        enum_key<rl::ActMode>("eval_mode", {"stochastic", "deterministic"}, "evaluation policy",
                              [](L& c) { return &c.trainer.eval_mode; }),
        int_key("checkpoint_every",
                "env steps between checkpoints (0: none by steps; checkpoint_every_s, --stop-at and the end "
                "still write one)",
                [](L& c) { return &c.trainer.checkpoint_every; }),
        int_key("select_paths",
                "model selection: validation items (the env suite's generated paths) each evaluation "
                "drives; the best policy is the run's (DIR/selected.bin; 0: off, the final weights)",
                [](L& c) { return &c.select_paths; }),
        int_key("select_first",
                "model selection: the first validation item (drive: a path seed past the "
                "training pool)",
                [](L& c) { return &c.select_first; }),
        int_key(
            "select_from",
            "model selection: env steps before which evaluations select nothing (the final one always does)",
            [](L& c) { return &c.select_from; }),
        real_key("checkpoint_every_s",
                 "wall-time seconds between checkpoints (0: off; results do not depend on it)",
                 [](L& c) { return &c.checkpoint_every_s; }),
        int_key("threads", "worker threads (results do not depend on it)",
                [](L& c) { return &c.trainer.threads; }),
    };
    return k;
}

const Key& find_key(const std::string& name) {
    for (const Key& k : keys())
        if (name == k.name) return k;
    throw UsageError("unknown config key '" + clip(name) + "' (see hsac train --help-keys)");
}

// checks a JSON value against the key's type and range, naming the key
void check_value(const Key& k, const nlohmann::json& v, const std::string& source) {
    auto fail = [&](const std::string& why) { throw UsageError(source + ": key '" + k.name + "' " + why); };
    switch (k.kind) {
        case Kind::Int: {
            // the key table checks the type and what the field's type can hold; the semantic range
            // is rl/config_range.h's, checked once by the learner's and trainer's validation
            if (!v.is_number_integer() &&
                !(v.is_number_float() && std::floor(v.get<double>()) == v.get<double>()))
                fail("must be an integer");
            const double d = v.get<double>();
            if (!(d >= k.lo && d <= k.hi)) {
                const rl::ConfigRange* r = rl::config_range_find(k.name);
                fail("= " + rl::config_number_text(d, false) + " is outside " +
                     (r ? rl::config_range_text(*r) : std::string("what the field holds")));
            }
            break;
        }
        case Kind::Real: {
            if (!v.is_number()) fail("must be a number");
            if (!std::isfinite(v.get<double>())) fail("must be finite");
            break;
        }
        case Kind::Bool:
            if (!v.is_boolean()) fail("must be true or false");
            break;
        case Kind::Enum: {
            if (!v.is_string()) fail("must be a string");
            bool ok = false;
            std::string all;
            for (const auto& c : k.choices) {
                ok = ok || c == v.get<std::string>();
                all += (all.empty() ? "" : ", ") + c;
            }
            if (!ok) fail("= '" + clip(v.get<std::string>()) + "' is not one of: " + all);
            break;
        }
        case Kind::IntList: {
            const rl::ConfigRange& layers = *rl::config_range_find("hidden_layers");
            if (!v.is_array() || v.empty() || double(v.size()) > layers.hi)
                fail("must be a list of 1 to " + rl::config_number_text(layers.hi, true) + " widths");
            for (const auto& e : v)
                if (!e.is_number_integer() || e.get<long long>() < 1 || e.get<long long>() > (1 << 30))
                    fail("widths must be positive integers");
            break;
        }
        case Kind::RealList: {
            if (!v.is_array()) fail("must be a list of numbers");
            for (const auto& e : v)
                if (!e.is_number() || !std::isfinite(e.get<double>())) fail("values must be finite numbers");
            break;
        }
    }
}

// a comma-separated list, each element through parse
template <class F>
nlohmann::json parse_list(const std::string& text, F parse) {
    nlohmann::json a = nlohmann::json::array();
    for (const std::string& item : split_commas(text)) a.push_back(parse(item));
    return a;
}

// text from --set to JSON by the key's type
nlohmann::json parse_value(const Key& k, const std::string& text) {
    const std::string what = "--set " + std::string(k.name);
    switch (k.kind) {
        case Kind::Int:
            return nlohmann::json(parse_int(text, what));
        case Kind::Real:
            return nlohmann::json(parse_real(text, what));
        case Kind::Bool:
            if (text == "true" || text == "1") return true;
            if (text == "false" || text == "0") return false;
            throw UsageError(what + ": '" + clip(text) + "' is not true or false");
        case Kind::Enum:
            return nlohmann::json(text);
        case Kind::IntList:
            return parse_list(text, [&](const std::string& t) { return nlohmann::json(parse_int(t, what)); });
        case Kind::RealList:
            if (text.empty()) return nlohmann::json::array();
            return parse_list(text,
                              [&](const std::string& t) { return nlohmann::json(parse_real(t, what)); });
    }
    return {};
}

}  // namespace

std::vector<std::string> preset_names(const std::string& env) {
    std::vector<std::string> names;
    for (const envs::EnvPreset& p : env_info(env).presets) names.push_back(p.name);
    return names;
}

std::vector<double> env_option_defaults(const std::string& env) {
    std::vector<double> v;
    for (const envs::EnvOption& o : env_info(env).options) v.push_back(o.def);
    return v;
}

RunConfig preset_config(const std::string& env, const std::string& preset) {
    const envs::EnvInfo& info = env_info(env);
    const envs::EnvPreset* p = envs::env_preset_find(info, preset);
    if (!p)
        throw UsageError("unknown preset '" + clip(preset) + "' for " + env +
                         " (known: " + envs::env_preset_names(info) + ")");
    RunConfig c;
    c.env = env;
    c.preset = preset;
    // what every env starts from; the preset's settings (the registry's row) go over it
    c.learner.reward_scale = info.reward_scale;
    c.learner.multipass = true;
    c.learner.grad_clip = 1.0f;
    c.trainer.threads = 2;
    c.env_options = env_option_defaults(env);
    std::istringstream settings(p->settings);
    for (std::string kv; settings >> kv;) {
        const auto eq = kv.find('=');
        if (eq == std::string::npos)
            throw std::logic_error("env registry: preset setting '" + kv + "' is not KEY=VALUE");
        config_set(c, kv.substr(0, eq), kv.substr(eq + 1));
    }
    return c;
}

namespace {

std::string fmt_real(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    return b;
}

// `env.NAME` = v, or the member NAME of "env_options", checked against the env's row
void env_option_set(RunConfig& cfg, const std::string& name, double v, const std::string& source) {
    const envs::EnvInfo& env = env_info(cfg.env);
    const int k = envs::env_option_index(env, name);
    if (k < 0)
        throw UsageError(source + ": unknown option 'env." + clip(name) + "' of env " + cfg.env +
                         " (known: " + envs::env_option_names(env) + ")");
    const envs::EnvOption& o = env.options[std::size_t(k)];
    if (!(v >= o.lo && v <= o.hi))
        throw UsageError(source + ": env." + name + " = " + fmt_real(v) + " is outside [" + fmt_real(o.lo) +
                         ", " + fmt_real(o.hi) + "]");
    cfg.env_options.resize(env.options.size());
    cfg.env_options[std::size_t(k)] = v;
}

}  // namespace

void config_set(RunConfig& cfg, const std::string& key, const std::string& value) {
    if (key.rfind("env.", 0) == 0) {
        env_option_set(cfg, key.substr(4), parse_real(value, "--set " + clip(key)), "--set");
        return;
    }
    const Key& k = find_key(key);
    const nlohmann::json v = parse_value(k, value);
    check_value(k, v, "--set");
    k.set(cfg, v);
}

void config_apply_json(RunConfig& cfg, const nlohmann::json& j, const std::string& source) {
    if (!j.is_object()) throw UsageError(source + ": the configuration must be a JSON object");
    for (auto it = j.begin(); it != j.end(); ++it) {
        // the base the caller built cfg from (hsac train reads them from the file first)
        if (it.key() == "env" || it.key() == "preset") continue;
        if (it.key() == "seed") {
            if (!it.value().is_number_unsigned() ||
                it.value().get<std::uint64_t>() > (std::uint64_t(1) << 62))
                throw UsageError(source + ": key 'seed' must be an integer in [0, 2^62]");
            cfg.seed = it.value().get<std::uint64_t>();
            continue;
        }
        if (it.key() == "env_options") {
            if (!it.value().is_object())
                throw UsageError(source +
                                 ": key 'env_options' must be an object of option names and numbers");
            // the object gives every option a run had: one it lacks did not exist yet, so it takes
            // the registry's default, not the preset's (a run's config.json reproduces it)
            cfg.env_options = env_option_defaults(cfg.env);
            for (auto o = it.value().begin(); o != it.value().end(); ++o) {
                if (!o.value().is_number())
                    throw UsageError(source + ": env_options." + clip(o.key()) + " must be a number");
                env_option_set(cfg, o.key(), o.value().get<double>(), source);
            }
            continue;
        }
        const Key& k = find_key(it.key());
        check_value(k, it.value(), source);
        k.set(cfg, it.value());
    }
}

nlohmann::json config_to_json(const RunConfig& cfg) {
    nlohmann::json j = {{"env", cfg.env}, {"preset", cfg.preset}, {"seed", cfg.seed}};
    for (const Key& k : keys()) j[k.name] = k.get(cfg);
    // only for an env that has options: configurations (and sweeps) of the others stay as they were
    const envs::EnvInfo& env = env_info(cfg.env);
    if (!env.options.empty()) {
        nlohmann::json o = nlohmann::json::object();
        for (std::size_t k = 0; k < env.options.size(); k++)
            o[env.options[k].name] = k < cfg.env_options.size() ? cfg.env_options[k] : env.options[k].def;
        j["env_options"] = o;
    }
    return j;
}

namespace {

// the validation set must be one the env's suite can select on, clear of what training draws from
// and of the held-out items (the final evaluation always selects, so any select_from will do)
void select_validate(const RunConfig& cfg, const envs::EnvInfo& env) {
    try {
        rl::config_range_check("select_paths", double(cfg.select_paths), "config");
        rl::config_range_check("select_first", double(cfg.select_first), "config");
        rl::config_range_check("select_from", double(cfg.select_from), "config");
    } catch (const std::invalid_argument& e) {
        throw UsageError(e.what());
    }
    if (cfg.select_paths == 0) return;
    if (!env.suite || !env.suite->select_key) {
        std::string some;  // the registry's envs that have them
        for (const envs::EnvInfo* e : envs::env_registry())
            if (e->suite && e->suite->select_key) some += (some.empty() ? "" : ", ") + std::string(e->name);
        throw UsageError("key 'select_paths': env '" + cfg.env +
                         "' has no validation items to select a policy on (envs that have: " + some + ")");
    }
    const auto lo = env.suite->select_lo, hi = env.suite->select_hi;
    if (std::uint64_t(cfg.select_first) < lo ||
        std::uint64_t(cfg.select_first) + std::uint64_t(cfg.select_paths) > hi)
        throw UsageError("keys 'select_first' = " + std::to_string(cfg.select_first) +
                         ", 'select_paths' = " + std::to_string(cfg.select_paths) + ": env '" + cfg.env +
                         "' validation items must lie in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                         "), clear of the training pool and the held-out items");
}

}  // namespace

void config_finalise(RunConfig& cfg) {
    const envs::EnvInfo& env = env_info(cfg.env);
    cfg.learner.space = env_action_space(env, cfg.flows);
    cfg.learner.obs_dim = env.spec->obs_dim;
    cfg.learner.seed = cfg.seed;
    cfg.trainer.seed = cfg.seed;
    try {
        rl::config_range_check("flows", cfg.flows, "config");
    } catch (const std::invalid_argument& e) {
        throw UsageError(e.what());
    }
    if (!(cfg.checkpoint_every_s >= 0))
        throw UsageError("key 'checkpoint_every_s' = " +
                         rl::config_number_text(cfg.checkpoint_every_s, false) + " must be >= 0");
    select_validate(cfg, env);
    cfg.trainer.mirror_obs.clear();
    cfg.trainer.mirror_params.clear();
    if (cfg.trainer.mirror) {
        if (!env.mirror) throw UsageError("key 'mirror': env '" + cfg.env + "' declares no mirror symmetry");
        cfg.trainer.mirror_obs.assign(env.mirror->obs.begin(), env.mirror->obs.end());
        cfg.trainer.mirror_params.assign(env.mirror->params.begin(), env.mirror->params.end());
    }
    cfg.learner.max_batch = cfg.trainer.batch;
    try {
        rl::learner_config_validate(cfg.learner);
        rl::trainer_config_validate(cfg.trainer);
    } catch (const std::invalid_argument& e) {
        throw UsageError(e.what());
    }
    // before anything is allocated: a bare std::bad_alloc names nothing
    const double bytes = replay_memory_bytes(cfg), limit = double(replay_memory_limit());
    if (bytes > limit) {
        char b[200];
        std::snprintf(b, sizeof b,
                      "key 'buffer' = %zu: the replay would need about %.1f GiB, more than the %.1f GiB "
                      "allowed (8 GiB or 3/4 of this machine's memory)",
                      cfg.trainer.buffer, bytes / double(1 << 30), limit / double(1 << 30));
        throw UsageError(b);
    }
}

std::size_t replay_memory_limit() {
    std::size_t limit = std::size_t(8) << 30;
    const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
    if (pages > 0 && page > 0) limit = std::min(limit, std::size_t(pages) / 4 * 3 * std::size_t(page));
    return limit;
}

double replay_memory_bytes(const RunConfig& cfg) {
    const envs::EnvSpec& spec = *env_info(cfg.env).spec;
    // obs and next obs, discrete (int32) and continuous columns, reward, two log-probs (float),
    // terminated and truncated (bytes), the episode id (8 bytes)
    const double floats = 2.0 * spec.obs_dim + envs::action_discrete_width(spec.action) +
                          std::max(envs::action_param_columns(spec.action), 1) + 3;
    return double(cfg.trainer.buffer) * (4 * floats + 2 + 8);
}

nlohmann::json config_parse_text(const std::string& text) {
    std::vector<std::set<std::string>> seen;  // the keys of each open object
    const auto check = [&seen](int depth, nlohmann::json::parse_event_t ev, nlohmann::json& parsed) {
        using E = nlohmann::json::parse_event_t;
        if (depth > 64) throw UsageError("nested deeper than 64 levels");
        if (ev == E::object_start) seen.emplace_back();
        if (ev == E::object_end && !seen.empty()) seen.pop_back();
        if (ev == E::key && !seen.empty() && !seen.back().insert(parsed.get<std::string>()).second)
            throw UsageError("duplicate key '" + clip(parsed.get<std::string>()) + "'");
        return true;
    };
    return nlohmann::json::parse(text, check);
}

std::string config_keys_help(const RunConfig& defaults) {
    std::ostringstream os;
    for (const Key& k : keys()) {
        std::string type;
        switch (k.kind) {
            case Kind::Int:
                type = "int";
                break;
            case Kind::Real:
                type = "real";
                break;
            case Kind::Bool:
                type = "bool";
                break;
            case Kind::IntList:
                type = "widths";
                break;
            case Kind::RealList:
                type = "reals";
                break;
            case Kind::Enum:
                for (const auto& c : k.choices) type += (type.empty() ? "" : "|") + c;
                break;
        }
        std::string left = "  " + std::string(k.name) + " (" + type + ")";
        if (left.size() < 52) left.resize(52, ' ');
        os << left << " " << k.help;
        const rl::ConfigRange* r = rl::config_range_find(k.kind == Kind::IntList ? "hidden_width" : k.name);
        if (r) os << " " << rl::config_range_text(*r);
        const nlohmann::json d = k.get(defaults);
        std::string text = d.is_string() ? d.get<std::string>() : d.dump();
        if (d.is_number_float()) {  // the float the field holds, without its double noise
            char b[32];
            std::snprintf(b, sizeof b, "%.7g", d.get<double>());
            text = b;
        }
        os << " [default: " << clip(text) << "]\n";
    }
    const envs::EnvInfo& env = env_info(defaults.env);
    for (std::size_t k = 0; k < env.options.size(); k++) {
        const envs::EnvOption& o = env.options[k];
        std::string left = "  env." + std::string(o.name) + " (real)";
        if (left.size() < 52) left.resize(52, ' ');
        os << left << " " << o.help << " [" << fmt_real(o.lo) << ", " << fmt_real(o.hi)
           << "] [default: " << fmt_real(k < defaults.env_options.size() ? defaults.env_options[k] : o.def)
           << "]\n";
    }
    return os.str();
}

}  // namespace hsac::apps
