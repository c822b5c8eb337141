#include "rl/config_range.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace hsac::rl {

namespace {

constexpr double kBig = 1e12;  // budgets and counters: far beyond any run, within every integer type used

// clang-format off
constexpr ConfigRange kRanges[] = {
    // learner
    {"gamma", 0, 1},
    {"tau", 0, 1, true},
    {"actor_ema", 0, 1},
    {"reward_scale", 0, 1e9, true},
    {"lr_actor", 0, 1, true},
    {"lr_critic", 0, 1, true},
    {"lr_alpha", 0, 1, true},
    {"adam_eps", 0, 1, true},
    {"grad_clip", 0, 1e9},
    {"init_alpha_d", 1e-6, 1e3},  // the learner keeps every temperature in [1e-6, 1e3]
    {"init_alpha_c", 1e-6, 1e3},
    {"target_entropy_d_eps", 0, 1, true, true},
    {"target_entropy_d_eps_start", 0, 1, true, true},
    {"entropy_anneal_updates", 0, kBig, false, false, true},
    {"lr_decay_start", 0, kBig, false, false, true},
    {"lr_decay_updates", 0, kBig, false, false, true},
    {"lr_final", 0, 1},
    {"target_entropy_c", -100, 100},
    {"log_std_min", -20, 20},
    {"log_std_max", -20, 20},
    {"weighting_floor", 0, 1},
    {"weighting_mix", 0, 1},
    {"policy_delay", 1, 1000, false, false, true},
    {"update_shards", 1, 64, false, false, true},
    {"flows", 0, 16, false, false, true},
    {"hidden_width", 1, 4096, false, false, true},
    {"hidden_layers", 1, 16, false, false, true},
    {"mc_beta", 0, 1},
    {"reset_every", 0, kBig, false, false, true},
    {"reset_layers", 1, 16, false, false, true},
    {"reset_count", 0, kBig, false, false, true},
    {"critics", 1, 32, false, false, true},  // nn::kMaxCritics
    {"critic_subset", 1, 32, false, false, true},
    // trainer
    {"num_envs", 1, 4096, false, false, true},
    {"total_env_steps", 1, kBig, false, false, true},
    {"total_episodes", 0, kBig, false, false, true},
    {"warmup_steps", 0, kBig, false, false, true},
    {"learning_starts", 0, kBig, false, false, true},
    {"utd", 0, 64, true},
    {"batch", 1, 8192, false, false, true},
    {"buffer", 1, 1e9, false, false, true},
    {"eval_every", 0, kBig, false, false, true},
    {"eval_episodes", 1, 1e7, false, false, true},
    {"final_eval_episodes", 1, 1e7, false, false, true},
    {"eval_envs", 1, 4096, false, false, true},
    {"checkpoint_every", 0, kBig, false, false, true},
    {"threads", 1, 256, false, false, true},
    {"nstep", 1, 1000, false, false, true},
    {"per_alpha", 0, 1},
    {"per_beta", 0, 1},
    {"per_beta_updates", 0, kBig, false, false, true},
    {"per_eps", 1e-12, 1e3},
    // model selection (apps/run_select.h; the env's suite bounds select_first further)
    {"select_paths", 0, 10000, false, false, true},
    {"select_first", 0, kBig, false, false, true},
    {"select_from", 0, kBig, false, false, true},
};
// clang-format on

}  // namespace

std::span<const ConfigRange> config_ranges() {
    return kRanges;
}

const ConfigRange* config_range_find(std::string_view key) {
    for (const ConfigRange& r : kRanges)
        if (key == r.key) return &r;
    return nullptr;
}

std::string config_shortest_text(double v, bool single) {
    char b[64];
    for (int digits = 1; digits <= 17; digits++) {
        std::snprintf(b, sizeof b, "%.*g", digits, v);
        const double r = std::strtod(b, nullptr);
        if (single ? static_cast<float>(r) == static_cast<float>(v) : r == v) break;
    }
    return b;
}

std::string config_number_text(double v, bool integer) {
    // whole numbers in full (never 1e+12); others as the shortest text that reads back the same
    if ((integer || v == std::floor(v)) && std::fabs(v) < 9e15) {
        char b[64];
        std::snprintf(b, sizeof b, "%.0f", v);
        return b;
    }
    return config_shortest_text(v, false);
}

std::string config_range_text(const ConfigRange& r) {
    return std::string(r.lo_open ? "(" : "[") + config_number_text(r.lo, r.integer) + ", " +
           config_number_text(r.hi, r.integer) + (r.hi_open ? ")" : "]");
}

void config_range_check(std::string_view key, double v, std::string_view what) {
    const ConfigRange* r = config_range_find(key);
    if (!r) throw std::logic_error("config: no range for key '" + std::string(key) + "'");
    const bool ok =
        std::isfinite(v) && (r->lo_open ? v > r->lo : v >= r->lo) && (r->hi_open ? v < r->hi : v <= r->hi);
    if (!ok)
        throw std::invalid_argument(std::string(what) + ": key '" + std::string(key) + "' = " +
                                    config_number_text(v, false) + " is outside " + config_range_text(*r));
}

}  // namespace hsac::rl
