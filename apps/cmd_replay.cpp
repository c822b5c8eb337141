// `hsac replay`: replays recorded trajectories of the original Python environments through our ports
// and compares every step bit for bit (DESIGN.md §4). Exit 0 only when everything matches.
#include <cstdio>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "envs/reference.h"
#include "envs/registry.h"
#include "run/files.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

namespace {

void print_report(const char* label, const envs::ReplayReport& r) {
    std::printf("%s: %ld episodes, %ld steps, %ld mismatches, max |diff| %.17g\n", label, r.episodes, r.steps,
                r.mismatches, r.max_abs_diff);
    if (r.any)
        std::printf("  first mismatch: episode %d, step %d, column %s: expected %.17g, got %.17g\n",
                    r.first.episode, r.first.step, r.first.column.c_str(), r.first.expected, r.first.got);
}

nlohmann::json report_json(const envs::ReplayReport& r) {
    nlohmann::json j = {{"steps", r.steps},
                        {"episodes", r.episodes},
                        {"mismatches", r.mismatches},
                        {"max_abs_diff", r.max_abs_diff}};
    if (r.any)
        j["first_mismatch"] = {{"episode", r.first.episode},
                               {"step", r.first.step},
                               {"column", r.first.column},
                               {"expected", r.first.expected},
                               {"got", r.first.got}};
    else
        j["first_mismatch"] = nullptr;
    return j;
}

}  // namespace

int cmd_replay(int argc, char** argv, int first) {
    Args args("replay",
              {{"env", "NAME", "platform or goal", ""},
               {"traj", "FILE", "trajectory file (reference/README.md format), e.g. platform_traj.csv", ""},
               {"episodes", "FILE", "its episodes file, e.g. platform_episodes.csv", ""},
               {"source", "WHAT",
                "random numbers: draws (the recorded ones), seed (regenerated from each episode's mt_key "
                "with MT19937 + numpy legacy) or both",
                "draws"},
               {"json", "", "print one JSON object as the last line"}},
              argc, argv, first);
    if (args.help()) {
        std::printf("%s",
                    args.usage("Replays recorded trajectories of the original Python environments through\n"
                               "our ports and compares every step bit for bit: frames, reward, terminal,\n"
                               "observation (and Goal's MP-DQN features) and internal state; with recorded\n"
                               "draws, every draw of a step must be consumed. Exit 0 only if all match.")
                        .c_str());
        return 0;
    }
    const std::string env = args.str("env", "");
    std::string known;
    for (const envs::EnvInfo* e : envs::env_registry())
        if (e->reference) known += (known.empty() ? "" : ", ") + std::string(e->name);
    const envs::EnvInfo* info = envs::env_find(env);
    if (!info || !info->reference)
        throw UsageError("replay: --env must be one with recorded trajectories (" + known + ")");
    if (!args.has("traj")) throw UsageError("replay: --traj FILE is required");
    if (!args.has("episodes")) throw UsageError("replay: --episodes FILE is required");
    for (const char* flag : {"traj", "episodes"})
        if (run::is_directory(args.str(flag, "")))
            throw UsageError(std::string("replay --") + flag + " '" + args.str(flag, "") +
                             "': is a directory, not a file");
    const std::string source = args.str("source", "draws");
    if (source != "draws" && source != "seed" && source != "both")
        throw UsageError("replay: --source must be draws, seed or both");
    const bool json = args.flag("json");

    envs::Reference ref;
    try {
        ref = envs::load_reference(*info->reference, args.str("traj", ""), args.str("episodes", ""));
    } catch (const envs::ReferenceError& e) {
        throw UsageError(std::string("replay: ") + e.what());
    }

    nlohmann::json out = {{"env", env}, {"source", source}};
    envs::ReplayReport total;
    auto run = [&](envs::ReplaySource s, const char* label) {
        const envs::ReplayReport r = envs::replay_reference(ref, s);
        print_report(label, r);
        out[label] = report_json(r);
        // the headline numbers cover every replay that ran (steps and episodes count once)
        total.steps = r.steps;
        total.episodes = r.episodes;
        total.mismatches += r.mismatches;
        if (r.max_abs_diff > total.max_abs_diff) total.max_abs_diff = r.max_abs_diff;
    };
    if (source == "draws" || source == "both") run(envs::ReplaySource::Draws, "draws");
    if (source == "seed" || source == "both") run(envs::ReplaySource::MtKey, "seed");
    const bool ok = total.mismatches == 0;
    std::printf("%s: %s\n", env.c_str(), ok ? "every step matches bit for bit" : "MISMATCH");
    out["steps"] = total.steps;
    out["episodes"] = total.episodes;
    out["mismatches"] = total.mismatches;
    out["max_abs_diff"] = total.max_abs_diff;
    if (json) std::printf("%s\n", out.dump().c_str());
    return ok ? 0 : 1;
}

}  // namespace hsac::apps
