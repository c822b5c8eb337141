#include "envs/spec.h"

namespace hsac::envs {

const char* action_desc_problem(const ActionDesc& a) {
    if (a.num_discrete < 0 || a.num_discrete > kMaxDiscrete) return "too many discrete components";
    if (a.num_continuous < 0 || a.num_continuous > kMaxContinuous) return "too many continuous components";
    if (a.num_discrete == 0 && a.num_continuous == 0) return "no action components";
    for (int i = 0; i < a.num_discrete; i++)
        if (a.choices[i] < 1) return "a discrete component has no choices";
    for (int j = 0; j < a.num_continuous; j++) {
        const ContinuousDesc& c = a.continuous[j];
        if (c.dims < 1) return "a continuous component has no dimensions";
        if (c.mode == ParamMode::Independent) continue;
        if (c.discrete < 0 || c.discrete >= a.num_discrete)
            return "a continuous component depends on a missing discrete component";
        if (c.mode == ParamMode::PerAction && (c.action < 0 || c.action >= a.choices[c.discrete]))
            return "a parameter vector belongs to a missing action";
    }
    if (action_param_columns(a) != a.num_params) return "num_params differs from the components' columns";
    if (a.num_params > kMaxParams) return "too many parameter columns";
    for (int c = 0; c < a.num_params; c++)
        if (!(a.low[c] < a.high[c])) return "a parameter column has low >= high";
    return "";
}

}  // namespace hsac::envs
