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
    if (i >= capacity_)
        throw std::invalid_argument("priority tree: leaf " + std::to_string(i) + " out of range");
    if (!(p >= 0) || !std::isfinite(p))
        throw std::invalid_argument("priority tree: priority " + std::to_string(p) +
                                    " is not finite and >= 0");
    std::size_t k = base_ + i;
    node_[k] = p;
    for (k /= 2; k >= 1; k /= 2) node_[k] = node_[2 * k] + node_[2 * k + 1];
    max_ = std::max(max_, p);
}

std::size_t PriorityTree::find(double u) const {
    // keep u in [0, sum) of the node: a leaf of positive priority at the end
    u = std::clamp(u, 0.0, std::nextafter(node_[1], 0.0));
    std::size_t k = 1;
    while (k < base_) {
        const double left = node_[2 * k];
        if (u < left || node_[2 * k + 1] <= 0) {
            k = 2 * k;
            u = std::min(u, std::nextafter(left, 0.0));
        } else {
            u -= left;
            k = 2 * k + 1;
            u = std::clamp(u, 0.0, std::nextafter(node_[k], 0.0));
        }
    }
    return std::min(k - base_, capacity_ - 1);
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
