#include "rl/priority_tree.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "nn/blob.h"

namespace hsac::rl {

namespace {

constexpr char kTreeMagic[] = "hsac-priorities";
constexpr std::uint32_t kTreeVersion = 1;

}  // namespace

PriorityTree::PriorityTree(std::size_t capacity) : capacity_(capacity) {
    if (capacity < 1 || capacity > (std::size_t(1) << 40))
        throw std::invalid_argument("priority tree: capacity " + std::to_string(capacity) + " out of range");
    base_ = 1;
    while (base_ < capacity) base_ *= 2;
    node_.assign(2 * base_, 0.0);
}

void PriorityTree::set(std::size_t i, double p) {
    set_many(&i, &p, 1);
}

std::size_t PriorityTree::find(double u) const {
    std::size_t leaf = 0;
    find_many(&u, &leaf, 1);
    return leaf;
}

void PriorityTree::find_many(const double* u, std::size_t* out, std::size_t n) const {
    // out holds each walk's node, then its leaf; uu its point, kept in [0, sum) of the node so that
    // the walk ends on a leaf of positive priority; in blocks that stay in L1
    constexpr std::size_t kBlock = 64;
    double uu[kBlock];
    for (std::size_t j0 = 0; j0 < n; j0 += kBlock) {
        const std::size_t m = std::min(kBlock, n - j0);
        std::size_t* k = out + j0;
        for (std::size_t j = 0; j < m; j++) {
            uu[j] = std::clamp(u[j0 + j], 0.0, std::nextafter(node_[1], 0.0));
            k[j] = 1;
        }
        for (std::size_t level = base_; level > 1; level /= 2) {
            for (std::size_t j = 0; j < m; j++) {
                const std::size_t c = k[j];
                const double left = node_[2 * c];
                if (uu[j] < left || node_[2 * c + 1] <= 0) {
                    k[j] = 2 * c;
                    uu[j] = std::min(uu[j], std::nextafter(left, 0.0));
                } else {
                    uu[j] -= left;
                    k[j] = 2 * c + 1;
                    uu[j] = std::clamp(uu[j], 0.0, std::nextafter(node_[k[j]], 0.0));
                }
                // the pair of children the next level reads
                if (level > 2) __builtin_prefetch(&node_[2 * k[j]]);
            }
        }
        for (std::size_t j = 0; j < m; j++) k[j] = std::min(k[j] - base_, capacity_ - 1);
    }
}

void PriorityTree::set_many(const std::size_t* leaf, const double* p, std::size_t n) {
    for (std::size_t j = 0; j < n; j++) {
        if (leaf[j] >= capacity_)
            throw std::invalid_argument("priority tree: leaf " + std::to_string(leaf[j]) + " out of range");
        if (!(p[j] >= 0) || !std::isfinite(p[j]))
            throw std::invalid_argument("priority tree: priority " + std::to_string(p[j]) +
                                        " is not finite and >= 0");
    }
    constexpr std::size_t kBlock = 64;
    std::size_t k[kBlock];
    for (std::size_t j0 = 0; j0 < n; j0 += kBlock) {
        const std::size_t m = std::min(kBlock, n - j0);
        for (std::size_t j = 0; j < m; j++) {
            k[j] = base_ + leaf[j0 + j];
            node_[k[j]] = p[j0 + j];
            max_ = std::max(max_, p[j0 + j]);
        }
        // every leaf is at the same depth, so level by level each sum is formed from final children
        for (std::size_t level = base_; level > 1; level /= 2) {
            for (std::size_t j = 0; j < m; j++) __builtin_prefetch(&node_[k[j] / 2]);
            for (std::size_t j = 0; j < m; j++) {
                k[j] /= 2;
                node_[k[j]] = node_[2 * k[j]] + node_[2 * k[j] + 1];
            }
        }
    }
}

std::string PriorityTree::save() const {
    nn::BlobWriter w(kTreeMagic, kTreeVersion);
    w.put<std::uint64_t>(capacity_);
    w.put<double>(max_);
    w.put_array(node_.data() + base_, capacity_);
    return w.finish();
}

void PriorityTree::load(std::string_view blob) {
    nn::BlobReader rd(blob, kTreeMagic, kTreeVersion, "replay priorities");
    const auto cap = rd.get<std::uint64_t>();
    if (cap != capacity_)
        throw std::runtime_error("replay priorities: " + std::to_string(cap) + " leaves, this replay has " +
                                 std::to_string(capacity_));
    const double mx = rd.get<double>();
    std::vector<double> leaves(capacity_);
    rd.get_array(leaves.data(), leaves.size(), "replay priorities");
    rd.expect_end();
    if (!std::isfinite(mx) || mx <= 0)
        throw std::runtime_error("replay priorities: the maximum priority is not finite and positive");
    for (double p : leaves)
        if (!std::isfinite(p) || p < 0 || p > mx)
            throw std::runtime_error(
                "replay priorities: a priority is negative, not finite or above the maximum");
    // the sums rebuilt from the leaves, in set()'s operation order: the same bits as the saved tree
    std::vector<double> node(2 * base_, 0.0);
    std::copy(leaves.begin(), leaves.end(), node.begin() + std::ptrdiff_t(base_));
    for (std::size_t k = base_ - 1; k >= 1; k--) node[k] = node[2 * k] + node[2 * k + 1];
    node_ = std::move(node);
    max_ = mx;
}

double per_beta(double beta0, std::int64_t anneal, std::int64_t u) {
    if (anneal <= 0) return beta0;
    const double f = std::min(1.0, double(u) / double(anneal));
    return beta0 + (1.0 - beta0) * f;
}

}  // namespace hsac::rl
