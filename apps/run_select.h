// Model selection for `hsac train` (config keys select_paths, select_first, select_from): at every
// evaluation from env step select_from on, and always at the final one, the current policy drives a
// validation set of the env suite's generated items (drive: paths A..B past the training pool, never
// the held-out test paths), deterministically, and the policy with the best suite value
// (EnvSuite::select_key; drive: completion_rate; a tie goes to the later) is the run's policy.
//
//   DIR/select.csv               one row per selecting evaluation: env_steps, the suite's summary
//                                values, policy (fnv1a64 of the policy file's bytes), best (0/1),
//                                seconds (its wall time)
//   DIR/selected/<env_steps>.bin the policy file of every row that was the best when it was driven
//   DIR/selected.bin             the best so far (a second name of its numbered file)
//
// A run resumed from a checkpoint at step K keeps the rows up to K and rewrites the rest, as
// metrics.csv does; the best of the kept rows is read back from its numbered file, checked against
// its row's hash and named selected.bin again, so a resumed run selects the policy an uninterrupted
// one selects (the bytes too, unless final_eval_episodes changed on resume: the file records it).
#pragma once

#include <cstdint>
#include <string>

#include "apps/train_config.h"
#include "nn/policy_file.h"
#include "rl/trainer.h"
#include "run/csv.h"

namespace hsac::apps {

class Selector {
public:
    Selector(const RunConfig& cfg, const std::string& dir);

    bool on() const { return cfg_.select_paths > 0; }

    // the validation selector, "A-B"
    const std::string& which() const { return which_; }

    // a resumed run's rows up to env step up_to; run::InputError (exit 2) naming the file when
    // select.csv or the best row's policy file is unreadable or does not match its row
    void resume(std::int64_t up_to);

    // at an evaluation (the trainer between ticks): drives the validation set when env_steps has
    // reached select_from or it is the final one, appends the row, keeps the policy when it is the
    // best so far; returns whether it drove
    bool evaluate(rl::Trainer& trainer, std::int64_t env_steps, bool final);

    bool has_best() const { return best_steps_ >= 0; }

    std::int64_t best_steps() const { return best_steps_; }

    double best_value() const { return best_value_; }

    double last_value() const { return last_value_; }

    const nn::PolicyFile& best() const { return best_; }

    double seconds() const { return seconds_; }  // wall time spent driving the validation set, all rows

    // the numbered policy file of a row's env steps
    std::string policy_path(std::int64_t env_steps) const;

private:
    const RunConfig& cfg_;
    std::string dir_, which_, key_;
    run::CsvTable table_;
    nn::PolicyFile best_;
    std::int64_t best_steps_ = -1;
    double best_value_ = 0, last_value_ = 0, seconds_ = 0;
};

}  // namespace hsac::apps
