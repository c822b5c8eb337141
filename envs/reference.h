// Recorded trajectories of the original Python environments (../shared/reference/README.md format)
// and their replay through our ports: every step of every episode is compared bit for bit (frames,
// reward, terminal, observation, internal state), and every recorded draw must be consumed. Used by
// the tests and by `hsac replay`. File errors throw ReferenceError naming the file and line.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "envs/rng.h"

namespace hsac::envs {

struct ReferenceError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// a CSV file: header names and rows of fields, with each row's 1-based line number
struct CsvTable {
    std::string path;
    std::vector<std::string> header;
    std::vector<std::vector<std::string>> rows;
    std::vector<int> line;

    // index of a column; throws ReferenceError naming the file when it is missing
    int col(const std::string& name) const;
};

// reads a CSV file (no quoting: the reference files need none); every row must have as many fields as
// the header
CsvTable read_csv(const std::string& path);

enum class RefEnv { Platform, Goal };

// one row of a trajectory file: step 0 is the state after reset (no action)
struct RefStep {
    int line = 0;
    int step = 0;
    int action = -1;
    double params[4] = {0, 0, 0,
                        0};  // Platform: run, hop, leap; Goal: kickto_x, kickto_y, shoot1_y, shoot2_y
    int frames = 0;
    double reward = 0;
    bool terminal = false, truncated = false;
    std::vector<double> obs;    // raw observation (9 or 14 values)
    std::vector<double> mpdqn;  // Goal: the 17 MP-DQN features
    std::vector<double> state;  // Platform: player_x..enemy2_dx (8); Goal: the same as obs
    std::vector<Draw> draws;
};

struct RefEpisode {
    int line = 0;
    int seed = 0, episode = 0;
    std::uint32_t key[2] = {0, 0};
    int key_len = 0;
    int n_steps = 0;
    double ret = 0;
    std::string outcome;
    double seed_reset_draw = 0, reset_draw = 0;  // Goal only
    std::vector<double> init_state;              // the init_* columns
    std::vector<RefStep> steps;                  // steps[0] is the reset row, then n_steps steps
};

struct Reference {
    RefEnv env = RefEnv::Platform;
    std::string traj_path, episodes_path;
    std::vector<RefEpisode> episodes;
};

// loads and cross-checks a trajectory file and its episodes file (columns present, numbers parse,
// n_draws equals the number of draws, each episode has rows 0..n_steps in order)
Reference load_reference(RefEnv env, const std::string& traj_path, const std::string& episodes_path);

// where the random numbers come from during a replay
enum class ReplaySource {
    Draws,  // the recorded draws of each step (ReplayRng)
    MtKey,  // MT19937 + numpy legacy from each episode's mt_key (NumpyRng)
};

struct ReplayMismatch {
    int episode = 0, step = 0;
    std::string column;
    double expected = 0, got = 0;
};

struct ReplayReport {
    long steps = 0;  // steps compared (reset rows excluded)
    long episodes = 0;
    long mismatches = 0;  // values that differ, draw-count errors included
    double max_abs_diff = 0;
    bool any = false;  // first is valid
    ReplayMismatch first;
};

// replays every episode through the port and compares every value bit for bit
ReplayReport replay_reference(const Reference& ref, ReplaySource source);

}  // namespace hsac::envs
