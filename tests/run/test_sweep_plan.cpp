#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "run/checkpoint.h"
#include "run/files.h"
#include "run/input_error.h"
#include "run/sweep_plan.h"
#include "run/sweep_pool.h"
#include "run/sweep_report.h"
#include "tests/support/catch.h"
#include "tests/support/temp_dir.h"

#include <nlohmann/json.hpp>

namespace ha = hsac::run;
using Json = nlohmann::json;

namespace {

// a budget of 600 env steps and a 20-episode final evaluation, on a success metric
hsac::rl::TrainerConfig budget() {
    hsac::rl::TrainerConfig t;
    t.total_env_steps = 600;
    t.total_episodes = 0;
    t.final_eval_episodes = 20;
    return t;
}

ha::SweepSpec spec_in(const std::string& dir) {
    ha::SweepSpec s;
    s.env = "platform";
    s.preset = "default";
    s.protocol = "preset";
    s.dir = dir;
    s.metric = "eval_goal_rate";
    s.metric_label = "P(goal)";
    s.success_label = "P(goal)";
    s.seeds_spec = "0-3";
    s.jobs = 2;
    s.child_sets = {"threads=1", "total_env_steps=600"};
    s.settings = {{"env", "platform"},
                  {"preset", "default"},
                  {"protocol", "preset"},
                  {"protocol_sets", Json::array()},
                  {"sets", {"total_env_steps=600"}},
                  {"config", {{"gamma", 0.9}, {"threads", 1}, {"total_env_steps", 600}}}};
    s.trainer = budget();
    s.paper = {{"MP-DQN", 0.7, 0.1}};
    return s;
}

Json complete_summary(double goal) {
    return {{"env_steps", 600},       {"episodes", 90},          {"updates", 592}, {"eval_episodes", 20},
            {"eval_goal_rate", goal}, {"eval_return_mean", 1.5}, {"wall_s", 2.0}};
}

}  // namespace

TEST_CASE("sweep plan: seed lists: ranges, lists and their mixture", "[run][sweep]") {
    using V = std::vector<std::uint64_t>;
    REQUIRE(ha::seed_spec_parse("0-4") == V{0, 1, 2, 3, 4});
    REQUIRE(ha::seed_spec_parse("0,3,5") == V{0, 3, 5});
    REQUIRE(ha::seed_spec_parse("0-4,10") == V{0, 1, 2, 3, 4, 10});
    REQUIRE(ha::seed_spec_parse("7") == V{7});
    REQUIRE(ha::seed_spec_parse("3-3") == V{3});
    REQUIRE(ha::seed_spec_parse("0-29").size() == 30);
    REQUIRE_THROWS_WITH(ha::seed_spec_parse(""), Catch::Contains("empty seed list"));
    REQUIRE_THROWS_WITH(ha::seed_spec_parse("0,,3"), Catch::Contains("empty item"));
    REQUIRE_THROWS_WITH(ha::seed_spec_parse("1,"), Catch::Contains("empty item"));
    REQUIRE_THROWS_WITH(ha::seed_spec_parse("x"), Catch::Contains("'x' is not a seed"));
    REQUIRE_THROWS_WITH(ha::seed_spec_parse("-3"), Catch::Contains("'-3' is not a seed"));
    REQUIRE_THROWS_WITH(ha::seed_spec_parse("1-2-3"), Catch::Contains("'1-2-3' is not a seed"));
    REQUIRE_THROWS_WITH(ha::seed_spec_parse("5-3"), Catch::Contains("runs backwards"));
    REQUIRE_THROWS_WITH(ha::seed_spec_parse("0-4,2"), Catch::Contains("seed 2 is listed twice"));
    REQUIRE_THROWS_WITH(ha::seed_spec_parse("0-1000000"), Catch::Contains("more than"));
    REQUIRE_THROWS_AS(ha::seed_spec_parse("1.5"), ha::InputError);
}

