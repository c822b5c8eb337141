#include <cmath>
#include <vector>

#include "kernels/optim.h"
#include "tests/support/catch.h"
#include "tests/support/numeric.h"

namespace hk = hsac::kernels;
namespace ht = hsac::test;
using Catch::Matchers::WithinRel;

TEST_CASE("adam matches a hand-computed two-step example", "[optim][adam]") {
    // p = 1, g = 0.5 then −1, lr 0.1, β = (0.9, 0.999), eps 1e-8, worked by hand (see the comment values)
    const hk::AdamConfig cfg{0.1f, 0.9f, 0.999f, 1e-8f};
    double p = 1, m = 0, v = 0, g1 = 0.5, g2 = -1.0;
    hk::adam_step_ref(&p, &m, &v, &g1, 1, cfg, 1);
    // m = 0.05, v = 0.00025, m̂ = 0.5, v̂ = 0.25 ⇒ p = 1 − 0.1·0.5/(0.5 + 1e-8)
    CHECK_THAT(m, WithinRel(0.05, 1e-6));
    CHECK_THAT(v, WithinRel(0.00025, 1e-4));  // 1 − 0.999f is 1.3e-5 off 0.001 in double
    CHECK_THAT(p, WithinRel(0.900000002, 1e-7));
    hk::adam_step_ref(&p, &m, &v, &g2, 1, cfg, 2);
    // m = −0.055, v = 0.00124975, m̂ = −0.055/0.19, v̂ = 0.00124975/0.001999
    CHECK_THAT(m, WithinRel(-0.055, 1e-6));
    CHECK_THAT(v, WithinRel(0.00124975, 1e-4));
    CHECK_THAT(p, WithinRel(0.9366103542405654, 1e-7));

    // the float SIMD kernel gives the same two steps on a vector of identical lanes
    std::vector<float> pf(37, 1.0f), mf(37, 0.0f), vf(37, 0.0f), gf(37, 0.5f);
    hk::adam_step(pf.data(), mf.data(), vf.data(), gf.data(), pf.size(), cfg, 1);
    gf.assign(37, -1.0f);
    hk::adam_step(pf.data(), mf.data(), vf.data(), gf.data(), pf.size(), cfg, 2);
    for (float e : pf) CHECK_THAT(double(e), WithinRel(0.9366103542405654, 1e-6));
}

TEST_CASE("vector kernels agree with their double references", "[optim][simd]") {
    for (std::size_t n : {1, 15, 16, 17, 37, 256, 1000}) {
        CAPTURE(n);
        const auto a0 = ht::random_vec<float>(n, 1), b0 = ht::random_vec<float>(n, 2),
                   g0 = ht::random_vec<float>(n, 3);
        auto up = [](const float* v, std::size_t k) { return std::vector<double>(v, v + k); };
        const double tol_a = ht::kSimdAbsTol, tol_r = ht::kSimdRelTol;

        {  // adam over three steps
            ht::Unaligned p(a0, 1), m(std::vector<float>(n, 0.0f), 1), v(std::vector<float>(n, 0.0f), 1),
                g(g0, 1);
            auto pd = up(a0.data(), n), md = std::vector<double>(n, 0.0), vd = md, gd = up(g0.data(), n);
            const hk::AdamConfig cfg{1e-2f, 0.9f, 0.999f, 1e-8f};
            for (int t = 1; t <= 3; t++) {
                hk::adam_step(p.data(), m.data(), v.data(), g.data(), n, cfg, t);
                hk::adam_step_ref(pd.data(), md.data(), vd.data(), gd.data(), n, cfg, t);
            }
            REQUIRE(ht::max_scaled_error(p.data(), pd.data(), n, tol_a, tol_r) <= 1.0);
            REQUIRE(ht::max_scaled_error(m.data(), md.data(), n, tol_a, tol_r) <= 1.0);
            REQUIRE(ht::max_scaled_error(v.data(), vd.data(), n, tol_a, tol_r) <= 1.0);
            REQUIRE(p.storage[p.offset + n] == -7.0f);
        }
        {  // polyak
            ht::Unaligned t(a0, 3), s(b0, 1);
            auto td = up(a0.data(), n), sd = up(b0.data(), n);
            hk::polyak_blend(t.data(), s.data(), n, 0.005f);
            hk::polyak_blend_ref(td.data(), sd.data(), n, 0.005);
            REQUIRE(ht::max_scaled_error(t.data(), td.data(), n, tol_a, tol_r) <= 1.0);
            REQUIRE(t.storage[t.offset + n] == -7.0f);
        }
        {  // zero, scale, norm, min
            ht::Unaligned z(a0, 1);
            hk::vec_zero(z.data(), n);
            for (std::size_t k = 0; k < n; k++) REQUIRE(z.data()[k] == 0.0f);
            REQUIRE(z.storage[z.offset + n] == -7.0f);
            ht::Unaligned s(a0, 2);
            auto sd = up(a0.data(), n);
            hk::vec_scale(s.data(), n, -2.5f);
            hk::vec_scale_ref(sd.data(), n, -2.5);
            REQUIRE(ht::max_scaled_error(s.data(), sd.data(), n, tol_a, tol_r) <= 1.0);
            const double nr = hk::vec_sq_norm_ref(up(a0.data(), n).data(), n);
            CHECK_THAT(hk::vec_sq_norm(ht::Unaligned(a0, 1).data(), n), WithinRel(nr, 1e-6));
            ht::Unaligned mo(std::vector<float>(n, 0.0f), 1), ma(a0, 1), mb(b0, 2);
            hk::vec_min(mo.data(), ma.data(), mb.data(), n);
            for (std::size_t k = 0; k < n; k++) REQUIRE(mo.data()[k] == std::min(a0[k], b0[k]));
        }
        {  // clip: above the limit rescales to it, below leaves g alone, and the pre-clip norm is returned
            ht::Unaligned g(g0, 1);
            const double norm = std::sqrt(hk::vec_sq_norm_ref(up(g0.data(), n).data(), n));
            const double got = hk::grad_clip_global_norm(g.data(), n, static_cast<float>(norm / 2));
            CHECK_THAT(got, WithinRel(norm, 1e-6));
            CHECK_THAT(std::sqrt(hk::vec_sq_norm(g.data(), n)), WithinRel(norm / 2, 1e-5));
            ht::Unaligned g2(g0, 1);
            hk::grad_clip_global_norm(g2.data(), n, static_cast<float>(norm * 2));
            for (std::size_t k = 0; k < n; k++) REQUIRE(g2.data()[k] == g0[k]);
        }
    }
}
