// PriorityTree: the sum tree of prioritised experience replay (Schaul et al. 2016, proportional
// variant) over the replay ring's newest `capacity` transitions.
//
// Design note
// -----------
// Leaves. Leaf i holds the priority p = (|δ| + ε)^α of the transition whose number seq has
// seq mod capacity = i among the ring's sampleable window (the newest min(inserted, capacity)
// rows): inserting transition seq overwrites the leaf of seq − capacity, the row the ring drops, so
// the tree covers exactly the window, and a leaf never written is 0 and is never drawn.
//
// Layout. A complete binary tree in one array of 2·L doubles (L = capacity rounded up to a power
// of two): node 1 is the root, node k has children 2k and 2k + 1, leaf i is node L + i. set()
// rewrites one leaf and the log₂ L sums above it, each as (left + right) of its children, so the
// sums are a pure function of the leaves and the tree's bits do not depend on the order of the
// writes that produced them (a resumed tree rebuilt from saved leaves is the same tree).
//
// Sampling (stratified, as in the paper): the batch's B draws split [0, total) into B equal
// segments and take one uniform point in each; find() walks from the root, going left while the
// point is below the left sum. Every step keeps the point inside the current node's [0, sum), so
// it ends on a leaf of positive priority (floating round-off is clamped there).
//
// Costs: set and find are O(log capacity) (17 levels for 10⁵ rows); the tree takes 16·L bytes (2 MiB
// for the default 10⁵-row replay). Not thread-safe: the trainer touches it only in its serial
// commit (insert) and learn (sample, update) steps, which never run at once.
//
// Batches. A tree of 5·10⁵ leaves is 8 MiB: below its top levels every step of a walk is a cache
// miss, and one walk's misses are serial (each node is found from the last). find_many and set_many
// take a minibatch's walks level by level, so the batch's misses at one level overlap (128 finds and
// 128 sets on 5·10⁵ leaves: 32 µs one by one, 23 µs batched), and give the bits of the one-by-one
// calls: each walk is the same arithmetic, and after a batch of sets every touched sum is
// (left + right) of its final children. find and set are batches of one.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace hsac::rl {

class PriorityTree {
public:
    // capacity ≥ 1 leaves, all 0 (std::invalid_argument otherwise)
    explicit PriorityTree(std::size_t capacity);

    std::size_t capacity() const { return capacity_; }

    // leaf i = p (finite, ≥ 0; std::invalid_argument otherwise); raises max() to p
    void set(std::size_t i, double p);

    double get(std::size_t i) const { return node_[base_ + i]; }

    // Σ leaves
    double total() const { return node_[1]; }

    // the largest priority ever set (1 before any): new transitions enter with it
    double max() const { return max_; }

    // the leaf whose cumulative range [Σ_{j<i} p_j, Σ_{j≤i} p_j) holds u, for u in [0, total());
    // a u outside is clamped into it. Requires total() > 0.
    std::size_t find(double u) const;

    // out[j] = find(u[j]) for j < n, interleaved (above)
    void find_many(const double* u, std::size_t* out, std::size_t n) const;

    // set(leaf[j], p[j]) for j = 0, 1, …, n − 1 in turn (a leaf named twice keeps its later p), with
    // the sums rebuilt level by level; checks every pair first, so a bad one changes nothing
    void set_many(const std::size_t* leaf, const double* p, std::size_t n);

    // leaves and max as one versioned blob with a checksum (nn/blob.h), and back: load throws
    // std::runtime_error naming the problem (damage, another capacity, a negative or non-finite
    // priority, a max below a leaf) and leaves the tree unchanged
    std::string save() const;
    void load(std::string_view blob);

private:
    std::size_t capacity_ = 0, base_ = 0;  // base_ = L, the first leaf's node
    std::vector<double> node_;
    double max_ = 1.0;
};

// Importance-sampling exponent β of update u: from beta0 linearly to 1 over anneal updates (0:
// beta0 throughout)
double per_beta(double beta0, std::int64_t anneal, std::int64_t u);

}  // namespace hsac::rl