TEST_CASE("sweep plan: a seed directory is done, resumed or trained afresh", "[run][sweep]") {
    const hsac::rl::TrainerConfig t = budget();
    const std::string m = "eval_goal_rate";
    CHECK(ha::seed_classify(complete_summary(0.5), true, t, m) == ha::SeedPlan::Done);
    CHECK(ha::seed_classify(complete_summary(0.5), false, t, m) == ha::SeedPlan::Done);
    // no summary: resume from a checkpoint, else start again
    CHECK(ha::seed_classify(nullptr, true, t, m) == ha::SeedPlan::Resume);
    CHECK(ha::seed_classify(nullptr, false, t, m) == ha::SeedPlan::Fresh);
    // the summary of a --stop-at part: budget not met, so resume
    Json part = complete_summary(0.1);
    part["env_steps"] = 300;
    CHECK(ha::seed_classify(part, true, t, m) == ha::SeedPlan::Resume);
    CHECK(ha::seed_classify(part, false, t, m) == ha::SeedPlan::Fresh);
    // trained, but without the final evaluation the sweep reports (resumed from the final
    // checkpoint, or another evaluation size): train again
    Json short_eval = complete_summary(0.5);
    short_eval["eval_episodes"] = 100;
    CHECK(ha::seed_classify(short_eval, true, t, m) == ha::SeedPlan::Fresh);
    Json no_metric = complete_summary(0.5);
    no_metric.erase("eval_goal_rate");
    CHECK(ha::seed_classify(no_metric, true, t, m) == ha::SeedPlan::Fresh);
    // an episode budget met first
    hsac::rl::TrainerConfig episodes = t;
    episodes.total_env_steps = 1000000;
    episodes.total_episodes = 90;
    CHECK(ha::summary_trained(complete_summary(0.5), episodes));
    CHECK_FALSE(ha::summary_trained(Json("not an object"), t));
}

TEST_CASE("sweep plan: the directory's seeds are classified and stale ones removed", "[run][sweep]") {
    const hsac::tests::TempDir tmp;
    const ha::SweepSpec spec = spec_in(tmp.path());
    // seed 0 done, seed 1 a partial run with a checkpoint, seed 2 a leftover without one, seed 3
    // a summary cut short (unreadable) beside a checkpoint
    ha::make_dirs(tmp / "seed-0");
    ha::atomic_write(tmp / "seed-0/summary.json", complete_summary(0.75).dump());
    ha::checkpoint_write(tmp / "seed-1", ha::checkpoint_encode({"{}", "s"}), 300);
    ha::make_dirs(tmp / "seed-2");
    ha::atomic_write(tmp / "seed-2/train.log", "crashed");
    ha::checkpoint_write(tmp / "seed-3", ha::checkpoint_encode({"{}", "s"}), 300);
    ha::atomic_write(tmp / "seed-3/summary.json", "{\"env_st");
    const auto seeds = ha::sweep_plan(spec, {0, 1, 2, 3, 4});
    REQUIRE(seeds.size() == 5);
    CHECK(seeds[0].status == ha::SeedStatus::Done);
    CHECK(seeds[0].summary["eval_goal_rate"] == 0.75);
    CHECK(seeds[1].status == ha::SeedStatus::Pending);
    CHECK(seeds[1].resume);
    CHECK(seeds[2].status == ha::SeedStatus::Pending);
    CHECK_FALSE(seeds[2].resume);
    CHECK_FALSE(ha::path_exists(tmp / "seed-2"));
    CHECK(seeds[3].resume);
    CHECK(seeds[4].dir == tmp / "seed-4");
    CHECK_FALSE(seeds[4].resume);
    // what each is asked to do
    const auto fresh = ha::seed_train_args(spec, seeds[4]);
    CHECK(fresh == std::vector<std::string>{"train", "--env", "platform", "--preset", "default", "--seed",
                                            "4", "--out", tmp / "seed-4", "--quiet", "--set", "threads=1",
                                            "--set", "total_env_steps=600"});
    const auto resume = ha::seed_train_args(spec, seeds[1]);
    CHECK(resume ==
          std::vector<std::string>{"train", "--resume", tmp / "seed-1", "--quiet", "--set", "threads=1"});
}

TEST_CASE("sweep plan: a finished training is done, failed, or retrained once", "[run][sweep]") {
    const hsac::tests::TempDir tmp;
    const ha::SweepSpec spec = spec_in(tmp.path());
    ha::SweepSeed s;
    s.dir = tmp / "seed-0";
    ha::make_dirs(s.dir);
    ha::atomic_write(s.dir + "/summary.json", complete_summary(0.5).dump());
    CHECK_FALSE(ha::seed_finish(s, spec, 0));
    CHECK(s.status == ha::SeedStatus::Done);
    // a non-zero exit: failed, whatever the directory holds
    const int exit3 = 3 << 8, killed = 9;
    CHECK_FALSE(ha::seed_finish(s, spec, exit3));
    CHECK(s.status == ha::SeedStatus::Failed);
    CHECK(s.failure == "exit code 3");
    CHECK_FALSE(ha::seed_finish(s, spec, killed));
    CHECK_THAT(s.failure, Catch::StartsWith("killed by signal"));
    // a resume that ended with the budget met but no final evaluation: retrained from scratch once
    Json trained = complete_summary(0.5);
    trained["eval_episodes"] = 0;
    ha::atomic_write(s.dir + "/summary.json", trained.dump());
    s.resume = true;
    CHECK(ha::seed_finish(s, spec, 0));
    CHECK(s.status == ha::SeedStatus::Pending);
    CHECK(s.retried);
    CHECK_FALSE(s.resume);
    CHECK_FALSE(ha::path_exists(s.dir));
    // ... and the same again is a failure
    ha::make_dirs(s.dir);
    ha::atomic_write(s.dir + "/summary.json", trained.dump());
    CHECK_FALSE(ha::seed_finish(s, spec, 0));
    CHECK(s.status == ha::SeedStatus::Failed);
    CHECK_THAT(s.failure, Catch::Contains("without a summary.json holding its final evaluation"));
}

