// Prioritised replay's pieces: the sum tree, the ring's gather of chosen rows, and the critic loss
// with importance weights and its |δ| output.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include "rl/learner.h"
#include "rl/losses.h"
#include "rl/priority_tree.h"
#include "rl/replay_ring.h"
#include "rl/rng.h"
#include "tests/rl/ring_rows.h"
#include "tests/support/catch.h"
#include "tests/support/gradcheck.h"
#include "tests/support/numeric.h"

namespace hr = hsac::rl;
namespace hn = hsac::nn;
namespace ht = hsac::test;

TEST_CASE("priority tree: sums, find against prefix sums, stratified draws in proportion", "[rl][per]") {
    for (std::size_t cap :
         {std::size_t(1), std::size_t(2), std::size_t(5), std::size_t(64), std::size_t(1000)}) {
        CAPTURE(cap);
        hr::PriorityTree t(cap);
        REQUIRE(t.total() == 0.0);
        REQUIRE(t.max() == 1.0);
        hr::RngStream rng(3, 4);
        std::vector<double> p(cap);
        for (std::size_t i = 0; i < cap; i++) {
            // zeros among them: never found
            p[i] = i % 3 == 1 ? 0.0 : 0.01 + double(rng.uniform_float()) * 3.0;
            t.set(i, p[i]);
        }
        if (cap == 2) p[1] = 0.5, t.set(1, 0.5);  // every leaf positive somewhere
        double sum = 0;
        for (double v : p) sum += v;
        REQUIRE(std::fabs(t.total() - sum) <= 1e-12 * sum);
        REQUIRE(t.max() == std::max(1.0, *std::max_element(p.begin(), p.end())));
        // find(u) is the leaf whose cumulative range holds u
        for (int k = 0; k < 2000; k++) {
            const double u = rng.uniform_double() * t.total();
            const std::size_t i = t.find(u);
            REQUIRE(i < cap);
            REQUIRE(p[i] > 0);
            double lo = 0;
            for (std::size_t j = 0; j < i; j++) lo += p[j];
            REQUIRE(u >= lo - 1e-9 * sum);
            REQUIRE(u <= lo + p[i] + 1e-9 * sum);
        }
        // the edges: 0, the total itself and beyond are clamped onto positive leaves
        for (double u : {0.0, t.total(), 2 * t.total(), -1.0}) REQUIRE(p[t.find(u)] > 0);
    }
    // stratified draws: counts ∝ priority (chi-square at the 0.1 % tail, fixed seed)
    hr::PriorityTree t(8);
    const double w[8] = {1, 2, 3, 4, 0, 6, 7, 9};
    for (std::size_t i = 0; i < 8; i++) t.set(i, w[i]);
    std::vector<double> count(8, 0.0);
    hr::RngStream rng(9, 1);
    const int draws = 64000, B = 64;
    for (int k = 0; k < draws / B; k++)
        for (int j = 0; j < B; j++) count[t.find((j + rng.uniform_double()) * t.total() / B)] += 1;
    REQUIRE(count[4] == 0.0);
    double chi2 = 0;
    for (std::size_t i = 0; i < 8; i++) {
        if (w[i] == 0) continue;
        const double e = draws * w[i] / t.total();
        chi2 += (count[i] - e) * (count[i] - e) / e;
    }
    CHECK(chi2 < 24.3);  // chi-square, 7 dof, 0.1 % (stratification makes it smaller, not larger)
    CHECK_THROWS_AS(t.set(8, 1.0), std::invalid_argument);
    CHECK_THROWS_AS(t.set(0, -1.0), std::invalid_argument);
    CHECK_THROWS_AS(t.set(0, std::nan("")), std::invalid_argument);
    CHECK_THROWS_AS(hr::PriorityTree(0), std::invalid_argument);
}

