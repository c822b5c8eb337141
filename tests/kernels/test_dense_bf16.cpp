// bf16 dense forward (kernels/dense_bf16.h): the conversion's rounding, the vector conversion and the
// AVX512-BF16 tile against the scalar definition on awkward shapes and unaligned rows, and the error
// against the fp32 forward within bf16's precision.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>
#include <vector>

#include "kernels/dense_bf16.h"
#include "tests/support/catch.h"
#include "tests/support/numeric.h"

namespace hk = hsac::kernels;
namespace ht = hsac::test;

namespace {

float from_bits(std::uint32_t u) {
    float f;
    std::memcpy(&f, &u, sizeof f);
    return f;
}

}  // namespace

TEST_CASE("bf16 rounding: nearest, ties to even, NaN, infinities, denormals", "[kernels][bf16]") {
    REQUIRE(hk::bf16_from_float(1.0f) == 0x3F80);
    REQUIRE(hk::bf16_from_float(-2.0f) == 0xC000);
    REQUIRE(hk::bf16_from_float(from_bits(0x3F808000u)) == 0x3F80);  // tie, even below
    REQUIRE(hk::bf16_from_float(from_bits(0x3F818000u)) == 0x3F82);  // tie, even above
    REQUIRE(hk::bf16_from_float(from_bits(0x3F808001u)) == 0x3F81);  // above the tie
    REQUIRE(hk::bf16_from_float(from_bits(0x3F807FFFu)) == 0x3F80);  // below the tie
    REQUIRE(hk::bf16_from_float(from_bits(0x7F7FFFFFu)) == 0x7F80);  // the largest float rounds to inf
    REQUIRE(hk::bf16_from_float(INFINITY) == 0x7F80);
    REQUIRE(hk::bf16_from_float(-INFINITY) == 0xFF80);
    REQUIRE(std::isnan(hk::bf16_to_float(hk::bf16_from_float(NAN))));
    REQUIRE(
        std::isnan(hk::bf16_to_float(hk::bf16_from_float(from_bits(0x7F800001u)))));  // no rounding to inf
    REQUIRE(hk::bf16_from_float(from_bits(0x00000001u)) == 0x0000);                   // denormal → +0
    REQUIRE(hk::bf16_from_float(from_bits(0x80400000u)) == 0x8000);                   // denormal → −0
    // every bf16 value that is not NaN converts back to itself
    for (std::uint32_t h = 0; h < 65536; h++) {
        const float f = hk::bf16_to_float(static_cast<hk::bf16>(h));
        if (std::isnan(f) || (h & 0x7F80u) == 0) continue;
        REQUIRE(hk::bf16_from_float(f) == h);
    }
}

TEST_CASE("bf16 vector conversion equals the scalar rounding, tails and unaligned pointers included",
          "[kernels][bf16][simd]") {
    std::vector<float> src(1000 + 3);
    std::uint64_t z = 12345;
    for (float& f : src) {
        z = z * 6364136223846793005ull + 1442695040888963407ull;
        f = from_bits(static_cast<std::uint32_t>(z >> 32));  // every bit pattern: NaNs, denormals, ties
    }
    for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(31), std::size_t(32), std::size_t(33),
                          std::size_t(1000)}) {
        std::vector<hk::bf16> v(n + 1), s(n + 1);
        hk::bf16_convert(v.data() + 1, src.data() + 3, n);
        for (std::size_t k = 0; k < n; k++) s[k + 1] = hk::bf16_from_float(src[k + 3]);
        for (std::size_t k = 1; k <= n; k++) {
            CAPTURE(n, k, src[k + 2]);
            const bool nan = std::isnan(hk::bf16_to_float(s[k]));
            if (nan)
                REQUIRE(std::isnan(hk::bf16_to_float(v[k])));
            else
                REQUIRE(v[k] == s[k]);
        }
    }
}

