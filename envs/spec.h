// What a learner needs to know about an environment's spaces (DESIGN.md §3), in the vocabulary of
// nn::ActionSpace: D discrete components with K_i choices each, and continuous components of m_j
// dimensions, each independent of the discrete choice, owned by one discrete action (parameterised
// actions, Platform/Goal/HFO), or conditioned on a discrete component (one head per action).
//
// What reaches the environment each step (EnvBatch::step_range):
//   discrete row (max(D, 1) int32)   one choice per component (a single 0 when D = 0)
//   parameter row (C floats)         every continuous column in [−1, 1], components in order; a
//                                    PerAction component's block is read only when its action is
//                                    chosen; a Conditioned component has K blocks of m, one per action
// The task maps [−1, 1] to its own units; low/high below are those units, per column.
#pragma once

namespace hsac::envs {

inline constexpr int kMaxDiscrete = 4;    // discrete components
inline constexpr int kMaxContinuous = 8;  // continuous components
inline constexpr int kMaxParams = 8;      // parameter columns C

// the same values as nn::ContinuousMode (apps converts one to the other by value)
enum class ParamMode : int {
    Independent = 0,  // one head, whatever the discrete choice (steering, throttle)
    PerAction = 1,    // the parameter vector of one discrete action (parameterised actions)
    Conditioned = 2,  // one head per action of a discrete component, all over the same space
};

struct ContinuousDesc {
    int dims = 1;
    ParamMode mode = ParamMode::Independent;
    int discrete = 0;  // PerAction, Conditioned: the discrete component depended on
    int action = -1;   // PerAction: the owning action
};

struct ActionDesc {
    int num_discrete = 0;            // D; 0 means continuous only
    int choices[kMaxDiscrete] = {};  // K_i of each component
    int num_continuous = 0;          // continuous components
    ContinuousDesc continuous[kMaxContinuous] = {};
    int num_params = 0;          // C: the columns of a parameter row (see above)
    float low[kMaxParams] = {};  // per column, environment units
    float high[kMaxParams] = {};
};

struct EnvSpec {
    const char* name;
    int obs_dim;
    ActionDesc action;
    int max_episode_steps;  // the time limit that sets `truncated`
};

// int32 entries of one env's discrete row: max(D, 1)
constexpr int action_discrete_width(const ActionDesc& a) {
    return a.num_discrete > 0 ? a.num_discrete : 1;
}

// the parameter columns the components above occupy (Σ dims, K·dims for a Conditioned component)
constexpr int action_param_columns(const ActionDesc& a) {
    int c = 0;
    for (int j = 0; j < a.num_continuous; j++) {
        const ContinuousDesc& d = a.continuous[j];
        c += d.mode == ParamMode::Conditioned ? d.dims * a.choices[d.discrete] : d.dims;
    }
    return c;
}

// the first parameter column of continuous component j
constexpr int action_param_offset(const ActionDesc& a, int j) {
    int c = 0;
    for (int i = 0; i < j; i++) {
        const ContinuousDesc& d = a.continuous[i];
        c += d.mode == ParamMode::Conditioned ? d.dims * a.choices[d.discrete] : d.dims;
    }
    return c;
}

// parameterised actions (Platform, Goal, HFO): one discrete component of K actions, action k owning
// dims[k] parameters (0: none), with bounds per column
template <int K>
constexpr ActionDesc action_parameterised(const int (&dims)[K], const float* low, const float* high) {
    ActionDesc a;
    a.num_discrete = 1;
    a.choices[0] = K;
    for (int k = 0; k < K; k++) {
        if (dims[k] == 0) continue;
        a.continuous[a.num_continuous++] = {dims[k], ParamMode::PerAction, 0, k};
        a.num_params += dims[k];
    }
    for (int c = 0; c < a.num_params; c++) {
        a.low[c] = low[c];
        a.high[c] = high[c];
    }
    return a;
}

// the first problem of a description as text ("" when valid): counts within the limits, K_i ≥ 1,
// dims ≥ 1, references to existing components and actions, num_params equal to the columns, bounds
// with low < high
const char* action_desc_problem(const ActionDesc& a);

}  // namespace hsac::envs
