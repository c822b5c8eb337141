// The measured constants of docs/DISTRIBUTED.md's throughput model (`mpirun -n 2 hsac bench mpi`):
// what one message of the actors' protocol costs between two ranks, on whatever transport MPI
// picked for them (shared memory on one machine, the network across machines). Design note:
//
//   latency   ping-pong of a message of the size, rank 0 ↔ rank 1: half the round trip (blocking
//             sends, busy polls: the transport's cost, not the actors' back-off)
//   ingest    rank 1 posts `count` messages back to back, rank 0 polls them in: the time per
//             message on rank 0 from the first to the last (the learner reading rows)
//   post      rank 0 posts `count` messages, progresses until all have gone and rank 1 has said
//             it holds them: the time per message (the learner sending credits and snapshots)
//
// Each is timed `reps` times; the result holds each one's median and range, and the bytes per
// second the ingest and post medians give. Ranks above 1 wait.
#pragma once

#include <cstddef>
#include <vector>

#include "dist/world.h"

namespace hsac::dist {

struct Spread {
    double median = 0, lo = 0, hi = 0;
};

struct MessageCost {
    std::size_t bytes = 0;
    Spread latency_us, ingest_us, post_us;  // per message
    double ingest_mb_s = 0, post_mb_s = 0;  // bytes / median time (MB = 10^6 bytes)
};

// on rank 0 the costs of each size (empty on the others); needs at least 2 ranks
std::vector<MessageCost> message_costs(const World& w, const std::vector<std::size_t>& sizes, int reps,
                                       int count);

}  // namespace hsac::dist
