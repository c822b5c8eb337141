#include "envs/combo.h"

#include "envs/registry.h"

namespace hsac::envs {

HSAC_ENV_BATCH_INSTANTIATE(ComboTask, StreamRng)

namespace {

constexpr EnvPreset kComboPresets[] = {
    {"default", "1x64 networks, 8 envs, 20,000 env steps",
     "gamma=0.5 multipass=false actor_hidden=64 critic_hidden=64 lr_actor=0.001 lr_critic=0.001 "
     "lr_alpha=0.001 "
     "tau=0.01 num_envs=8 total_env_steps=20000 warmup_steps=1000 learning_starts=500 batch=128 buffer=20000 "
     "eval_every=1000 eval_episodes=100 final_eval_episodes=1000"},
};

}  // namespace

const EnvInfo& combo_env_info() {
    static const EnvInfo info = {"combo",
                                 "two discrete choices and an aim from the observation (a test task, D = 2)",
                                 &kComboSpec,
                                 1.0,
                                 "P(hit)",
                                 kComboPresets,
                                 std::nullopt,
                                 {},
                                 &any_batch_create<ComboTask>};
    return info;
}

}  // namespace hsac::envs