TEST_CASE("priority tree: save and load give the same tree; bad blobs are refused and change nothing",
          "[rl][per]") {
    hr::PriorityTree a(37);
    hr::RngStream rng(5, 5);
    for (int k = 0; k < 200; k++) a.set(rng.uniform_below(37), 0.001 + 4 * double(rng.uniform_float()));
    const std::string blob = a.save();
    hr::PriorityTree b(37);
    b.load(blob);
    REQUIRE(b.total() == a.total());  // the sums rebuilt from the leaves: the same bits
    REQUIRE(b.max() == a.max());
    for (std::size_t i = 0; i < 37; i++) REQUIRE(b.get(i) == a.get(i));
    for (int k = 0; k < 100; k++) {
        const double u = rng.uniform_double() * a.total();
        REQUIRE(a.find(u) == b.find(u));
    }
    hr::PriorityTree c(36);
    REQUIRE_THROWS_WITH(c.load(blob), Catch::Matchers::Contains("37 leaves, this replay has 36"));
    std::string bad = blob;
    bad[bad.size() / 2] ^= 4;
    REQUIRE_THROWS_WITH(b.load(bad), Catch::Matchers::Contains("checksum"));
    // valid checksums, bad values: a negative priority, one above the maximum, a non-positive max
    const auto write = [](double mx, const std::vector<double>& leaves) {
        hsac::nn::BlobWriter w("hsac-priorities", 1);
        w.put<std::uint64_t>(leaves.size());
        w.put<double>(mx);
        w.put_array(leaves.data(), leaves.size());
        return w.finish();
    };
    hr::PriorityTree d(3);
    REQUIRE_THROWS_WITH(d.load(write(2.0, {1.0, -1.0, 0.5})), Catch::Matchers::Contains("negative"));
    REQUIRE_THROWS_WITH(d.load(write(2.0, {1.0, 3.0, 0.5})), Catch::Matchers::Contains("above the maximum"));
    REQUIRE_THROWS_WITH(d.load(write(0.0, {0.0, 0.0, 0.0})), Catch::Matchers::Contains("maximum priority"));
    REQUIRE(d.total() == 0.0);
    d.load(write(2.0, {1.0, 2.0, 0.5}));
    REQUIRE(d.total() == 3.5);
}

TEST_CASE("importance-sampling exponent anneals to 1", "[rl][per]") {
    REQUIRE(hr::per_beta(0.4, 0, 123) == 0.4);
    REQUIRE(hr::per_beta(0.4, 100, 0) == 0.4);
    REQUIRE(std::fabs(hr::per_beta(0.4, 100, 50) - 0.7) < 1e-15);
    REQUIRE(hr::per_beta(0.4, 100, 100) == 1.0);
    REQUIRE(hr::per_beta(0.4, 100, 1000) == 1.0);
}

TEST_CASE("ring gather_at: the chosen rows, only from the window", "[rl][per][replay]") {
    hr::ReplaySpec spec;
    spec.capacity = 10;
    spec.obs_dim = 3;
    spec.n_discrete = 1;
    spec.cont_dim = 2;
    spec.max_insert = 4;
    hr::ReplayRing ring(spec);
    ht::StampedRows rows(spec, 4);
    for (std::uint64_t s = 0; s < 24; s += 4) ring.insert(rows.make(s, 4));
    hr::BatchStorage out(spec, 4);
    const hr::BatchView v = out.view();
    const std::uint64_t seqs[4] = {14, 23, 14, 19};
    REQUIRE(ring.gather_at(v, seqs, 4, 24));
    for (std::size_t r = 0; r < 4; r++) {
        REQUIRE(out.seq[r] == seqs[r]);
        REQUIRE(ht::check_row(v, spec, r));
    }
    const std::uint64_t old[1] = {13}, future[1] = {24};
    REQUIRE_FALSE(ring.gather_at(v, old, 1, 24));     // dropped from the window
    REQUIRE_FALSE(ring.gather_at(v, future, 1, 24));  // not yet inserted at that end
    REQUIRE_FALSE(ring.gather_at(v, seqs, 1, 25));    // an end beyond what was published
}

TEST_CASE("weighted critic loss: finite differences, weight 1 is the unweighted bits, |delta| output",
          "[rl][per][fd]") {
    const int B = 5, K = 3;
    const auto q = ht::random_vec<double>(std::size_t(B) * K, 1),
               y = ht::random_vec<double>(std::size_t(B), 2);
    const auto w = ht::random_vec<double>(std::size_t(B), 3, 0.1, 1.0);
    const std::vector<std::int32_t> a = {0, 2, 1, 1, 0};
    std::vector<double> dq(q.size()), dq1(q.size()), td(B, 0.0);
    const std::vector<double> ones(B, 1.0);
    const double l1 = hr::critic_loss(dq1.data(), q.data(), a.data(), y.data(), B, K);
    const double lw1 = hr::critic_loss(dq.data(), q.data(), a.data(), y.data(), B, K, ones.data(), td.data());
    REQUIRE(lw1 == l1);
    REQUIRE(dq == dq1);
    for (int b = 0; b < B; b++)
        REQUIRE(td[std::size_t(b)] ==
                std::fabs(q[std::size_t(b * K + a[std::size_t(b)])] - y[std::size_t(b)]));
    auto qq = q;
    std::vector<double> scratch(q.size());
    hr::critic_loss(dq.data(), qq.data(), a.data(), y.data(), B, K, w.data());
    auto loss = [&] {
        return hr::critic_loss(scratch.data(), qq.data(), a.data(), y.data(), B, K, w.data());
    };
    ht::require_fd(ht::fd_check(loss, qq, dq, 1000, 1.0), "weighted critic loss");
    // several components: the same, with the factored heads' mean |delta|
    const int Ks[2] = {2, 3}, off[2] = {0, 2};
    hr::MultiDiscrete md{2, Ks, off, false, 5};
    const std::vector<std::int32_t> a2 = {1, 2, 0, 0, 1, 1, 0, 2, 1, 0};
    const auto q5 = ht::random_vec<double>(std::size_t(B) * 5, 4);
    std::vector<double> m(q5.size()), mt(B, 0.0), mu(q5.size());
    hr::multi_critic_loss(mu.data(), q5.data(), a2.data(), y.data(), md, B);
    hr::multi_critic_loss(m.data(), q5.data(), a2.data(), y.data(), md, B, ones.data(), mt.data());
    REQUIRE(m == mu);
    for (int b = 0; b < B; b++) {
        const double e0 = std::fabs(q5[std::size_t(b * 5 + a2[std::size_t(2 * b)])] - y[std::size_t(b)]);
        const double e1 =
            std::fabs(q5[std::size_t(b * 5 + 2 + a2[std::size_t(2 * b + 1)])] - y[std::size_t(b)]);
        REQUIRE(std::fabs(mt[std::size_t(b)] - (e0 + e1) / 2) < 1e-15);
    }
}

