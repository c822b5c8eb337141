// The C API of include/hsac/policy.h over nn/: a policy file decoded by nn::policy_file_decode (every
// field checked), its torso and head pre-packed once, and nn::policy_act on a per-thread cache. No
// exception leaves this file: each entry point catches and turns what it caught into an hsac_status.
#include "hsac/policy.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "nn/policy.h"
#include "nn/policy_file.h"

#include "capi/cpu_check.h"
#include "capi/error.h"

// hsac_policy_info hands out the layout's own int arrays as int32_t
static_assert(std::is_same_v<int, std::int32_t>);

struct hsac_policy {
    hsac::nn::PolicyFile file;
    hsac::nn::Policy pol;
    std::vector<float> packed;                // nn::mlp_pack of the torso and head, once
    std::vector<std::int32_t> column_action;  // per continuous column, the owning discrete action
};

struct hsac_workspace {
    const hsac_policy* owner = nullptr;
    int max_batch = 0;
    hsac::nn::PolicyCache<float> cache;
    std::vector<float> eps, uni;  // (max_batch, C) normals, (D, max_batch) uniforms
};

namespace {

using hsac::nn::ActionLayout;

using hsac::capi::set_error;

void set_ok(hsac_error* err) {
    set_error(err, HSAC_OK, "");
}

// the CPU check first (before any code built for the kernels' instruction sets runs), then f; any
// exception f lets out (out of memory while building a message) becomes an error, never a throw
template <class R, class F>
R guarded(hsac_error* err, R fail, F&& f) noexcept {
    if (const char* missing = hsac::capi::cpu_missing(hsac::capi::cpu_compiled())) {
        if (err) {
            err->code = HSAC_ERR_CPU;
            std::snprintf(err->message, sizeof(err->message),
                          "this CPU lacks %s, which libhsac_policy was built for", missing);
        }
        return fail;
    }
    try {
        return f();
    } catch (...) {
        set_error(err, HSAC_ERR_MEMORY, "libhsac_policy: out of memory");
        return fail;
    }
}

const char* activation_name(hsac::kernels::Act a) {
    switch (a) {
        case hsac::kernels::Act::Identity:
            return "identity";
        case hsac::kernels::Act::Relu:
            return "relu";
        case hsac::kernels::Act::LeakyRelu:
            return "leaky_relu";
        case hsac::kernels::Act::Tanh:
            return "tanh";
    }
    return "unknown";
}

// SplitMix64 (Steele, Lea, Flood 2014): the stochastic mode's noise, a function of the seed alone
struct SplitMix {
    std::uint64_t s;

    std::uint64_t next() {
        std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }

    // in [0, 1) with 24 random bits (every float of the grid representable)
    float uniform() { return float(next() >> 40) * 0x1.0p-24f; }

    // Box-Muller in double from two uniforms in (0, 1]
    float normal() {
        const double u1 = (double(next() >> 11) + 1.0) * 0x1.0p-53;
        const double u2 = double(next() >> 11) * 0x1.0p-53;
        return float(std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2));
    }
};

// n rows (arguments already checked): noise, nn::policy_act on the packed weights straight into out,
// then the finiteness checks and the clamp to the bounds
hsac_status act_rows(const hsac_policy& p, hsac_workspace& ws, int n, const float* obs, bool stochastic,
                     std::uint64_t seed, const hsac_action& out) {
    const ActionLayout& L = p.pol.lay;
    const int C = L.C, D = L.D;
    // a non-finite observation would be hidden by a ReLU (max(NaN, 0) = 0) and acted on: refuse it
    for (std::size_t k = 0; k < std::size_t(n) * std::size_t(p.file.spec.obs); k++)
        if (!std::isfinite(obs[k])) return HSAC_ERR_NUMERIC;
    if (stochastic) {
        // row by row: C normals, then one uniform per discrete component (row 0 is a single act)
        SplitMix rng{seed};
        for (int r = 0; r < n; r++) {
            for (int j = 0; j < C; j++) ws.eps[std::size_t(r) * C + j] = rng.normal();
            for (int i = 0; i < D; i++) ws.uni[std::size_t(i) * n + r] = rng.uniform();
        }
    }
    hsac::nn::policy_act(out.discrete, C > 0 ? out.continuous : nullptr, ws.cache, obs,
                         stochastic && C > 0 ? ws.eps.data() : nullptr,
                         stochastic && D > 0 ? ws.uni.data() : nullptr, p.file.params.data(), p.pol, n,
                         p.packed.data());
    // a non-finite probability or action is reported, never handed out as an action
    bool finite = true;
    for (std::size_t k = 0; k < std::size_t(n) * std::size_t(L.n_logits); k++)
        finite = finite && std::isfinite(ws.cache.p[k]);
    // mid + half·b can round past a bound by an ulp (bounds of very different magnitudes): clamp
    for (int r = 0; r < n; r++)
        for (int j = 0; j < C; j++) {
            float& a = out.continuous[std::size_t(r) * C + j];
            finite = finite && std::isfinite(a);
            a = std::clamp(a, L.lo[std::size_t(j)], L.hi[std::size_t(j)]);
        }
    if (!finite) return HSAC_ERR_NUMERIC;
    if (C > 0 && out.normalized) std::copy(ws.cache.b, ws.cache.b + std::size_t(n) * C, out.normalized);
    return HSAC_OK;
}

