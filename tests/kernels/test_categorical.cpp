#include <cmath>
#include <cstdint>
#include <vector>

#include "kernels/categorical.h"
#include "tests/support/catch.h"
#include "tests/support/gradcheck.h"
#include "tests/support/numeric.h"

namespace hk = hsac::kernels;
namespace ht = hsac::test;

namespace {

// probe loss Σ cp·p + Σ cl·logp + Σ ch·H over the forward outputs
double probe(const std::vector<double>& logits, const std::vector<double>& cp, const std::vector<double>& cl,
             const std::vector<double>& ch, int B, int K) {
    std::vector<double> lp(logits.size()), p(logits.size()), h(static_cast<std::size_t>(B));
    hk::categorical_forward_ref(lp.data(), p.data(), h.data(), logits.data(), B, K);
    double L = 0;
    for (std::size_t k = 0; k < lp.size(); k++) L += cp[k] * p[k] + cl[k] * lp[k];
    for (int b = 0; b < B; b++) L += ch[std::size_t(b)] * h[std::size_t(b)];
    return L;
}

}  // namespace

TEST_CASE("categorical backward matches finite differences in double", "[categorical][fd]") {
    for (int K : {1, 2, 3, 5}) {
        for (int which = 0; which < 4; which++) {  // all paths, then p, logp, entropy alone
            CAPTURE(K, which);
            const int B = 4;
            const std::size_t n = std::size_t(B) * K;
            auto l = ht::random_vec<double>(n, 31, -3, 3);
            auto cp = ht::random_vec<double>(n, 32), cl = ht::random_vec<double>(n, 33);
            auto ch = ht::random_vec<double>(std::size_t(B), 34);
            if (which == 2 || which == 3) cp.assign(n, 0.0);
            if (which == 1 || which == 3) cl.assign(n, 0.0);
            if (which == 1 || which == 2) ch.assign(std::size_t(B), 0.0);
            std::vector<double> lp(n), p(n), h(static_cast<std::size_t>(B)), dl(n, 0.0);
            hk::categorical_forward_ref(lp.data(), p.data(), h.data(), l.data(), B, K);
            auto backward = [&](std::vector<double>& out) {
                hk::categorical_backward_ref(out.data(), which == 2 || which == 3 ? nullptr : cp.data(),
                                             which == 1 || which == 3 ? nullptr : cl.data(),
                                             which == 1 || which == 2 ? nullptr : ch.data(), p.data(),
                                             lp.data(), h.data(), B, K);
            };
            backward(dl);
            auto loss = [&] { return probe(l, cp, cl, ch, B, K); };
            if (K == 1) {
                // one action: p = 1 whatever the logit, every gradient is exactly 0
                for (double d : dl) REQUIRE(d == 0.0);
                continue;
            }
            ht::require_fd(ht::fd_check(loss, l, dl), "dlogits");
            auto dl2 = dl;
            backward(dl2);
            ht::require_doubled(dl, dl2, "dlogits twice");
        }
    }
}

TEST_CASE("categorical entropy gradient has the closed form -p (logp + H)", "[categorical][fd]") {
    const int B = 3, K = 4;
    auto l = ht::random_vec<double>(std::size_t(B) * K, 41, -2, 2);
    std::vector<double> lp(l.size()), p(l.size()), h(static_cast<std::size_t>(B)), dl(l.size(), 0.0);
    hk::categorical_forward_ref(lp.data(), p.data(), h.data(), l.data(), B, K);
    const std::vector<double> ones(std::size_t(B), 1.0);
    hk::categorical_backward_ref<double>(dl.data(), nullptr, nullptr, ones.data(), p.data(), lp.data(),
                                         h.data(), B, K);
    for (int b = 0; b < B; b++)
        for (int k = 0; k < K; k++) {
            const std::size_t i = std::size_t(b) * K + k;
            REQUIRE(ht::fd_error(dl[i], -p[i] * (lp[i] + h[std::size_t(b)])) < 1e-14);
        }
    // and against finite differences of Σ H
    auto loss = [&] {
        std::vector<double> a(l.size()), q(l.size()), e(static_cast<std::size_t>(B));
        hk::categorical_forward_ref(a.data(), q.data(), e.data(), l.data(), B, K);
        return e[0] + e[1] + e[2];
    };
    ht::require_fd(ht::fd_check(loss, l, dl), "dH/dlogits");
}

