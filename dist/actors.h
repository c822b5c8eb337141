// Distributed experience collection (issue 20, part 1): `mpirun -n R hsac train --distributed`.
// Rank 0 is the learner: the trainer graph, replay ring and learner of rl/trainer.h, whose env
// batch is RemoteActors (a BatchEnv that acts itself). Ranks 1..R−1 are actors: each steps its
// share of the num_envs envs with its own copy of the policy. Design note:
//
//   rank 0, tick t (act_and_step, beside learn(t))          actor r
//   credit {t−1, warm-up, params if ≥ M updates newer} ──►  queues it: applies it before its tick
//                                                           t + K (K = max_lag) in deterministic
//                                                           mode, on arrival otherwise
//                                                           computes tick τ once it holds credit
//                                                           τ − K − 1 (at most K + 1 ticks ahead):
//                                                           acts (uniform in warm-up), steps, sends
//   rows of tick t, rank order ◄─────────────────────────  {τ, version acted with, actions,
//                                                            log-probabilities, step outputs}
//
// - Determinism: an actor's tick τ acts with the parameters of the newest credit ≤ τ − K − 1 that
//   carried some, and its draws come from counter-based streams of (seed, rank), its envs from
//   (seed, rank); the learner reads the actors in rank order. So with --deterministic a run gives
//   the same bits for the same R, seed and config at any timing. Without it, parameters are applied
//   as they arrive (fresher, not reproducible). Results differ from the single-process trainer's
//   (other acting streams and env seeds).
// - Arrival order: without --deterministic the learner consumes, each tick, the rows of every actor
//   whose rows have come (it waits only for the first); the others' rows are idle that tick (not
//   live: no step, they keep their observation) and are consumed at a later tick. Credits are per
//   actor (its rows consumed up to its own tick), so a slow actor never stalls the others and a
//   fast one never runs more than K + 1 of its ticks ahead. An actor is dropped there when neither
//   rows nor a heartbeat (a second, while it waits) came for timeout_s.
// - Bounded staleness: the parameters acted with are at most K + 1 ticks plus M updates old; each
//   row batch carries the update count it was acted with, and the lag (the learner's update count
//   when it consumed the batch minus that one) goes to metrics.csv (BatchEnv::take_acting_lag).
// - A lost actor: when the learner has waited timeout_s for an actor's rows, it drops that actor
//   with a message and its rows are not live from then on (rl::ActingIO::live): the run continues on
//   the others (launch with mpirun --enable-recovery, or mpirun ends every rank); with none left
//   the run stops with an error. An actor whose learner is silent for 3 × timeout_s + 60 s (it may
//   be waiting out a lost actor, or evaluating) stops.
// - Checkpoints: the learner's env state (rl::kEnvStateRemoteMagic) holds each actor's state — its
//   envs, acting stream, policy copy, tick and the credits it holds — taken on a query after its
//   tick t + K (t: the learner's last tick; deterministic mode, so the blob is the same at any
//   timing; t ≥ 0: checkpoints follow ticks) or at once (otherwise), and the rows it posted up to
//   then, which a resumed learner consumes first. `mpirun -n R hsac train --distributed --resume DIR` (same
//   R, K, M and mode) sends each actor its state back: a deterministic run resumed is the uninterrupted run's
//   bits. An actor lost before the checkpoint stays lost (its rank idles until the end). hsac eval and export
//   read such checkpoints with envs of their own.
// - Startup: the actors take the run's configuration and the --distributed settings from rank 0
//   (send_run_config), send their first observations, and wait for a go (a fresh run's first
//   tick), their saved state, or a park (lost before the checkpoint).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "rl/trainer.h"

#include "dist/world.h"

namespace hsac::dist {

struct ActorsConfig {
    int max_lag = 0;                  // K: ticks an actor may run ahead of the learner (0: lock-step)
    std::int64_t snapshot_every = 1;  // M: updates between the parameter copies sent to actors
    bool deterministic = true;
    double timeout_s = 30;  // an actor the learner has waited on this long is dropped
};

// the env share of rank r (1..R−1) of num_envs envs: [first, first + count)
struct EnvShare {
    int first = 0, count = 0;
};

EnvShare actor_share(int num_envs, int actors, int rank);

// the seed of rank r's envs and acting streams (distinct per rank, never a training seed's own)
std::uint64_t actor_seed(std::uint64_t seed, int rank);

// rank 0: the trainer's env batch, its envs on ranks 1..R−1 (InputError when num_envs < R − 1)
std::unique_ptr<rl::BatchEnv> remote_actors(const World& w, const rl::LearnerConfig& lcfg,
                                            const rl::TrainerConfig& tcfg, int max_episode_steps,
                                            const ActorsConfig& c);

// ranks > 0: steps this rank's share with the learner's parameters until rank 0 says stop; returns
// the exit code (1 when rank 0 fell silent)
int actor_run(const World& w, const rl::LearnerConfig& lcfg, const rl::TrainerConfig& tcfg,
              const rl::EnvFactory& make_env, const ActorsConfig& c);

// the bytes of one rows message of an actor with n envs, and of a credit that carries the actor's
// parameters (the snapshot an actor is sent), for the learner configuration lcfg
std::size_t actor_rows_bytes(const rl::LearnerConfig& lcfg, int n);
std::size_t actor_credit_bytes(const rl::LearnerConfig& lcfg, bool with_params);

// rank 0: the run's configuration (apps/: config.json's object and the --distributed settings, as
// JSON text) to every actor; actors: it, or nothing after timeout_s
void send_run_config(const World& w, const std::string& text);
std::optional<std::string> receive_run_config(const World& w, double timeout_s);

}  // namespace hsac::dist
