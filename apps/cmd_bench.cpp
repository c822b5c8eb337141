// `hsac bench <what>`: throughput measurements. Each benchmark lives in its own bench_*.cpp.
#include <cstdio>
#include <cstring>

#include "apps/bench.h"
#include "apps/cli.h"
#include "apps/commands.h"

namespace hsac::apps {

namespace {

struct Bench {
    const char* name;
    const char* summary;
    int (*run)(int argc, char** argv, int first);
};

constexpr Bench kBenches[] = {
    {"dense", "dense layer forward/backward: ours vs Eigen, OpenBLAS, libxsmm (GFLOP/s)", bench_dense},
    {"env", "environment steps/s with random actions, any registered env (batched, threaded)", bench_env},
    {"act", "single-state action selection latency: deterministic and stochastic (us per call)", bench_act},
    {"update", "learner updates/s, GFLOP/s and % of peak (critic + actor + temperatures + Polyak)",
     bench_update},
    {"mpi", "per-message cost of the MPI actors' protocol, under mpirun -n 2 (us per message, MB/s)",
     bench_mpi},
};

}  // namespace

int cmd_bench(int argc, char** argv, int first) {
    if (first >= argc || std::strcmp(argv[first], "--help") == 0 || std::strcmp(argv[first], "-h") == 0) {
        std::printf("usage: hsac bench <what> [options]\n\nbenchmarks:\n");
        for (const auto& b : kBenches) std::printf("  %-8s %s\n", b.name, b.summary);
        std::printf("\n'hsac bench <what> --help' lists each benchmark's options.\n");
        return first >= argc ? 2 : 0;
    }
    for (const auto& b : kBenches)
        if (std::strcmp(argv[first], b.name) == 0) return b.run(argc, argv, first + 1);
    throw UsageError(std::string("bench: unknown benchmark '") + argv[first] + "' (see hsac bench --help)");
}

}  // namespace hsac::apps
