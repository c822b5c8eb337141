#include "apps/env_adapter.h"

#include <type_traits>
#include <vector>

#include "apps/cli.h"
#include "envs/batch.h"
#include "rl/blob.h"

namespace hsac::apps {

namespace {

constexpr char kEnvMagic[] = "hsac-envbatch";

template <class Task>
class EnvAdapter final : public rl::BatchEnv {
public:
    using Batch = envs::EnvBatch<Task, envs::StreamRng>;
    static_assert(std::is_trivially_copyable_v<typename Task::State>, "env state must be plain data");
    static_assert(std::is_trivially_copyable_v<envs::StreamRng>, "env streams must be plain data");

    EnvAdapter(int n, std::uint64_t seed) : b_(envs::env_batch_create<Task, envs::StreamRng>(n, seed)) {}

    int num_envs() const override { return b_.n; }

    int obs_dim() const override { return Task::spec.obs_dim; }

    void reset_range(int begin, int end, float* obs) override { envs::reset_range(b_, begin, end, obs); }

    void step_range(int begin, int end, const std::int32_t* ad, const float* ac,
                    const rl::EnvStepIO& io) override {
        const envs::BatchActions a{ad, ac};
        const envs::BatchOutputs out{io.obs, io.final_obs, io.reward, io.terminated, io.truncated, nullptr};
        envs::step_range(b_, begin, end, a, out);
        // success: Goal pays 50 exactly when the ball enters the net
        for (int i = begin; i < end; i++)
            io.success[i] = std::is_same_v<Task, envs::GoalTask> && io.terminated[i] && io.reward[i] >= 50.0f;
    }

    std::string save_state() const override {
        rl::BlobWriter w(kEnvMagic, 1);
        w.put_string(Task::spec.name);
        w.put_array(b_.state.data(), b_.state.size());
        w.put_array(b_.rng.data(), b_.rng.size());
        w.put_array(b_.episode_step.data(), b_.episode_step.size());
        return w.finish();
    }

    void load_state(const std::string& blob) override {
        rl::BlobReader rd(blob, kEnvMagic, 1, "env state");
        const std::string name = rd.get_string();
        if (name != Task::spec.name)
            throw std::runtime_error("env state: saved for '" + name + "', not '" + Task::spec.name + "'");
        Batch nb = b_;
        rd.get_array(nb.state.data(), nb.state.size(), "env states");
        rd.get_array(nb.rng.data(), nb.rng.size(), "env streams");
        rd.get_array(nb.episode_step.data(), nb.episode_step.size(), "env step counters");
        rd.expect_end();
        b_ = std::move(nb);
    }

private:
    Batch b_;
};

const envs::EnvSpec* spec_of(const std::string& name) {
    if (name == "platform") return &envs::kPlatformSpec;
    if (name == "goal") return &envs::kGoalSpec;
    if (name == "pendulum") return &envs::kPendulumSpec;
    return nullptr;
}

const envs::EnvSpec& spec_or_throw(const std::string& name) {
    const envs::EnvSpec* s = spec_of(name);
    if (!s) throw UsageError("unknown environment '" + name + "' (known: platform, goal, pendulum)");
    return *s;
}

}  // namespace

bool env_known(const std::string& name) {
    return spec_of(name) != nullptr;
}

std::unique_ptr<rl::BatchEnv> env_create(const std::string& name, int n, std::uint64_t seed) {
    spec_or_throw(name);
    if (name == "platform") return std::make_unique<EnvAdapter<envs::PlatformTask>>(n, seed);
    if (name == "goal") return std::make_unique<EnvAdapter<envs::GoalTask>>(n, seed);
    return std::make_unique<EnvAdapter<envs::PendulumTask>>(n, seed);
}

int env_obs_dim(const std::string& name) {
    return spec_or_throw(name).obs_dim;
}

nn::ActionSpace env_action_space(const std::string& name, int flows) {
    const envs::EnvSpec& s = spec_or_throw(name);
    if (s.num_discrete == 0) {
        nn::ActionSpace a;
        nn::ContinuousComponent c;
        c.dims = s.num_params;
        c.flows = flows;
        a.continuous.push_back(c);
        return a;
    }
    std::vector<int> dims(s.param_dims, s.param_dims + s.num_discrete);
    return nn::action_space_parameterised(dims, -1.0f, 1.0f, flows);
}

double env_reward_scale(const std::string& name) {
    return name == "goal" ? envs::kGoalRewardScale : 1.0;
}

}  // namespace hsac::apps
