#include "apps/env_adapter.h"

#include <algorithm>
#include <stdexcept>

#include "apps/cli.h"
#include "nn/blob.h"

namespace hsac::apps {

namespace {

static_assert(
    static_cast<int>(envs::ParamMode::Independent) == static_cast<int>(nn::ContinuousMode::Independent) &&
    static_cast<int>(envs::ParamMode::PerAction) == static_cast<int>(nn::ContinuousMode::PerAction) &&
    static_cast<int>(envs::ParamMode::Conditioned) == static_cast<int>(nn::ContinuousMode::Conditioned));

constexpr char kEnvMagic[] = "hsac-envbatch";
constexpr std::uint32_t kEnvVersion = 2;  // 2: batch bytes from envs::batch_save (heap-state replay)

class EnvAdapter final : public rl::BatchEnv {
public:
    EnvAdapter(const envs::EnvInfo& env, int n, std::uint64_t seed, std::span<const double> options)
        : env_(env), b_(env.create(n, seed)) {
        if (!options.empty()) b_->set_options(options);
    }

    int num_envs() const override { return b_->num_envs(); }

    int obs_dim() const override { return env_.spec->obs_dim; }

    int max_episode_steps() const override { return env_.spec->max_episode_steps; }

    void reset_range(int begin, int end, float* obs) override { b_->reset_range(begin, end, obs); }

    void step_range(int begin, int end, const std::int32_t* ad, const float* ac,
                    const rl::EnvStepIO& io) override {
        const envs::BatchActions a{ad, ac};
        const envs::BatchOutputs out{io.obs,       io.final_obs, io.reward, io.terminated,
                                     io.truncated, nullptr,      io.success};
        b_->step_range(begin, end, a, out);
    }

    std::string save_state() const override {
        nn::BlobWriter w(kEnvMagic, kEnvVersion);
        w.put_string(env_.name);
        w.put_string(b_->save());
        return w.finish();
    }

    void load_state(const std::string& blob) override {
        nn::BlobReader rd(blob, kEnvMagic, kEnvVersion, "env state");
        if (rd.version() != kEnvVersion)
            throw std::runtime_error("env state: format version " + std::to_string(rd.version()) +
                                     " is no longer read (this build reads " + std::to_string(kEnvVersion) +
                                     ")");
        const std::string name = rd.get_string();
        if (name != env_.name)
            throw std::runtime_error("env state: saved for '" + name + "', not '" + env_.name + "'");
        const std::string bytes = rd.get_string();
        rd.expect_end();
        b_->load(bytes);
    }

private:
    const envs::EnvInfo& env_;
    std::unique_ptr<envs::AnyBatch> b_;
};

}  // namespace

const envs::EnvInfo& env_info(const std::string& name) {
    const envs::EnvInfo* e = envs::env_find(name);
    if (!e) throw UsageError("unknown environment '" + clip(name) + "' (known: " + envs::env_names() + ")");
    return *e;
}

std::string env_help_lines(const std::string& indent) {
    std::size_t w = 0;
    for (const envs::EnvInfo* e : envs::env_registry()) w = std::max(w, std::string(e->name).size());
    std::string out;
    for (const envs::EnvInfo* e : envs::env_registry()) {
        std::string name = e->name;
        name.resize(w + 2, ' ');
        out += indent + name + e->help + " (presets: " + envs::env_preset_names(*e) + ")\n";
    }
    return out;
}

std::unique_ptr<rl::BatchEnv> env_create(const envs::EnvInfo& env, int n, std::uint64_t seed,
                                         std::span<const double> options) {
    return std::make_unique<EnvAdapter>(env, n, seed, options);
}

nn::ActionSpace env_action_space(const envs::EnvInfo& env, int flows) {
    const envs::ActionDesc& d = env.spec->action;
    if (const char* p = envs::action_desc_problem(d); *p)
        throw std::logic_error(std::string("env registry: ") + env.name + "'s action description: " + p);
    nn::ActionSpace s;
    s.discrete.assign(d.choices, d.choices + d.num_discrete);
    for (int j = 0; j < d.num_continuous; j++) {
        const envs::ContinuousDesc& c = d.continuous[j];
        nn::ContinuousComponent n;
        n.dims = c.dims;
        n.mode = static_cast<nn::ContinuousMode>(static_cast<int>(c.mode));
        n.discrete = c.mode == envs::ParamMode::Independent ? 0 : c.discrete;
        n.action = c.mode == envs::ParamMode::PerAction ? c.action : -1;
        n.flows = flows;
        // The learner and the env exchange normalised units (the task maps [−1, 1] to low/high
        // itself); the bounds here are what a policy reports in environment units (the C API's and
        // the ONNX graph's `continuous`, mid + half·b). A Conditioned component's K blocks share one
        // set of bounds in nn::ActionSpace.
        const int off = envs::action_param_offset(d, j);
        n.lo.assign(d.low + off, d.low + off + c.dims);
        n.hi.assign(d.high + off, d.high + off + c.dims);
        const int blocks = c.mode == envs::ParamMode::Conditioned ? d.choices[c.discrete] : 1;
        for (int k = 1; k < blocks; k++)
            if (!std::equal(n.lo.begin(), n.lo.end(), d.low + off + k * c.dims) ||
                !std::equal(n.hi.begin(), n.hi.end(), d.high + off + k * c.dims))
                throw std::logic_error(std::string("env registry: ") + env.name +
                                       ": a conditioned component's heads have different bounds");
        s.continuous.push_back(n);
    }
    return s;
}

}  // namespace hsac::apps
