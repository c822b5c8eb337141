// `hsac eval` and `hsac export` (DESIGN.md §4; export also to ONNX, export/onnx_export.h). Both sources of a
// policy, a run's checkpoint and a policy file, are evaluated by the same function on the same envs
// (evaluate_policy_file), so `hsac export` then `hsac eval --policy` gives exactly the number of `hsac eval
// --checkpoint`; by default with the run's final-evaluation protocol (episodes, envs, seed), which reproduces
// the run's summary.json. Deterministic unless --mode stochastic.
#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/env_adapter.h"
#include "apps/plot_trace.h"
#include "apps/policy_eval.h"
#include "apps/run_wiring.h"
#include "apps/train_config.h"
#include "envs/registry.h"
#include "nn/policy_file.h"
#include "rl/evaluate.h"
#include "run/files.h"

#include "export/onnx_export.h"
#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

nn::PolicyFile policy_read(const std::string& path) {
    try {
        return nn::policy_file_decode(run::read_file(path, nn::kPolicyMaxBytes),
                                      "policy file '" + path + "'");
    } catch (const std::runtime_error& e) {
        throw UsageError(e.what());
    }
}

rl::EvalResult evaluate_policy_file(const nn::PolicyFile& f, int episodes, std::uint64_t seed,
                                    rl::ActMode mode) {
    const envs::EnvInfo& env = policy_env(f);
    nn::ParamLayout layout;
    const nn::Policy pol = nn::policy_layout(layout, f.spec);
    auto batch = env_create(env, rl::evaluate_num_envs(f.eval.envs, episodes), seed, policy_env_options(f));
    return rl::evaluate_policy(pol, f.params.data(), *batch, episodes, seed, mode);
}

// --set env.NAME=V ...: the policy's env options with these changed, so that a policy can be judged
// under other env settings than it was trained with (the policy itself does not change); `changed`
// lists them as given, for the output
nn::PolicyFile with_env_sets(nn::PolicyFile f, const Args& args, nlohmann::json& changed) {
    const std::vector<std::string> sets = args.all("set");
    if (sets.empty()) return f;
    RunConfig c;
    c.env = f.env;
    c.env_options = policy_env_options(f);
    for (const std::string& s : sets) {
        const auto eq = s.find('=');
        if (eq == std::string::npos) throw UsageError("eval --set: '" + clip(s) + "' is not env.NAME=VALUE");
        const std::string key = s.substr(0, eq);
        if (key.rfind("env.", 0) != 0)
            throw UsageError(
                "eval --set: '" + clip(key) +
                "' is not an env option (env.NAME); a trained policy's other keys do not change");
        config_set(c, key, s.substr(eq + 1));
        const int k = envs::env_option_index(env_info(f.env), key.substr(4));  // config_set checked the name
        changed[key.substr(4)] = c.env_options[std::size_t(k)];
    }
    f.env_options = config_to_json(c)["env_options"].dump();
    return f;
}

// the line that says an evaluation ran under changed env options
void print_env_sets(const nlohmann::json& changed) {
    if (changed.empty()) return;
    std::string text;
    for (const auto& [k, v] : changed.items()) {
        char b[48];
        std::snprintf(b, sizeof b, "=%g", v.get<double>());
        text += " " + k + b;
    }
    std::printf("env options changed from the policy's:%s\n", text.c_str());
}

// `hsac eval --paths WHICH`: the env's own held-out suite, one line per item and the summary
int eval_suite(const nn::PolicyFile& f, const std::string& which, bool json, const std::string& trace,
               const std::string& source, std::optional<std::uint64_t> stochastic_seed,
               const nlohmann::json& changed) {
    const envs::EnvSuiteReport rep = suite_run(f, which, "eval --paths", stochastic_seed);
    if (!trace.empty()) {
        if (rep.traces.empty())
            throw UsageError("eval --trace: env '" + f.env + "'s suite records no traces");
        try {
            run::atomic_write(trace, suite_trace_json(rep, f.env, which, source).dump() + "\n");
        } catch (const std::exception& e) {
            throw UsageError(std::string("eval --trace: ") + e.what());
        }
    }
    print_env_sets(changed);
    std::printf("%-12s", "path");
    for (const std::string& c : rep.columns) std::printf(" %12s", c.c_str());
    std::printf("\n");
    for (std::size_t i = 0; i < rep.rows.size(); i++) {
        std::printf("%-12s", rep.item_names[i].c_str());
        for (double v : rep.rows[i]) std::printf(" %12.4g", v);
        std::printf("\n");
    }
    // the deterministic line as it always was; a sampled run says so
    const std::string mode =
        stochastic_seed ? " (stochastic, seed " + std::to_string(*stochastic_seed) + ")" : "";
    std::printf("%s paths %s%s:%s\n", f.env.c_str(), which.c_str(), mode.c_str(),
                suite_summary_text(rep).c_str());
    if (!json) return 0;
    nlohmann::json j = {{"env", f.env}};
    if (stochastic_seed) j.update({{"mode", "stochastic"}, {"seed", *stochastic_seed}});
    if (!changed.empty()) j["env_options_set"] = changed;
    j.update(suite_summary_json(rep, which));
    nlohmann::json items = nlohmann::json::array();
    for (std::size_t i = 0; i < rep.rows.size(); i++) {
        nlohmann::json row = {{"path", rep.item_names[i]}};
        for (std::size_t c = 0; c < rep.columns.size(); c++) row[rep.columns[c]] = rep.rows[i][c];
        items.push_back(row);
    }
    j["items"] = items;
    std::printf("%s\n", j.dump().c_str());
    return 0;
}

