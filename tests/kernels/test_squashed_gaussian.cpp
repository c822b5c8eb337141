#include <cmath>
#include <vector>

#include "kernels/squashed_gaussian.h"
#include "tests/support/catch.h"
#include "tests/support/gradcheck.h"
#include "tests/support/numeric.h"

namespace hk = hsac::kernels;
namespace ht = hsac::test;

namespace {

constexpr double kRmin = -5.0, kRmax = 2.0;

struct Sample {
    std::vector<double> u, rho, lg, b, ls;
};

Sample run(const std::vector<double>& mean, const std::vector<double>& o, const std::vector<double>& eps) {
    const int n = int(mean.size());
    Sample s{std::vector<double>(mean.size()), std::vector<double>(mean.size()),
             std::vector<double>(mean.size()), std::vector<double>(mean.size()),
             std::vector<double>(mean.size())};
    hk::gaussian_forward_ref(s.u.data(), s.rho.data(), s.lg.data(), mean.data(), o.data(), eps.data(), n,
                             kRmin, kRmax);
    hk::tanh_squash_forward_ref(s.b.data(), s.ls.data(), s.u.data(), n);
    return s;
}

}  // namespace

TEST_CASE("squashed Gaussian log-density and sample gradients match finite differences", "[gaussian][fd]") {
    const int n = 12;
    auto mean = ht::random_vec<double>(n, 71, -2, 2);
    auto o = ht::random_vec<double>(n, 72, -1.5, 1.5);
    auto eps = ht::random_vec<double>(n, 73, -2, 2);
    const auto cb = ht::random_vec<double>(n, 74), cl = ht::random_vec<double>(n, 75);
    // probe L = Σ cb·b + Σ cl·(gaussian term + squash term)
    auto loss = [&] {
        const Sample s = run(mean, o, eps);
        double L = 0;
        for (int k = 0; k < n; k++) L += cb[k] * s.b[k] + cl[k] * (s.lg[k] + s.ls[k]);
        return L;
    };
    const Sample s = run(mean, o, eps);
    auto backward = [&](std::vector<double>& dmean, std::vector<double>& dout) {
        std::vector<double> du(n, 0.0);
        hk::tanh_squash_backward_ref(du.data(), cb.data(), cl.data(), s.b.data(), n);
        hk::gaussian_backward_ref(dmean.data(), dout.data(), du.data(), cl.data(), o.data(), s.rho.data(),
                                  eps.data(), n, kRmin, kRmax);
    };
    std::vector<double> dmean(n, 0.0), dout(n, 0.0);
    backward(dmean, dout);
    ht::require_fd(ht::fd_check(loss, mean, dmean), "dmean");
    ht::require_fd(ht::fd_check(loss, o, dout), "dlogstd (raw head output)");
    auto dmean2 = dmean, dout2 = dout;
    backward(dmean2, dout2);
    ht::require_doubled(dmean, dmean2, "dmean twice");
    ht::require_doubled(dout, dout2, "dout twice");

    // the closed forms of algorithm.md §6.1 for the log-density alone: d ell/d mu = 2b,
    // d ell/d rho = −1 + 2b·sigma·eps
    std::vector<double> ones(n, 1.0), du(n, 0.0), dm(n, 0.0), dd(n, 0.0);
    hk::tanh_squash_backward_ref<double>(du.data(), nullptr, ones.data(), s.b.data(), n);
    hk::gaussian_backward_ref(dm.data(), dd.data(), du.data(), ones.data(), o.data(), s.rho.data(),
                              eps.data(), n, kRmin, kRmax);
    for (int k = 0; k < n; k++) {
        REQUIRE(ht::fd_error(dm[k], 2 * s.b[k]) < 1e-14);
        const double t = std::tanh(o[k]);
        const double drho_do = (kRmax - kRmin) / 2 * (1 - t * t);
        REQUIRE(ht::fd_error(dd[k], (-1 + 2 * s.b[k] * std::exp(s.rho[k]) * eps[k]) * drho_do) < 1e-13);
    }
}

