// metrics.csv of a run: one row per evaluation (DESIGN.md §4), written by one writer and read back
// through the one CSV reader (run/csv.h), by column name. Columns:
//
//   env_steps, updates, wall_s, eval_return_mean, eval_return_std,
//   eval_goal_rate        always present; empty when the env has no success metric
//   eval_length_mean, train_return_mean, alpha_d, alpha_c, entropy_d, entropy_c,
//   target_entropy_d      H̄_d of the last update (annealed with entropy_anneal_updates), summed over
//                         discrete components like entropy_d
//   (alpha_d, entropy_d and target_entropy_d are empty without a discrete component: Pendulum)
//   target_entropy_c      H̄_c, averaged over the continuous temperatures
//   critic_loss, actor_loss, q_mean, env_steps_per_s, updates_per_s,
//   freq_<k>              the share of training actions that chose discrete action k; with several
//                         discrete components freq_<i>_<k>, component-major
//   log_std_<h>           mean bounded log-std of continuous head h (freq_ and log_std_ are empty in
//                         a distributed run: the actors choose the actions)
//   total_env_steps, total_episodes   the budgets the row was trained under (a resume may raise them)
//   actors_live, actor_lag_mean, actor_lag_max   only in a distributed run (hsac train --distributed):
//                         the actor ranks still in the run, and how stale the policy copies they
//                         acted with were over the rows consumed since the previous row (learner
//                         updates between the copy and the consumption; empty when none came)
//
// Each row is rewritten atomically with the whole file (a crash never leaves half a row), and a
// resumed run keeps the rows up to its checkpoint's env steps, so its file reads as one run's.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "rl/trainer.h"
#include "run/csv.h"

namespace hsac::run {

// what decides the columns of a run and the per-run constants some of them hold
struct MetricsSpec {
    std::vector<int> discrete_actions;  // K_i of each discrete component (the freq_ columns)
    int heads = 0;                      // continuous heads (log_std_<h> columns)
    bool has_success = false;           // eval_goal_rate is filled
    double target_entropy_d = 0, target_entropy_c = 0;
    // the learner's temperatures when this process started: the alpha_d/alpha_c of rows written
    // before its first update (whose update statistics are still all zero)
    double start_alpha_d = 0, start_alpha_c = 0;
    // the budgets in force for this process's rows (a resume may raise them: the rows record it)
    std::int64_t total_env_steps = 0, total_episodes = 0;
    bool remote_acting = false;  // a distributed run: the actor columns
};

// the header's column names, in order
std::vector<std::string> metrics_header(const MetricsSpec& spec);

// one row's cells (as wide as the header); throws std::logic_error when m reports more choice
// frequencies or heads than spec has columns for
std::vector<std::string> metrics_row(const MetricsSpec& spec, const rl::TrainMetrics& m);

// the table as file text: header and rows, comma-separated, one line each
std::string metrics_text(const CsvTable& table);

class MetricsWriter {
public:
    // writes nothing until the first append (or resume)
    MetricsWriter(std::string path, MetricsSpec spec);

    // keeps the rows of the file already at the path whose env_steps are at most up_to (the
    // checkpoint a run resumes from), cells matched to this header by column name (a column the
    // file lacks stays empty); no file: nothing is kept. Throws InputError naming the file when
    // it is not a metrics table (no env_steps column, ragged rows).
    void resume(std::int64_t up_to);

    // appends a row for m and rewrites the file
    void append(const rl::TrainMetrics& m);

    // the header and every row so far, the cells as written
    const CsvTable& table() const { return table_; }

private:
    std::string path_;
    MetricsSpec spec_;
    CsvTable table_;
};

}  // namespace hsac::run
