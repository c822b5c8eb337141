#include "nn/action_space.h"

#include <cmath>
#include <stdexcept>

namespace hsac::nn {

namespace {

[[noreturn]] void fail(const std::string& what) {
    throw std::invalid_argument("action space: " + what);
}

std::string comp_name(std::size_t j) {
    return "continuous component " + std::to_string(j);
}

}  // namespace

ActionSpace action_space_parameterised(const std::vector<int>& param_dims, float lo, float hi, int flows) {
    ActionSpace s;
    s.discrete = {static_cast<int>(param_dims.size())};
    for (std::size_t k = 0; k < param_dims.size(); k++) {
        if (param_dims[k] == 0) continue;  // a discrete action without parameters
        ContinuousComponent c;
        c.dims = param_dims[k];
        c.lo.assign(std::size_t(param_dims[k] > 0 ? param_dims[k] : 0), lo);
        c.hi.assign(c.lo.size(), hi);
        c.mode = ContinuousMode::PerAction;
        c.discrete = 0;
        c.action = static_cast<int>(k);
        c.flows = flows;
        s.continuous.push_back(c);
    }
    return s;
}

void action_space_validate(const ActionSpace& space) {
    if (space.discrete.empty() && space.continuous.empty()) fail("no discrete and no continuous components");
    for (std::size_t i = 0; i < space.discrete.size(); i++)
        if (space.discrete[i] < 1)
            fail("discrete component " + std::to_string(i) + " has " + std::to_string(space.discrete[i]) +
                 " actions (needs at least 1)");
    int depends_on = -1;
    std::vector<std::vector<int>> owned(space.discrete.size());
    for (std::size_t i = 0; i < space.discrete.size(); i++)
        owned[i].assign(std::size_t(space.discrete[i]), 0);
    for (std::size_t j = 0; j < space.continuous.size(); j++) {
        const ContinuousComponent& c = space.continuous[j];
        if (c.dims < 1)
            fail(comp_name(j) + " has " + std::to_string(c.dims) + " dimensions (needs at least 1)");
        if (c.lo.size() != c.hi.size() || (!c.lo.empty() && c.lo.size() != std::size_t(c.dims)))
            fail(comp_name(j) + ": bounds need " + std::to_string(c.dims) + " lo and hi values (got " +
                 std::to_string(c.lo.size()) + " and " + std::to_string(c.hi.size()) + ")");
        for (std::size_t d = 0; d < c.lo.size(); d++) {
            if (!std::isfinite(c.lo[d]) || !std::isfinite(c.hi[d]))
                fail(comp_name(j) + ": bounds of dimension " + std::to_string(d) + " are not finite");
            if (!(c.lo[d] < c.hi[d]))
                fail(comp_name(j) + ": dimension " + std::to_string(d) + " has lo " +
                     std::to_string(c.lo[d]) + " ≥ hi " + std::to_string(c.hi[d]));
        }
        if (c.flows < 0 || c.flows > 16)
            fail(comp_name(j) + " asks for " + std::to_string(c.flows) + " radial flows (0 to 16)");
        if (c.mode == ContinuousMode::Independent) continue;
        if (c.discrete < 0 || std::size_t(c.discrete) >= space.discrete.size())
            fail(comp_name(j) + " depends on discrete component " + std::to_string(c.discrete) +
                 ", which does not exist");
        if (depends_on >= 0 && depends_on != c.discrete)
            fail("continuous components depend on discrete components " + std::to_string(depends_on) +
                 " and " + std::to_string(c.discrete) + "; all must depend on the same one");
        depends_on = c.discrete;
        if (c.mode == ContinuousMode::PerAction) {
            const int K = space.discrete[std::size_t(c.discrete)];
            if (c.action < 0 || c.action >= K)
                fail(comp_name(j) + " is owned by action " + std::to_string(c.action) +
                     " of discrete component " + std::to_string(c.discrete) + ", which has " +
                     std::to_string(K) + " actions");
            int& n = owned[std::size_t(c.discrete)][std::size_t(c.action)];
            if (n++) fail("discrete action " + std::to_string(c.action) + " owns two parameter vectors");
        }
    }
}

ActionLayout action_layout(const ActionSpace& space) {
    action_space_validate(space);
    ActionLayout L;
    L.D = static_cast<int>(space.discrete.size());
    L.K = space.discrete;
    for (int k : L.K) {
        L.logit_off.push_back(L.n_logits);
        L.n_logits += k;
    }
    for (const auto& c : space.continuous)
        if (c.mode != ContinuousMode::Independent) {
            L.cond = c.discrete;
            L.depends_on_discrete = true;
        }
    L.Kc = L.D > 0 ? L.K[std::size_t(L.cond)] : 1;
    int slot = 0;
    for (std::size_t j = 0; j < space.continuous.size(); j++) {
        const ContinuousComponent& c = space.continuous[j];
        const int copies = c.mode == ContinuousMode::Conditioned ? L.Kc : 1;
        if (c.mode == ContinuousMode::Conditioned) L.has_conditioned = true;
        for (int k = 0; k < copies; k++) {
            ActionHead h;
            h.component = static_cast<int>(j);
            h.copy = c.mode == ContinuousMode::Conditioned ? k : -1;
            h.action = c.mode == ContinuousMode::Conditioned ? k
                       : c.mode == ContinuousMode::PerAction ? c.action
                                                             : -1;
            h.dims = c.dims;
            h.col = L.C;
            h.slot = slot;
            h.flows = c.flows;
            L.heads.push_back(h);
            L.C += c.dims;
            for (int d = 0; d < c.dims; d++) {
                L.lo.push_back(c.lo.empty() ? -1.0f : c.lo[std::size_t(d)]);
                L.hi.push_back(c.hi.empty() ? 1.0f : c.hi[std::size_t(d)]);
            }
            L.max_head_dims = c.dims > L.max_head_dims ? c.dims : L.max_head_dims;
        }
        slot += c.dims;
    }
    L.critic_cont = slot;
    return L;
}

std::string action_space_describe(const ActionSpace& space) {
    std::string s = "discrete {";
    for (std::size_t i = 0; i < space.discrete.size(); i++)
        s += (i ? ", " : "") + std::to_string(space.discrete[i]);
    s += "}; continuous {";
    for (std::size_t j = 0; j < space.continuous.size(); j++) {
        const auto& c = space.continuous[j];
        s += (j ? ", " : "") + std::to_string(c.dims);
        if (c.mode == ContinuousMode::PerAction) s += " per-action(" + std::to_string(c.action) + ")";
        if (c.mode == ContinuousMode::Conditioned) s += " conditioned(" + std::to_string(c.discrete) + ")";
        if (c.flows) s += " +" + std::to_string(c.flows) + " flows";
    }
    return s + "}";
}

}  // namespace hsac::nn
