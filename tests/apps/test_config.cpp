// The run configuration (every preset of every registered env resolves and survives its own JSON)
// and the env adapter's checkpoint of an env batch.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/env_adapter.h"
#include "apps/train_config.h"
#include "nn/blob.h"
#include "tests/support/catch.h"

namespace ha = hsac::apps;
namespace he = hsac::envs;

TEST_CASE("every preset of every env resolves, validates and round-trips through its JSON", "[apps]") {
    for (const he::EnvInfo* e : he::env_registry()) {
        for (const he::EnvPreset& p : e->presets) {
            INFO(e->name << " / " << p.name);
            ha::RunConfig c = ha::preset_config(e->name, p.name);
            REQUIRE_NOTHROW(ha::config_finalise(c));
            CHECK(c.learner.obs_dim == e->spec->obs_dim);
            CHECK(c.learner.reward_scale == Approx(e->reward_scale));
            // a run's config.json reproduces the configuration
            const nlohmann::json j = ha::config_to_json(c);
            ha::RunConfig d = ha::preset_config(e->name, p.name);
            ha::config_apply_json(d, j, "config.json");
            ha::config_finalise(d);
            CHECK(ha::config_to_json(d) == j);
        }
    }
    CHECK(ha::preset_names(he::env_default().name).front() == "default");
}

TEST_CASE("unknown envs, presets, keys and bad values are refused by name", "[apps]") {
    CHECK_THROWS_AS(ha::preset_config("no-such-env", "default"), ha::UsageError);
    CHECK_THROWS_WITH(ha::preset_config("no-such-env", "default"), Catch::Contains(he::env_names()));
    CHECK_THROWS_WITH(ha::preset_config(he::env_default().name, "nope"),
                      Catch::Contains("unknown preset 'nope'"));
    ha::RunConfig c = ha::preset_config(he::env_default().name, "default");
    CHECK_THROWS_WITH(ha::config_set(c, "no_key", "1"), Catch::Contains("unknown config key 'no_key'"));
    // a value of the right type outside its range is refused by the one validation, naming the key
    ha::config_set(c, "gamma", "2");
    CHECK_THROWS_WITH(ha::config_finalise(c), Catch::Contains("key 'gamma' = 2 is outside [0, 1]"));
    c = ha::preset_config(he::env_default().name, "default");
    ha::config_set(c, "init_alpha_d", "1e6");
    CHECK_THROWS_WITH(ha::config_finalise(c), Catch::Contains("key 'init_alpha_d' = 1000000 is outside"));
    c = ha::preset_config(he::env_default().name, "default");
    CHECK_THROWS_WITH(ha::config_set(c, "num_envs", "99999999999"), Catch::Contains("is outside [1, 4096]"));
    CHECK_THROWS_WITH(ha::config_set(c, "actor_hidden", std::string(40, '1')),
                      Catch::Contains("actor_hidden"));
    CHECK_THROWS_WITH(ha::config_set(c, "batch", "1.5"), Catch::Contains("batch"));
    CHECK_THROWS_WITH(ha::config_set(c, "actor_hidden", "8,8,8,8,8,8,8,8,8,8,8,8,8,8,8,8,8"),
                      Catch::Contains("1 to 16 widths"));
    CHECK_THROWS_WITH(ha::config_set(c, "actor_hidden", "0"), Catch::Contains("actor_hidden"));
    CHECK_THROWS_WITH(ha::config_set(c, "weighting", "best"), Catch::Contains("weighting"));
}

