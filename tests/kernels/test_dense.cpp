#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "kernels/dense.h"
#include "tests/support/catch.h"
#include "tests/support/numeric.h"

using hsac::kernels::Act;
namespace hk = hsac::kernels;
namespace ht = hsac::test;

namespace {

constexpr Act kActs[] = {Act::Identity, Act::Relu, Act::LeakyRelu, Act::Tanh};

// loss L = Σ c ⊙ dense(x, W, b): its gradient with respect to y is c
double dense_loss(const std::vector<double>& x, const std::vector<double>& w, const std::vector<double>& b,
                  const std::vector<double>& c, int B, int I, int O, Act act) {
    std::vector<double> y(std::size_t(B) * O);
    hk::dense_forward_ref(y.data(), x.data(), w.data(), b.data(), B, I, O, act);
    double L = 0;
    for (std::size_t k = 0; k < y.size(); k++) L += c[k] * y[k];
    return L;
}

// smallest |pre-activation|: finite differences are only meaningful away from the ReLU kink
double min_abs_preact(const std::vector<double>& x, const std::vector<double>& w,
                      const std::vector<double>& b, int B, int I, int O) {
    std::vector<double> z(std::size_t(B) * O);
    hk::dense_forward_ref(z.data(), x.data(), w.data(), b.data(), B, I, O, Act::Identity);
    double m = 1e300;
    for (double e : z) m = std::min(m, std::fabs(e));
    return m;
}

}  // namespace

TEST_CASE("dense backward matches central finite differences in double", "[dense][fd]") {
    struct Shape {
        int B, I, O;
    };

    for (Shape s : {Shape{3, 5, 4}, Shape{1, 7, 2}, Shape{4, 1, 3}, Shape{2, 3, 1}}) {
        for (Act act : kActs) {
            const int B = s.B, I = s.I, O = s.O;
            CAPTURE(B, I, O, static_cast<int>(act));
            auto x = ht::random_vec<double>(std::size_t(B) * I, 11);
            auto w = ht::random_vec<double>(std::size_t(O) * I, 12);
            auto b = ht::random_vec<double>(std::size_t(O), 13);
            auto c = ht::random_vec<double>(std::size_t(B) * O, 14);
            // keep pre-activations clear of the kink so the central difference sees one branch
            for (unsigned seed = 15; min_abs_preact(x, w, b, B, I, O) < 1e-3; seed++)
                b = ht::random_vec<double>(std::size_t(O), seed);
            std::vector<double> y(std::size_t(B) * O), dz(y.size());
            hk::dense_forward_ref(y.data(), x.data(), w.data(), b.data(), B, I, O, act);
            std::vector<double> dx(x.size(), 0.0), dw(w.size(), 0.0), db(b.size(), 0.0);
            hk::dense_backward_ref(dx.data(), dw.data(), db.data(), dz.data(), c.data(), y.data(), x.data(),
                                   w.data(), B, I, O, act);
            auto loss = [&] { return dense_loss(x, w, b, c, B, I, O, act); };
            auto check = [&](std::vector<double>& param, const std::vector<double>& grad) {
                double worst = 0, norm = 0;
                for (std::size_t k = 0; k < param.size(); k++) {
                    const double n = ht::fd_derivative(loss, param[k]);
                    worst = std::max(worst, ht::fd_error(grad[k], n));
                    norm += std::fabs(grad[k]);
                }
                CHECK(worst <= ht::kFdRelTol);
                CHECK(norm > 0.0);  // a zero gradient would pass the comparison vacuously
            };
            check(x, dx);
            check(w, dw);
            check(b, db);

            // backward adds: a second call doubles every accumulated gradient
            auto dx2 = dx, dw2 = dw, db2 = db;
            hk::dense_backward_ref(dx2.data(), dw2.data(), db2.data(), dz.data(), c.data(), y.data(),
                                   x.data(), w.data(), B, I, O, act);
            // (not bit-exact: the second call adds term by term onto the first result)
            for (std::size_t k = 0; k < dw.size(); k++) REQUIRE(ht::fd_error(dw2[k], 2 * dw[k]) < 1e-12);
            for (std::size_t k = 0; k < dx.size(); k++) REQUIRE(ht::fd_error(dx2[k], 2 * dx[k]) < 1e-12);
            for (std::size_t k = 0; k < db.size(); k++) REQUIRE(ht::fd_error(db2[k], 2 * db[k]) < 1e-12);
        }
    }
}

