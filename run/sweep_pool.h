// The trainings of `hsac sweep`: one child process per seed running this very binary,
//
//   fork/exec /proc/self/exe train ... --out DIR/seed-S --quiet   (at most --jobs at once; without an
//     MPI launcher's OMPI_/PMI_/PMIX_ variables: a training is never a rank of the sweep's job)
//     stdout+stderr → DIR/seed-S/train.log (appended to when the seed resumes, so the log keeps its
//     first part); stdin from /dev/null; SIGKILLed if the sweep dies (PR_SET_PDEATHSIG)
//   waitpid, polled every 20 ms so the caller's progress line keeps ticking
//
// and on any exception every running child is killed and reaped before it propagates: orphans
// would keep writing into DIR.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "run/sweep_plan.h"

#include <sys/types.h>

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

// the child trainings of one process, started and reaped one at a time (sweep_pool_run's loop, and
// each rank of an MPI sweep, dist/sweep_mpi.h). A seed must stay at its address while it runs. The
// destructor kills and reaps every child still running: orphans would keep writing into DIR.
class SeedPool {
public:
    explicit SeedPool(const SweepSpec& spec);
    ~SeedPool();
    SeedPool(const SeedPool&) = delete;
    SeedPool& operator=(const SeedPool&) = delete;

    int running() const { return static_cast<int>(children_.size()); }

    // starts `hsac train` for s (seed_train_args): s becomes Running and ran, s.pid its child
    void start(SweepSeed& s);
    // a child that has exited, without waiting: its seed (pid reset to -1) and waitpid status, or
    // nullptr when none has
    SweepSeed* reap(int& wait_status);
    // kills and reaps every running child; their seeds are left Running
    void kill_all();

private:
    const SweepSpec& spec_;
    int devnull_ = -1;
    std::vector<std::string> env_;  // the trainings' environment (no MPI launcher variables)
    std::map<pid_t, SweepSeed*> children_;
};

// trains every Pending seed, at most spec.jobs at once, in order; returns when none is pending or
// running. A seed that is started is marked Running and ran.
void sweep_pool_run(std::vector<SweepSeed>& seeds, const SweepSpec& spec, const PoolHooks& hooks);

// the last n non-blank lines of a file, each as "  | line" (progress lines split at \r), for a
// failed seed's log
std::string file_tail(const std::string& path, int n);

}  // namespace hsac::run
