#include "envs/reference.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "envs/goal.h"
#include "envs/platform.h"

namespace hsac::envs {

namespace {

std::string where(const std::string& path, int line) {
    return path + ":" + std::to_string(line);
}

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::size_t start = 0;
    for (;;) {
        const auto p = s.find(sep, start);
        out.push_back(s.substr(start, p == std::string::npos ? std::string::npos : p - start));
        if (p == std::string::npos) break;
        start = p + 1;
    }
    return out;
}

double parse_double(const std::string& text, const std::string& path, int line, const std::string& column) {
    double v = 0;
    const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || ec != std::errc() || p != text.data() + text.size())
        throw ReferenceError(where(path, line) + ": column " + column + ": '" + text + "' is not a number");
    return v;
}

long long parse_integer(const std::string& text, const std::string& path, int line,
                        const std::string& column) {
    long long v = 0;
    const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || ec != std::errc() || p != text.data() + text.size())
        throw ReferenceError(where(path, line) + ": column " + column + ": '" + text + "' is not an integer");
    return v;
}

// typed access to one row of a table
struct Row {
    const CsvTable& t;
    std::size_t r;

    const std::string& text(const std::string& c) const { return t.rows[r][std::size_t(t.col(c))]; }

    double real(const std::string& c) const { return parse_double(text(c), t.path, t.line[r], c); }

    long long integer(const std::string& c) const { return parse_integer(text(c), t.path, t.line[r], c); }

    bool flag(const std::string& c) const {
        const long long v = integer(c);
        if (v != 0 && v != 1)
            throw ReferenceError(where(t.path, t.line[r]) + ": column " + c + ": expected 0 or 1");
        return v == 1;
    }
};

std::vector<Draw> parse_draws(const std::string& text, const std::string& path, int line) {
    std::vector<Draw> out;
    if (text.empty()) return out;
    for (const auto& tok : split(text, ' ')) {
        if (tok.size() < 3 || tok[1] != ':' || (tok[0] != 'N' && tok[0] != 'U' && tok[0] != 'R'))
            throw ReferenceError(where(path, line) + ": column draws: bad draw '" + tok + "'");
        out.push_back({tok[0], parse_double(tok.substr(2), path, line, "draws")});
    }
    return out;
}

const char* const kPlatformState[] = {"player_x", "player_y",  "player_vx", "player_vy",
                                      "enemy1_x", "enemy1_dx", "enemy2_x",  "enemy2_dx"};
const char* const kGoalState[] = {"player_x", "player_y", "player_vx", "player_vy", "player_orient",
                                  "goalie_x", "goalie_y", "goalie_vx", "goalie_vy", "goalie_orient",
                                  "ball_x",   "ball_y",   "ball_vx",   "ball_vy"};

void platform_state_values(double* v, const PlatformState& s) {
    const double x[8] = {s.px, s.py, s.vx, s.vy, s.ex[0], s.edx[0], s.ex[1], s.edx[1]};
    for (int i = 0; i < 8; i++) v[i] = x[i];
}

// compares two doubles bit for bit and records the first difference
struct Checker {
    ReplayReport& rep;
    int episode = 0, step = 0;

    void value(const std::string& column, double expected, double got) {
        std::uint64_t a, b;
        std::memcpy(&a, &expected, 8);
        std::memcpy(&b, &got, 8);
        if (a == b) return;
        const double d = std::fabs(expected - got);
        if (!(d <= rep.max_abs_diff))
            rep.max_abs_diff = std::isnan(d) ? std::numeric_limits<double>::infinity() : d;
        fail(column, expected, got);
    }

    void fail(const std::string& column, double expected, double got) {
        if (!rep.any) {
            rep.any = true;
            rep.first = {episode, step, column, expected, got};
        }
        rep.mismatches++;
    }
};

void check_replay_rng(Checker& c, const ReplayRng& rng) {
    if (rng.kind_errors) c.fail("draws (kind of draw)", 0, double(rng.kind_errors));
    if (rng.exhausted)
        c.fail("draws (more draws than recorded)", double(rng.n), double(rng.n + rng.exhausted));
    if (rng.pos < rng.n) c.fail("draws (recorded draws left unconsumed)", double(rng.n), double(rng.pos));
}