namespace {

// runs the float SIMD kernels on unaligned copies and compares with the double reference
void compare_simd_to_ref(int B, int I, int O, Act act, bool bias, bool want_dx, std::size_t offset) {
    CAPTURE(B, I, O, static_cast<int>(act), bias, want_dx, offset);
    const auto xs = ht::random_vec<float>(std::size_t(B) * I, 21);
    // fan-in scaled weights keep outputs O(1) so tanh is not saturated everywhere
    const auto ws = ht::random_vec<float>(std::size_t(O) * I, 22, -1.0 / std::sqrt(I), 1.0 / std::sqrt(I));
    const auto bs = ht::random_vec<float>(std::size_t(O), 23);
    const auto dys = ht::random_vec<float>(std::size_t(B) * O, 24);
    const auto dx0 = ht::random_vec<float>(std::size_t(B) * I, 25);  // backward adds onto these
    const auto dw0 = ht::random_vec<float>(std::size_t(O) * I, 26);
    const auto db0 = ht::random_vec<float>(std::size_t(O), 27);

    ht::Unaligned x(xs, offset), w(ws, offset), b(bs, offset), dy(dys, offset), dx(dx0, offset),
        dw(dw0, offset), db(db0, offset), y(std::vector<float>(std::size_t(B) * O, 0.0f), offset),
        dz(std::vector<float>(std::size_t(B) * O, 0.0f), offset);
    hk::dense_forward(y.data(), x.data(), w.data(), bias ? b.data() : nullptr, B, I, O, act);
    hk::dense_backward(want_dx ? dx.data() : nullptr, dw.data(), bias ? db.data() : nullptr, dz.data(),
                       dy.data(), y.data(), x.data(), w.data(), B, I, O, act);

    // the double reference on the same (float-rounded) inputs
    auto up = [](const std::vector<float>& v) { return std::vector<double>(v.begin(), v.end()); };
    auto xd = up(xs), wd = up(ws), bd = up(bs), dyd = up(dys), dxd = up(dx0), dwd = up(dw0), dbd = up(db0);
    std::vector<double> yd(std::size_t(B) * O), dzd(yd.size());
    hk::dense_forward_ref(yd.data(), xd.data(), wd.data(), bias ? bd.data() : nullptr, B, I, O, act);
    // the derivative is taken from the float output so both sides pick the same ReLU branch
    std::vector<double> yf(y.data(), y.data() + yd.size());
    hk::dense_backward_ref(want_dx ? dxd.data() : nullptr, dwd.data(), bias ? dbd.data() : nullptr,
                           dzd.data(), dyd.data(), yf.data(), xd.data(), wd.data(), B, I, O, act);

    REQUIRE(ht::max_scaled_error(y.data(), yd.data(), yd.size(), ht::simd_abs_tol(I), ht::kSimdRelTol) <=
            1.0);

    // the pre-packed path: same layout as the reference pack (bit for bit), same outputs
    const std::size_t np = hk::dense_packed_size(I, O);
    ht::Unaligned wp(std::vector<float>(np, 0.0f), offset),
        yp(std::vector<float>(std::size_t(B) * O, 0.0f), offset);
    std::vector<float> wp_ref(np);
    hk::dense_pack(wp.data(), w.data(), I, O);
    hk::dense_pack_ref(wp_ref.data(), ws.data(), I, O);
    for (std::size_t k = 0; k < np; k++) REQUIRE(wp.data()[k] == wp_ref[k]);
    REQUIRE(wp.storage[offset + np] == -7.0f);
    hk::dense_forward_packed(yp.data(), x.data(), wp.data(), bias ? b.data() : nullptr, B, I, O, act);
    REQUIRE(ht::max_scaled_error(yp.data(), yd.data(), yd.size(), ht::simd_abs_tol(I), ht::kSimdRelTol) <=
            1.0);
    REQUIRE(yp.storage[offset + std::size_t(B) * O] == -7.0f);
    std::vector<double> wpd(np), ypd(yd.size());
    hk::dense_pack_ref(wpd.data(), wd.data(), I, O);
    hk::dense_forward_packed_ref(ypd.data(), xd.data(), wpd.data(), bias ? bd.data() : nullptr, B, I, O, act);
    for (std::size_t k = 0; k < yd.size(); k++)
        REQUIRE(std::fabs(ypd[k] - yd[k]) <= 1e-12 * (1 + std::fabs(yd[k])));
    REQUIRE(ht::max_scaled_error(dw.data(), dwd.data(), dwd.size(), ht::simd_abs_tol(B), ht::kSimdRelTol) <=
            1.0);
    if (bias)
        REQUIRE(ht::max_scaled_error(db.data(), dbd.data(), dbd.size(), ht::simd_abs_tol(B),
                                     ht::kSimdRelTol) <= 1.0);
    if (want_dx)
        REQUIRE(ht::max_scaled_error(dx.data(), dxd.data(), dxd.size(), ht::simd_abs_tol(O),
                                     ht::kSimdRelTol) <= 1.0);
    // nothing written outside the buffers (guard values after the end)
    REQUIRE(y.storage[y.offset + std::size_t(B) * O] == -7.0f);
    REQUIRE(dw.storage[dw.offset + std::size_t(O) * I] == -7.0f);
    REQUIRE(dx.storage[dx.offset + std::size_t(B) * I] == -7.0f);
    if (offset > 0) REQUIRE(dx.storage[offset - 1] == -7.0f);  // and nothing before them
}

}  // namespace