TEST_CASE("the learner's weighted critic step: finite differences and the rows' mean |delta|",
          "[rl][per][learner][fd]") {
    hr::LearnerConfig cfg;
    cfg.space = hn::action_space_parameterised({1, 2});
    cfg.obs_dim = 3;
    cfg.actor_hidden = {5};
    cfg.critic_hidden = {4};
    cfg.hidden_act = hsac::kernels::Act::Tanh;
    cfg.max_batch = 4;
    cfg.critics = 3;
    cfg.seed = 2;
    hr::LearnerT<double> L(cfg);
    const int B = 4, C = L.layout().C;
    const auto obs = ht::random_vec<double>(std::size_t(B) * 3, 10),
               next = ht::random_vec<double>(std::size_t(B) * 3, 11);
    const auto ac = ht::random_vec<double>(std::size_t(B) * C, 12, -0.9, 0.9),
               r = ht::random_vec<double>(std::size_t(B), 13);
    const auto wt = ht::random_vec<double>(std::size_t(B), 14, 0.2, 1.0);
    const auto eps = ht::random_vec<double>(std::size_t(B) * C, 15);
    const std::vector<std::int32_t> ad = {0, 1, 1, 0};
    const std::vector<std::uint8_t> term = {0, 0, 1, 0};
    std::vector<double> td(B, -1.0);
    hr::LearnerBatch<double> b{obs.data(), next.data(), ad.data(), ac.data(), r.data(), term.data()};
    b.weight = wt.data();
    b.td = td.data();
    L.critic_grads(b, B, eps.data());
    std::vector<double> g(L.critic_grad(), L.critic_grad() + L.critic_size());
    for (double d : td) REQUIRE(d >= 0.0);
    hr::LearnerBatch<double> quiet = b;
    quiet.td = nullptr;
    auto loss = [&] { return L.critic_grads(quiet, B, eps.data()); };
    std::vector<double> p(L.critic_params(), L.critic_params() + L.critic_size());
    double* cp = L.critic_params();
    for (std::size_t k = 0; k < L.critic_size(); k += 7) {
        const double num = ht::fd_derivative(loss, cp[k]);
        REQUIRE(std::fabs(num - g[k]) <= 1e-6 * std::max(1.0, std::fabs(num)));
    }
    // one critic, weight 1: the loss is the batch mean of ½|δ|², so td holds exactly each row's |δ|
    {
        hr::LearnerConfig one = cfg;
        one.critics = 1;
        hr::LearnerT<double> L1(one);
        std::vector<double> t1(B, -1.0);
        hr::LearnerBatch<double> b1 = quiet;
        b1.weight = nullptr;
        b1.td = t1.data();
        const double l1 = L1.critic_grads(b1, B, eps.data());
        double half = 0;
        for (double d : t1) half += 0.5 * d * d / B;
        REQUIRE(std::fabs(l1 - half) <= 1e-12 * std::max(1.0, l1));
        // a sharded update writes every row's |δ| too, the same values
        hr::LearnerConfig sharded = one;
        sharded.update_shards = 2;
        hr::LearnerT<double> L2(sharded), L3(one);
        std::vector<double> t2(B, -1.0), t3(B, -1.0);
        hr::LearnerBatch<double> b2 = b1, b3 = b1;
        b2.td = t2.data();
        b3.td = t3.data();
        b2.weight = b3.weight = wt.data();
        L2.update(b2, B);
        L3.update(b3, B);
        for (int k = 0; k < B; k++) {
            REQUIRE(t2[std::size_t(k)] >= 0.0);
            REQUIRE(std::fabs(t2[std::size_t(k)] - t3[std::size_t(k)]) <= 1e-12 * (1 + t3[std::size_t(k)]));
        }
        // and the weights reach every shard: the sharded step equals the whole-batch one
        for (std::size_t k = 0; k < L2.critic_size(); k++)
            REQUIRE(std::fabs(L2.critic_params()[k] - L3.critic_params()[k]) <= 1e-12);
    }
    // the weights matter: unweighted gradients differ
    hr::LearnerBatch<double> plain = quiet;
    plain.weight = nullptr;
    L.critic_grads(plain, B, eps.data());
    bool differs = false;
    for (std::size_t k = 0; k < L.critic_size(); k++) differs |= L.critic_grad()[k] != g[k];
    REQUIRE(differs);
}

