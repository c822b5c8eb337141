// `hsac`: one command, subcommands dispatched from a table (DESIGN.md §4).
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "apps/env_adapter.h"
#include "rl/trainer.h"
#include "run/input_error.h"

namespace {

struct Command {
    const char* name;
    const char* summary;
    int (*run)(int argc, char** argv, int first);
};

constexpr Command kCommands[] = {
    {"train", "train an agent: hsac train --env NAME [--preset ...] [--set k=v ...] (environments below)",
     hsac::apps::cmd_train},
    {"sweep", "one training per seed in parallel, then mean, std, 95% CI: hsac sweep --env NAME --out DIR",
     hsac::apps::cmd_sweep},
    {"eval", "evaluate a run's policy: hsac eval --checkpoint DIR/checkpoints/latest.bin | --policy FILE",
     hsac::apps::cmd_eval},
    {"export", "the policy alone (hsac or ONNX): hsac export --checkpoint PATH --out FILE [--format onnx]",
     hsac::apps::cmd_export},
    {"plot", "a run's panels as SVG (returns, entropies vs targets, temperatures, losses): hsac plot RUN_DIR",
     hsac::apps::cmd_plot},
    {"bench", "measure throughput: bench dense | update | env | act", hsac::apps::cmd_bench},
    {"replay", "replay recorded Platform/Goal trajectories through the ports, bit for bit",
     hsac::apps::cmd_replay},
    {"rollout",
     "a fixed policy's returns and outcomes: hsac rollout --env NAME --policy heuristic|random|noop",
     hsac::apps::cmd_rollout},
    {"toy",
     "fit Gaussian and radial-flow policies to a Gaussian mixture under RKL/FKL/JS (--grid: the figure)",
     hsac::apps::cmd_toy},
};

// to stdout for --help; to stderr when no command was given (a usage error: exit 2)
void print_help(std::FILE* to) {
    std::fprintf(to, "usage: hsac <command> [options]\n\nHybrid Soft Actor-Critic trainer.\n\ncommands:\n");
    for (const auto& c : kCommands) std::fprintf(to, "  %-10s %s\n", c.name, c.summary);
    std::fprintf(to, "\nenvironments:\n%s", hsac::apps::env_help_lines().c_str());
    std::fprintf(to, "\n'hsac <command> --help' describes each command's options.\n");
    std::fprintf(to,
                 "\nexit codes:\n"
                 "  0  success\n"
                 "  1  internal error\n"
                 "  2  usage or input error (a bad flag, config key, value or file; nothing is written)\n"
                 "  3  training diverged (a non-finite loss, Q value or parameter, or a critic loss beyond\n"
                 "     1e20 x reward_scale^2); the diverged state is not checkpointed: the run's newest\n"
                 "     checkpoint is the last good one\n");
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
        print_help(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    for (const auto& c : kCommands) {
        if (std::strcmp(argv[1], c.name) != 0) continue;
        try {
            return c.run(argc, argv, 2);
        } catch (const hsac::run::InputError& e) {  // apps' UsageError too
            std::fprintf(stderr, "hsac: %s\n", e.what());
            return 2;
        } catch (const hsac::rl::DivergenceError& e) {
            // the last good checkpoint's path is the run directory's, which cmd_train knows
            std::fprintf(stderr, "hsac %s: diverged: %s\n", c.name, e.what());
            return 3;
        } catch (const std::exception& e) {
            std::fprintf(stderr, "hsac %s: error: %s\n", c.name, e.what());
            return 1;
        }
    }
    std::fprintf(stderr, "hsac: unknown command '%s' (see hsac --help)\n", argv[1]);
    return 2;
}
