// apps/'s side of the run library (run/): a RunConfig in and out of checkpoint files, and what the
// run library needs to know about a run (its metrics columns, its summary header), read from the
// configuration, the env registry and the learner.
#pragma once

#include <memory>
#include <string>

#include "apps/train_config.h"
#include "rl/learner.h"
#include "rl/trainer.h"
#include "run/metrics.h"
#include "run/summary.h"

namespace hsac::apps {

// the trainer of a configuration, on training envs from the registry (evaluations on fresh ones)
std::unique_ptr<rl::Trainer> trainer_create(const RunConfig& cfg);
// the same on another training batch (hsac train --distributed: the MPI actors); evaluation envs
// are made here as always
std::unique_ptr<rl::Trainer> trainer_create(const RunConfig& cfg, std::unique_ptr<rl::BatchEnv> env);

// a checkpoint of this configuration and trainer state (file bytes)
std::string checkpoint_blob(const RunConfig& cfg, const std::string& trainer_state);

// the same for the trainer's state now, written in place (no copy of the replay)
std::string checkpoint_blob(const RunConfig& cfg, const rl::Trainer& trainer);

// the configuration in a checkpoint file, finalised; its trainer state in trainer_state. Refuses
// (UsageError naming the file) an unreadable or damaged file and a configuration this build
// does not accept.
RunConfig checkpoint_load(const std::string& path, std::string& trainer_state);

// a configuration from its config.json text (env, preset, then the keys), finalised; UsageError
// prefixed by `what` when it is not one this build accepts
RunConfig config_from_text(const std::string& text, const std::string& what);

// the metrics.csv columns of a run, and the learner's constants they hold (its entropy targets,
// its temperatures now: call it before training)
run::MetricsSpec metrics_spec(const RunConfig& cfg, const rl::Learner& learner);

// the summary.json header of a run
run::RunInfo run_info(const RunConfig& cfg);

}  // namespace hsac::apps
