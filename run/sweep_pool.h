// The trainings of `hsac sweep`: one child process per seed running this very binary,
//
//   fork/exec /proc/self/exe train ... --out DIR/seed-S --quiet   (at most --jobs at once)
//     stdout+stderr → DIR/seed-S/train.log (appended to when the seed resumes, so the log keeps its
//     first part); stdin from /dev/null; SIGKILLed if the sweep dies (PR_SET_PDEATHSIG)
//   waitpid, polled every 20 ms so the caller's progress line keeps ticking
//
// and on any exception every running child is killed and reaped before it propagates: orphans
// would keep writing into DIR.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "run/sweep_plan.h"

namespace hsac::run {

// the cores this process may run on (its affinity mask), else hardware_concurrency
int default_jobs();

// the `hsac train` arguments of a seed (after the program name): a fresh training with the
// sweep's preset and --set list, or --resume of its directory
std::vector<std::string> seed_train_args(const SweepSpec& spec, const SweepSeed& s);

struct PoolHooks {
    // a seed's training exited (the waitpid status); sets the seed's new status. Pending trains
    // it again.
    std::function<void(SweepSeed& s, int wait_status)> on_exit;
    // about once a second while trainings run, and after every exit
    std::function<void()> on_progress;
};

// trains every Pending seed, at most spec.jobs at once, in order; returns when none is pending or
// running. A seed that is started is marked Running and ran.
void sweep_pool_run(std::vector<SweepSeed>& seeds, const SweepSpec& spec, const PoolHooks& hooks);

// the last n non-blank lines of a file, each as "  | line" (progress lines split at \r), for a
// failed seed's log
std::string file_tail(const std::string& path, int n);

}  // namespace hsac::run