TEST_CASE("the log-density is the change of variables, finite for pre-tanh values up to 20", "[gaussian]") {
    // u spans the saturated range; mean and eps give exactly those u at rho = 0
    std::vector<double> u;
    for (double x = -20; x <= 20.0001; x += 0.5) u.push_back(x);
    const int n = int(u.size());
    // o = atanh(2·(0 − rmin)/(rmax − rmin) − 1) puts rho at 0
    const double o0 = std::atanh(2 * (0 - kRmin) / (kRmax - kRmin) - 1);
    std::vector<double> mean(n), o(n, o0), eps(n, 0.8);
    for (int k = 0; k < n; k++) mean[k] = u[k] - 0.8;
    const Sample s = run(mean, o, eps);
    std::vector<float> mf(mean.begin(), mean.end()), of(o.begin(), o.end()), ef(eps.begin(), eps.end());
    std::vector<float> uf(n), rf(n), lgf(n), bf(n), lsf(n);
    hk::gaussian_forward(uf.data(), rf.data(), lgf.data(), mf.data(), of.data(), ef.data(), n, float(kRmin),
                         float(kRmax));
    hk::tanh_squash_forward(bf.data(), lsf.data(), uf.data(), n);
    for (int k = 0; k < n; k++) {
        CAPTURE(u[k]);
        REQUIRE(std::fabs(s.rho[k]) < 1e-12);
        // log N(u; mean, 1) − log(1 − tanh² u), the latter as log 4 − 2|u| − 2 log1p(e^{−2|u|})
        const double gauss = -0.5 * 0.8 * 0.8 - 0.5 * std::log(2 * M_PI);
        const double log1mt2 =
            std::log(4.0) - 2 * std::fabs(u[k]) - 2 * std::log1p(std::exp(-2 * std::fabs(u[k])));
        REQUIRE(std::fabs(s.lg[k] + s.ls[k] - (gauss - log1mt2)) < 1e-12 * (1 + std::fabs(log1mt2)));
        // float: finite everywhere, and still the exact value where 1 − b² has underflowed to 0
        REQUIRE(std::isfinite(lsf[k]));
        REQUIRE(std::isfinite(lgf[k]));
        REQUIRE(std::fabs(double(lsf[k]) + log1mt2) <= 1e-5 * (1 + std::fabs(log1mt2)));
    }
    // |u| = 20: the true correction is 2·20 − 2 log 2, far beyond the −log(1e−6) ≈ 13.8 of the ε form
    REQUIRE(lsf.back() == Approx(40.0 - 2 * std::log(2.0)).epsilon(1e-5));
}

TEST_CASE("log-std is bounded smoothly inside rmin..rmax", "[gaussian]") {
    const std::vector<double> o = {-50, -3, -0.5, 0, 0.5, 3, 50};
    const int n = int(o.size());
    const std::vector<double> mean(n, 0.1), eps(n, 0.0);
    const Sample s = run(mean, o, eps);
    for (int k = 0; k < n; k++) {
        REQUIRE(s.rho[k] >= kRmin);
        REQUIRE(s.rho[k] <= kRmax);
        if (k > 0) REQUIRE(s.rho[k] >= s.rho[k - 1]);
        REQUIRE(s.u[k] == 0.1);  // eps = 0 is the deterministic sample
    }
    REQUIRE(s.rho[3] == Approx((kRmin + kRmax) / 2));
    REQUIRE(s.rho[0] == Approx(kRmin));
    REQUIRE(s.rho[6] == Approx(kRmax));
}