rl::ActMode mode_arg(const Args& args) {
    const std::string m = args.str("mode", "deterministic");
    if (m == "deterministic") return rl::ActMode::Deterministic;
    if (m == "stochastic") return rl::ActMode::Stochastic;
    throw UsageError("eval --mode: '" + clip(m) + "' is not deterministic or stochastic");
}

void print_eval(const nn::PolicyFile& f, const rl::EvalResult& e, const char* mode, std::uint64_t seed,
                std::int64_t env_steps, bool json, const nlohmann::json& changed) {
    const char* success = env_info(f.env).success_label;
    print_env_sets(changed);
    std::printf("%s: %d episodes (%s, seed %" PRIu64 "), return %.4f ± %.4f, length %.2f", f.env.c_str(),
                e.episodes, mode, seed, e.return_mean, e.return_std, e.length_mean);
    if (success) std::printf(", %s %.4f", success, e.success_rate);
    std::printf("\n");
    if (!json) return;
    nlohmann::json j = {{"env", f.env},
                        {"mode", mode},
                        {"seed", seed},
                        {"episodes", e.episodes},
                        {"eval_envs", rl::evaluate_num_envs(f.eval.envs, e.episodes)},
                        {"eval_return_mean", e.return_mean},
                        {"eval_return_std", e.return_std},
                        {"eval_length_mean", e.length_mean}};
    if (env_steps >= 0) j["env_steps"] = env_steps;
    if (!changed.empty()) j["env_options_set"] = changed;
    if (success) j["eval_goal_rate"] = e.success_rate;
    std::printf("%s\n", j.dump().c_str());
}

}  // namespace

int cmd_eval(int argc, char** argv, int first) {
    Args args("eval",
              {{"checkpoint", "PATH", "a checkpoint file (DIR/checkpoints/latest.bin)"},
               {"policy", "FILE", "a policy file (hsac export)"},
               {"episodes", "N", "evaluation episodes", "the run's final evaluation's"},
               {"seed", "N", "evaluation seed", "the run's final evaluation's"},
               {"mode", "M", "deterministic (argmax, mean action) or stochastic (sampled)", "deterministic"},
               {"paths", "WHICH",
                "the env's held-out suite instead (drive: test = the 20 held-out paths and the test track, "
                "track, or A-B), one episode per path: deterministic, or with --mode stochastic sampled "
                "from --seed's stream, the same for the same WHICH and seed [default seed: 0]"},
               {"trace", "FILE",
                "with --paths: every path's driven line to FILE (JSON; hsac plot FILE draws it), written "
                "before the table is printed"},
               {"set", "env.NAME=V",
                "evaluate under this env option instead of the policy's (e.g. env.hand_brake=0; the "
                "policy's options otherwise)",
                "", true},
               {"json", "", "print one JSON object as the last line"}},
              argc, argv, first);
    if (args.help()) {
        std::printf(
            "%s", args.usage("Evaluates a run's policy from a checkpoint or a policy file. By default with\n"
                             "the run's final-evaluation protocol (episodes, envs, seed), which reproduces\n"
                             "its summary.json; both sources give the same number for the same options.")
                      .c_str());
        return 0;
    }
    if (args.has("checkpoint") == args.has("policy"))
        throw UsageError("eval: give one of --checkpoint PATH and --policy FILE");
    const rl::ActMode mode = mode_arg(args);
    std::int64_t env_steps = -1;
    nlohmann::json changed = nlohmann::json::object();
    const nn::PolicyFile f =
        with_env_sets(args.has("checkpoint") ? policy_of_checkpoint(args.str("checkpoint", ""), env_steps)
                                             : policy_read(args.str("policy", "")),
                      args, changed);
    if (args.has("trace") && !args.has("paths")) throw UsageError("eval --trace: needs --paths WHICH");
    if (args.has("paths")) {
        if (args.has("episodes"))
            throw UsageError("eval --paths: the suite sets its own episodes; --episodes does not apply");
        if (args.has("seed") && mode != rl::ActMode::Stochastic)
            throw UsageError(
                "eval --paths: --seed needs --mode stochastic (a deterministic suite draws nothing)");
        std::optional<std::uint64_t> stochastic_seed;
        if (mode == rl::ActMode::Stochastic)
            stochastic_seed = std::uint64_t(args.integer("seed", 0, 0, INT64_MAX));
        return eval_suite(f, args.str("paths", ""), args.flag("json"), args.str("trace", ""),
                          args.has("checkpoint") ? args.str("checkpoint", "") : args.str("policy", ""),
                          stochastic_seed, changed);
    }
    const int episodes = static_cast<int>(args.integer("episodes", f.eval.episodes, 1, 100000000));
    const std::uint64_t seed = std::uint64_t(args.integer("seed", std::int64_t(f.eval.seed), 0, INT64_MAX));
    const rl::EvalResult e = evaluate_policy_file(f, episodes, seed, mode);
    print_eval(f, e, mode == rl::ActMode::Stochastic ? "stochastic" : "deterministic", seed, env_steps,
               args.flag("json"), changed);
    return 0;
}

