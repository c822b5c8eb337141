#include "nn/policy_file.h"

#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "nn/blob.h"

namespace hsac::nn {

namespace {

constexpr char kPolicyMagic[] = "hsac-policy";
constexpr std::uint32_t kPolicyVersion = 3;  // 2: the passthrough; 3: the env options

[[noreturn]] void bad(const std::string& what, const std::string& why) {
    throw std::runtime_error(what + ": " + why);
}

}  // namespace

std::string policy_file_encode(const PolicyFile& f) {
    BlobWriter w(kPolicyMagic, kPolicyVersion);
    w.put_string(f.env);
    w.put<std::int32_t>(f.eval.envs);
    w.put<std::int32_t>(f.eval.episodes);
    w.put<std::uint64_t>(f.eval.seed);
    const PolicySpec& s = f.spec;
    w.put<std::int32_t>(s.obs);
    w.put_array(s.hidden.data(), s.hidden.size());
    w.put<std::int32_t>(static_cast<std::int32_t>(s.act));
    w.put<float>(s.log_std_min);
    w.put<float>(s.log_std_max);
    w.put_array(s.space.discrete.data(), s.space.discrete.size());
    w.put<std::uint64_t>(s.space.continuous.size());
    for (const ContinuousComponent& c : s.space.continuous) {
        for (int v : {c.dims, static_cast<int>(c.mode), c.discrete, c.action, c.flows})
            w.put<std::int32_t>(v);
        w.put_array(c.lo.data(), c.lo.size());
        w.put_array(c.hi.data(), c.hi.size());
    }
    w.put_array(s.passthrough.data(), s.passthrough.size());
    w.put_array(f.params.data(), f.params.size());
    w.put_string(f.env_options);
    return w.finish();
}

PolicyFile policy_file_decode(std::string_view bytes, const std::string& what) {
    if (bytes.size() > kPolicyMaxBytes) bad(what, "larger than a policy file can be");
    BlobReader rd(bytes, kPolicyMagic, kPolicyVersion, what);
    PolicyFile f;
    f.env = rd.get_string();
    if (f.env.empty() || f.env.size() > 64)
        bad(what, "field 'env' must name an environment (1 to 64 characters)");
    f.eval.envs = rd.get<std::int32_t>();
    f.eval.episodes = rd.get<std::int32_t>();
    f.eval.seed = rd.get<std::uint64_t>();
    if (f.eval.envs < 1 || f.eval.envs > 4096) bad(what, "field 'eval.envs' is outside [1, 4096]");
    if (f.eval.episodes < 1 || f.eval.episodes > 100000000)
        bad(what, "field 'eval.episodes' is outside [1, 1e8]");
    PolicySpec& s = f.spec;
    s.obs = rd.get<std::int32_t>();
    if (s.obs < 1 || s.obs > kPolicyMaxObs)
        bad(what, "field 'obs' = " + std::to_string(s.obs) + " is outside [1, " +
                      std::to_string(kPolicyMaxObs) + "]");
    s.hidden = rd.get_vector<int>(kPolicyMaxLayers, "hidden");
    for (int h : s.hidden)
        if (h < 1 || h > kPolicyMaxWidth)
            bad(what, "field 'hidden' has a width " + std::to_string(h) + " outside [1, " +
                          std::to_string(kPolicyMaxWidth) + "]");
    const auto act = rd.get<std::int32_t>();
    if (act < 0 || act > static_cast<int>(kernels::Act::Tanh))
        bad(what, "field 'activation' = " + std::to_string(act) + " is not an activation");
    s.act = static_cast<kernels::Act>(act);
    s.log_std_min = rd.get<float>();
    s.log_std_max = rd.get<float>();
    if (!std::isfinite(s.log_std_min) || !std::isfinite(s.log_std_max) || !(s.log_std_min < s.log_std_max) ||
        s.log_std_min < -20 || s.log_std_max > 20)
        bad(what, "fields 'log_std_min/max' are not a range within [-20, 20]");
    s.space.discrete = rd.get_vector<int>(16, "discrete");
    for (int k : s.space.discrete)
        if (k < 1 || k > kPolicyMaxWidth)
            bad(what, "field 'discrete' has " + std::to_string(k) + " choices, outside [1, " +
                          std::to_string(kPolicyMaxWidth) + "]");
    const auto nc = rd.get<std::uint64_t>();
    if (nc > 64)
        bad(what, "field 'continuous' has " + std::to_string(nc) + " components, at most 64 allowed");
    for (std::uint64_t j = 0; j < nc; j++) {
        ContinuousComponent c;
        c.dims = rd.get<std::int32_t>();
        const auto mode = rd.get<std::int32_t>();
        c.discrete = rd.get<std::int32_t>();
        c.action = rd.get<std::int32_t>();
        c.flows = rd.get<std::int32_t>();
        if (c.dims < 1 || c.dims > 256)
            bad(what, "continuous component " + std::to_string(j) + " has dims outside [1, 256]");
        if (mode < 0 || mode > static_cast<int>(ContinuousMode::Conditioned))
            bad(what, "continuous component " + std::to_string(j) + " has mode " + std::to_string(mode));
        c.mode = static_cast<ContinuousMode>(mode);
        c.lo = rd.get_vector<float>(256, "continuous lo");
        c.hi = rd.get_vector<float>(256, "continuous hi");
        s.space.continuous.push_back(c);
    }
    if (rd.version() >= 2) s.passthrough = rd.get_vector<float>(std::size_t(256) * 4097, "passthrough");
    // the space's own checks (references, flows, bounds), then the parameter count of this shape
    Policy pol;
    ParamLayout layout;
    try {
        pol = policy_layout(layout, s);
    } catch (const std::invalid_argument& e) {
        bad(what, std::string("the network it describes is invalid: ") + e.what());
    }
    f.params = rd.get_vector<float>(layout.size, "parameters");
    if (f.params.size() != layout.size)
        bad(what, "field 'parameters' has " + std::to_string(f.params.size()) +
                      " entries, the network needs " + std::to_string(layout.size));
    if (rd.version() >= 3) {
        f.env_options = rd.get_string();
        if (f.env_options.size() > 4096) bad(what, "field 'env_options' is longer than 4096 characters");
    }
    rd.expect_end();
    for (std::size_t i = 0; i < f.params.size(); i++)
        if (!std::isfinite(f.params[i])) bad(what, "parameter " + std::to_string(i) + " is not finite");
    return f;
}

}  // namespace hsac::nn
