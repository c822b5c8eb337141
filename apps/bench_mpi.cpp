// `mpirun -n 2 hsac bench mpi`: what one message of the MPI actors' protocol costs (dist/
// message_bench.h): a credit, a credit with the actor's parameters (a snapshot) and an actor's rows
// message, sized from an env's preset — the constants of docs/DISTRIBUTED.md's throughput model.
#include <cstdio>
#include <string>
#include <vector>

#include "apps/bench.h"
#include "apps/cli.h"
#include "apps/train_config.h"
#include "envs/registry.h"

#include "dist/actors.h"
#include "dist/message_bench.h"
#include "dist/world.h"
#include <nlohmann/json.hpp>

namespace hsac::apps {

int bench_mpi(int argc, char** argv, int first) {
    Args args(
        "bench mpi",
        {{"env", "NAME", envs::env_names(), envs::env_default().name},
         {"preset", "NAME", "the env's preset the message sizes come from", "default"},
         {"actors", "A", "actor ranks the preset's num_envs are shared over (the rows message size)", "1"},
         {"reps", "N", "timed repetitions (median and range reported)", "5"},
         {"count", "N", "messages (or round trips) per repetition", "200"},
         {"json", "", "print one JSON object as the last line"}},
        argc, argv, first);
    if (args.help()) {
        std::printf("%s",
                    args.usage("Per-message cost of the MPI actors' protocol between rank 0 and rank 1\n"
                               "(run it under mpirun -n 2; across two machines for a network): the\n"
                               "latency (half a ping-pong), the learner's ingest time per message\n"
                               "(posted back to back) and its post time per message.")
                        .c_str());
        return 0;
    }
    const std::string env = args.str("env", envs::env_default().name);
    RunConfig cfg = preset_config(env, args.str("preset", "default"));
    config_finalise(cfg);
    const int actors = int(args.integer("actors", 1, 1, 1 << 20));
    const int reps = int(args.integer("reps", 5, 1, 1000)),
              count = int(args.integer("count", 200, 2, 1 << 20));
    const bool json = args.flag("json");
    dist::World world;
    if (world.size() < 2)
        throw UsageError("bench mpi: run it under mpirun with 2 ranks (mpirun -n 2 hsac bench mpi)");
    const int n = (cfg.trainer.num_envs + actors - 1) / actors;

    const struct {
        const char* what;
        std::size_t bytes;
    } sizes[] = {{"credit", dist::actor_credit_bytes(cfg.learner, false)},
                 {"rows", dist::actor_rows_bytes(cfg.learner, n)},
                 {"snapshot", dist::actor_credit_bytes(cfg.learner, true)}};

    std::vector<std::size_t> bytes;
    for (const auto& s : sizes) bytes.push_back(s.bytes);
    const std::vector<dist::MessageCost> costs = dist::message_costs(world, bytes, reps, count);
    if (world.rank() != 0) return 0;
    std::printf("%s / %s: %d envs per actor, ranks on %s; medians of %d reps [range], %d messages each\n",
                env.c_str(), args.str("preset", "default").c_str(), n, world.host().c_str(), reps, count);
    std::printf("%-9s %9s %24s %24s %24s %10s %10s\n", "message", "bytes", "latency us", "ingest us/msg",
                "post us/msg", "ingest MB/s", "post MB/s");
    nlohmann::json j = {{"env", env},          {"preset", args.str("preset", "default")},
                        {"envs_per_actor", n}, {"reps", reps},
                        {"count", count},      {"host", world.host()}};
    const auto cell = [](const dist::Spread& s) {
        char b[64];
        std::snprintf(b, sizeof b, "%.2f [%.2f, %.2f]", s.median, s.lo, s.hi);
        return std::string(b);
    };
    const auto js = [](const dist::Spread& s) {
        return nlohmann::json{{"median", s.median}, {"lo", s.lo}, {"hi", s.hi}};
    };
    for (std::size_t k = 0; k < costs.size(); k++) {
        const dist::MessageCost& c = costs[k];
        std::printf("%-9s %9zu %24s %24s %24s %10.0f %10.0f\n", sizes[k].what, c.bytes,
                    cell(c.latency_us).c_str(), cell(c.ingest_us).c_str(), cell(c.post_us).c_str(),
                    c.ingest_mb_s, c.post_mb_s);
        j[sizes[k].what] = {
            {"bytes", c.bytes},         {"latency_us", js(c.latency_us)}, {"ingest_us", js(c.ingest_us)},
            {"post_us", js(c.post_us)}, {"ingest_mb_s", c.ingest_mb_s},   {"post_mb_s", c.post_mb_s}};
    }
    // without the message's head
    j["rows_bytes_per_transition"] = double(sizes[1].bytes - dist::actor_rows_bytes(cfg.learner, 0)) / n;
    if (json) std::printf("%s\n", j.dump().c_str());
    return 0;
}

}  // namespace hsac::apps