TEST_CASE("dense SIMD kernels agree with the double reference on awkward shapes", "[dense][simd]") {
    constexpr int kSizes[] = {1, 15, 16, 17, 37, 256, 1000};  // 1, W−1, W, W+1 for 16 float lanes
    for (int s : kSizes) {
        for (Act act : kActs) {
            compare_simd_to_ref(s, 37, 19, act, true, true, 1);
            compare_simd_to_ref(7, s, 19, act, true, true, 1);
            compare_simd_to_ref(7, 37, s, act, true, true, 1);
        }
        compare_simd_to_ref(s, 12, 3, Act::Tanh, false, false, 3);
        compare_simd_to_ref(1, s, s, Act::Relu, true, true, 0);
    }
    for (int s : {8, 33, 64, 256}) compare_simd_to_ref(s, s, s, Act::LeakyRelu, true, true, 2);
    compare_simd_to_ref(256, 256, 256, Act::Relu, true, true, 1);
    compare_simd_to_ref(1024, 256, 256, Act::Relu, true, false, 0);
    compare_simd_to_ref(256, 256, 3, Act::Identity, true, true, 1);
    compare_simd_to_ref(256, 1000, 8, Act::Relu, true, true, 1);
}

#if HSAC_SIMD && defined(__AVX512F__)  // the AVX-512 kernels' arithmetic (the reference is another order)
TEST_CASE("dense thin-head forward: per-lane FMA chains, then hsum's reduction tree, bit for bit",
          "[dense][simd]") {
    // the dot path of heads with O <= kDensePackThinO, modelled in scalar code: lane l of 16 runs
    // one FMA chain over inputs l, l + 16, ... (a padded tail lane adds 0 * 0), then xsimd's hadd
    // tree: a_j = v_j + v_(j+8), b_j = a_j + a_(j+4), (b_0 + b_1) + (b_2 + b_3); then bias and act
    for (auto [B, I, O] : {std::array<int, 3>{1, 128, 3},
                           {4, 37, 8},
                           {128, 256, 3},
                           {7, 16, 1},
                           {9, 5, 6},
                           {16, 64, 2},
                           {9, 37, 2}}) {
        for (Act act : {Act::Identity, Act::Relu}) {
            CAPTURE(B, I, O, int(act));
            const auto x = ht::random_vec<float>(std::size_t(B) * I, 41),
                       w = ht::random_vec<float>(std::size_t(O) * I, 42),
                       b = ht::random_vec<float>(std::size_t(O), 43);
            std::vector<float> y(std::size_t(B) * O), wp(hk::dense_packed_size(I, O));
            hk::dense_pack(wp.data(), w.data(), I, O);
            hk::dense_forward_packed(y.data(), x.data(), wp.data(), b.data(), B, I, O, act);
            for (int r = 0; r < B; r++)
                for (int o = 0; o < O; o++) {
                    float v[16];
                    for (int l = 0; l < 16; l++) {
                        float acc = 0.0f;
                        for (int i0 = 0; i0 < I; i0 += 16) {
                            const int i = i0 + l;
                            acc = i < I ? std::fma(x[std::size_t(r) * I + i], w[std::size_t(o) * I + i], acc)
                                        : std::fma(0.0f, 0.0f, acc);
                        }
                        v[l] = acc;
                    }
                    float a[8], c[4];
                    for (int j = 0; j < 8; j++) a[j] = v[j + 8] + v[j];
                    for (int j = 0; j < 4; j++) c[j] = a[j] + a[j + 4];
                    const float sum = (c[0] + c[1]) + (c[2] + c[3]);
                    const float want = hk::act_apply(sum + b[std::size_t(o)], act);
                    REQUIRE(y[std::size_t(r) * O + o] == want);
                }
        }
    }
}
#endif

