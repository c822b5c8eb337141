#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "kernels/radial_flow.h"
#include "tests/support/catch.h"
#include "tests/support/gradcheck.h"
#include "tests/support/numeric.h"

namespace hk = hsac::kernels;
namespace ht = hsac::test;

namespace {

// random non-identity flows: z0 near the data, x and y apart so beta ≠ 0 (both signs occur)
std::vector<double> random_flow_params(int N, int m, unsigned seed) {
    auto p = ht::random_vec<double>(std::size_t(N) * (m + 2), seed, -0.6, 0.6);
    for (int t = 0; t < N; t++) {
        p[std::size_t(t) * (m + 2) + m] = (t % 2 ? -0.4 : 0.3);      // x
        p[std::size_t(t) * (m + 2) + m + 1] = (t % 2 ? 0.5 : -0.9);  // y
    }
    return p;
}

// runs the stack; returns zN (m, B) and logdet (B)
void flows(std::vector<double>& zN, std::vector<double>& ld, const std::vector<double>& z,
           const std::vector<double>& p, int N, int B, int m) {
    const std::size_t S = std::size_t(m) * B;
    std::vector<double> zs(S * (N + 1));
    for (std::size_t k = 0; k < S; k++) zs[k] = z[k];
    ld.assign(std::size_t(B), 0.0);
    hk::radial_flows_forward_ref(zs.data(), ld.data(), p.data(), N, B, m);
    zN.assign(zs.end() - std::ptrdiff_t(S), zs.end());
}

}  // namespace

TEST_CASE("radial flow backward matches finite differences in double", "[flow][fd]") {
    for (int m : {1, 2, 3, 5}) {
        for (int N : {1, 3}) {
            CAPTURE(m, N);
            const int B = 4;
            const std::size_t S = std::size_t(m) * B;
            auto z = ht::random_vec<double>(S, 91, -1.5, 1.5);
            auto p = random_flow_params(N, m, 92);
            const auto c = ht::random_vec<double>(S, 93), cl = ht::random_vec<double>(std::size_t(B), 94);
            auto loss = [&] {
                std::vector<double> zN, ld;
                flows(zN, ld, z, p, N, B, m);
                double L = 0;
                for (std::size_t k = 0; k < S; k++) L += c[k] * zN[k];
                for (int b = 0; b < B; b++) L += cl[std::size_t(b)] * ld[std::size_t(b)];
                return L;
            };
            std::vector<double> zs(S * (N + 1)), ld(static_cast<std::size_t>(B));
            for (std::size_t k = 0; k < S; k++) zs[k] = z[k];
            hk::radial_flows_forward_ref(zs.data(), ld.data(), p.data(), N, B, m);
            // keep every row clear of its flow centre (the r epsilon is a kink-like region)
            for (int t = 0; t < N; t++)
                for (int b = 0; b < B; b++) {
                    double r2 = 0;
                    for (int d = 0; d < m; d++) {
                        const double v =
                            zs[std::size_t(t) * S + std::size_t(d) * B + b] - p[std::size_t(t) * (m + 2) + d];
                        r2 += v * v;
                    }
                    REQUIRE(std::sqrt(r2) > 1e-2);
                }
            std::vector<double> g((m + 2) * std::size_t(B)), dz(S, 0.0), dp(p.size(), 0.0);
            hk::radial_flows_backward_ref(dz.data(), dp.data(), g.data(), c.data(), cl.data(), zs.data(),
                                          p.data(), N, B, m);
            ht::require_fd(ht::fd_check(loss, z, dz), "dz");
            ht::require_fd(ht::fd_check(loss, p, dp), "dparams (z0, x, y)");
            // only the log-det path, and only the map path
            std::vector<double> dz_ld(S, 0.0), dp_ld(p.size(), 0.0);
            hk::radial_flows_backward_ref<double>(dz_ld.data(), dp_ld.data(), g.data(), nullptr, cl.data(),
                                                  zs.data(), p.data(), N, B, m);
            auto loss_ld = [&] {
                std::vector<double> zN, l2;
                flows(zN, l2, z, p, N, B, m);
                double L = 0;
                for (int b = 0; b < B; b++) L += cl[std::size_t(b)] * l2[std::size_t(b)];
                return L;
            };
            ht::require_fd(ht::fd_check(loss_ld, p, dp_ld), "dlogdet/dparams");
            if (m > 1 || N > 1) ht::require_fd(ht::fd_check(loss_ld, z, dz_ld), "dlogdet/dz");
            // backward adds
            auto dz2 = dz, dp2 = dp;
            hk::radial_flows_backward_ref(dz2.data(), dp2.data(), g.data(), c.data(), cl.data(), zs.data(),
                                          p.data(), N, B, m);
            ht::require_doubled(dz, dz2, "dz twice");
            ht::require_doubled(dp, dp2, "dparams twice");
        }
    }
}