TEST_CASE("uniform logits give entropy log K", "[categorical]") {
    for (int K : {1, 2, 3, 7, 16, 17, 100}) {
        CAPTURE(K);
        const int B = 5;
        std::vector<double> l(std::size_t(B) * K, 0.37), lp(l.size()), p(l.size()),
            h(static_cast<std::size_t>(B));
        hk::categorical_forward_ref(lp.data(), p.data(), h.data(), l.data(), B, K);
        std::vector<float> lf(l.size(), -12.5f), lpf(l.size()), pf(l.size()), hf(static_cast<std::size_t>(B));
        hk::categorical_forward(lpf.data(), pf.data(), hf.data(), lf.data(), B, K);
        for (int b = 0; b < B; b++) {
            REQUIRE(std::fabs(h[std::size_t(b)] - std::log(double(K))) < 1e-13);  // K-term sum rounding
            REQUIRE(std::fabs(double(hf[std::size_t(b)]) - std::log(double(K))) < 1e-6 * (1 + std::log(K)));
        }
        for (std::size_t k = 0; k < l.size(); k++) REQUIRE(std::fabs(p[k] - 1.0 / K) < 1e-15);
    }
}

TEST_CASE("categorical log-softmax stays finite for extreme logits", "[categorical]") {
    // a 200-nat spread underflows exp in float; logp must stay finite and exact
    const std::vector<float> l = {100.0f, -100.0f, 0.0f, 3e4f, -3e4f, 3e4f};
    std::vector<float> lp(6), p(6), h(2);
    hk::categorical_forward(lp.data(), p.data(), h.data(), l.data(), 2, 3);
    for (int k = 0; k < 6; k++) REQUIRE(std::isfinite(lp[k]));
    REQUIRE(lp[1] == Approx(-200.0f));
    REQUIRE(lp[4] == Approx(-6e4f));
    REQUIRE(p[0] == Approx(1.0f));
    REQUIRE(h[1] == Approx(std::log(2.0f)));
    REQUIRE(std::isfinite(h[0]));
}

namespace {

void compare_categorical(int B, int K, std::size_t off) {
    CAPTURE(B, K, off);
    const std::size_t n = std::size_t(B) * K;
    const auto l = ht::random_vec<float>(n, 51, -6, 6);
    const auto dp = ht::random_vec<float>(n, 52), dlp = ht::random_vec<float>(n, 53);
    const auto dh = ht::random_vec<float>(std::size_t(B), 54);
    const auto dl0 = ht::random_vec<float>(n, 55);
    ht::Unaligned lu(l, off), dpu(dp, off), dlpu(dlp, off), dhu(dh, off), dlu(dl0, off);
    ht::Unaligned lpu(std::vector<float>(n), off), pu(std::vector<float>(n), off),
        hu(std::vector<float>(static_cast<std::size_t>(B)), off);
    hk::categorical_forward(lpu.data(), pu.data(), hu.data(), lu.data(), B, K);
    hk::categorical_backward(dlu.data(), dpu.data(), dlpu.data(), dhu.data(), pu.data(), lpu.data(),
                             hu.data(), B, K);

    auto ld = ht::to_double(l), dpd = ht::to_double(dp), dlpd = ht::to_double(dlp), dhd = ht::to_double(dh),
         dld = ht::to_double(dl0);
    std::vector<double> lpd(n), pd(n), hd(static_cast<std::size_t>(B));
    hk::categorical_forward_ref(lpd.data(), pd.data(), hd.data(), ld.data(), B, K);
    hk::categorical_backward_ref(dld.data(), dpd.data(), dlpd.data(), dhd.data(), pd.data(), lpd.data(),
                                 hd.data(), B, K);
    REQUIRE(ht::max_scaled_error(lpu.data(), lpd.data(), n, ht::kSimdAbsTol, ht::kSimdRelTol) <= 1.0);
    REQUIRE(ht::max_scaled_error(pu.data(), pd.data(), n, ht::kSimdAbsTol, ht::kSimdRelTol) <= 1.0);
    REQUIRE(ht::max_scaled_error(hu.data(), hd.data(), std::size_t(B), ht::simd_abs_tol(K),
                                 ht::kSimdRelTol) <= 1.0);
    REQUIRE(ht::max_scaled_error(dlu.data(), dld.data(), n, ht::simd_abs_tol(K), ht::kSimdRelTol) <= 1.0);
    REQUIRE(lpu.storage[off + n] == -7.0f);
    REQUIRE(hu.storage[off + std::size_t(B)] == -7.0f);
    if (off > 0) REQUIRE(pu.storage[off - 1] == -7.0f);
}

}  // namespace