int cmd_export(int argc, char** argv, int first) {
    Args args("export",
              {{"checkpoint", "PATH", "a checkpoint file (DIR/checkpoints/latest.bin)"},
               {"policy", "FILE", "a policy file (hsac export) to convert instead"},
               {"out", "FILE", "the file to write"},
               {"format", "F",
                "hsac (nn/policy_file.h: hsac eval --policy and the C API) or onnx (the deterministic actor "
                "as an ONNX opset-13 graph, checked by onnx's checker)",
                "hsac"},
               {"json", "", "print one JSON object as the last line"}},
              argc, argv, first);
    if (args.help()) {
        std::printf("%s",
                    args.usage("Writes a run's policy alone (nn/policy_file.h): the env's name, observation\n"
                               "size, action space with bounds, network shape and actor parameters, with\n"
                               "the run's final-evaluation protocol; versioned and checksummed. hsac eval\n"
                               "--policy FILE evaluates it without a trainer, and include/hsac/policy.h\n"
                               "loads it in a game. --format onnx writes the deterministic actor as an ONNX\n"
                               "graph instead (inputs 'obs' [N, obs]; outputs 'discrete' int64 [N, D],\n"
                               "'normalized' and 'continuous' [N, C]; export/onnx_export.h).")
                        .c_str());
        return 0;
    }
    if (args.has("checkpoint") == args.has("policy"))
        throw UsageError("export: give one of --checkpoint PATH and --policy FILE");
    const std::string fmt = args.str("format", "hsac");
    if (fmt != "hsac" && fmt != "onnx")
        throw UsageError("export --format: '" + clip(fmt) +
                         "' is not a format this build writes (known: hsac, onnx)");
    if (!args.has("out") || args.str("out", "").empty()) throw UsageError("export: --out FILE is required");
    std::int64_t env_steps = -1;
    const std::string out = args.str("out", "");
    const nn::PolicyFile f = args.has("checkpoint")
                                 ? policy_of_checkpoint(args.str("checkpoint", ""), env_steps)
                                 : policy_read(args.str("policy", ""));
    const std::string bytes = fmt == "onnx" ? exporter::policy_to_onnx(f) : nn::policy_file_encode(f);
    run::atomic_write(out, bytes);
    std::printf("%s: %s policy of %s", out.c_str(), fmt.c_str(), f.env.c_str());
    if (env_steps >= 0) std::printf(" after %" PRId64 " env steps", env_steps);
    std::printf(" (%zu parameters, %zu bytes)\n", f.params.size(), bytes.size());
    if (args.flag("json")) {
        nlohmann::json j = {{"out", out},
                            {"format", fmt},
                            {"env", f.env},
                            {"parameters", f.params.size()},
                            {"bytes", bytes.size()}};
        if (env_steps >= 0) j["env_steps"] = env_steps;
        std::printf("%s\n", j.dump().c_str());
    }
    return 0;
}

}  // namespace hsac::apps