// a workspace for p (arguments checked); throws std::bad_alloc
std::unique_ptr<hsac_workspace> workspace_make(const hsac_policy& p, int max_batch) {
    const ActionLayout& L = p.pol.lay;
    const std::size_t B = std::size_t(max_batch);
    auto ws = std::make_unique<hsac_workspace>();
    ws->owner = &p;
    ws->max_batch = max_batch;
    ws->cache = hsac::nn::policy_cache_create<float>(p.pol, max_batch);
    ws->eps.assign(B * std::size_t(std::max(L.C, 1)), 0.0f);
    ws->uni.assign(B * std::size_t(std::max(L.D, 1)), 0.0f);
    return ws;
}

// both modes on the zero observation must give finite outputs (weights that overflow are refused)
void probe(const hsac_policy& p, const std::string& what) {
    const auto ws = workspace_make(p, 1);
    const ActionLayout& L = p.pol.lay;
    const std::vector<float> obs(std::size_t(p.file.spec.obs), 0.0f);
    std::vector<std::int32_t> ad(std::size_t(std::max(L.D, 1)));
    std::vector<float> a(std::size_t(std::max(L.C, 1)));
    const hsac_action out{ad.data(), a.data(), nullptr};
    for (bool stochastic : {false, true})
        if (act_rows(p, *ws, 1, obs.data(), stochastic, 1, out) != HSAC_OK)
            throw std::runtime_error(what + ": its network gives non-finite outputs on the zero observation");
}

hsac_policy* policy_from_bytes(std::string_view bytes, const std::string& what, hsac_error* err) {
    try {
        auto p = std::make_unique<hsac_policy>();
        p->file = hsac::nn::policy_file_decode(bytes, what);
        hsac::nn::ParamLayout layout;
        p->pol = hsac::nn::policy_layout(layout, p->file.spec);
        p->packed.resize(hsac::nn::mlp_packed_size(p->pol.net));
        hsac::nn::mlp_pack(p->packed.data(), p->file.params.data(), p->pol.net);
        p->column_action.assign(std::size_t(p->pol.lay.C), -1);
        for (const hsac::nn::ActionHead& h : p->pol.lay.heads)
            for (int d = 0; d < h.dims; d++) p->column_action[std::size_t(h.col + d)] = h.action;
        probe(*p, what);
        set_ok(err);
        return p.release();
    } catch (const std::bad_alloc&) {
        set_error(err, HSAC_ERR_MEMORY, what + ": out of memory");
    } catch (const std::exception& e) {
        set_error(err, HSAC_ERR_FORMAT, e.what());
    }
    return nullptr;
}

bool workspace_fits(const hsac_policy* p, const hsac_workspace* ws, int n) {
    return p && ws && ws->owner == p && n >= 1 && n <= ws->max_batch;
}

hsac_workspace* workspace_new(const hsac_policy* p, int max_batch, hsac_error* err) {
    if (!p || max_batch < 1 || max_batch > (1 << 20)) {
        set_error(
            err, HSAC_ERR_ARGUMENT,
            !p ? "hsac_workspace_new: policy is NULL" : "hsac_workspace_new: max_batch outside [1, 2^20]");
        return nullptr;
    }
    // the kernels index a batch's elements with int: rows × the widest row must fit
    const hsac::nn::Policy& pol = p->pol;
    const std::size_t widest =
        std::max({std::size_t(pol.lay.C) * std::max<std::size_t>(1, pol.lay.heads.size()),
                  std::size_t(pol.n_head), std::size_t(pol.net.max_width), std::size_t(pol.lay.n_logits)});
    if (std::size_t(max_batch) * widest > std::size_t(1) << 30) {
        set_error(err, HSAC_ERR_ARGUMENT,
                  "hsac_workspace_new: max_batch × the policy's widest row exceeds 2^30");
        return nullptr;
    }
    auto ws = workspace_make(*p, max_batch);  // out of memory: hsac_workspace_new's guard
    set_ok(err);
    return ws.release();
}

}  // namespace