TEST_CASE("categorical SIMD kernels agree with the double reference", "[categorical][simd]") {
    for (int B : {1, 15, 16, 17, 37, 256, 1000})
        for (int K : {1, 2, 3, 5, 17}) {
            compare_categorical(B, K, 1);
            compare_categorical(B, K, 0);
        }
}

TEST_CASE("categorical sampling inverts the CDF of the supplied uniforms", "[categorical]") {
    const std::vector<double> p = {0.2, 0.5, 0.3};
    const std::vector<double> u = {0.0, 0.1, 0.2000001, 0.69, 0.7000001, 0.9999999};
    const std::vector<std::int32_t> want = {0, 0, 1, 1, 2, 2};
    std::vector<double> prows;
    for (std::size_t k = 0; k < u.size(); k++) prows.insert(prows.end(), p.begin(), p.end());
    std::vector<std::int32_t> a(u.size(), -1);
    hk::categorical_sample_ref(a.data(), prows.data(), u.data(), int(u.size()), 3);
    REQUIRE(a == want);
    std::vector<float> pf(prows.begin(), prows.end()), uf(u.begin(), u.end());
    std::vector<std::int32_t> af(u.size(), -1);
    hk::categorical_sample(af.data(), pf.data(), uf.data(), int(u.size()), 3);
    REQUIRE(af == want);

    // a row summing below u by rounding picks the last action with mass, never a zero-mass one
    const std::vector<float> short_row = {0.3f, 0.3f, 0.3f, 0.0f};
    const float u_hi = 0.95f;
    std::int32_t one = -1;
    hk::categorical_sample(&one, short_row.data(), &u_hi, 1, 4);
    REQUIRE(one == 2);
    const std::vector<float> zero_first = {0.0f, 1.0f};
    const float u0 = 0.0f;
    hk::categorical_sample(&one, zero_first.data(), &u0, 1, 2);
    REQUIRE(one == 1);

    // frequencies of many seeded draws match p
    const int n = 200000;
    auto uu = ht::random_vec<float>(std::size_t(n), 61, 0.0, 1.0);
    std::vector<float> pp;
    for (int k = 0; k < n; k++) pp.insert(pp.end(), {0.2f, 0.5f, 0.3f});
    std::vector<std::int32_t> draws(static_cast<std::size_t>(n));
    hk::categorical_sample(draws.data(), pp.data(), uu.data(), n, 3);
    double count[3] = {0, 0, 0};
    for (auto d : draws) count[d] += 1.0 / n;
    for (int k = 0; k < 3; k++) REQUIRE(std::fabs(count[k] - p[std::size_t(k)]) < 0.005);
}

TEST_CASE("categorical argmax picks the first maximum", "[categorical]") {
    const std::vector<float> p = {0.1f, 0.6f, 0.3f, 0.4f, 0.2f, 0.4f};
    std::vector<std::int32_t> a(2, -1);
    hk::categorical_argmax(a.data(), p.data(), 2, 3);
    REQUIRE(a == std::vector<std::int32_t>{1, 0});
}