namespace {

// the tree of rl/priority_tree.h's design note, one walk at a time: 2·L nodes (L the capacity rounded
// up to a power of two), node k's children 2k and 2k + 1, leaf i at L + i; set rewrites a leaf and
// the sums above it, find walks from the root keeping the point inside [0, sum) of its node
struct RefTree {
    std::size_t cap, L = 1;
    std::vector<double> node;

    explicit RefTree(std::size_t c) : cap(c) {
        while (L < cap) L *= 2;
        node.assign(2 * L, 0.0);
    }

    void set(std::size_t i, double p) {
        std::size_t k = L + i;
        node[k] = p;
        for (k /= 2; k >= 1; k /= 2) node[k] = node[2 * k] + node[2 * k + 1];
    }

    std::size_t find(double u) const {
        u = std::clamp(u, 0.0, std::nextafter(node[1], 0.0));
        std::size_t k = 1;
        while (k < L) {
            const double left = node[2 * k];
            if (u < left || node[2 * k + 1] <= 0) {
                k = 2 * k;
                u = std::min(u, std::nextafter(left, 0.0));
            } else {
                k = 2 * k + 1;
                u = std::clamp(u - left, 0.0, std::nextafter(node[k], 0.0));
            }
        }
        return std::min(k - L, cap - 1);
    }
};

}  // namespace

TEST_CASE("priority tree: find_many and set_many give the one-by-one calls' bits", "[rl][per]") {
    for (std::size_t cap : {std::size_t(1), std::size_t(3), std::size_t(100), std::size_t(70000)}) {
        CAPTURE(cap);
        hr::PriorityTree a(cap), b(cap);
        RefTree ref(cap);  // the walks one at a time, outside the class (set and find are batches of one)
        hr::RngStream rng(11, 2);
        // batches of sets with repeated leaves (the later value wins), of every length around the
        // 64-wide blocks
        for (std::size_t n : {std::size_t(1), std::size_t(63), std::size_t(64), std::size_t(130)}) {
            std::vector<std::size_t> leaf(n);
            std::vector<double> p(n);
            for (std::size_t j = 0; j < n; j++) {
                leaf[j] = j % 7 == 3 && j > 0 ? leaf[j - 1] : std::size_t(rng.uniform_double() * double(cap));
                p[j] = j % 5 == 2 ? 0.0 : double(rng.uniform_float()) * 4.0;
                a.set(leaf[j], p[j]);
                ref.set(leaf[j], p[j]);
            }
            b.set_many(leaf.data(), p.data(), n);
            REQUIRE(a.save() == b.save());  // every leaf, the sums through them (a.total()) and max
            REQUIRE(a.total() == b.total());
            REQUIRE(ht::same_bits(std::vector<double>{b.total()}, std::vector<double>{ref.node[1]}));
            for (std::size_t i = 0; i < cap; i += 1 + cap / 50) REQUIRE(b.get(i) == ref.node[ref.L + i]);
        }
        if (a.total() <= 0) continue;
        std::vector<double> u(200);
        for (std::size_t j = 0; j < u.size(); j++)
            u[j] = (double(j) - 3.0 + rng.uniform_double()) * a.total() / 190;
        std::vector<std::size_t> got(u.size());
        a.find_many(u.data(), got.data(), u.size());
        // every inner sum a walk reads: the reference's walks over its own sums land on the same leaves
        for (std::size_t j = 0; j < u.size(); j++) {
            REQUIRE(got[j] == a.find(u[j]));
            REQUIRE(got[j] == ref.find(u[j]));
        }
    }
    // a bad pair anywhere in the batch changes nothing
    hr::PriorityTree t(10);
    t.set(4, 2.0);
    const std::string before = t.save();
    const std::size_t leaf[] = {1, 2, 11};
    const double p[] = {1.0, 1.0, 1.0};
    CHECK_THROWS_AS(t.set_many(leaf, p, 3), std::invalid_argument);
    const std::size_t leaf2[] = {1, 2};
    const double nan[] = {1.0, std::nan("")};
    CHECK_THROWS_AS(t.set_many(leaf2, nan, 2), std::invalid_argument);
    CHECK(t.save() == before);
}
