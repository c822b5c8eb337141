#include "run/summary.h"

#include <algorithm>
#include <exception>

#include "run/files.h"

namespace hsac::run {

nlohmann::json summary_json(const RunInfo& info, const rl::TrainMetrics& m) {
    const double w = std::max(m.wall_s, 1e-9);
    nlohmann::json j = {{"env", info.env},
                        {"preset", info.preset},
                        {"seed", info.seed},
                        {"env_steps", m.env_steps},
                        {"episodes", m.episodes},
                        {"updates", m.updates},
                        {"wall_s", m.wall_s},
                        {"env_steps_per_s", double(m.env_steps) / w},
                        {"updates_per_s", double(m.updates) / w},
                        {"eval_episodes", m.eval.episodes},
                        {"eval_return_mean", m.eval.return_mean},
                        {"eval_return_std", m.eval.return_std},
                        {"eval_length_mean", m.eval.length_mean},
                        {"train_return_mean", m.train_return_mean},
                        {"alpha_d", m.last.alpha_d},
                        {"alpha_c", m.last.alpha_c},
                        {"env_s", m.env_s},
                        {"learn_s", m.learn_s},
                        {"eval_s", m.eval_s},
                        {"checkpoint_s", m.ckpt_s},
                        // the training ticks alone (evaluations and checkpoints are serial)
                        {"train_loop_s", std::max(0.0, m.wall_s - m.eval_s - m.ckpt_s)},
                        {"overlap_ratio", (m.env_s + m.learn_s) / w}};
    if (info.has_success) j["eval_goal_rate"] = m.eval.success_rate;
    return j;
}

nlohmann::json summary_read(const std::string& run_dir) {
    const std::string path = run_dir + "/summary.json";
    if (!path_exists(path)) return nullptr;
    try {
        nlohmann::json j = nlohmann::json::parse(read_file(path));
        return j.is_object() ? j : nlohmann::json(nullptr);
    } catch (const std::exception&) {
        // a summary cut short or overwritten by hand counts as none: the seed is trained again
        return nullptr;
    }
}

}  // namespace hsac::run
