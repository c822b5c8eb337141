#include "run/sweep_plan.h"

#include <cstring>
#include <filesystem>
#include <map>
#include <set>

#include "run/checkpoint.h"
#include "run/files.h"
#include "run/input_error.h"
#include "run/summary.h"

#include <sys/wait.h>

namespace hsac::run {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

constexpr std::size_t kMaxSeeds = 100000;

// resolved keys that change how a run is executed or saved, not what it computes
const char* const kNeutralKeys[] = {"threads", "checkpoint_every", "checkpoint_every_s"};

std::string json_short(const Json& v) {
    return v.is_null() ? "(none)" : v.dump();
}

std::uint64_t seed_number(const std::string& what, const std::string& s, const std::string& item) {
    if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos)
        throw InputError(what + ": '" + item.substr(0, 80) +
                         "' is not a seed or a range A-B of non-negative integers");
    // digits only: at most 19 of them fit before the comparison below can overflow
    if (s.size() > 19 || std::stoull(s) > (1ULL << 62))
        throw InputError(what + ": seed " + s.substr(0, 80) + " is too large");
    return std::stoull(s);
}

}  // namespace

std::vector<std::uint64_t> seed_spec_parse(const std::string& spec) {
    const std::string what = "sweep --seeds";
    if (spec.empty()) throw InputError(what + ": empty seed list (e.g. 0-29, 0,3,5 or 0-4,10)");
    std::vector<std::uint64_t> out;
    std::set<std::uint64_t> seen;
    std::size_t start = 0;
    while (true) {
        const auto comma = spec.find(',', start);
        const std::string item =
            spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        if (item.empty()) throw InputError(what + ": empty item in '" + spec.substr(0, 80) + "'");
        std::uint64_t lo = 0, hi = 0;
        if (const auto dash = item.find('-'); dash != std::string::npos) {
            lo = seed_number(what, item.substr(0, dash), item);
            hi = seed_number(what, item.substr(dash + 1), item);
            if (hi < lo) throw InputError(what + ": range '" + item.substr(0, 80) + "' runs backwards");
        } else {
            lo = hi = seed_number(what, item, item);
        }
        if (hi - lo >= kMaxSeeds || out.size() + (hi - lo + 1) > kMaxSeeds)
            throw InputError(what + ": more than " + std::to_string(kMaxSeeds) + " seeds");
        for (std::uint64_t s = lo; s <= hi; s++) {
            if (!seen.insert(s).second)
                throw InputError(what + ": seed " + std::to_string(s) + " is listed twice in '" +
                                 spec.substr(0, 80) + "'");
            out.push_back(s);
        }
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    return out;
}

bool summary_trained(const Json& j, const rl::TrainerConfig& t) {
    if (!j.is_object()) return false;
    return j.value("env_steps", 0LL) >= t.total_env_steps ||
           (t.total_episodes > 0 && j.value("episodes", 0LL) >= t.total_episodes);
}

bool summary_complete(const Json& j, const rl::TrainerConfig& t, const std::string& metric) {
    return summary_trained(j, t) && j.contains(metric) && j[metric].is_number() &&
           j.value("eval_episodes", 0) == t.final_eval_episodes;
}

SeedPlan seed_classify(const Json& summary, bool has_checkpoint, const rl::TrainerConfig& t,
                       const std::string& metric) {
    if (summary_complete(summary, t, metric)) return SeedPlan::Done;
    if (!summary_trained(summary, t) && has_checkpoint) return SeedPlan::Resume;
    // no checkpoint, or trained without its final evaluation on record: start again
    return SeedPlan::Fresh;
}

Json sweep_comparable_config(const Json& config) {
    Json j = config;
    j.erase("seed");
    for (const char* k : kNeutralKeys) j.erase(k);
    return j;
}

void sweep_config_check(const std::string& path, const Json& now, const Json& defaults) {
    Json was;
    try {
        was = Json::parse(read_file(path));
    } catch (const std::exception& e) {
        throw InputError("sweep: cannot read '" + path + "' (" + e.what() +
                         "); remove it or use another --out");
    }
    std::vector<std::string> diffs;
    for (const char* k : {"env", "preset", "protocol"}) {
        const Json a = was.value(k, Json()), b = now.value(k, Json());
        if (a != b)
            diffs.push_back(std::string("--") + k + " " + json_short(a) + " there, " + json_short(b) +
                            " now");
    }
    const Json ca = sweep_comparable_config(was.value("config", Json::object()));
    const Json cb = sweep_comparable_config(now.value("config", Json::object()));
    std::map<std::string, int> keys;
    for (auto it = ca.begin(); it != ca.end(); ++it) keys[it.key()] = 1;
    for (auto it = cb.begin(); it != cb.end(); ++it) keys[it.key()] = 1;
    for (const auto& [k, unused] : keys) {
        const Json a = ca.value(k, Json()), b = cb.value(k, Json());
        if (a == b) continue;
        // a key the other side's binary did not have yet: the behaviour it hard-wired is the default
        const bool one_side = !ca.contains(k) || !cb.contains(k);
        if (one_side && defaults.contains(k) && (ca.contains(k) ? a : b) == defaults[k]) continue;
        diffs.push_back(k + " = " + json_short(a) + " there, " + json_short(b) + " now");
    }
    if (diffs.empty()) return;
    std::string msg = "sweep: '" + path + "' was written for another configuration (seeds of two " +
                      "configurations are never mixed; use another --out):";
    for (const auto& d : diffs) msg += "\n  " + d;
    throw InputError(msg);
}

void sweep_dir_claim(const SweepSpec& spec, DirLock& lock) {
    const std::string settings_path = spec.dir + "/sweep_config.json";
    if (path_exists(settings_path)) {
        sweep_config_check(settings_path, spec.settings, spec.config_defaults);
    } else if (path_exists(spec.dir)) {
        for (const auto& e : fs::directory_iterator(spec.dir))
            if (e.path().filename().string().rfind("seed-", 0) == 0)
                throw InputError("sweep: '" + spec.dir +
                                 "' holds seed directories but no sweep_config.json; " + "use another --out");
    }
    make_dirs(spec.dir);
    if (!lock.try_lock(spec.dir, "sweep"))
        throw InputError("sweep: another hsac sweep is running in '" + spec.dir + "'");
    if (!path_exists(settings_path)) atomic_write(settings_path, spec.settings.dump(2) + "\n");
}

SweepSeed seed_plan(const SweepSpec& spec, std::uint64_t seed) {
    SweepSeed e;
    e.seed = seed;
    e.dir = spec.dir + "/seed-" + std::to_string(seed);
    const Json summary = summary_read(e.dir);
    switch (seed_classify(summary, path_exists(checkpoint_latest_path(e.dir)), spec.trainer, spec.metric)) {
        case SeedPlan::Done:
            e.status = SeedStatus::Done;
            e.summary = summary;
            break;
        case SeedPlan::Resume:
            e.resume = true;
            break;
        case SeedPlan::Fresh:
            if (path_exists(e.dir)) fs::remove_all(e.dir);
            break;
    }
    return e;
}

std::vector<SweepSeed> sweep_plan(const SweepSpec& spec, const std::vector<std::uint64_t>& seeds) {
    std::vector<SweepSeed> out;
    for (std::uint64_t s : seeds) out.push_back(seed_plan(spec, s));
    return out;
}

bool seed_finish(SweepSeed& s, const SweepSpec& spec, int wait_status) {
    s.pid = -1;
    const bool ok = WIFEXITED(wait_status) && WEXITSTATUS(wait_status) == 0;
    const Json summary = ok ? summary_read(s.dir) : Json(nullptr);
    if (summary_complete(summary, spec.trainer, spec.metric)) {
        s.status = SeedStatus::Done;
        s.summary = summary;
        return false;
    }
    if (ok && s.resume && !s.retried && summary_trained(summary, spec.trainer)) {
        // the checkpoint was the final one (killed before its summary was written): a resumed run
        // has no final evaluation to report, so train the seed again from the start
        fs::remove_all(s.dir);
        s.resume = false;
        s.retried = true;
        s.status = SeedStatus::Pending;
        return true;
    }
    s.status = SeedStatus::Failed;
    s.failure = ok ? "exited 0 without a summary.json holding its final evaluation" : exit_text(wait_status);
    return false;
}

std::string exit_text(int status) {
    if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
    if (WIFSIGNALED(status)) return std::string("killed by signal ") + strsignal(WTERMSIG(status));
    return "status " + std::to_string(status);
}

}  // namespace hsac::run
