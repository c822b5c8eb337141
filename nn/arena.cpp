#include "nn/arena.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace hsac::nn {

namespace {

std::size_t round_up(std::size_t n) {
    return (n + kArenaAlign - 1) / kArenaAlign * kArenaAlign;
}

// first 64-byte aligned element of v
template <class T>
T* aligned_begin(std::vector<T>& v) {
    const auto addr = reinterpret_cast<std::uintptr_t>(v.data());
    const std::uintptr_t mask = 63;
    return reinterpret_cast<T*>((addr + mask) & ~mask);
}

}  // namespace

std::size_t layout_reserve(ParamLayout& layout, std::size_t n) {
    const std::size_t off = layout.size;
    layout.size += round_up(n);
    return off;
}

ParamArena arena_create(const ParamLayout& layout) {
    ParamArena a;
    a.n = round_up(layout.size);
    a.storage.assign(4 * a.n + 64 / sizeof(float), 0.0f);
    float* base = aligned_begin(a.storage);
    a.params = base;
    a.grads = base + a.n;
    a.adam_m = base + 2 * a.n;
    a.adam_v = base + 3 * a.n;
    return a;
}

void arena_zero_grads(ParamArena& arena) {
    kernels::vec_zero(arena.grads, arena.n);
}

void arena_adam_step(ParamArena& arena, const kernels::AdamConfig& cfg) {
    arena.adam_t++;
    kernels::adam_step(arena.params, arena.adam_m, arena.adam_v, arena.grads, arena.n, cfg, arena.adam_t);
}

double arena_clip_grads(ParamArena& arena, float max_norm) {
    return kernels::grad_clip_global_norm(arena.grads, arena.n, max_norm);
}

void arena_polyak(ParamArena& target, const ParamArena& online, float tau) {
    kernels::polyak_blend(target.params, online.params, target.n < online.n ? target.n : online.n, tau);
}

void arena_copy_params(ParamArena& dst, const ParamArena& src) {
    std::memcpy(dst.params, src.params, sizeof(float) * (dst.n < src.n ? dst.n : src.n));
}

template <class T>
void workspace_reserve(Workspace<T>& ws, std::size_t n) {
    ws.storage.assign(n + 64 / sizeof(T) + kArenaAlign, T(0));
    ws.base = aligned_begin(ws.storage);
    ws.capacity = n;
    ws.top = 0;
}

template <class T>
T* workspace_alloc(Workspace<T>& ws, std::size_t n) {
    const std::size_t off = ws.top;
    ws.top += round_up(n);
    if (!ws.base) return nullptr;
    if (ws.top > ws.capacity) {
        std::fprintf(stderr, "hsac: workspace overflow (%zu of %zu elements): a sizing bug\n", ws.top,
                     ws.capacity);
        std::abort();
    }
    return ws.base + off;
}

template void workspace_reserve<float>(Workspace<float>&, std::size_t);
template void workspace_reserve<double>(Workspace<double>&, std::size_t);
template float* workspace_alloc<float>(Workspace<float>&, std::size_t);
template double* workspace_alloc<double>(Workspace<double>&, std::size_t);

}  // namespace hsac::nn