TEST_CASE("dense backward: a dW column has the same bits at any input width (thin and wide tiles)",
          "[dense][simd]") {
    // inputs of up to 16 take the thin tiles (vectors along the outputs), wider ones the tiles along
    // the inputs; each output's chain is the same FMAs in the same row order in both
    for (auto [B, O] : {std::array<int, 2>{37, 19}, {6, 40}, {256, 256}, {1, 1}}) {
        for (auto [narrow, wide] : {std::array<int, 2>{12, 20}, {16, 70}, {3, 33}, {13, 17}}) {
            CAPTURE(B, O, narrow, wide);
            const auto xw = ht::random_vec<float>(std::size_t(B) * wide, 31),
                       dy = ht::random_vec<float>(std::size_t(B) * O, 32);
            std::vector<float> xn(std::size_t(B) * narrow);
            for (int r = 0; r < B; r++)
                for (int i = 0; i < narrow; i++)
                    xn[std::size_t(r) * narrow + i] = xw[std::size_t(r) * wide + i];
            std::vector<float> y(dy.size(), 0.5f), dwn(std::size_t(O) * narrow, 0.0f),
                dww(std::size_t(O) * wide, 0.0f);
            hk::dense_backward(nullptr, dwn.data(), nullptr, nullptr, dy.data(), y.data(), xn.data(), nullptr,
                               B, narrow, O, Act::Identity);
            hk::dense_backward(nullptr, dww.data(), nullptr, nullptr, dy.data(), y.data(), xw.data(), nullptr,
                               B, wide, O, Act::Identity);
            for (int o = 0; o < O; o++)
                for (int i = 0; i < narrow; i++)
                    REQUIRE(dwn[std::size_t(o) * narrow + i] == dww[std::size_t(o) * wide + i]);
        }
    }
}

TEST_CASE("dense identity backward without scratch uses dy directly", "[dense]") {
    const int B = 5, I = 9, O = 17;
    auto x = ht::random_vec<float>(B * I, 1), w = ht::random_vec<float>(O * I, 2),
         dy = ht::random_vec<float>(B * O, 3);
    std::vector<float> y(B * O), dw1(O * I, 0.0f), dw2(O * I, 0.0f), dz(B * O);
    hk::dense_forward(y.data(), x.data(), w.data(), nullptr, B, I, O, Act::Identity);
    hk::dense_backward(nullptr, dw1.data(), nullptr, nullptr, dy.data(), y.data(), x.data(), w.data(), B, I,
                       O, Act::Identity);
    hk::dense_backward(nullptr, dw2.data(), nullptr, dz.data(), dy.data(), y.data(), x.data(), w.data(), B, I,
                       O, Act::Identity);
    for (int k = 0; k < O * I; k++) REQUIRE(dw1[k] == dw2[k]);
}

