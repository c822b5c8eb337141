#include <cmath>
#include <string>
#include <vector>

#include "run/csv.h"
#include "run/files.h"
#include "run/input_error.h"
#include "run/metrics.h"
#include "tests/support/catch.h"
#include "tests/support/temp_dir.h"

namespace hr = hsac::run;

namespace {

// Platform's shape: one discrete component of three actions, a parameter head per action
hr::MetricsSpec platform_like(bool success) {
    hr::MetricsSpec s;
    s.discrete_actions = {3};
    s.heads = 3;
    s.has_success = success;
    s.target_entropy_d = 0.5;
    s.target_entropy_c = -1;
    s.start_alpha_d = 0.2;
    s.start_alpha_c = 0.25;
    s.total_env_steps = 20000;
    return s;
}

hsac::rl::TrainMetrics row_at(std::int64_t steps, bool updated) {
    hsac::rl::TrainMetrics m;
    m.env_steps = steps;
    m.updates = updated ? steps - 8 : 0;
    m.episodes = steps / 10;
    m.wall_s = double(steps) / 1000;
    m.eval.episodes = 10;
    m.eval.return_mean = 0.125 + double(steps) * 1e-6;
    m.eval.return_std = 0.5;
    m.eval.success_rate = 0.3;
    m.eval.length_mean = 7.25;
    m.train_return_mean = -1.5;
    if (updated) {
        m.last.alpha_d = 0.0244608;
        m.last.alpha_c = 0.00379295;
        m.last.entropy_d = 0.279048;
        m.last.entropy_c = -0.918635;
        m.last.critic_loss = 0.00209084;
        m.last.actor_loss = -0.428149;
        m.last.q_mean = 0.347952;
        m.target_entropy_d = 0.5;
    }
    m.action_freq = {0.423, 0.57467, 0.0023333};
    m.head_log_std = {-0.42319, -1.2998, -1.107};
    return m;
}

}  // namespace

TEST_CASE("metrics.csv: the header follows the action layout and the success metric", "[run][metrics]") {
    const auto h = hr::metrics_header(platform_like(false));
    const std::string want =
        "env_steps,updates,wall_s,eval_return_mean,eval_return_std,eval_goal_rate,eval_length_mean,"
        "train_return_mean,alpha_d,alpha_c,entropy_d,entropy_c,target_entropy_d,target_entropy_c,critic_loss,"
        "actor_loss,q_mean,env_steps_per_s,updates_per_s,freq_0,freq_1,freq_2,log_std_0,log_std_1,log_std_2,"
        "total_env_steps,total_episodes";
    hr::CsvTable t;
    t.header = h;
    CHECK(hr::metrics_text(t) == want + "\n");
    // several discrete components: freq_<component>_<action>, component-major; continuous only: none
    hr::MetricsSpec multi;
    multi.discrete_actions = {2, 3};
    const auto hm = hr::metrics_header(multi);
    CHECK(hm[hm.size() - 7] == "freq_0_0");
    CHECK(hm[hm.size() - 3] == "freq_1_2");
    CHECK(hm.size() == 19 + 5 + 2);
    hr::MetricsSpec cont;
    cont.heads = 1;
    CHECK(hr::metrics_header(cont)[19] == "log_std_0");
    CHECK(hr::metrics_header(cont).size() == 22);
}

TEST_CASE("metrics.csv: a distributed run's actor columns", "[run][metrics]") {
    hr::MetricsSpec spec = platform_like(false);
    spec.remote_acting = true;
    const auto h = hr::metrics_header(spec);
    REQUIRE(h.size() == 27 + 3);
    CHECK(h[27] == "actors_live");
    CHECK(h[28] == "actor_lag_mean");
    CHECK(h[29] == "actor_lag_max");
    hsac::rl::TrainMetrics m;
    m.remote_acting = true;
    m.acting.actors = 3;
    m.acting.actors_live = 2;
    m.acting.batches = 4;
    m.acting.lag_sum = 10;
    m.acting.lag_max = 7;
    auto r = hr::metrics_row(spec, m);
    REQUIRE(r.size() == h.size());
    CHECK(r[27] == "2");
    CHECK(r[28] == "2.5");
    CHECK(r[29] == "7");
    // no policy rows consumed since the last row (warm-up): the lag cells are empty, not zeros
    m.acting.batches = 0;
    r = hr::metrics_row(spec, m);
    CHECK(r[27] == "2");
    CHECK(r[28].empty());
    CHECK(r[29].empty());
    // a single-process run has none of the columns
    CHECK(hr::metrics_header(platform_like(false)).size() == 27);
}

TEST_CASE("metrics.csv: rows keep the first writer's number formats", "[run][metrics]") {
    const auto r = hr::metrics_row(platform_like(false), row_at(5000, true));
    const std::vector<std::string> want = {
        "5000",       "4992",      "5.000",      "0.13",     "0.5",       "",      "7.25",
        "-1.5",       "0.0244608", "0.00379295", "0.279048", "-0.918635", "0.5",   "-1",
        "0.00209084", "-0.428149", "0.347952",   "1000.0",   "998.4",     "0.423", "0.57467",
        "0.0023333",  "-0.42319",  "-1.2998",    "-1.107",   "20000",     "0"};
    CHECK(r == want);
    // a success rate as std::to_string writes it; before any update the temperatures are the start
    // ones and the update statistics (entropies, losses, Q) empty cells
    const auto g = hr::metrics_row(platform_like(true), row_at(1000, false));
    CHECK(g[5] == "0.300000");
    CHECK(g[8] == "0.2");
    CHECK(g[9] == "0.25");
    for (int c : {10, 11, 14, 15, 16}) CHECK(g[std::size_t(c)].empty());
    CHECK(g[12] == "0.5");  // the targets are known before any update
    // an annealed discrete target: the row reports the last update's, not the start's
    hsac::rl::TrainMetrics annealed = row_at(5000, true);
    annealed.target_entropy_d = 0.29114;
    CHECK(hr::metrics_row(platform_like(false), annealed)[12] == "0.29114");
    // frequencies the trainer does not report are empty cells
    hr::MetricsSpec multi = platform_like(false);
    multi.discrete_actions = {3, 2};
    const auto pm = hr::metrics_row(multi, row_at(1000, true));
    CHECK(pm.size() == hr::metrics_header(multi).size());
    CHECK(pm[22].empty());
    CHECK(pm[23].empty());
    hsac::rl::TrainMetrics wide = row_at(1000, true);
    wide.action_freq.push_back(0.5);
    CHECK_THROWS_AS(hr::metrics_row(platform_like(false), wide), std::logic_error);
}