TEST_CASE("bf16 dense forward: the kernel against the scalar definition and against fp32",
          "[kernels][bf16][simd]") {
    // without the kernel the checks below compare the reference with itself: say so loudly
    if (!hk::dense_bf16_available())
        WARN("AVX512-BF16 kernel not run here (" << hk::dense_bf16_unavailable_reason()
                                                 << "): only the scalar definition is checked");

    struct Shape {
        int B, I, O;
    };

    const Shape shapes[] = {{1, 1, 1},   {3, 3, 5},     {13, 17, 16},  {12, 64, 32}, {25, 255, 33},
                            {7, 2, 100}, {256, 64, 64}, {37, 128, 17}, {5, 9, 48}};
    const hk::Act acts[] = {hk::Act::Identity, hk::Act::Relu, hk::Act::LeakyRelu, hk::Act::Tanh};
    for (const Shape& s : shapes)
        for (hk::Act act : acts) {
            CAPTURE(s.B, s.I, s.O, int(act));
            const auto w = ht::random_vec<float>(std::size_t(s.O) * s.I, 1);
            const auto b = ht::random_vec<float>(std::size_t(s.O), 2);
            // one float of offset: rows that are not 64-byte aligned
            const auto xbuf = ht::random_vec<float>(std::size_t(s.B) * s.I + 1, 3);
            const float* x = xbuf.data() + 1;
            std::vector<hk::bf16> wp(hk::dense_bf16_packed_size(s.I, s.O)),
                xs(hk::dense_bf16_scratch_size(s.B, s.I));
            hk::dense_bf16_pack(wp.data(), w.data(), s.I, s.O);
            std::vector<float> y(std::size_t(s.B) * s.O + 1, 7.0f), yr(std::size_t(s.B) * s.O);
            hk::dense_forward_bf16(y.data(), x, wp.data(), b.data(), s.B, s.I, s.O, act, xs.data());
            REQUIRE(y.back() == 7.0f);  // nothing written past y
            hk::dense_forward_bf16_ref(yr.data(), x, wp.data(), b.data(), s.B, s.I, s.O, act);
            // fp32 forward of the unrounded values
            std::vector<float> yf(std::size_t(s.B) * s.O);
            hk::dense_forward_ref<float>(yf.data(), x, w.data(), b.data(), s.B, s.I, s.O, act);
            for (int r = 0; r < s.B; r++)
                for (int o = 0; o < s.O; o++) {
                    double mag = std::fabs(b[std::size_t(o)]);
                    for (int i = 0; i < s.I; i++)
                        mag += std::fabs(double(x[std::size_t(r) * s.I + i]) * w[std::size_t(o) * s.I + i]);
                    const std::size_t k = std::size_t(r) * s.O + std::size_t(o);
                    // the same rounded products: only the fp32 sums' order and rounding may differ
                    REQUIRE(std::fabs(y[k] - yr[k]) <= 1e-6 * mag + 1e-30);
                    // against fp32: each input and weight rounded to 8 significant bits (≤ 2^-8 each)
                    REQUIRE(std::fabs(y[k] - yf[k]) <= 2 * 0x1p-8 * mag + 1e-6 * mag);
                }
        }
    // weights of bf16 values and inputs of bf16 values with exact sums: the kernel is exact
    const int B = 4, I = 6, O = 20;
    std::vector<float> w(std::size_t(O) * I), x(std::size_t(B) * I);
    for (std::size_t k = 0; k < w.size(); k++) w[k] = float(int(k % 7) - 3) * 0.5f;
    for (std::size_t k = 0; k < x.size(); k++) x[k] = float(int(k % 5) - 2) * 0.25f;
    std::vector<hk::bf16> wp(hk::dense_bf16_packed_size(I, O)), xs(hk::dense_bf16_scratch_size(B, I));
    hk::dense_bf16_pack(wp.data(), w.data(), I, O);
    std::vector<float> y(std::size_t(B) * O), yf(y.size());
    hk::dense_forward_bf16(y.data(), x.data(), wp.data(), nullptr, B, I, O, hk::Act::Identity, xs.data());
    hk::dense_forward_ref<float>(yf.data(), x.data(), w.data(), nullptr, B, I, O, hk::Act::Identity);
    REQUIRE(y == yf);
}