void replay_platform_episode(const RefEpisode& e, ReplaySource src, ReplayReport& rep) {
    Checker c{rep, e.episode, 0};
    PlatformState s;
    platform_reset(s);
    NumpyRng np = numpy_rng_from_key(e.key, std::size_t(e.key_len));
    double v[9];
    platform_state_values(v, s);
    for (int i = 0; i < 8; i++) c.value(std::string("init_") + kPlatformState[i], e.init_state[i], v[i]);
    for (const RefStep& r : e.steps) {
        c.step = r.step;
        bool terminal = false, truncated = false;
        if (r.step > 0) {
            PlatformStepResult out;
            if (src == ReplaySource::Draws) {
                ReplayRng rng = replay_rng(r.draws);
                out = platform_step(s, rng, r.action, r.params);
                check_replay_rng(c, rng);
            } else {
                const std::uint64_t before = np.draws;
                out = platform_step(s, np, r.action, r.params);
                c.value("n_draws", double(r.draws.size()), double(np.draws - before));
            }
            rep.steps++;
            // gym's TimeLimit(200) forces done after the 200th step
            truncated = r.step >= kPlatformSpec.max_episode_steps && !out.terminal;
            terminal = out.terminal || truncated;
            c.value("frames", r.frames, out.frames);
            c.value("reward", r.reward, out.reward);
        }
        c.value("terminal", r.terminal, terminal);
        c.value("truncated", r.truncated, truncated);
        platform_observe(v, s);
        for (int i = 0; i < 9; i++) c.value("obs" + std::to_string(i), r.obs[i], v[i]);
        platform_state_values(v, s);
        for (int i = 0; i < 8; i++) c.value(kPlatformState[i], r.state[i], v[i]);
    }
}

void replay_goal_episode(const RefEpisode& e, ReplaySource src, ReplayReport& rep) {
    Checker c{rep, e.episode, 0};
    GoalState s;
    NumpyRng np = numpy_rng_from_key(e.key, std::size_t(e.key_len));
    if (src == ReplaySource::Draws) {
        const std::vector<Draw> d = {{'U', e.reset_draw}};
        ReplayRng rng = replay_rng(d);
        goal_reset(s, rng);
        check_replay_rng(c, rng);
    } else {
        // env.seed() resets once (one uniform), then the episode's own reset()
        goal_reset(s, np);
        c.value("seed_reset_draw", e.seed_reset_draw, s.p.y);
        goal_reset(s, np);
        c.value("reset_draw", e.reset_draw, s.p.y);
    }
    double v[kGoalObsDim];
    goal_observe(v, s);
    for (int i = 0; i < kGoalRawObsDim; i++)
        c.value(std::string("init_") + kGoalState[i], e.init_state[i], v[i]);
    for (const RefStep& r : e.steps) {
        c.step = r.step;
        if (r.step > 0) {
            GoalStepResult out;
            if (src == ReplaySource::Draws) {
                ReplayRng rng = replay_rng(r.draws);
                out = goal_step(s, rng, r.action, r.params);
                check_replay_rng(c, rng);
            } else {
                const std::uint64_t before = np.draws;
                out = goal_step(s, np, r.action, r.params);
                c.value("n_draws", double(r.draws.size()), double(np.draws - before));
            }
            rep.steps++;
            c.value("frames", r.frames, out.frames);
            c.value("reward", r.reward, out.reward);
            c.value("terminal", r.terminal, out.terminal);
        }
        goal_observe(v, s);
        for (int i = 0; i < kGoalRawObsDim; i++) c.value("obs" + std::to_string(i), r.obs[i], v[i]);
        goal_observe_mpdqn(v, s);
        for (int i = 0; i < kGoalObsDim; i++) c.value("mpdqn_obs" + std::to_string(i), r.mpdqn[i], v[i]);
    }
}

}  // namespace

int CsvTable::col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); i++)
        if (header[i] == name) return int(i);
    throw ReferenceError(path + ": missing column '" + name + "'");
}

CsvTable read_csv(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw ReferenceError(path + ": cannot open file");
    CsvTable t;
    t.path = path;
    std::string s;
    int line = 0;
    bool last_had_newline = true;
    while (std::getline(in, s)) {
        line++;
        last_had_newline = !in.eof();
        if (!s.empty() && s.back() == '\r') s.pop_back();
        if (line == 1) {
            t.header = split(s, ',');
            continue;
        }
        if (s.empty()) continue;
        auto fields = split(s, ',');
        if (fields.size() != t.header.size())
            throw ReferenceError(where(path, line) + ": " + std::to_string(fields.size()) +
                                 " fields, the header has " + std::to_string(t.header.size()) +
                                 (last_had_newline ? "" : " (file truncated?)"));
        t.rows.push_back(std::move(fields));
        t.line.push_back(line);
    }
    if (line == 0) throw ReferenceError(path + ": empty file");
    return t;
}

