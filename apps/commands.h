// The `hsac` subcommands. Each takes the whole argv and the index of its first own argument, and
// returns the process exit code; usage errors are thrown as UsageError (exit 2).
#pragma once

namespace hsac::apps {

int cmd_bench(int argc, char** argv, int first);
int cmd_train(int argc, char** argv, int first);
int cmd_eval(int argc, char** argv, int first);
int cmd_export(int argc, char** argv, int first);
int cmd_replay(int argc, char** argv, int first);
int cmd_toy(int argc, char** argv, int first);
int cmd_sweep(int argc, char** argv, int first);
int cmd_plot(int argc, char** argv, int first);
int cmd_rollout(int argc, char** argv, int first);

}  // namespace hsac::apps