TEST_CASE("bf16 dense backward: dx, dW, db against the scalar definition and fp32, accumulating",
          "[kernels][bf16][simd]") {
    struct Shape {
        int B, I, O;
    };

    const Shape shapes[] = {{1, 1, 1},    {3, 5, 3},     {13, 17, 16}, {12, 64, 32},
                            {25, 33, 65}, {256, 64, 64}, {7, 100, 2}};
    for (const Shape& s : shapes)
        for (hk::Act act : {hk::Act::Identity, hk::Act::Relu, hk::Act::LeakyRelu, hk::Act::Tanh}) {
            CAPTURE(s.B, s.I, s.O, int(act));
            const auto w = ht::random_vec<float>(std::size_t(s.O) * s.I, 11);
            const auto xbuf = ht::random_vec<float>(std::size_t(s.B) * s.I + 1, 12);
            const float* x = xbuf.data() + 1;  // unaligned rows
            const auto dy = ht::random_vec<float>(std::size_t(s.B) * s.O, 13);
            // a forward output with the activation's range (its derivative is read from y)
            std::vector<float> y(std::size_t(s.B) * s.O);
            hk::dense_forward_ref<float>(y.data(), x, w.data(), nullptr, s.B, s.I, s.O, act);
            std::vector<hk::bf16> wpt(hk::dense_bf16_packed_size(s.O, s.I));
            std::vector<hk::bf16> scratch(hk::dense_bf16_backward_scratch_size(s.B, s.I, s.O));
            hk::dense_bf16_pack_t(wpt.data(), w.data(), s.O, s.I);
            // start from non-zero gradients: the backward accumulates
            const auto dx0 = ht::random_vec<float>(std::size_t(s.B) * s.I, 14),
                       dw0 = ht::random_vec<float>(w.size(), 15),
                       db0 = ht::random_vec<float>(std::size_t(s.O), 16);
            std::vector<float> dx = dx0, dw = dw0, db = db0, dz(dy.size());
            std::vector<float> dxr = dx0, dwr = dw0, dbr = db0, dzr(dy.size());
            std::vector<float> dxf = dx0, dwf = dw0, dbf = db0, dzf(dy.size());
            hk::dense_backward_bf16(dx.data(), dw.data(), db.data(), dz.data(), dy.data(), y.data(), x,
                                    wpt.data(), s.B, s.I, s.O, act, scratch.data());
            hk::dense_backward_bf16_ref(dxr.data(), dwr.data(), dbr.data(), dzr.data(), dy.data(), y.data(),
                                        x, wpt.data(), s.B, s.I, s.O, act);
            hk::dense_backward_ref<float>(dxf.data(), dwf.data(), dbf.data(), dzf.data(), dy.data(), y.data(),
                                          x, w.data(), s.B, s.I, s.O, act);
            REQUIRE(dz == dzr);
            REQUIRE(db == dbr);
            for (std::size_t k = 0; k < db.size(); k++)
                REQUIRE(std::fabs(db[k] - dbf[k]) <= 1e-5 * (1 + std::fabs(dbf[k])));
            for (int r = 0; r < s.B; r++)
                for (int i = 0; i < s.I; i++) {
                    double mag = std::fabs(dx0[std::size_t(r) * s.I + i]);
                    for (int o = 0; o < s.O; o++)
                        mag += std::fabs(double(dzf[std::size_t(r) * s.O + o]) * w[std::size_t(o) * s.I + i]);
                    const std::size_t k = std::size_t(r) * s.I + std::size_t(i);
                    REQUIRE(std::fabs(dx[k] - dxr[k]) <= 1e-6 * mag + 1e-30);
                    REQUIRE(std::fabs(dx[k] - dxf[k]) <= 2 * 0x1p-8 * mag + 1e-6 * mag);
                }
            for (int o = 0; o < s.O; o++)
                for (int i = 0; i < s.I; i++) {
                    double mag = std::fabs(dw0[std::size_t(o) * s.I + i]);
                    for (int r = 0; r < s.B; r++)
                        mag += std::fabs(double(dzf[std::size_t(r) * s.O + o]) * x[std::size_t(r) * s.I + i]);
                    const std::size_t k = std::size_t(o) * s.I + std::size_t(i);
                    REQUIRE(std::fabs(dw[k] - dwr[k]) <= 1e-6 * mag + 1e-30);
                    REQUIRE(std::fabs(dw[k] - dwf[k]) <= 2 * 0x1p-8 * mag + 1e-6 * mag);
                }
            // null outputs are skipped: input gradients only
            std::vector<float> dxo = dx0, dzo(dy.size());
            hk::dense_backward_bf16(dxo.data(), nullptr, nullptr, dzo.data(), dy.data(), y.data(), x,
                                    wpt.data(), s.B, s.I, s.O, act, scratch.data());
            REQUIRE(dxo == dx);
            // weight gradients only (the dz roundings for dW are made without the dx pass)
            std::vector<float> dwo = dw0, dbo = db0;
            hk::dense_backward_bf16(nullptr, dwo.data(), dbo.data(), dzo.data(), dy.data(), y.data(), x,
                                    wpt.data(), s.B, s.I, s.O, act, scratch.data());
            REQUIRE(dwo == dw);
            REQUIRE(dbo == db);
            // dz may alias dy (the MLP's backward reuses its gradient buffer in place)
            std::vector<float> inplace = dy, dxa = dx0, dwa = dw0, dba = db0;
            hk::dense_backward_bf16(dxa.data(), dwa.data(), dba.data(), inplace.data(), inplace.data(),
                                    y.data(), x, wpt.data(), s.B, s.I, s.O, act, scratch.data());
            REQUIRE(inplace == dz);
            REQUIRE(dxa == dx);
            REQUIRE(dwa == dw);
            REQUIRE(dba == db);
            {  // dz may be null whatever the activation: the same gradients, kernel and reference
                std::vector<float> dxn = dx0, dwn = dw0, dbn = db0, dxnr = dx0, dwnr = dw0, dbnr = db0;
                hk::dense_backward_bf16(dxn.data(), dwn.data(), dbn.data(), nullptr, dy.data(), y.data(), x,
                                        wpt.data(), s.B, s.I, s.O, act, scratch.data());
                hk::dense_backward_bf16_ref(dxnr.data(), dwnr.data(), dbnr.data(), nullptr, dy.data(),
                                            y.data(), x, wpt.data(), s.B, s.I, s.O, act);
                REQUIRE(dxn == dx);
                REQUIRE(dwn == dw);
                REQUIRE(dbn == db);
                REQUIRE(dxnr == dxr);
                REQUIRE(dwnr == dwr);
                REQUIRE(dbnr == dbr);
            }
            {  // dx_assign: over garbage, the bits of accumulating into zeros (kernel and reference)
                std::vector<float> zero(dx0.size(), 0.0f), acc = zero, accr = zero;
                std::vector<float> set = dx0, setr = dx0;  // non-zero: must be overwritten
                hk::dense_backward_bf16(acc.data(), nullptr, nullptr, nullptr, dy.data(), y.data(), x,
                                        wpt.data(), s.B, s.I, s.O, act, scratch.data());
                hk::dense_backward_bf16(set.data(), nullptr, nullptr, nullptr, dy.data(), y.data(), x,
                                        wpt.data(), s.B, s.I, s.O, act, scratch.data(), true);
                hk::dense_backward_bf16_ref(accr.data(), nullptr, nullptr, nullptr, dy.data(), y.data(), x,
                                            wpt.data(), s.B, s.I, s.O, act);
                hk::dense_backward_bf16_ref(setr.data(), nullptr, nullptr, nullptr, dy.data(), y.data(), x,
                                            wpt.data(), s.B, s.I, s.O, act, true);
                REQUIRE(ht::same_bits(set, acc));
                REQUIRE(ht::same_bits(setr, accr));
            }
        }
}

