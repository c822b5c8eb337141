// `hsac rollout`: a fixed policy (the env's heuristic controller, uniform random actions or the no-op
// action) over N episodes, with return, length and outcome statistics (envs/rollout.h). The numbers
// the ports are checked against (specs/box2d.md §7.5) come from this.
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "envs/registry.h"
#include "envs/rollout.h"

#include <nlohmann/json.hpp>

namespace hsac::apps {

int cmd_rollout(int argc, char** argv, int first) {
    Args args(
        "rollout",
        {{"env", "NAME", "environment (" + envs::env_names() + ")", envs::env_default().name},
         {"policy", "WHAT", "heuristic (the env's controller), random (uniform actions) or noop",
          "heuristic"},
         {"episodes", "N", "episodes", "1000"},
         {"seed", "S", "seed of the envs' streams (and of the random policy)", "0"},
         {"envs", "N", "environments stepped together (the episodes are spread evenly over them)", "16"},
         {"json", "", "print one JSON object as the last line"}},
        argc, argv, first);
    if (args.help()) {
        std::printf("%s", args.usage("Runs a fixed policy for N episodes and prints the return, length and\n"
                                     "outcome statistics (success, other terminations, time limit).")
                              .c_str());
        return 0;
    }
    const std::string name = args.str("env", envs::env_default().name);
    const envs::EnvInfo* env = envs::env_find(name);
    if (!env)
        throw UsageError("rollout: unknown environment '" + name + "' (known: " + envs::env_names() + ")");
    const std::string pname = args.str("policy", "heuristic");
    envs::RolloutPolicy policy;
    if (!envs::rollout_policy_parse(pname, policy))
        throw UsageError("rollout: --policy '" + pname + "' is not heuristic, random or noop");
    if (policy == envs::RolloutPolicy::Heuristic && !env->heuristic) {
        std::string with;
        for (const envs::EnvInfo* e : envs::env_registry())
            if (e->heuristic) with += (with.empty() ? "" : ", ") + std::string(e->name);
        throw UsageError("rollout: " + name + " has no heuristic controller (envs with one: " + with + ")");
    }
    const long episodes = static_cast<long>(args.integer("episodes", 1000, 1, 100000000));
    const auto seed = static_cast<std::uint64_t>(args.integer("seed", 0, 0, (1ll << 62)));
    const int n = static_cast<int>(args.integer("envs", 16, 1, 4096));
    const envs::RolloutStats s = envs::rollout(*env, policy, episodes, seed, n);
    const char* label = env->success_label ? env->success_label : "success";
    std::printf(
        "%s, %s policy, %ld episodes (seed %llu, %d envs): return %.3f +- %.3f (sd; sem %.3f), "
        "[%.3f, %.3f]; length %.1f +- %.1f; %s %.4f, other terminations %.4f, time limit %.4f\n",
        name.c_str(), pname.c_str(), s.episodes, static_cast<unsigned long long>(seed), n, s.return_mean,
        s.return_std, s.return_std / std::sqrt(double(s.episodes)), s.return_min, s.return_max, s.length_mean,
        s.length_std, label, s.success, s.terminated, s.truncated);
    if (args.flag("json")) {
        const nlohmann::json j = {{"env", name},
                                  {"policy", pname},
                                  {"episodes", s.episodes},
                                  {"seed", seed},
                                  {"envs", n},
                                  {"env_steps", s.steps},
                                  {"return_mean", s.return_mean},
                                  {"return_std", s.return_std},
                                  {"return_min", s.return_min},
                                  {"return_max", s.return_max},
                                  {"length_mean", s.length_mean},
                                  {"length_std", s.length_std},
                                  {"success_label", label},
                                  {"outcome_success", s.success},
                                  {"outcome_terminated", s.terminated},
                                  {"outcome_truncated", s.truncated}};
        std::printf("%s\n", j.dump().c_str());
    }
    return 0;
}

}  // namespace hsac::apps