TEST_CASE("dense backward with no weight gradient gives the same input gradient", "[dense]") {
    // shapes that cover full and partial tiles, through the SIMD kernel and the reference
    for (auto [B, I, O] : {std::array<int, 3>{5, 9, 17}, {13, 70, 33}, {1, 3, 1}}) {
        CAPTURE(B, I, O);
        auto x = ht::random_vec<float>(std::size_t(B * I), 1),
             w = ht::random_vec<float>(std::size_t(O * I), 2),
             dy = ht::random_vec<float>(std::size_t(B * O), 3);
        std::vector<float> y(std::size_t(B * O)), dw(std::size_t(O * I), 0.0f), dz(y.size());
        std::vector<float> dx1(std::size_t(B * I), 0.0f), dx2(dx1.size(), 0.0f), dx3(dx1.size(), 0.0f),
            dx4(dx1.size(), 0.0f);
        hk::dense_forward(y.data(), x.data(), w.data(), nullptr, B, I, O, Act::Tanh);
        hk::dense_backward(dx1.data(), dw.data(), nullptr, dz.data(), dy.data(), y.data(), x.data(), w.data(),
                           B, I, O, Act::Tanh);
        hk::dense_backward(dx2.data(), nullptr, nullptr, dz.data(), dy.data(), y.data(), x.data(), w.data(),
                           B, I, O, Act::Tanh);
        hk::dense_backward_ref(dx3.data(), dw.data(), static_cast<float*>(nullptr), dz.data(), dy.data(),
                               y.data(), x.data(), w.data(), B, I, O, Act::Tanh);
        hk::dense_backward_ref(dx4.data(), static_cast<float*>(nullptr), static_cast<float*>(nullptr),
                               dz.data(), dy.data(), y.data(), x.data(), w.data(), B, I, O, Act::Tanh);
        for (std::size_t k = 0; k < dx1.size(); k++) {
            REQUIRE(dx2[k] == dx1[k]);
            REQUIRE(dx4[k] == dx3[k]);
        }
    }
}

TEST_CASE("dense backward with dx_assign over garbage: the bits of accumulating into zeros",
          "[dense][simd]") {
    // full and partial tiles and vectors, with dx_begin; the SIMD kernel and both references
    for (auto [B, I, O, from] :
         {std::array<int, 4>{5, 9, 17, 0}, {13, 70, 33, 17}, {32, 130, 40, 64}, {1, 3, 1, 0}}) {
        CAPTURE(B, I, O, from);
        const auto x = ht::random_vec<float>(std::size_t(B * I), 1),
                   w = ht::random_vec<float>(std::size_t(O * I), 2),
                   dy = ht::random_vec<float>(std::size_t(B * O), 3),
                   junk = ht::random_vec<float>(std::size_t(B * I), 4);
        std::vector<float> y(std::size_t(B * O)), dz(y.size());
        hk::dense_forward(y.data(), x.data(), w.data(), nullptr, B, I, O, Act::Relu);
        std::vector<float> acc(junk), set(junk), accr(junk), setr(junk);
        for (int r = 0; r < B; r++)
            for (int i = from; i < I; i++) acc[std::size_t(r) * I + i] = accr[std::size_t(r) * I + i] = 0.0f;
        hk::dense_backward(acc.data(), nullptr, nullptr, dz.data(), dy.data(), y.data(), x.data(), w.data(),
                           B, I, O, Act::Relu, from);
        hk::dense_backward(set.data(), nullptr, nullptr, dz.data(), dy.data(), y.data(), x.data(), w.data(),
                           B, I, O, Act::Relu, from, true);
        hk::dense_backward_ref(accr.data(), static_cast<float*>(nullptr), static_cast<float*>(nullptr),
                               dz.data(), dy.data(), y.data(), x.data(), w.data(), B, I, O, Act::Relu, from);
        hk::dense_backward_ref(setr.data(), static_cast<float*>(nullptr), static_cast<float*>(nullptr),
                               dz.data(), dy.data(), y.data(), x.data(), w.data(), B, I, O, Act::Relu, from,
                               true);
        REQUIRE(ht::same_bits(set, acc));  // columns before dx_begin keep the junk in both
        REQUIRE(ht::same_bits(setr, accr));
    }
}