TEST_CASE("bf16 dense forward is batch invariant: a row's output is the same bits at any B",
          "[kernels][bf16][simd]") {
    // the gemm's row tiles (12 rows, a short remainder merged into two half tiles) must not change a
    // row's result: batches whose remainders are 1 .. 11, and 256 (= 20·12 + 8 + 8)
    const int I = 70, O = 40;
    const auto x = ht::random_vec<float>(std::size_t(256) * I, 51),
               w = ht::random_vec<float>(std::size_t(O) * I, 52),
               b = ht::random_vec<float>(std::size_t(O), 53);
    std::vector<hk::bf16> wp(hk::dense_bf16_packed_size(I, O)), xs(hk::dense_bf16_scratch_size(256, I));
    hk::dense_bf16_pack(wp.data(), w.data(), I, O);
    std::vector<float> alone(std::size_t(256) * O);
    for (int r = 0; r < 256; r++)
        hk::dense_forward_bf16(alone.data() + std::size_t(r) * O, x.data() + std::size_t(r) * I, wp.data(),
                               b.data(), 1, I, O, hk::Act::Relu, xs.data());
    for (int B : {2, 7, 13, 14, 16, 19, 20, 23, 24, 25, 31, 256}) {
        CAPTURE(B);
        std::vector<float> y(std::size_t(B) * O);
        hk::dense_forward_bf16(y.data(), x.data(), wp.data(), b.data(), B, I, O, hk::Act::Relu, xs.data());
        REQUIRE(std::equal(y.begin(), y.end(), alone.begin()));
    }
}

TEST_CASE("bf16 transposed pack: the pack of the explicit transpose, bit for bit", "[kernels][bf16][simd]") {
    for (const auto& [R, C] :
         {std::pair{1, 1}, std::pair{2, 16}, std::pair{3, 17}, std::pair{64, 33}, std::pair{255, 100}}) {
        CAPTURE(R, C);
        const auto m = ht::random_vec<float>(std::size_t(R) * C, 21);
        std::vector<float> mt(m.size());
        for (int r = 0; r < R; r++)
            for (int c = 0; c < C; c++) mt[std::size_t(c) * R + r] = m[std::size_t(r) * C + c];
        std::vector<hk::bf16> a(hk::dense_bf16_packed_size(R, C), 0xFFFF), b(a.size(), 0x1234);
        hk::dense_bf16_pack_t(a.data(), m.data(), R, C);
        hk::dense_bf16_pack(b.data(), mt.data(), R, C);
        REQUIRE(a == b);
        // the forward pack against its scalar twin, on both orientations
        std::vector<hk::bf16> c(b.size(), 0x4321), d(hk::dense_bf16_packed_size(C, R), 0x1111),
            e(d.size(), 0x2222);
        hk::dense_bf16_pack_ref(c.data(), mt.data(), R, C);
        REQUIRE(b == c);
        hk::dense_bf16_pack(d.data(), m.data(), C, R);
        hk::dense_bf16_pack_ref(e.data(), m.data(), C, R);
        REQUIRE(d == e);
    }
}