extern "C" {

const char* hsac_version(void) {
    return "0.1.0";
}

hsac_policy* hsac_policy_load(const char* path, hsac_error* err) {
    return guarded(err, static_cast<hsac_policy*>(nullptr), [&]() -> hsac_policy* {
        if (!path) {
            set_error(err, HSAC_ERR_ARGUMENT, "hsac_policy_load: path is NULL");
            return nullptr;
        }
        const std::string what = std::string("policy file '") + path + "'";
        std::FILE* f = std::fopen(path, "rb");
        if (!f) {
            set_error(err, HSAC_ERR_IO, what + ": cannot open (" + std::strerror(errno) + ")");
            return nullptr;
        }
        std::string bytes;
        try {
            char buf[1 << 16];
            std::size_t got;
            while ((got = std::fread(buf, 1, sizeof(buf), f)) > 0) {
                if (bytes.size() + got > hsac::nn::kPolicyMaxBytes) {
                    std::fclose(f);
                    set_error(err, HSAC_ERR_FORMAT, what + ": larger than a policy file can be");
                    return nullptr;
                }
                bytes.append(buf, got);
            }
        } catch (const std::bad_alloc&) {
            std::fclose(f);
            set_error(err, HSAC_ERR_MEMORY, what + ": out of memory");
            return nullptr;
        }
        const bool failed = std::ferror(f) != 0;
        std::fclose(f);
        if (failed) {
            set_error(err, HSAC_ERR_IO, what + ": read error (a directory?)");
            return nullptr;
        }
        return policy_from_bytes(bytes, what, err);
    });
}

hsac_policy* hsac_policy_load_memory(const void* bytes, size_t size, hsac_error* err) {
    return guarded(err, static_cast<hsac_policy*>(nullptr), [&]() -> hsac_policy* {
        if (!bytes && size) {
            set_error(err, HSAC_ERR_ARGUMENT, "hsac_policy_load_memory: bytes is NULL");
            return nullptr;
        }
        return policy_from_bytes(std::string_view(static_cast<const char*>(bytes), bytes ? size : 0),
                                 "policy bytes", err);
    });
}

void hsac_policy_free(hsac_policy* policy) {
    delete policy;
}

hsac_status hsac_policy_info_get(const hsac_policy* p, hsac_policy_info* info) {
    if (!p || !info) return HSAC_ERR_ARGUMENT;
    const ActionLayout& L = p->pol.lay;
    info->env = p->file.env.c_str();
    info->obs_size = p->file.spec.obs;
    info->num_discrete = L.D;
    info->choices = L.K.data();
    info->num_columns = L.C;
    info->low = L.lo.data();
    info->high = L.hi.data();
    info->column_action = p->column_action.data();
    info->num_hidden = static_cast<int>(p->file.spec.hidden.size());
    info->hidden = p->file.spec.hidden.data();
    info->activation = activation_name(p->file.spec.act);
    info->parameters = p->file.params.size();
    info->eval_envs = p->file.eval.envs;
    info->eval_episodes = p->file.eval.episodes;
    info->eval_seed = p->file.eval.seed;
    return HSAC_OK;
}

const char* hsac_policy_env_options(const hsac_policy* p) {
    if (!p) return nullptr;
    return p->file.env_options.empty() ? "{}" : p->file.env_options.c_str();
}

hsac_workspace* hsac_workspace_new(const hsac_policy* p, int max_batch, hsac_error* err) {
    return guarded(err, static_cast<hsac_workspace*>(nullptr),
                   [&]() { return workspace_new(p, max_batch, err); });
}

void hsac_workspace_free(hsac_workspace* ws) {
    delete ws;
}

hsac_status hsac_policy_act_batch(const hsac_policy* p, hsac_workspace* ws, int n, const float* obs,
                                  hsac_mode mode, uint64_t seed, const hsac_action* out) {
    if (!workspace_fits(p, ws, n) || !obs || !out || (mode != HSAC_DETERMINISTIC && mode != HSAC_STOCHASTIC))
        return HSAC_ERR_ARGUMENT;
    if ((p->pol.lay.D > 0 && !out->discrete) || (p->pol.lay.C > 0 && !out->continuous))
        return HSAC_ERR_ARGUMENT;
    return act_rows(*p, *ws, n, obs, mode == HSAC_STOCHASTIC, seed, *out);
}

hsac_status hsac_policy_act(const hsac_policy* p, hsac_workspace* ws, const float* obs, hsac_mode mode,
                            uint64_t seed, const hsac_action* out) {
    return hsac_policy_act_batch(p, ws, 1, obs, mode, seed, out);
}

}  // extern "C"