TEST_CASE("radial flow log-det equals log|det| of the finite-difference Jacobian", "[flow][fd]") {
    for (int m : {1, 2, 3, 4, 8}) {
        CAPTURE(m);
        const int N = 3, B = 5;
        const auto p = random_flow_params(N, m, 101);
        const auto z = ht::random_vec<double>(std::size_t(m) * B, 102, -1.5, 1.5);
        std::vector<double> zN, ld;
        flows(zN, ld, z, p, N, B, m);
        for (int b = 0; b < B; b++) {
            // Jacobian of one row's map by central differences, column j = d f / d z_j
            Eigen::MatrixXd J(m, m);
            std::vector<double> zr(static_cast<std::size_t>(m));
            for (int d = 0; d < m; d++) zr[std::size_t(d)] = z[std::size_t(d) * B + b];
            for (int j = 0; j < m; j++) {
                for (int i = 0; i < m; i++) {
                    auto fi = [&] {
                        std::vector<double> out, l1;
                        flows(out, l1, zr, p, N, 1, m);
                        return out[std::size_t(i)];
                    };
                    J(i, j) = ht::fd_derivative(fi, zr[std::size_t(j)]);
                }
            }
            const Eigen::PartialPivLU<Eigen::MatrixXd> lu(J);
            const Eigen::MatrixXd U = lu.matrixLU().triangularView<Eigen::Upper>();
            double logabsdet = 0;
            for (int d = 0; d < m; d++) logabsdet += std::log(std::fabs(U(d, d)));
            CAPTURE(b, ld[std::size_t(b)], logabsdet);
            REQUIRE(std::fabs(ld[std::size_t(b)] - logabsdet) < 1e-9);
            REQUIRE(std::fabs(ld[std::size_t(b)]) > 1e-3);  // the flows really deform space
        }
    }
}

TEST_CASE("radial flows at initialisation (y = x) are the identity with zero log-det", "[flow]") {
    for (int m : {1, 3}) {
        const int N = 3, B = 37;
        const std::size_t S = std::size_t(m) * B;
        auto p = ht::random_vec<double>(std::size_t(N) * (m + 2), 111, -0.1, 0.1);
        for (int t = 0; t < N; t++) p[std::size_t(t) * (m + 2) + m + 1] = p[std::size_t(t) * (m + 2) + m];
        const auto z = ht::random_vec<double>(S, 112, -3, 3);
        std::vector<double> zN, ld;
        flows(zN, ld, z, p, N, B, m);
        REQUIRE(zN == z);
        for (double l : ld) REQUIRE(l == 0.0);

        std::vector<float> pf(p.begin(), p.end()), zs(S * (N + 1)), lf(std::size_t(B), 1.0f);
        for (std::size_t k = 0; k < S; k++) zs[k] = float(z[k]);
        hk::radial_flows_forward(zs.data(), lf.data(), pf.data(), N, B, m);
        for (std::size_t k = 0; k < S; k++) REQUIRE(zs[S * N + k] == zs[k]);
        for (float l : lf) REQUIRE(l == 0.0f);
    }
}

namespace {

void compare_flows(int B, int m, int N, std::size_t off, bool with_dz, bool with_dl) {
    CAPTURE(B, m, N, off, with_dz, with_dl);
    const std::size_t S = std::size_t(m) * B;
    const auto z = ht::random_vec<float>(S, 121, -2, 2);
    std::vector<float> p;
    for (double e : random_flow_params(N, m, 122)) p.push_back(float(e));
    const auto c = ht::random_vec<float>(S, 123), cl = ht::random_vec<float>(std::size_t(B), 124);
    const auto dz0 = ht::random_vec<float>(S, 125), dp0 = ht::random_vec<float>(p.size(), 126);
    std::vector<float> zs0(S * (N + 1), 0.0f);
    for (std::size_t k = 0; k < S; k++) zs0[k] = z[k];
    ht::Unaligned zs(zs0, off), ld(std::vector<float>(std::size_t(B), 0.0f), off), pu(p, off), cu(c, off),
        clu(cl, off), dz(dz0, off), dp(dp0, off), g(std::vector<float>((m + 2) * std::size_t(B)), off);
    hk::radial_flows_forward(zs.data(), ld.data(), pu.data(), N, B, m);
    hk::radial_flows_backward(dz.data(), dp.data(), g.data(), with_dz ? cu.data() : nullptr,
                              with_dl ? clu.data() : nullptr, zs.data(), pu.data(), N, B, m);

    auto zsd = ht::to_double(zs0), pd = ht::to_double(p), cd = ht::to_double(c), cld = ht::to_double(cl),
         dzd = ht::to_double(dz0), dpd = ht::to_double(dp0);
    std::vector<double> ldd(static_cast<std::size_t>(B)), gd((m + 2) * std::size_t(B));
    hk::radial_flows_forward_ref(zsd.data(), ldd.data(), pd.data(), N, B, m);
    hk::radial_flows_backward_ref(dzd.data(), dpd.data(), gd.data(), with_dz ? cd.data() : nullptr,
                                  with_dl ? cld.data() : nullptr, zsd.data(), pd.data(), N, B, m);
    const double a = ht::kSimdAbsTol, r = ht::kSimdRelTol;
    REQUIRE(ht::max_scaled_error(zs.data(), zsd.data(), zsd.size(), a, r) <= 1.0);
    REQUIRE(ht::max_scaled_error(ld.data(), ldd.data(), std::size_t(B), a, r) <= 1.0);
    REQUIRE(ht::max_scaled_error(dz.data(), dzd.data(), S, a, r) <= 1.0);
    // parameter gradients are sums over B rows: the absolute part of the bound grows with B
    REQUIRE(ht::max_scaled_error(dp.data(), dpd.data(), p.size(), ht::simd_abs_tol(B), r) <= 1.0);
    REQUIRE(zs.storage[off + zsd.size()] == -7.0f);
    REQUIRE(ld.storage[off + std::size_t(B)] == -7.0f);
    REQUIRE(dp.storage[off + p.size()] == -7.0f);
    if (off > 0) REQUIRE(dz.storage[off - 1] == -7.0f);
}

}  // namespace