TEST_CASE("dense backward from column dx_begin: those columns as in the full pass, the rest untouched",
          "[dense][simd]") {
    // dx_begin at 0, mid-vector, on a vector edge and past a 64-float panel; unaligned rows
    for (auto [B, I, O, from] : {std::array<int, 4>{7, 64, 128, 59},
                                 {13, 70, 33, 17},
                                 {32, 130, 40, 64},
                                 {3, 9, 17, 8},
                                 {5, 20, 9, 0},
                                 {6, 33, 12, 32}}) {
        CAPTURE(B, I, O, from);
        const auto x = ht::random_vec<float>(std::size_t(B * I), 1),
                   w = ht::random_vec<float>(std::size_t(O * I), 2),
                   dy = ht::random_vec<float>(std::size_t(B * O), 3),
                   dx0 = ht::random_vec<float>(std::size_t(B * I), 4);
        ht::Unaligned wu(w, 3), full(dx0, 1), part(dx0, 2);
        std::vector<float> y(std::size_t(B * O)), dz(y.size());
        hk::dense_forward(y.data(), x.data(), w.data(), nullptr, B, I, O, Act::Relu);
        hk::dense_backward(full.data(), nullptr, nullptr, dz.data(), dy.data(), y.data(), x.data(), wu.data(),
                           B, I, O, Act::Relu);
        hk::dense_backward(part.data(), nullptr, nullptr, dz.data(), dy.data(), y.data(), x.data(), wu.data(),
                           B, I, O, Act::Relu, from);
        std::vector<double> xd(x.begin(), x.end()), wd(w.begin(), w.end()), dyd(dy.begin(), dy.end()),
            yd(y.begin(), y.end()), dzd(y.size()), fulld(dx0.begin(), dx0.end()), partd(fulld);
        hk::dense_backward_ref(fulld.data(), static_cast<double*>(nullptr), static_cast<double*>(nullptr),
                               dzd.data(), dyd.data(), yd.data(), xd.data(), wd.data(), B, I, O, Act::Relu);
        hk::dense_backward_ref(partd.data(), static_cast<double*>(nullptr), static_cast<double*>(nullptr),
                               dzd.data(), dyd.data(), yd.data(), xd.data(), wd.data(), B, I, O, Act::Relu,
                               from);
        for (int r = 0; r < B; r++)
            for (int i = 0; i < I; i++) {
                const std::size_t k = std::size_t(r) * I + i;
                if (i < from) {
                    REQUIRE(part.data()[k] == dx0[k]);
                    REQUIRE(partd[k] == double(dx0[k]));
                } else {
                    REQUIRE(part.data()[k] == full.data()[k]);
                    REQUIRE(partd[k] == fulld[k]);
                }
            }
        REQUIRE(part.storage[part.offset + std::size_t(B) * I] == -7.0f);
        REQUIRE(part.storage[part.offset - 1] == -7.0f);
    }
}