TEST_CASE("metrics.csv: what the writer writes the reader reads back by name", "[run][metrics]") {
    const hsac::tests::TempDir tmp;
    const std::string path = tmp / "metrics.csv";
    hr::MetricsWriter w(path, platform_like(true));
    CHECK_FALSE(hr::path_exists(path));  // nothing before the first row
    for (std::int64_t s : {1000, 2000, 3000}) w.append(row_at(s, s > 1000));
    const hr::CsvTable t = hr::csv_read(path);
    CHECK(t.header == w.table().header);
    CHECK(t.rows == w.table().rows);
    CHECK(t.numbers("env_steps") == std::vector<double>{1000, 2000, 3000});
    CHECK(t.numbers("eval_goal_rate") == std::vector<double>{0.3, 0.3, 0.3});
    CHECK(t.numbers("target_entropy_c") == std::vector<double>{-1, -1, -1});
    CHECK(t.numbers("alpha_d") == std::vector<double>{0.2, 0.0244608, 0.0244608});
    // no success metric: the column is there and empty
    hr::MetricsWriter w2(tmp / "m2.csv", platform_like(false));
    w2.append(row_at(1000, true));
    const hr::CsvTable t2 = hr::csv_read(tmp / "m2.csv");
    CHECK(t2.column("eval_goal_rate") == 5);
    CHECK(std::isnan(t2.numbers("eval_goal_rate")[0]));
}

TEST_CASE("metrics.csv: a resumed run keeps the rows up to its checkpoint and drops the rest",
          "[run][metrics]") {
    const hsac::tests::TempDir tmp;
    const std::string path = tmp / "metrics.csv";
    {
        hr::MetricsWriter first(path, platform_like(true));
        for (std::int64_t s : {500, 1000, 1500, 2000}) first.append(row_at(s, true));
    }
    // killed after the 2000-step row, resumed from the checkpoint at 1500 steps
    hr::MetricsWriter resumed(path, platform_like(true));
    resumed.resume(1500);
    REQUIRE(resumed.table().rows.size() == 3);
    const std::vector<std::string> before = hr::csv_read(path).rows[2];
    CHECK(resumed.table().rows[2] == before);  // kept cell for cell, not reformatted
    resumed.append(row_at(2000, true));
    resumed.append(row_at(2500, true));
    CHECK(hr::csv_read(path).numbers("env_steps") == std::vector<double>{500, 1000, 1500, 2000, 2500});
    // no file yet (killed before the first evaluation): nothing to keep
    hr::MetricsWriter fresh(tmp / "none.csv", platform_like(true));
    fresh.resume(1000);
    CHECK(fresh.table().rows.empty());
}

TEST_CASE("metrics.csv: a file from before a column existed resumes with that column empty",
          "[run][metrics]") {
    const hsac::tests::TempDir tmp;
    const std::string path = tmp / "metrics.csv";
    hr::atomic_write(path, "env_steps,updates,eval_return_mean,freq_0\n100,92,0.5,0.25\n200,192,0.6,0.5\n");
    hr::MetricsWriter w(path, platform_like(false));
    w.resume(150);
    REQUIRE(w.table().rows.size() == 1);
    const hr::CsvTable& t = w.table();
    CHECK(t.rows[0][std::size_t(t.column("updates"))] == "92");
    CHECK(t.rows[0][std::size_t(t.column("freq_0"))] == "0.25");
    CHECK(t.rows[0][std::size_t(t.column("target_entropy_d"))].empty());
    // not a metrics table: refused naming the file
    hr::atomic_write(path, "a,b\n1,2\n");
    CHECK_THROWS_WITH(w.resume(150), Catch::Contains(path) && Catch::Contains("env_steps"));
    CHECK_THROWS_AS(w.resume(150), hr::InputError);
}

TEST_CASE("metrics.csv: without a discrete component the discrete temperature, entropy and target are empty",
          "[run][metrics]") {
    hr::MetricsSpec cont;  // Pendulum: one continuous head, no discrete component
    cont.heads = 1;
    cont.target_entropy_c = -1;
    cont.start_alpha_c = 0.2;
    hsac::rl::TrainMetrics m = row_at(2000, true);
    m.action_freq.clear();
    m.head_log_std = {-0.5};
    const auto header = hr::metrics_header(cont);
    const auto row = hr::metrics_row(cont, m);
    REQUIRE(row.size() == header.size());
    for (std::size_t c = 0; c < header.size(); c++) {
        INFO(header[c]);
        if (header[c] == "alpha_d" || header[c] == "entropy_d" || header[c] == "target_entropy_d")
            CHECK(row[c].empty());
        if (header[c] == "alpha_c" || header[c] == "entropy_c" || header[c] == "target_entropy_c")
            CHECK(!row[c].empty());
    }
}