namespace {

void compare_gaussian(int n, std::size_t off, bool with_du, bool with_dl) {
    CAPTURE(n, off, with_du, with_dl);
    const auto mean = ht::random_vec<float>(n, 81, -2, 2), o = ht::random_vec<float>(n, 82, -3, 3),
               eps = ht::random_vec<float>(n, 83, -3, 3), db = ht::random_vec<float>(n, 84),
               dl = ht::random_vec<float>(n, 85), dz0 = ht::random_vec<float>(n, 86),
               dm0 = ht::random_vec<float>(n, 87), do0 = ht::random_vec<float>(n, 88);
    const std::vector<float> zeros(n, 0.0f);
    ht::Unaligned m(mean, off), ou(o, off), e(eps, off), dbu(db, off), dlu(dl, off), u(zeros, off),
        rho(zeros, off), lg(zeros, off), b(zeros, off), ls(zeros, off), dz(dz0, off), dm(dm0, off),
        dout(do0, off);
    const float rmin = -5.0f, rmax = 2.0f;
    hk::gaussian_forward(u.data(), rho.data(), lg.data(), m.data(), ou.data(), e.data(), n, rmin, rmax);
    hk::tanh_squash_forward(b.data(), ls.data(), u.data(), n);
    hk::tanh_squash_backward(dz.data(), with_du ? dbu.data() : nullptr, with_dl ? dlu.data() : nullptr,
                             b.data(), n);
    hk::gaussian_backward(dm.data(), dout.data(), with_du ? dz.data() : nullptr,
                          with_dl ? dlu.data() : nullptr, ou.data(), rho.data(), e.data(), n, rmin, rmax);

    auto md = ht::to_double(mean), od = ht::to_double(o), ed = ht::to_double(eps), dbd = ht::to_double(db),
         dld = ht::to_double(dl), dzd = ht::to_double(dz0), dmd = ht::to_double(dm0),
         dod = ht::to_double(do0);
    std::vector<double> ud(n), rd(n), lgd(n), bd(n), lsd(n);
    hk::gaussian_forward_ref(ud.data(), rd.data(), lgd.data(), md.data(), od.data(), ed.data(), n,
                             double(rmin), double(rmax));
    hk::tanh_squash_forward_ref(bd.data(), lsd.data(), ud.data(), n);
    hk::tanh_squash_backward_ref(dzd.data(), with_du ? dbd.data() : nullptr, with_dl ? dld.data() : nullptr,
                                 bd.data(), n);
    hk::gaussian_backward_ref(dmd.data(), dod.data(), with_du ? dzd.data() : nullptr,
                              with_dl ? dld.data() : nullptr, od.data(), rd.data(), ed.data(), n,
                              double(rmin), double(rmax));
    const double a = ht::kSimdAbsTol, r = ht::kSimdRelTol;
    REQUIRE(ht::max_scaled_error(u.data(), ud.data(), n, a, r) <= 1.0);
    REQUIRE(ht::max_scaled_error(rho.data(), rd.data(), n, a, r) <= 1.0);
    REQUIRE(ht::max_scaled_error(lg.data(), lgd.data(), n, a, r) <= 1.0);
    REQUIRE(ht::max_scaled_error(b.data(), bd.data(), n, a, r) <= 1.0);
    REQUIRE(ht::max_scaled_error(ls.data(), lsd.data(), n, a, r) <= 1.0);
    REQUIRE(ht::max_scaled_error(dz.data(), dzd.data(), n, a, r) <= 1.0);
    REQUIRE(ht::max_scaled_error(dm.data(), dmd.data(), n, a, r) <= 1.0);
    REQUIRE(ht::max_scaled_error(dout.data(), dod.data(), n, a, r) <= 1.0);
    REQUIRE(u.storage[off + std::size_t(n)] == -7.0f);
    REQUIRE(dout.storage[off + std::size_t(n)] == -7.0f);
    if (off > 0) REQUIRE(ls.storage[off - 1] == -7.0f);
}

}  // namespace

TEST_CASE("squashed Gaussian SIMD kernels agree with the double reference", "[gaussian][simd]") {
    for (int n : {1, 15, 16, 17, 37, 256, 1000}) {
        compare_gaussian(n, 1, true, true);
        compare_gaussian(n, 0, true, false);
        compare_gaussian(n, 3, false, true);
    }
}

TEST_CASE("scale_to_bounds maps -1..1 onto each column's bounds", "[gaussian]") {
    const std::vector<float> lo = {-1.0f, 0.0f, 2.0f}, hi = {1.0f, 30.0f, 6.0f};
    const std::vector<float> b = {-1.0f, -1.0f, -1.0f, 1.0f, 1.0f, 1.0f, 0.0f, 0.5f, -0.5f};
    std::vector<float> a(9);
    hk::scale_to_bounds(a.data(), b.data(), lo.data(), hi.data(), 3, 3);
    const std::vector<float> want = {-1.0f, 0.0f, 2.0f, 1.0f, 30.0f, 6.0f, 0.0f, 22.5f, 3.0f};
    for (int k = 0; k < 9; k++) REQUIRE(a[k] == Approx(want[k]));
    std::vector<double> ad(9), bd(b.begin(), b.end()), lod(lo.begin(), lo.end()), hid(hi.begin(), hi.end());
    hk::scale_to_bounds_ref(ad.data(), bd.data(), lod.data(), hid.data(), 3, 3);
    REQUIRE(ht::max_scaled_error(a.data(), ad.data(), 9, ht::kSimdAbsTol, ht::kSimdRelTol) <= 1.0);
}
