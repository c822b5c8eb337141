// The C API of include/hsac/env.h over the env registry (envs/registry.h): the envs `hsac eval`
// steps, created by the registry row's own create function. No exception leaves this file.
#include "hsac/env.h"

#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "envs/registry.h"

#include "capi/error.h"

struct hsac_env {
    const hsac::envs::EnvInfo* info = nullptr;
    std::unique_ptr<hsac::envs::AnyBatch> batch;
    std::vector<float> final_obs;  // for callers that pass no final_obs
    std::vector<double> options;   // the env's option values (EnvInfo::options order)
};

namespace {

using hsac::capi::set_error;

hsac_env* env_new(const char* name, int n, uint64_t seed, hsac_error* err) {
    const hsac::envs::EnvInfo* info = name ? hsac::envs::env_find(name) : nullptr;
    if (!info) {
        set_error(err, HSAC_ERR_ARGUMENT,
                  std::string("unknown environment '") + (name ? name : "(null)") +
                      "' (known: " + hsac::envs::env_names() + ")");
        return nullptr;
    }
    if (n < 1 || n > 4096) {
        set_error(err, HSAC_ERR_ARGUMENT, "hsac_env_new: n = " + std::to_string(n) + " is outside [1, 4096]");
        return nullptr;
    }
    try {
        auto env = std::make_unique<hsac_env>();
        env->info = info;
        env->batch = info->create(n, seed);
        env->final_obs.assign(std::size_t(n) * std::size_t(info->spec->obs_dim), 0.0f);
        for (const hsac::envs::EnvOption& o : info->options) env->options.push_back(o.def);
        set_error(err, HSAC_OK, "");
        return env.release();
    } catch (const std::bad_alloc&) {
        throw;  // hsac_env_new's
    } catch (const std::exception& e) {
        set_error(err, HSAC_ERR_ARGUMENT, std::string("hsac_env_new: ") + e.what());
    }
    return nullptr;
}

}  // namespace

extern "C" {

const char* hsac_env_names(void) {
    try {
        static const std::string names = hsac::envs::env_names(" ");
        return names.c_str();
    } catch (...) {
        return "";
    }
}

hsac_env* hsac_env_new(const char* name, int n, uint64_t seed, hsac_error* err) {
    try {
        return env_new(name, n, seed, err);
    } catch (...) {
        set_error(err, HSAC_ERR_MEMORY, "hsac_env_new: out of memory");
        return nullptr;
    }
}

void hsac_env_free(hsac_env* env) {
    delete env;
}

hsac_status hsac_env_info_get(const hsac_env* env, hsac_env_info* info) {
    if (!env || !info) return HSAC_ERR_ARGUMENT;
    const hsac::envs::EnvSpec& s = *env->info->spec;
    info->name = env->info->name;
    info->num_envs = env->batch->num_envs();
    info->obs_size = s.obs_dim;
    info->discrete_width = hsac::envs::action_discrete_width(s.action);
    info->num_columns = s.action.num_params > 0 ? s.action.num_params : 1;
    info->max_episode_steps = s.max_episode_steps;
    return HSAC_OK;
}

hsac_status hsac_env_set_option(hsac_env* env, const char* name, double value, hsac_error* err) {
    if (!env || !name) {
        set_error(err, HSAC_ERR_ARGUMENT, "hsac_env_set_option: env or name is NULL");
        return HSAC_ERR_ARGUMENT;
    }
    try {
        const int k = hsac::envs::env_option_index(*env->info, name);
        if (k < 0) {
            set_error(err, HSAC_ERR_ARGUMENT,
                      std::string("hsac_env_set_option: env '") + env->info->name + "' has no option '" +
                          name + "' (known: " + hsac::envs::env_option_names(*env->info) + ")");
            return HSAC_ERR_ARGUMENT;
        }
        const hsac::envs::EnvOption& o = env->info->options[std::size_t(k)];
        if (!(value >= o.lo && value <= o.hi)) {
            char b[160];
            std::snprintf(b, sizeof b, "hsac_env_set_option: %s = %g is outside [%g, %g]", name, value, o.lo,
                          o.hi);
            set_error(err, HSAC_ERR_ARGUMENT, b);
            return HSAC_ERR_ARGUMENT;
        }
        std::vector<double> next = env->options;
        next[std::size_t(k)] = value;
        env->batch->set_options(next);
        env->options = std::move(next);
        set_error(err, HSAC_OK, "");
        return HSAC_OK;
    } catch (const std::bad_alloc&) {
        set_error(err, HSAC_ERR_MEMORY, "hsac_env_set_option: out of memory");
        return HSAC_ERR_MEMORY;
    } catch (const std::exception& e) {
        // the message's own string may fail to allocate: then the plain one
        try {
            set_error(err, HSAC_ERR_ARGUMENT, std::string("hsac_env_set_option: ") + e.what());
        } catch (...) {
            set_error(err, HSAC_ERR_ARGUMENT, "hsac_env_set_option: refused");
        }
    } catch (...) {
        set_error(err, HSAC_ERR_ARGUMENT, "hsac_env_set_option: refused");
    }
    return HSAC_ERR_ARGUMENT;
}

hsac_status hsac_env_reset(hsac_env* env, float* obs) {
    if (!env || !obs) return HSAC_ERR_ARGUMENT;
    env->batch->reset_range(0, env->batch->num_envs(), obs);
    return HSAC_OK;
}

hsac_status hsac_env_step(hsac_env* env, const int32_t* discrete, const float* normalized,
                          const hsac_env_step_out* out) {
    if (!env || !discrete || !normalized || !out || !out->obs || !out->reward || !out->terminated ||
        !out->truncated)
        return HSAC_ERR_ARGUMENT;
    // the tasks index their tables by the choice: a choice out of range or a non-finite parameter is
    // refused before anything is stepped
    const hsac::envs::ActionDesc& ad = env->info->spec->action;
    const int n = env->batch->num_envs(), dw = hsac::envs::action_discrete_width(ad);
    const int cw = ad.num_params > 0 ? ad.num_params : 1;
    for (int i = 0; i < n; i++) {
        for (int c = 0; c < dw; c++) {
            const int32_t k = discrete[std::size_t(i) * dw + c];
            if (k < 0 || k >= (ad.num_discrete > 0 ? ad.choices[c] : 1)) return HSAC_ERR_ARGUMENT;
        }
        for (int j = 0; j < cw; j++)
            if (!std::isfinite(normalized[std::size_t(i) * cw + j])) return HSAC_ERR_ARGUMENT;
    }
    const hsac::envs::BatchActions a{discrete, normalized};
    const hsac::envs::BatchOutputs o{out->obs,       out->final_obs ? out->final_obs : env->final_obs.data(),
                                     out->reward,    out->terminated,
                                     out->truncated, nullptr,
                                     out->success};
    env->batch->step_range(0, env->batch->num_envs(), a, o);
    return HSAC_OK;
}

}  // extern "C"
