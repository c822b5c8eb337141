#include <cstdint>
#include <vector>

#include "kernels/optim.h"
#include "nn/arena.h"
#include "tests/support/catch.h"
#include "tests/support/numeric.h"

namespace hn = hsac::nn;
namespace hk = hsac::kernels;
namespace ht = hsac::test;

TEST_CASE("layout offsets are 64-byte multiples and the four arena blocks share them", "[nn][arena]") {
    hn::ParamLayout lay;
    const std::size_t a = hn::layout_reserve(lay, 5);
    const std::size_t b = hn::layout_reserve(lay, 33);
    const std::size_t c = hn::layout_reserve(lay, 16);
    REQUIRE(a == 0);
    REQUIRE(b == 16);
    REQUIRE(c == 64);
    REQUIRE(lay.size == 80);
    hn::ParamArena ar = hn::arena_create(lay);
    REQUIRE(ar.n == 80);
    for (float* p : {ar.params, ar.grads, ar.adam_m, ar.adam_v})
        REQUIRE(reinterpret_cast<std::uintptr_t>(p) % 64 == 0);
    REQUIRE(ar.grads - ar.params == std::ptrdiff_t(ar.n));
    REQUIRE(ar.adam_v - ar.adam_m == std::ptrdiff_t(ar.n));
    for (std::size_t k = 0; k < 4 * ar.n; k++) REQUIRE(ar.params[k] == 0.0f);
    // moving keeps the blocks valid
    ar.params[3] = 2.5f;
    hn::ParamArena moved = std::move(ar);
    REQUIRE(moved.params[3] == 2.5f);
}

TEST_CASE("arena Adam, clip, zero and Polyak are the flat kernels over the block", "[nn][arena]") {
    hn::ParamLayout lay;
    hn::layout_reserve(lay, 70);
    hn::ParamArena ar = hn::arena_create(lay), tgt = hn::arena_create(lay);
    const auto p0 = ht::random_vec<float>(ar.n, 1), g0 = ht::random_vec<float>(ar.n, 2);
    for (std::size_t k = 0; k < ar.n; k++) {
        ar.params[k] = p0[k];
        ar.grads[k] = g0[k];
    }
    std::vector<float> p = p0, m(ar.n, 0.0f), v(ar.n, 0.0f);
    const hk::AdamConfig cfg{};
    for (int t = 1; t <= 3; t++) {
        hn::arena_adam_step(ar, cfg);
        hk::adam_step(p.data(), m.data(), v.data(), g0.data(), ar.n, cfg, t);
    }
    REQUIRE(ar.adam_t == 3);
    for (std::size_t k = 0; k < ar.n; k++) REQUIRE(ar.params[k] == p[k]);
    for (std::size_t k = 0; k < ar.n; k++) REQUIRE(ar.adam_v[k] == v[k]);

    const double norm = hn::arena_clip_grads(ar, 0.5f);
    REQUIRE(norm > 0.5);
    REQUIRE(hk::vec_sq_norm(ar.grads, ar.n) == Approx(0.25).epsilon(1e-5));
    hn::arena_zero_grads(ar);
    for (std::size_t k = 0; k < ar.n; k++) REQUIRE(ar.grads[k] == 0.0f);

    hn::arena_copy_params(tgt, ar);
    for (std::size_t k = 0; k < ar.n; k++) REQUIRE(tgt.params[k] == ar.params[k]);
    for (std::size_t k = 0; k < ar.n; k++) ar.params[k] += 1.0f;
    hn::arena_polyak(tgt, ar, 0.25f);
    for (std::size_t k = 0; k < ar.n; k++) REQUIRE(tgt.params[k] == Approx(ar.params[k] - 0.75f));
}

TEST_CASE("a counting workspace sizes the real one, allocations are aligned and reset by mark",
          "[nn][arena]") {
    auto carve = [](hn::Workspace<double>& ws, double** out) {
        out[0] = hn::workspace_alloc(ws, 3);
        out[1] = hn::workspace_alloc(ws, 17);
        out[2] = hn::workspace_alloc(ws, 1);
    };
    hn::Workspace<double> count;
    double* ptrs[3];
    carve(count, ptrs);
    REQUIRE(ptrs[0] == nullptr);
    REQUIRE(count.top == 16 + 32 + 16);
    hn::Workspace<double> ws;
    hn::workspace_reserve(ws, count.top);
    carve(ws, ptrs);
    for (double* p : ptrs) REQUIRE(reinterpret_cast<std::uintptr_t>(p) % 64 == 0);
    REQUIRE(ws.top == ws.capacity);
    hn::workspace_reset(ws, 16);
    REQUIRE(hn::workspace_alloc(ws, 4) == ptrs[1]);
    const std::size_t mark = hn::workspace_mark(ws);
    hn::workspace_alloc(ws, 8);
    hn::workspace_reset(ws, mark);
    REQUIRE(hn::workspace_mark(ws) == mark);
}
