// The action-space description shared by the policy and the critics: every representation of the
// paper (section "Mixing discrete and continuous actions", cases 1–6 and their mixes) is a list of
// discrete components and a list of continuous components.
//
//   case 1  discrete {K}                      continuous {}
//   case 2  discrete {}                       continuous {m × Independent, 1 dim each (or one m-dim)}
//   case 3  discrete {}                       continuous {Independent, dims m, flows 3}
//   case 4  discrete {K}                      continuous {Conditioned on component 0, dims m}
//   case 5  discrete {K}                      continuous {PerAction k = 0..K−1, dims m_k}  (Platform, Goal)
//   case 6  discrete {K_1, ..., K_D}          continuous {}
//   mixed   any discrete components plus Independent continuous ones (e.g. buttons + steering)
//
// The derived ActionLayout fixes where everything lives:
// - logits: the policy head's first n_logits outputs, component i at logit_off[i];
// - Gaussian heads: one per Independent or PerAction component and K per Conditioned component
//   (one per discrete action); head h has dims m_h, its sample columns [col, col + m_h) of the
//   (B, C) sample, its own stack of radial flows, and its slot in the critic's continuous input;
// - critic input: every continuous component once, in order (a Conditioned component's K heads
//   share its slot: pass k of a multi-pass critic puts head k's sample there).
// Continuous actions are produced in normalised [−1, 1] units (what the critic sees and what the
// log-densities are measured in) and in environment units (bounds applied).
#pragma once

#include <string>
#include <vector>

namespace hsac::nn {

enum class ContinuousMode : int {
    Independent = 0,  // one head, independent of the discrete choice
    PerAction = 1,    // owned by one discrete action of one component (parameterised actions)
    Conditioned = 2,  // one head per discrete action of one component, all over the same space
};

struct ContinuousComponent {
    int dims = 1;
    std::vector<float> lo, hi;  // bounds per dimension; both empty means [−1, 1]
    ContinuousMode mode = ContinuousMode::Independent;
    int discrete = 0;  // PerAction, Conditioned: the discrete component depended on
    int action = -1;   // PerAction: the discrete action (0-based) that owns this parameter vector
    int flows = 0;     // radial flows between the Gaussian and the tanh, per head
};

struct ActionSpace {
    std::vector<int> discrete;  // K_i of each discrete component
    std::vector<ContinuousComponent> continuous;
};

// K discrete actions, action k owning a parameter vector of param_dims[k] dimensions (0: none) in
// [lo, hi] per dimension (Platform: {1, 1, 1}; Goal: {2, 1, 1}), each with `flows` radial flows
ActionSpace action_space_parameterised(const std::vector<int>& param_dims, float lo = -1.0f, float hi = 1.0f,
                                       int flows = 0);

// throws std::invalid_argument naming the first problem: no components, a discrete component with
// fewer than 1 action, a continuous component with dims < 1, bounds of the wrong size, non-finite or
// with lo ≥ hi, negative or more than 16 flows, a reference to a missing discrete component or
// action, two parameter vectors for one action, or PerAction/Conditioned components that depend on
// different discrete components
void action_space_validate(const ActionSpace& space);

// one Gaussian head
struct ActionHead {
    int component = 0;  // continuous component
    int copy = -1;      // Conditioned: the discrete action this head serves; −1 otherwise
    int action = -1;    // the discrete action (of the conditioning component) it belongs to; −1: all
    int dims = 0;
    int col = 0;    // first column in the (B, C) continuous sample
    int slot = 0;   // first column in the critic's continuous input
    int flows = 0;  // radial flows of this head
};

struct ActionLayout {
    int D = 0;                   // discrete components
    std::vector<int> K;          // actions per component
    std::vector<int> logit_off;  // first logit of each component
    int n_logits = 0;
    int cond = 0;  // the discrete component continuous heads may depend on (0 when none does)
    int Kc = 1;    // its number of actions (1 when D = 0): the width of per-action outputs
    std::vector<ActionHead> heads;
    int C = 0;                         // continuous sample columns (Σ head dims)
    std::vector<float> lo, hi;         // bounds per sample column
    int critic_cont = 0;               // continuous inputs of the critic (each component once)
    bool depends_on_discrete = false;  // some head is PerAction or Conditioned
    bool has_conditioned = false;
    int max_head_dims = 0;
};

// validates space and derives its layout
ActionLayout action_layout(const ActionSpace& space);

// a one-line description, e.g. "discrete {3}; continuous {1 per-action(0), 1 per-action(1), ...}"
std::string action_space_describe(const ActionSpace& space);

}  // namespace hsac::nn