Reference load_reference(RefEnv env, const std::string& traj_path, const std::string& episodes_path) {
    Reference ref;
    ref.env = env;
    ref.traj_path = traj_path;
    ref.episodes_path = episodes_path;
    const CsvTable et = read_csv(episodes_path);
    const CsvTable tt = read_csv(traj_path);
    const bool goal = env == RefEnv::Goal;
    const int n_state = goal ? 14 : 8;
    const char* const* state_names = goal ? kGoalState : kPlatformState;
    for (std::size_t r = 0; r < et.rows.size(); r++) {
        const Row row{et, r};
        RefEpisode e;
        e.line = et.line[r];
        e.seed = int(row.integer("seed"));
        e.episode = int(row.integer("episode"));
        e.n_steps = int(row.integer("n_steps"));
        e.ret = row.real("return");
        e.outcome = row.text("outcome");
        const auto words = split(row.text("mt_key"), ' ');
        if (words.empty() || words.size() > 2)
            throw ReferenceError(where(episodes_path, e.line) + ": column mt_key: expected one or two words");
        for (std::size_t w = 0; w < words.size(); w++) {
            const long long k = parse_integer(words[w], episodes_path, e.line, "mt_key");
            if (k < 0 || k > 0xffffffffll)
                throw ReferenceError(where(episodes_path, e.line) + ": column mt_key: word out of range");
            e.key[w] = std::uint32_t(k);
        }
        e.key_len = int(words.size());
        if (goal) {
            e.seed_reset_draw = row.real("seed_reset_draw");
            e.reset_draw = row.real("reset_draw");
        }
        for (int i = 0; i < n_state; i++)
            e.init_state.push_back(row.real(std::string("init_") + state_names[i]));
        if (e.n_steps < 0) throw ReferenceError(where(episodes_path, e.line) + ": negative n_steps");
        ref.episodes.push_back(std::move(e));
    }
    if (ref.episodes.empty()) throw ReferenceError(episodes_path + ": no episodes");

    const char* const p_names[] = {"param_run", "param_hop", "param_leap"};
    const char* const g_names[] = {"param_kickto_x", "param_kickto_y", "param_shoot1_y", "param_shoot2_y"};
    const int n_obs = goal ? 14 : 9;
    for (std::size_t r = 0; r < tt.rows.size(); r++) {
        const Row row{tt, r};
        const int line = tt.line[r];
        const int ep = int(row.integer("episode"));
        RefEpisode* e = nullptr;
        for (auto& x : ref.episodes)
            if (x.episode == ep) e = &x;
        if (!e)
            throw ReferenceError(where(traj_path, line) + ": episode " + std::to_string(ep) + " is not in " +
                                 episodes_path);
        RefStep s;
        s.line = line;
        s.step = int(row.integer("step"));
        if (s.step != int(e->steps.size()))
            throw ReferenceError(where(traj_path, line) + ": episode " + std::to_string(ep) +
                                 ": expected step " + std::to_string(e->steps.size()) + ", found " +
                                 std::to_string(s.step));
        if (s.step > 0) {
            s.action = int(row.integer("action"));
            if (s.action < 0 || s.action > 2)
                throw ReferenceError(where(traj_path, line) + ": column action: must be 0, 1 or 2");
            for (int i = 0; i < (goal ? 4 : 3); i++) s.params[i] = row.real(goal ? g_names[i] : p_names[i]);
        }
        s.frames = int(row.integer("frames"));
        s.reward = row.real("reward");
        s.terminal = row.flag("terminal");
        if (!goal) s.truncated = row.flag("truncated");
        for (int i = 0; i < n_obs; i++) s.obs.push_back(row.real("obs" + std::to_string(i)));
        if (goal) {
            for (int i = 0; i < 17; i++) s.mpdqn.push_back(row.real("mpdqn_obs" + std::to_string(i)));
            s.state = s.obs;
        } else {
            for (int i = 0; i < 8; i++) s.state.push_back(row.real(kPlatformState[i]));
        }
        s.draws = parse_draws(row.text("draws"), traj_path, line);
        const long long nd = row.integer("n_draws");
        if (nd != static_cast<long long>(s.draws.size()))
            throw ReferenceError(where(traj_path, line) + ": n_draws is " + std::to_string(nd) + " but " +
                                 std::to_string(s.draws.size()) + " draws are listed (file truncated?)");
        e->steps.push_back(std::move(s));
    }
    for (const auto& e : ref.episodes) {
        if (int(e.steps.size()) != e.n_steps + 1)
            throw ReferenceError(traj_path + ": episode " + std::to_string(e.episode) + " has " +
                                 std::to_string(e.steps.empty() ? 0 : e.steps.size() - 1) + " steps, " +
                                 where(episodes_path, e.line) + " says " + std::to_string(e.n_steps) +
                                 " (file truncated?)");
    }
    return ref;
}

ReplayReport replay_reference(const Reference& ref, ReplaySource source) {
    ReplayReport rep;
    for (const auto& e : ref.episodes) {
        if (ref.env == RefEnv::Platform)
            replay_platform_episode(e, source, rep);
        else
            replay_goal_episode(e, source, rep);
        rep.episodes++;
    }
    return rep;
}

}  // namespace hsac::envs
