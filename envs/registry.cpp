#include "envs/registry.h"

#include <stdexcept>

namespace hsac::envs {

// the registry line: each name N has `const EnvInfo& N_env_info()` in envs/N.cpp
#define HSAC_ENVS(X) \
    X(platform) X(goal) X(hfo) X(drive) X(pendulum) X(lunar) X(walker) X(walker_hardcore) X(combo)

#define HSAC_ENV_DECLARE(N) const EnvInfo& N##_env_info();
HSAC_ENVS(HSAC_ENV_DECLARE)
#undef HSAC_ENV_DECLARE

std::span<const EnvInfo* const> env_registry() {
#define HSAC_ENV_ROW(N) &N##_env_info(),
    static const EnvInfo* const rows[] = {HSAC_ENVS(HSAC_ENV_ROW)};
#undef HSAC_ENV_ROW
    return rows;
}

const EnvInfo& env_default() {
    return *env_registry()[0];
}

const EnvInfo* env_find(std::string_view name) {
    for (const EnvInfo* e : env_registry())
        if (name == e->name) return e;
    return nullptr;
}

const EnvInfo& env_get(std::string_view name) {
    const EnvInfo* e = env_find(name);
    if (!e)
        throw std::invalid_argument("unknown environment '" + std::string(name) + "' (known: " + env_names() +
                                    ")");
    return *e;
}

std::string env_names(std::string_view sep) {
    std::string s;
    for (const EnvInfo* e : env_registry()) s.append(s.empty() ? "" : sep).append(e->name);
    return s;
}

const EnvPreset* env_preset_find(const EnvInfo& env, std::string_view name) {
    for (const EnvPreset& p : env.presets)
        if (name == p.name) return &p;
    return nullptr;
}

std::string env_preset_names(const EnvInfo& env) {
    std::string s;
    for (const EnvPreset& p : env.presets) s.append(s.empty() ? "" : ", ").append(p.name);
    return s;
}

int env_option_index(const EnvInfo& env, std::string_view name) {
    for (std::size_t k = 0; k < env.options.size(); k++)
        if (name == env.options[k].name) return static_cast<int>(k);
    return -1;
}

std::string env_option_names(const EnvInfo& env) {
    std::string out;
    for (const EnvOption& o : env.options) out += (out.empty() ? "" : ", ") + std::string(o.name);
    return out.empty() ? "none" : out;
}

}  // namespace hsac::envs
