#include "apps/run_select.h"

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "apps/env_adapter.h"
#include "apps/policy_eval.h"
#include "nn/blob.h"
#include "rl/clock.h"
#include "run/files.h"
#include "run/input_error.h"
#include "run/metrics.h"

namespace hsac::apps {

namespace {

using rl::now_s;

std::string hex64(std::uint64_t v) {
    char b[24];
    std::snprintf(b, sizeof b, "%016" PRIx64, v);
    return b;
}

// exact: a resumed run compares its rows with the values it drives again
std::string cell(double v) {
    if (std::isnan(v)) return "";
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    return b;
}

// a NaN value is never the best
bool at_least(double v, double best, bool have) {
    return !std::isnan(v) && (!have || v >= best);
}

}  // namespace

Selector::Selector(const RunConfig& cfg, const std::string& dir) : cfg_(cfg), dir_(dir) {
    if (!on()) return;
    which_ = std::to_string(cfg.select_first) + "-" + std::to_string(cfg.select_first + cfg.select_paths - 1);
    key_ = env_info(cfg.env).suite->select_key;
}

std::string Selector::policy_path(std::int64_t env_steps) const {
    return dir_ + "/selected/" + std::to_string(env_steps) + ".bin";
}

void Selector::resume(std::int64_t up_to) {
    table_ = {};
    best_steps_ = -1;
    const std::string path = dir_ + "/select.csv";
    if (!on() || !run::path_exists(path)) return;
    std::vector<double> steps, values, best, secs;
    int policy_col = -1;
    try {
        table_ = run::csv_read(path);
        steps = table_.numbers("env_steps");
        values = table_.numbers(key_);
        best = table_.numbers("best");
        secs = table_.numbers("seconds");
        policy_col = table_.column("policy");
        if (policy_col < 0) throw std::runtime_error(path + ": no column 'policy'");
    } catch (const std::runtime_error& e) {
        throw run::InputError(std::string("cannot resume model selection: ") + e.what());
    }
    std::vector<std::vector<std::string>> kept;
    std::string want_hash;
    for (std::size_t r = 0; r < table_.rows.size(); r++) {
        // rows after the checkpoint are driven and written again
        if (!(steps[r] <= double(up_to))) continue;
        kept.push_back(table_.rows[r]);
        last_value_ = values[r];
        seconds_ += secs[r];
        if (best[r] == 1 && at_least(values[r], best_value_, has_best())) {
            best_steps_ = std::int64_t(steps[r]);
            best_value_ = values[r];
            want_hash = table_.rows[r][std::size_t(policy_col)];
        }
    }
    table_.rows = std::move(kept);
    const std::string current = dir_ + "/selected.bin";
    if (!has_best()) {
        // a best of a row after the checkpoint is driven again, or not at all
        if (run::path_exists(current) && std::remove(current.c_str()) != 0)
            throw std::runtime_error("cannot remove '" + current + "'");
        return;
    }
    const std::string file = policy_path(best_steps_);
    std::string bytes;
    try {
        bytes = run::read_file(file, nn::kPolicyMaxBytes);
        if (hex64(nn::fnv1a64(bytes)) != want_hash)
            throw std::runtime_error("its hash is not the one select.csv records for env step " +
                                     std::to_string(best_steps_));
        best_ = nn::policy_file_decode(bytes, "policy file '" + file + "'");
    } catch (const std::runtime_error& e) {
        throw run::InputError("cannot resume model selection: '" + file + "': " + e.what());
    }
    // selected.bin may name a best of a row after the checkpoint: the kept best again
    if (!run::atomic_link(file, current)) run::atomic_write(current, bytes);
}

bool Selector::evaluate(rl::Trainer& trainer, std::int64_t env_steps, bool final) {
    if (!on() || (env_steps < cfg_.select_from && !final)) return false;
    const double t0 = now_s();
    nn::PolicyFile f = policy_of_trainer(cfg_, trainer);
    const envs::EnvSuiteReport rep = suite_run(f, which_, "model selection (select_paths)");
    double v = std::nan("");
    for (const auto& [k, x] : rep.summary)
        if (k == key_) v = x;
    const bool is_best = at_least(v, best_value_, has_best());
    const std::string bytes = nn::policy_file_encode(f);
    if (table_.header.empty()) {
        table_.header = {"env_steps"};
        for (const auto& [k, x] : rep.summary) table_.header.push_back(k);
        table_.header.insert(table_.header.end(), {"policy", "best", "seconds"});
    }
    std::vector<std::string> row(table_.header.size());
    row[0] = std::to_string(env_steps);
    for (const auto& [k, x] : rep.summary) {
        const int c = table_.column(k);
        if (c >= 0) row[std::size_t(c)] = cell(x);
    }
    row[std::size_t(table_.column("policy"))] = hex64(nn::fnv1a64(bytes));
    row[std::size_t(table_.column("best"))] = is_best ? "1" : "0";
    if (is_best) {
        // the numbered file first: select.csv never names a best whose file is missing
        run::make_dirs(dir_ + "/selected");
        const std::string file = policy_path(env_steps);
        run::atomic_write(file, bytes);
        if (!run::atomic_link(file, dir_ + "/selected.bin")) run::atomic_write(dir_ + "/selected.bin", bytes);
        best_ = std::move(f);
        best_steps_ = env_steps;
        best_value_ = v;
    }
    const double took = now_s() - t0;
    row[std::size_t(table_.column("seconds"))] = cell(took);
    table_.rows.push_back(std::move(row));
    run::atomic_write(dir_ + "/select.csv", run::metrics_text(table_));
    last_value_ = v;
    seconds_ += took;
    return true;
}

}  // namespace hsac::apps
