// `hsac sweep` under mpirun: seeds spread over ranks (DESIGN.md §4). Design note:
//
//   rank 0 (the coordinator)                          rank r > 0 (a worker)
//   claims DIR, plans the seeds (run/sweep_plan.h)     waits for go / abort
//   go ─────────────────────────────────────────────► checks DIR/sweep_config.json is the one rank 0
//                                                      wrote (DIR must be on a filesystem every rank
//   ◄───────────────────────────── hello {jobs, host}  sees), replies with its slots (--jobs there)
//   trains seeds itself (run::SeedPool, --jobs), and
//   hands the next Pending seed to any rank with a
//   free slot: assign {k, seed, resume} ────────────► hsac train in its own run::SeedPool
//   ◄─────────────────────────── result {k, status}   when that training exits (waitpid status)
//   seed_finish reads DIR/seed-S as for a local seed,
//   so sweep.json, table.md and curve.svg are written
//   by rank 0 alone, the same as without MPI
//   stop (all done) ────────────────────────────────► exits 0
//
// - Heartbeats both ways every second. A worker silent for rank_timeout_s is lost: its seeds are
//   planned again from what they left (a checkpoint is resumed) and go to other ranks. A worker whose
//   coordinator is silent that long kills its trainings and exits. For the job itself to outlive a
//   dead rank, launch with `mpirun --enable-recovery` (without it mpirun ends every rank).
// - A seed whose training was killed by a signal on one rank (the machine's OOM killer, say) is
//   retried once on another rank; a training that exits with an error fails as it would without MPI,
//   since it would fail the same way anywhere.
// - The numbers do not depend on the ranks: each seed's training is deterministic and its directory
//   is the same, so `mpirun -n R hsac sweep` writes the sweep.json of a single-process sweep.
#pragma once

#include <string>
#include <vector>

#include "run/sweep_plan.h"
#include "run/sweep_pool.h"

#include "dist/world.h"

namespace hsac::dist {

// a rank as its hello described it
struct RankInfo {
    int slots = 0;  // trainings at once there (its --jobs)
    std::string host;
};

// rank 0, after the plan: starts the workers and learns their slots (entry 0: rank 0's own);
// run::InputError (after telling every worker to stop) when one cannot see DIR or never answers
std::vector<RankInfo> sweep_start_workers(const World& w, const run::SweepSpec& spec, double rank_timeout_s);

// rank 0 could not start the sweep (its error is reported there): every worker exits
void sweep_abort_workers(const World& w);

// rank 0: trains every Pending seed on all ranks (the hooks as in run::sweep_pool_run), then tells
// the workers to stop
void sweep_coordinate(std::vector<run::SweepSeed>& seeds, const run::SweepSpec& spec,
                      const run::PoolHooks& hooks, const World& w, const std::vector<RankInfo>& ranks,
                      double rank_timeout_s);

// ranks > 0: the worker's loop; returns the process exit code (0 after stop, 2 after an abort, 1
// when rank 0 fell silent)
int sweep_work(const run::SweepSpec& spec, const World& w, double rank_timeout_s);

}  // namespace hsac::dist