TEST_CASE("sweep plan: a directory of another configuration is refused naming the differences",
          "[run][sweep]") {
    const hsac::tests::TempDir tmp;
    ha::SweepSpec spec = spec_in(tmp / "sw");
    ha::DirLock lock;
    ha::sweep_dir_claim(spec, lock);
    CHECK(lock.held());
    CHECK(ha::path_exists(tmp / "sw/sweep_config.json"));
    // a second sweep in the same directory while the first holds it
    ha::DirLock second;
    CHECK_THROWS_WITH(ha::sweep_dir_claim(spec, second), Catch::Contains("another hsac sweep is running in"));
    lock.unlock();
    // neutral keys (threads) and the seed may differ; gamma and the preset may not
    ha::SweepSpec same = spec;
    same.settings["config"]["threads"] = 4;
    same.settings["config"]["seed"] = 9;
    CHECK_NOTHROW(ha::sweep_config_check(tmp / "sw/sweep_config.json", same.settings));
    ha::SweepSpec other = spec;
    other.settings["preset"] = "paper";
    other.settings["config"]["gamma"] = 0.5;
    other.settings["config"]["lr"] = 0.1;
    try {
        ha::DirLock l;
        ha::sweep_dir_claim(other, l);
        FAIL("accepted another configuration");
    } catch (const ha::InputError& e) {
        const std::string msg = e.what();
        CHECK_THAT(msg, Catch::Contains("was written for another configuration"));
        CHECK_THAT(msg, Catch::Contains("--preset \"default\" there, \"paper\" now"));
        CHECK_THAT(msg, Catch::Contains("gamma = 0.9 there, 0.5 now"));
        CHECK_THAT(msg, Catch::Contains("lr = (none) there, 0.1 now"));
    }
    // a key the directory's binary did not have: the same configuration when it holds its default
    ha::SweepSpec newer = spec;
    newer.settings["config"]["critics"] = 2;
    newer.config_defaults = {{"critics", 2}};
    CHECK_NOTHROW(
        ha::sweep_config_check(tmp / "sw/sweep_config.json", newer.settings, newer.config_defaults));
    newer.settings["config"]["critics"] = 10;
    CHECK_THROWS_WITH(
        ha::sweep_config_check(tmp / "sw/sweep_config.json", newer.settings, newer.config_defaults),
        Catch::Contains("critics = (none) there, 10 now"));
    // seed directories without a sweep_config.json: not this sweep's
    ha::make_dirs(tmp / "loose/seed-0");
    ha::DirLock l;
    CHECK_THROWS_WITH(ha::sweep_dir_claim(spec_in(tmp / "loose"), l),
                      Catch::Contains("holds seed directories but no sweep_config.json"));
    ha::make_dirs(tmp / "bad");
    ha::atomic_write(tmp / "bad/sweep_config.json", "{");
    CHECK_THROWS_WITH(ha::sweep_dir_claim(spec_in(tmp / "bad"), l), Catch::Contains("cannot read"));
}

TEST_CASE("sweep report: the table, the JSON and the curves of finished seeds", "[run][sweep]") {
    const hsac::tests::TempDir tmp;
    const ha::SweepSpec spec = spec_in(tmp.path());
    std::vector<ha::SweepSeed> seeds(3);
    for (int k = 0; k < 3; k++) {
        seeds[std::size_t(k)].seed = std::uint64_t(k);
        seeds[std::size_t(k)].dir = tmp / ("seed-" + std::to_string(k));
    }
    seeds[0].status = seeds[1].status = ha::SeedStatus::Done;
    seeds[0].summary = complete_summary(0.25);
    seeds[1].summary = complete_summary(0.75);
    seeds[2].status = ha::SeedStatus::Failed;
    seeds[2].failure = "exit code 1";
    const Json r = ha::sweep_result_json(spec, seeds, 3.0);
    CHECK(r["n"] == 2);
    CHECK(r["mean"] == 0.5);
    CHECK(r["failed"] == Json::array({2}));
    CHECK(r["seeds"] == 3);
    const Json j = ha::sweep_json(spec, seeds, 3.0);
    CHECK(j["seeds"].size() == 2);
    CHECK(j["failed"][0]["reason"] == "exit code 1");
    CHECK(j["stats"]["eval_goal_rate"]["n"] == 2);
    CHECK(j["config"]["seeds"] == "0-3");
    const std::string md = ha::sweep_table_md(spec, seeds, 3.0);
    CHECK_THAT(md, Catch::Contains("| Hybrid SAC (hsac, this sweep) | 0.5000 |"));
    CHECK_THAT(md, Catch::Contains("| MP-DQN | 0.700 | 0.100 |"));
    CHECK_THAT(md, Catch::Contains("| seed | P(goal) | return |"));
    CHECK_THAT(md, Catch::Contains("Failed seeds (see `seed-S/train.log`): 2."));
    CHECK(ha::sweep_budget_text(spec.trainer) ==
          "600 env steps; final evaluation: 20 deterministic episodes");
    // a seed's curve: env steps against the metric, rows without the metric skipped
    ha::make_dirs(seeds[0].dir);
    ha::atomic_write(seeds[0].dir + "/metrics.csv", "env_steps,eval_goal_rate\n100,0.1\n200,\n300,0.3\n");
    const ha::SeedCurve c = ha::seed_curve_read(seeds[0].dir, "eval_goal_rate");
    CHECK(c.x == std::vector<double>{100, 300});
    CHECK(c.y == std::vector<double>{0.1, 0.3});
    CHECK(ha::seed_curve_read(seeds[1].dir, "eval_goal_rate").x.empty());  // no file
    CHECK(ha::sweep_curves(spec, seeds).size() == 2);
    CHECK(ha::fmt_fixed(std::nan("")) == "–");
}

