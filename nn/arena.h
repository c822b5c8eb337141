// Parameter arenas and workspaces: the memory every network in nn/ lives in (STYLE.md B.5).
//
// A ParamLayout hands out offsets while networks are laid out; one ParamArena then holds four blocks
// of that one layout (params, grads, Adam m, Adam v), so Adam, Polyak, zeroing and checkpointing are
// one call each over a flat block. Offsets are multiples of kArenaAlign floats (64 bytes), so every
// weight matrix starts on a cache line.
//
// A Workspace is one aligned block carved by a bump allocator with mark/reset. Caches size theirs
// once for the largest batch (a counting pass over the same carving code, then one allocation); the
// hot path only bumps and resets.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/optim.h"

namespace hsac::nn {

inline constexpr std::size_t kArenaAlign = 16;  // floats (64 bytes)

// offsets handed out so far; size is the floats one block needs
struct ParamLayout {
    std::size_t size = 0;
};

// reserves n floats (rounded up to kArenaAlign) and returns their offset
std::size_t layout_reserve(ParamLayout& layout, std::size_t n);

// params, grads, Adam m and Adam v: four blocks of n floats, each 64-byte aligned, all zeroed at
// creation. Move-only (the block pointers point into storage).
struct ParamArena {
    std::size_t n = 0;  // floats per block
    float* params = nullptr;
    float* grads = nullptr;
    float* adam_m = nullptr;
    float* adam_v = nullptr;
    std::int64_t adam_t = 0;  // Adam steps taken (bias correction)
    std::vector<float> storage;

    ParamArena() = default;
    ParamArena(const ParamArena&) = delete;
    ParamArena& operator=(const ParamArena&) = delete;
    ParamArena(ParamArena&&) = default;
    ParamArena& operator=(ParamArena&&) = default;
};

// an arena for a layout (allocates; setup only)
ParamArena arena_create(const ParamLayout& layout);

// grads = 0 (callers zero once per update; every backward adds)
void arena_zero_grads(ParamArena& arena);

// one Adam step of params from grads (adam_t is incremented first)
void arena_adam_step(ParamArena& arena, const kernels::AdamConfig& cfg);

// global-norm clip of grads; returns the norm before clipping (max_norm ≤ 0: no clip)
double arena_clip_grads(ParamArena& arena, float max_norm);

// target.params = (1 − tau)·target.params + tau·online.params (same layout required)
void arena_polyak(ParamArena& target, const ParamArena& online, float tau);

// dst.params = src.params (same layout required)
void arena_copy_params(ParamArena& dst, const ParamArena& src);

// bump allocator over one aligned block; a default Workspace (no storage) only counts, so the same
// carving code both sizes a workspace and fills it
template <class T>
struct Workspace {
    std::vector<T> storage;
    T* base = nullptr;
    std::size_t capacity = 0;  // elements
    std::size_t top = 0;       // elements handed out (rounded to kArenaAlign)

    Workspace() = default;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    Workspace(Workspace&&) = default;
    Workspace& operator=(Workspace&&) = default;
};

// allocates capacity for n elements (setup only) and resets top
template <class T>
void workspace_reserve(Workspace<T>& ws, std::size_t n);

// n elements from the top, 64-byte aligned; nullptr in a counting workspace. Running past the
// capacity is a sizing bug: it aborts with a message (hot paths never throw).
template <class T>
T* workspace_alloc(Workspace<T>& ws, std::size_t n);

template <class T>
std::size_t workspace_mark(const Workspace<T>& ws) {
    return ws.top;
}

template <class T>
void workspace_reset(Workspace<T>& ws, std::size_t mark) {
    ws.top = mark;
}

}  // namespace hsac::nn