TEST_CASE("the env adapter saves and restores a training batch, refusing other envs and versions", "[apps]") {
    for (const he::EnvInfo* e : he::env_registry()) {
        INFO(e->name);
        const int n = 3, od = e->spec->obs_dim, C = e->spec->action.num_params;
        const int dw = he::action_discrete_width(e->spec->action);
        auto a = ha::env_create(*e, n, 5), b = ha::env_create(*e, n, 6);
        std::vector<float> obs(std::size_t(n * od)), nobs(obs.size()), fobs(obs.size()), rew(n);
        std::vector<std::uint8_t> term(n), trunc(n), succ(n);
        std::vector<std::int32_t> ad(std::size_t(n * dw), 0);
        std::vector<float> ac(std::size_t(n * C), 0.25f);
        const hsac::rl::EnvStepIO io{nobs.data(), fobs.data(),  rew.data(),
                                     term.data(), trunc.data(), succ.data()};
        a->reset_range(0, n, obs.data());
        for (int t = 0; t < 7; t++) a->step_range(0, n, ad.data(), ac.data(), io);
        const std::string saved = a->save_state();
        b->load_state(saved);
        CHECK(b->save_state() == saved);
        std::vector<float> ra, rb;
        for (int t = 0; t < 20; t++) {
            a->step_range(0, n, ad.data(), ac.data(), io);
            ra.insert(ra.end(), nobs.begin(), nobs.end());
            b->step_range(0, n, ad.data(), ac.data(), io);
            rb.insert(rb.end(), nobs.begin(), nobs.end());
        }
        CHECK(ra == rb);
        // another env's state, and an old format, are refused by name
        for (const he::EnvInfo* o : he::env_registry()) {
            if (o == e) continue;
            auto other = ha::env_create(*o, n, 5);
            CHECK_THROWS_WITH(other->load_state(saved),
                              Catch::Contains(std::string("saved for '") + e->name));
        }
        hsac::nn::BlobWriter w("hsac-envbatch", 1);
        w.put_string(e->name);
        CHECK_THROWS_WITH(a->load_state(w.finish()), Catch::Contains("version 1"));
    }
}

TEST_CASE("config_parse_text refuses duplicate keys and deep nesting by name", "[apps]") {
    REQUIRE_THROWS_WITH(ha::config_parse_text(R"({"gamma": 0.9, "gamma": 0.8})"),
                        Catch::Matchers::Contains("duplicate key 'gamma'"));
    REQUIRE_THROWS_WITH(ha::config_parse_text(R"({"a": {"b": 1, "b": 2}})"),
                        Catch::Matchers::Contains("duplicate key 'b'"));
    REQUIRE_THROWS_WITH(ha::config_parse_text(std::string(100, '[') + std::string(100, ']')),
                        Catch::Matchers::Contains("deeper than 64"));
    // the same key in sibling objects is fine
    CHECK(ha::config_parse_text(R"({"a": {"k": 1}, "b": {"k": 2}})").size() == 2);
}

TEST_CASE("a replay too large for memory is refused by key with its estimate", "[apps]") {
    ha::RunConfig c = ha::preset_config("platform", "default");
    ha::config_set(c, "buffer", "1000000000");
    REQUIRE_THROWS_WITH(ha::config_finalise(c),
                        Catch::Matchers::Contains("key 'buffer'") && Catch::Matchers::Contains("GiB"));
    ha::RunConfig d = ha::preset_config("platform", "default");
    ha::config_finalise(d);
    CHECK(ha::replay_memory_bytes(d) < double(ha::replay_memory_limit()));
}

TEST_CASE("clip echoes at most 80 characters of a value", "[apps]") {
    const std::string big(5000000, '9');
    CHECK(ha::clip(big).size() < 120);
    CHECK(ha::clip("short") == "short");
}

TEST_CASE("an out-of-range integer is said to be out of range, not 'not an integer'", "[apps]") {
    REQUIRE_THROWS_WITH(ha::parse_int("99999999999999999999", "--seed"),
                        Catch::Matchers::Contains("out of range"));
    REQUIRE_THROWS_WITH(ha::parse_int("12x", "--seed"), Catch::Matchers::Contains("not an integer"));
}

TEST_CASE("config.json writes the value the user gave, not float noise", "[apps]") {
    ha::RunConfig c = ha::preset_config(he::env_default().name, "default");
    ha::config_set(c, "lr_actor", "0.0003");
    ha::config_set(c, "adam_eps", "1e-8");
    const nlohmann::json j = ha::config_to_json(c);
    CHECK(j["lr_actor"].dump() == "0.0003");
    CHECK(j["adam_eps"].dump() == "1e-08");
    // and it reads back as the same float
    ha::RunConfig d = ha::preset_config(he::env_default().name, "default");
    ha::config_apply_json(d, j, "config.json");
    CHECK(d.learner.lr_actor == c.learner.lr_actor);
    CHECK(d.learner.adam_eps == c.learner.adam_eps);
}

