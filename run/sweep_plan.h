// Planning `hsac sweep`: the seed list, the sweep directory's compatibility with this invocation,
// and what each seed directory needs. Design note:
//
//   validate everything (seed list, DIR/sweep_config.json) before anything starts
//   classify DIR/seed-S:  summary.json of a met budget with the final evaluation → Done
//                         checkpoints/latest.bin, budget not met (no summary, or
//                         that of a --stop-at part)                → Resume (hsac train --resume)
//                         anything else                            → Fresh (removed, trained afresh)
//   after a seed's training exits (seed_finish): Done, Failed, or — a resume from the final
//   checkpoint (killed between it and summary.json), which has no evaluation to report — trained
//   again from the start, once
//
// Same configuration or refusal: DIR/sweep_config.json keeps env, preset, protocol, the --set list
// and the resolved configuration (keys that do not change results — threads, checkpoint_every —
// aside); a rerun that resolves differently is refused naming the differences, so seeds of two
// configurations are never mixed. DIR/.sweep.lock (run/dir_lock.h) refuses a second sweep in DIR.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rl/trainer.h"
#include "run/dir_lock.h"

#include <nlohmann/json.hpp>

namespace hsac::run {

// a published result shown beside the sweep's (the env registry's rows)
struct PaperRow {
    std::string agent;
    double mean = 0, ci95 = 0;
};

// a sweep, resolved by apps/ from its flags before anything runs
struct SweepSpec {
    std::string env, preset, protocol;
    std::string dir;                      // DIR: DIR/seed-S per seed
    std::string metric;                   // the summary key reported: eval_goal_rate or eval_return_mean
    std::string metric_label;             // its name in texts: the env's success metric, or "return"
    std::string success_label;            // the env's success metric, empty when it has none
    std::string seeds_spec;               // as given to --seeds
    int jobs = 1;                         // trainings at once
    int threads = 1;                      // worker threads of each training
    std::vector<std::string> child_sets;  // KEY=VALUE for `hsac train --set` of a fresh seed
    nlohmann::json settings;    // what sweep_config.json holds: env, preset, protocol, protocol_sets,
                                // sets and the resolved config (without its seed)
    rl::TrainerConfig trainer;  // the resolved budget every seed trains to
    std::vector<PaperRow> paper;
    // every key's built-in default (a config of no preset and no sets): a key that a directory's
    // older sweep_config.json lacks is the same configuration when its value now is this default
    nlohmann::json config_defaults = nlohmann::json::object();
};

enum class SeedStatus { Pending, Running, Done, Failed };

struct SweepSeed {
    std::uint64_t seed = 0;
    std::string dir;  // DIR/seed-S
    SeedStatus status = SeedStatus::Pending;
    bool resume = false;   // a checkpoint without a complete summary: hsac train --resume
    bool retried = false;  // trained again after a resume that had no final evaluation
    bool ran = false;      // trained (or resumed) by this invocation
    nlohmann::json summary;
    std::string failure;  // why it failed, for sweep.json
    int pid = -1;         // its training while it runs
};

// seeds from "0-29", "0,3,5" or "0-4,10" (ranges inclusive, in the order written); throws
// InputError naming the bad item for empty items, non-integers, negative numbers, reversed
// ranges, seeds listed twice, or more than 100,000 seeds
std::vector<std::uint64_t> seed_spec_parse(const std::string& spec);

// the summary says the training budget was met (rl::Trainer::finished)
bool summary_trained(const nlohmann::json& summary, const rl::TrainerConfig& t);

// ... and holds the final evaluation the sweep reports. A `--stop-at` part has a summary too, and
// a run resumed from its final checkpoint has none of its evaluation in the summary.
bool summary_complete(const nlohmann::json& summary, const rl::TrainerConfig& t, const std::string& metric);

enum class SeedPlan { Done, Resume, Fresh };

// what a seed directory with this summary (null: none) and checkpoint needs
SeedPlan seed_classify(const nlohmann::json& summary, bool has_checkpoint, const rl::TrainerConfig& t,
                       const std::string& metric);

// the resolved configuration that decides what a seed computes (no seed, no neutral keys)
nlohmann::json sweep_comparable_config(const nlohmann::json& config);

// refuses (InputError) DIR/sweep_config.json at path written for another configuration than
// `now` (a settings object), naming every difference, or one that cannot be read. A key on one side
// only (written by a binary that did not have it yet) differs only when its value is not the key's
// entry in defaults.
void sweep_config_check(const std::string& path, const nlohmann::json& now,
                        const nlohmann::json& defaults = nlohmann::json::object());

// the sweep directory before anything is written: its sweep_config.json matches spec.settings,
// or it has none and holds no seed directories (InputError otherwise); then creates DIR, takes
// its lock (InputError naming DIR when another sweep holds it) and writes sweep_config.json if it
// is new
void sweep_dir_claim(const SweepSpec& spec, DirLock& lock);

// one seed's directory classified (seed_classify): Done with its summary, Pending with resume set,
// or Pending with its leftover directory removed (Fresh). Also re-plans a seed whose training was
// lost with its rank (dist/), from what that training left.
SweepSeed seed_plan(const SweepSpec& spec, std::uint64_t seed);

// every seed's directory classified (seed_plan)
std::vector<SweepSeed> sweep_plan(const SweepSpec& spec, const std::vector<std::uint64_t>& seeds);

// a seed's training exited with `wait_status` (waitpid): reads its summary and sets the seed Done
// or Failed (with the reason), or — a resume that had no final evaluation, the first time —
// removes its directory and sets it Pending to train afresh. Returns true in that last case.
bool seed_finish(SweepSeed& s, const SweepSpec& spec, int wait_status);

// "exit code 3", "killed by signal Killed", ...
std::string exit_text(int wait_status);

}  // namespace hsac::run