TEST_CASE("dense forward split at a column: ldw, the packed prefix and the continuation", "[dense][simd]") {
    // W (O, I) split after I0 columns: y0 = x[:, :I0] · W[:, :I0]ᵀ (strided W, or the prefix of its
    // pack), then dense_forward_continue over the other A = I − I0 columns with rows_per_base = P.
    // Against the double references on unaligned pointers; bit for bit against the whole forward
    // where dense_forward_is_one_chain says the split is exact.
    for (auto [B, I0, A, O, P] : {std::array<int, 5>{32, 59, 5, 128, 3},
                                  {7, 1, 1, 17, 1},
                                  {5, 15, 2, 9, 2},
                                  {13, 16, 17, 33, 4},
                                  {3, 37, 3, 40, 3},
                                  {64, 200, 56, 100, 1},
                                  {6, 8, 3, 8, 2}}) {
        CAPTURE(B, I0, A, O, P);
        const int I = I0 + A, R = B * P;
        for (Act act : kActs) {
            const auto ws = ht::random_vec<float>(std::size_t(O) * I, 31),
                       bs = ht::random_vec<float>(std::size_t(O), 32);
            const auto xs = ht::random_vec<float>(std::size_t(B) * I0, 33);
            // the whole rows: row r = [x[r / P], xa[r]]
            const auto xas = ht::random_vec<float>(std::size_t(R) * A, 34);
            std::vector<float> whole(std::size_t(R) * I);
            for (int r = 0; r < R; r++)
                for (int i = 0; i < I; i++)
                    whole[std::size_t(r) * I + i] =
                        i < I0 ? xs[std::size_t(r / P) * I0 + i] : xas[std::size_t(r) * A + i - I0];
            ht::Unaligned w(ws, 1), x(xs, 2), b(bs, 3), base(std::vector<float>(std::size_t(B) * O, 0.0f), 1),
                pbase(std::vector<float>(std::size_t(B) * O, 0.0f), 2),
                y(std::vector<float>(std::size_t(R) * O, 0.0f), 3);
            hk::dense_forward(base.data(), x.data(), w.data(), nullptr, B, I0, O, Act::Identity, I);
            std::vector<float> wp(hk::dense_packed_size(I, O));
            hk::dense_pack(wp.data(), w.data(), I, O);
            const bool panels = O > hk::kDensePackThinO;
            if (panels) hk::dense_forward_packed_prefix(pbase.data(), x.data(), wp.data(), I, B, I0, O);
            std::vector<float> wt(std::size_t(A) * O);
            for (int j = 0; j < A; j++)
                for (int o = 0; o < O; o++) wt[std::size_t(j) * O + o] = ws[std::size_t(o) * I + I0 + j];
            ht::Unaligned xa(xas, 1);
            hk::dense_forward_continue(y.data(), base.data(), P, xa.data(), A, wt.data(), b.data(), R, A, O,
                                       act);
            // the double references
            std::vector<double> wd(ws.begin(), ws.end()), bd(bs.begin(), bs.end()), xd(xs.begin(), xs.end()),
                xad(xas.begin(), xas.end()), wtd(wt.begin(), wt.end()), based(std::size_t(B) * O),
                yd(std::size_t(R) * O), wholed(whole.begin(), whole.end()), yw(yd.size());
            hk::dense_forward_ref(based.data(), xd.data(), wd.data(), static_cast<const double*>(nullptr), B,
                                  I0, O, Act::Identity, I);
            hk::dense_forward_continue_ref(yd.data(), based.data(), P, xad.data(), A, wtd.data(), bd.data(),
                                           R, A, O, act);
            hk::dense_forward_ref(yw.data(), wholed.data(), wd.data(), bd.data(), R, I, O, act);
            for (std::size_t k = 0; k < yd.size(); k++)
                REQUIRE(std::fabs(yd[k] - yw[k]) <= 1e-12 * (1 + std::fabs(yw[k])));
            REQUIRE(ht::max_scaled_error(base.data(), based.data(), based.size(), ht::simd_abs_tol(I0),
                                         ht::kSimdRelTol) <= 1.0);
            REQUIRE(ht::max_scaled_error(y.data(), yd.data(), yd.size(), ht::simd_abs_tol(I),
                                         ht::kSimdRelTol) <= 1.0);
            if (panels) {
                std::vector<double> wpd(wp.begin(), wp.end()), pbased(based.size());
                hk::dense_forward_packed_prefix_ref(pbased.data(), xd.data(), wpd.data(), I, B, I0, O);
                for (std::size_t k = 0; k < based.size(); k++)
                    REQUIRE(std::fabs(pbased[k] - based[k]) <= 1e-12 * (1 + std::fabs(based[k])));
            }
            // exact where the kernels say so: the unpacked and the packed split, each against its whole
            std::vector<float> yf(std::size_t(R) * O), yp(yf.size()), ypf(yf.size());
            if (hk::dense_forward_is_one_chain(R, I, O) && hk::dense_forward_is_one_chain(B, I0, O)) {
                hk::dense_forward(yf.data(), whole.data(), w.data(), b.data(), R, I, O, act);
                for (std::size_t k = 0; k < yf.size(); k++) REQUIRE(y.data()[k] == yf[k]);
            }
            if (hk::dense_forward_packed_is_one_chain(I, O)) {
                hk::dense_forward_continue(ypf.data(), pbase.data(), P, xa.data(), A, wt.data(), b.data(), R,
                                           A, O, act);
                hk::dense_forward_packed(yp.data(), whole.data(), wp.data(), b.data(), R, I, O, act);
                for (std::size_t k = 0; k < yp.size(); k++) REQUIRE(ypf[k] == yp[k]);
            }
            REQUIRE(y.storage[y.offset + std::size_t(R) * O] == -7.0f);
            REQUIRE(base.storage[base.offset + std::size_t(B) * O] == -7.0f);
            REQUIRE(y.storage[y.offset - 1] == -7.0f);
        }
    }
    // where no split is exact, in every build
    CHECK_FALSE(hk::dense_forward_packed_is_one_chain(64, 8));     // thin: the dot path
    CHECK_FALSE(hk::dense_forward_is_one_chain(4, 64, 128));       // acting batches: the dot path
    CHECK_FALSE(hk::dense_forward_packed_is_one_chain(300, 128));  // two k-blocks
}