TEST_CASE("env options: --set env.NAME, config.json's env_options, refused by name", "[apps]") {
    ha::RunConfig c = ha::preset_config("drive", "default");
    // the preset's lookahead_past_end, train_margin and train_mu_min
    REQUIRE(c.env_options == std::vector<double>{1.0, 0.0, -10.0, 1.0, 0.0, 1.0, 0.85});
    ha::config_set(c, "env.hand_brake", "0");
    CHECK(c.env_options == std::vector<double>{0.0, 0.0, -10.0, 1.0, 0.0, 1.0, 0.85});
    ha::config_set(c, "env.stall_penalty", "-10");
    CHECK(c.env_options == std::vector<double>{0.0, -10.0, -10.0, 1.0, 0.0, 1.0, 0.85});
    ha::config_set(c, "env.crash_penalty", "-100");
    CHECK(c.env_options == std::vector<double>{0.0, -10.0, -100.0, 1.0, 0.0, 1.0, 0.85});
    const nlohmann::json j = ha::config_to_json(c);
    CHECK(j["env_options"]["hand_brake"] == 0.0);
    CHECK(j["env_options"]["stall_penalty"] == -10.0);
    ha::RunConfig d = ha::preset_config("drive", "default");
    ha::config_apply_json(d, j, "config.json");
    CHECK(d.env_options == std::vector<double>{0.0, -10.0, -100.0, 1.0, 0.0, 1.0, 0.85});
    // a config.json from before an option existed keeps that option's default (the registry's, not
    // the preset's: the preset sets lookahead_past_end = 1)
    ha::RunConfig old = ha::preset_config("drive", "default");
    ha::config_apply_json(old, nlohmann::json{{"env_options", {{"hand_brake", 0.0}}}}, "old.json");
    CHECK(old.env_options == std::vector<double>{0.0, 0.0, -10.0, 0.0, 0.0, 0.0, 1.0});
    // an env without options keeps its config.json as before
    CHECK_FALSE(ha::config_to_json(ha::preset_config("platform", "default")).contains("env_options"));
    auto refused = [](auto f, const std::string& what) {
        try {
            f();
            FAIL("accepted: " << what);
        } catch (const ha::UsageError& e) {
            CHECK(std::string(e.what()).find(what) != std::string::npos);
        }
    };
    refused([&] { ha::config_set(c, "env.hand_brake", "2"); }, "env.hand_brake = 2 is outside [0, 1]");
    refused([&] { ha::config_set(c, "env.stall_penalty", "5"); },
            "env.stall_penalty = 5 is outside [-100, 0]");
    refused([&] { ha::config_set(c, "env.crash_penalty", "-2000"); },
            "env.crash_penalty = -2000 is outside [-1000, 0]");
    refused([&] { ha::config_set(c, "env.x", "0"); },
            "unknown option 'env.x' of env drive (known: hand_brake, stall_penalty, crash_penalty, "
            "lookahead_past_end, kinematic_low_speed, train_margin, train_mu_min)");
    refused([&] { ha::config_set(c, "env.hand_brake", "off"); }, "env.hand_brake");
    ha::RunConfig p = ha::preset_config("platform", "default");
    refused([&] { ha::config_set(p, "env.hand_brake", "0"); }, "(known: none)");
    refused(
        [&] {
            ha::config_apply_json(c, nlohmann::json{{"env_options", 3}}, "f.json");
        },
        "f.json: key 'env_options' must be an object");
    refused(
        [&] {
            ha::config_apply_json(c, nlohmann::json{{"env_options", {{"hand_brake", "no"}}}}, "f.json");
        },
        "env_options.hand_brake must be a number");
}
