#include <cmath>
#include <string>

#include "apps/cli.h"
#include "apps/run_wiring.h"
#include "apps/train_config.h"
#include "envs/registry.h"
#include "rl/learner.h"
#include "run/checkpoint.h"
#include "run/files.h"
#include "run/input_error.h"
#include "run/metrics.h"
#include "tests/support/catch.h"
#include "tests/support/temp_dir.h"

namespace ha = hsac::apps;
namespace hr = hsac::run;

TEST_CASE("every env's configuration survives a checkpoint file", "[apps][run]") {
    const hsac::tests::TempDir tmp;
    for (const hsac::envs::EnvInfo* env : hsac::envs::env_registry()) {
        for (const std::string& preset : ha::preset_names(env->name)) {
            INFO(env->name << " " << preset);
            ha::RunConfig cfg = ha::preset_config(env->name, preset);
            cfg.seed = 17;
            ha::config_set(cfg, "gamma", "0.97");
            ha::config_finalise(cfg);
            hr::atomic_write(tmp / "c.bin", ha::checkpoint_blob(cfg, "state bytes"));
            std::string state;
            const ha::RunConfig back = ha::checkpoint_load(tmp / "c.bin", state);
            CHECK(state == "state bytes");
            CHECK(ha::config_to_json(back) == ha::config_to_json(cfg));
        }
    }
    // a damaged file and a configuration this build refuses are input errors (exit 2) naming the file
    hr::atomic_write(tmp / "bad.bin", "garbage");
    std::string state;
    CHECK_THROWS_AS(ha::checkpoint_load(tmp / "bad.bin", state), hr::InputError);
    hr::atomic_write(tmp / "cfg.bin", hr::checkpoint_encode({R"({"env":"platform","preset":"nope"})", "s"}));
    CHECK_THROWS_AS(ha::checkpoint_load(tmp / "cfg.bin", state), ha::UsageError);
    hr::atomic_write(tmp / "json.bin", hr::checkpoint_encode({"{not json", "s"}));
    CHECK_THROWS_WITH(ha::checkpoint_load(tmp / "json.bin", state), Catch::Contains("json.bin' config"));
}

TEST_CASE("a learner's action layout carries each env column's bounds in environment units", "[apps][run]") {
    // what a policy file records and the C API's `continuous` reports (mid + half·b); the env itself
    // takes the normalised columns
    for (const hsac::envs::EnvInfo* env : hsac::envs::env_registry()) {
        INFO(env->name);
        ha::RunConfig cfg = ha::preset_config(env->name, "default");
        ha::config_finalise(cfg);
        const hsac::rl::Learner learner(cfg.learner);
        const auto& lay = learner.layout();
        REQUIRE(lay.C == env->spec->action.num_params);
        for (int j = 0; j < lay.C; j++) {
            CHECK(lay.lo[std::size_t(j)] == env->spec->action.low[j]);
            CHECK(lay.hi[std::size_t(j)] == env->spec->action.high[j]);
        }
    }
}

TEST_CASE("metrics.csv columns follow the env's action and success metric", "[apps][run]") {
    for (const hsac::envs::EnvInfo* env : hsac::envs::env_registry()) {
        INFO(env->name);
        ha::RunConfig cfg = ha::preset_config(env->name, "default");
        ha::config_finalise(cfg);
        const hsac::rl::Learner learner(cfg.learner);
        const hr::MetricsSpec spec = ha::metrics_spec(cfg, learner);
        CHECK(spec.has_success == (env->success_label != nullptr));
        CHECK(spec.heads == static_cast<int>(learner.layout().heads.size()));
        CHECK(spec.discrete_actions == learner.layout().K);
        // before any update the rows carry the configured temperatures
        CHECK_THAT(spec.start_alpha_d, Catch::WithinRel(cfg.learner.init_alpha_d, 1e-12));
        CHECK_THAT(spec.start_alpha_c, Catch::WithinRel(cfg.learner.init_alpha_c, 1e-12));
        CHECK(spec.target_entropy_c <= 0);
    }
    // Platform: three discrete actions with a parameter each; H̄_d of ε-greedy over three actions
    ha::RunConfig cfg = ha::preset_config("platform", "default");
    ha::config_finalise(cfg);
    const hsac::rl::Learner learner(cfg.learner);
    const hr::MetricsSpec spec = ha::metrics_spec(cfg, learner);
    CHECK(spec.discrete_actions == std::vector<int>{3});
    CHECK(spec.heads == 3);
    CHECK(spec.target_entropy_d > 0);
    CHECK(spec.target_entropy_d < std::log(3.0));
}