TEST_CASE("radial flow SIMD kernels agree with the double reference", "[flow][simd]") {
    for (int B : {1, 15, 16, 17, 37, 256, 1000}) {
        for (int m : {1, 2, 3, 7}) {
            compare_flows(B, m, 3, 1, true, true);
            compare_flows(B, m, 1, 0, true, false);
        }
        compare_flows(B, 2, 0, 2, true, true);
        compare_flows(B, 3, 2, 3, false, true);
    }
}

TEST_CASE("grouped radial flows equal each stack run alone", "[flow][simd]") {
    for (int m : {1, 2, 3}) {
        for (int B : {1, 5, 17}) {
            for (int G : {1, 3, 4}) {
                CAPTURE(m, B, G);
                const int N = 3, R = G * B;
                const std::size_t S = std::size_t(m) * R;
                std::vector<std::vector<double>> pd;
                std::vector<const double*> pdp;
                std::vector<std::vector<float>> pf;
                std::vector<const float*> pfp;
                for (int g = 0; g < G; g++) {
                    pd.push_back(random_flow_params(N, m, 130 + unsigned(g)));
                    pf.emplace_back(pd.back().begin(), pd.back().end());
                }
                for (int g = 0; g < G; g++) {
                    pdp.push_back(pd[std::size_t(g)].data());
                    pfp.push_back(pf[std::size_t(g)].data());
                }
                const auto z = ht::random_vec<float>(S, 140, -2, 2);
                std::vector<double> zsd(S * (N + 1), 0.0), ldd(static_cast<std::size_t>(R));
                std::vector<float> zsf(S * (N + 1), 0.0f), ldf(static_cast<std::size_t>(R));
                for (std::size_t k = 0; k < S; k++) {
                    zsd[k] = z[k];
                    zsf[k] = z[k];
                }
                hk::radial_flows_forward_grouped_ref(zsd.data(), ldd.data(), pdp.data(), N, B, m, G);
                hk::radial_flows_forward_grouped(zsf.data(), ldf.data(), pfp.data(), N, B, m, G);
                REQUIRE(ht::max_scaled_error(zsf.data(), zsd.data(), zsd.size(), ht::kSimdAbsTol,
                                             ht::kSimdRelTol) <= 1.0);
                REQUIRE(ht::max_scaled_error(ldf.data(), ldd.data(), ldd.size(), ht::kSimdAbsTol,
                                             ht::kSimdRelTol) <= 1.0);
                // each stack alone through the plain reference gives the same bits
                for (int g = 0; g < G; g++) {
                    std::vector<double> zone(std::size_t(m) * B * (N + 1)), lone(static_cast<std::size_t>(B));
                    for (int d = 0; d < m; d++)
                        for (int b = 0; b < B; b++)
                            zone[std::size_t(d) * B + b] = z[std::size_t(d) * R + g * B + b];
                    hk::radial_flows_forward_ref(zone.data(), lone.data(), pdp[std::size_t(g)], N, B, m);
                    for (int b = 0; b < B; b++) {
                        REQUIRE(lone[std::size_t(b)] == ldd[std::size_t(g) * B + b]);
                        for (int d = 0; d < m; d++)
                            REQUIRE(zone[std::size_t(N) * m * B + std::size_t(d) * B + b] ==
                                    zsd[S * N + std::size_t(d) * R + std::size_t(g) * B + b]);
                    }
                }
            }
        }
    }
}