TEST_CASE("dense packed forward is batch invariant: a row's output is the same bits at any B",
          "[dense][simd]") {
    // O spans thin heads, one partial panel, whole panels and a ragged last one; I spans a k-block
    // boundary (kKC = 256) and unaligned tails; rows sit at every offset of batches 1..40
    struct Shape {
        int I, O;
    };

    for (Shape s : {Shape{9, 256}, Shape{256, 256}, Shape{300, 77}, Shape{17, 5}, Shape{64, 9}, Shape{5, 130},
                    Shape{64, 2}, Shape{37, 2}}) {
        for (Act act : {Act::Relu, Act::Tanh}) {
            const int I = s.I, O = s.O, Bmax = 40;
            CAPTURE(I, O, static_cast<int>(act));
            const auto x = ht::random_vec<float>(std::size_t(Bmax) * I + 1, 21);  // +1: an unaligned view
            const auto w = ht::random_vec<float>(std::size_t(O) * I, 22);
            const auto b = ht::random_vec<float>(std::size_t(O), 23);
            std::vector<float> wp(hk::dense_packed_size(I, O));
            hk::dense_pack(wp.data(), w.data(), I, O);
            // each row alone
            std::vector<float> alone(std::size_t(Bmax) * O);
            for (int r = 0; r < Bmax; r++)
                hk::dense_forward_packed(alone.data() + std::size_t(r) * O, x.data() + 1 + std::size_t(r) * I,
                                         wp.data(), b.data(), 1, I, O, act);
            for (int B = 2; B <= Bmax; B++) {
                for (int start : {0, Bmax - B}) {
                    CAPTURE(B, start);
                    std::vector<float> y(std::size_t(B) * O);
                    const float* xs = x.data() + 1 + std::size_t(start) * I;
                    hk::dense_forward_packed(y.data(), xs, wp.data(), b.data(), B, I, O, act);
                    int differ = 0;
                    for (std::size_t k = 0; k < y.size(); k++)
                        differ += y[k] != alone[std::size_t(start) * O + k] ? 1 : 0;
                    REQUIRE(differ == 0);
                    // the unpacked forward gives the same bits on batches past the dot path
                    if (B > 4) {
                        std::vector<float> y2(y.size());
                        hk::dense_forward(y2.data(), xs, w.data(), b.data(), B, I, O, act);
                        REQUIRE(y2 == y);
                    }
                }
            }
        }
    }
}