TEST_CASE("sweep report: the seeds' held-out suite summaries make their own table and statistics",
          "[run][sweep]") {
    const hsac::tests::TempDir tmp;
    const ha::SweepSpec spec = spec_in(tmp.path());
    std::vector<ha::SweepSeed> seeds(4);
    for (int k = 0; k < 4; k++) {
        seeds[std::size_t(k)].seed = std::uint64_t(k);
        seeds[std::size_t(k)].status = ha::SeedStatus::Done;
        seeds[std::size_t(k)].summary = complete_summary(0.5);
    }
    seeds[0].summary["suite"] = {
        {"paths", "test"}, {"completion_rate", 0.9}, {"mean_completion_time_s", 70.0}};
    seeds[1].summary["suite"] = {
        {"paths", "test"}, {"completion_rate", 1.0}, {"mean_completion_time_s", 72.0}};
    // a seed trained before the suite existed, and one whose suite lacks a key: left out of that key
    seeds[3].summary["suite"] = {{"paths", "test"}, {"completion_rate", 0.8}};
    // a value with nothing to measure (null) in the first seed is a column all the same
    seeds[0].summary["suite"]["test_track_time_s"] = nullptr;
    seeds[1].summary["suite"]["test_track_time_s"] = 80.0;
    const Json j = ha::sweep_json(spec, seeds, 1.0);
    const Json& st = j["stats"]["suite"];
    CHECK(st["paths"] == "test");
    CHECK(st["completion_rate"]["n"] == 3);
    CHECK(st["completion_rate"]["mean"].get<double>() == Approx(0.9));
    CHECK(st["mean_completion_time_s"]["n"] == 2);
    CHECK(st["mean_completion_time_s"]["mean"].get<double>() == Approx(71.0));
    CHECK(st["test_track_time_s"]["n"] == 1);
    CHECK(st["test_track_time_s"]["mean"] == 80.0);
    CHECK(j["seeds"][0]["suite"]["completion_rate"] == 0.9);
    CHECK_FALSE(j["seeds"][2].contains("suite"));
    const std::string md = ha::sweep_table_md(spec, seeds, 1.0);
    CHECK_THAT(md, Catch::Contains("## Held-out suite (`test`"));
    CHECK_THAT(md,
               Catch::Contains("| seed | completion_rate | mean_completion_time_s | test_track_time_s |"));
    CHECK_THAT(md, Catch::Contains("| 0 | 0.9000 | 70.0000 | – |"));
    CHECK_THAT(md, Catch::Contains("| 1 | 1.0000 | 72.0000 | 80.0000 |"));
    CHECK_THAT(md, Catch::Contains("| 2 | – | – | – |"));
    CHECK_THAT(md, Catch::Contains("| 3 | 0.8000 | – | – |"));
    // mean 0.9 over three seeds, t_{0.975,2} 4.303 x std 0.1 / sqrt 3
    CHECK_THAT(md, Catch::Contains("| mean ± 95% CI | 0.9000 ± 0.2484 | 71.0000 ± 12.7062 | 80.0000 ± – |"));
    // none of the seeds ran a suite: no section, no statistics
    for (auto& s : seeds) s.summary.erase("suite");
    CHECK_THAT(ha::sweep_table_md(spec, seeds, 1.0), !Catch::Contains("Held-out suite"));
    CHECK_FALSE(ha::sweep_json(spec, seeds, 1.0)["stats"].contains("suite"));
}
