#include "rl/policy_snapshot.h"

#include <stdexcept>

namespace hsac::rl {

namespace {

constexpr std::size_t kLineFloats = 64 / sizeof(float);

static_assert(std::atomic_ref<float>::is_always_lock_free);
static_assert(std::atomic_ref<std::uint64_t>::is_always_lock_free);

constexpr std::uint64_t stamp_writing(std::uint64_t v) {
    return 2 * v + 1;
}

constexpr std::uint64_t stamp_done(std::uint64_t v) {
    return 2 * v + 2;
}

}  // namespace

PolicySnapshot::PolicySnapshot(std::size_t n_params, const float* initial, int buffers)
    : n_(n_params), stride_((n_params + kLineFloats - 1) / kLineFloats * kLineFloats), buffers_(buffers) {
    if (n_params == 0) throw std::invalid_argument("PolicySnapshot: n_params must be at least 1");
    if (buffers < 2) throw std::invalid_argument("PolicySnapshot: at least 2 buffers are needed");
    headers_ = std::make_unique<Header[]>(static_cast<std::size_t>(buffers_));
    data_ = std::make_unique<float[]>(stride_ * static_cast<std::size_t>(buffers_));
    // version 0 is complete before any reader can exist (construction happens-before sharing)
    if (initial)
        for (std::size_t k = 0; k < n_; k++) data_[k] = initial[k];
    headers_[0].stamp = stamp_done(0);
}

std::uint64_t PolicySnapshot::publish(const float* params, std::uint64_t tag) {
    // single writer: latest_ is only stored here, so a relaxed load is exact
    const std::uint64_t v = latest_.load(std::memory_order_relaxed) + 1;
    const std::size_t b = static_cast<std::size_t>(v % static_cast<std::uint64_t>(buffers_));
    Header& h = headers_[b];
    float* dst = data_.get() + b * stride_;
    std::atomic_ref<std::uint64_t> stamp(h.stamp);
    // odd stamp first: each release store below carries it to any reader that sees the new value
    stamp.store(stamp_writing(v), std::memory_order_relaxed);
    for (std::size_t k = 0; k < n_; k++)
        std::atomic_ref<float>(dst[k]).store(params[k], std::memory_order_release);
    std::atomic_ref<std::uint64_t>(h.tag).store(tag, std::memory_order_release);
    stamp.store(stamp_done(v), std::memory_order_release);
    latest_.store(v, std::memory_order_release);
    return v;
}

bool PolicySnapshot::copy_version(float* dst, std::uint64_t v, SnapshotRead* info) const {
    const std::size_t b = static_cast<std::size_t>(v % static_cast<std::uint64_t>(buffers_));
    Header& h = headers_[b];
    float* src = data_.get() + b * stride_;
    std::atomic_ref<std::uint64_t> stamp(h.stamp);
    const std::uint64_t s1 = stamp.load(std::memory_order_acquire);
    // latest_ = v was acquired, so the stamp is at least 2·v+2; more means v's buffer is being reused
    if (s1 != stamp_done(v)) return false;
    for (std::size_t k = 0; k < n_; k++)
        dst[k] = std::atomic_ref<float>(src[k]).load(std::memory_order_acquire);
    const std::uint64_t tag = std::atomic_ref<std::uint64_t>(h.tag).load(std::memory_order_acquire);
    // the acquire loads above stay before this re-check: a changed stamp means a torn copy
    if (stamp.load(std::memory_order_relaxed) != s1) return false;
    if (info) {
        info->version = v;
        info->tag = tag;
    }
    return true;
}

bool PolicySnapshot::try_read(float* dst, SnapshotRead* info) const {
    const std::uint64_t v = latest_.load(std::memory_order_acquire);
    if (!copy_version(dst, v, info)) return false;
    if (info) info->retries = 0;
    return true;
}

SnapshotRead PolicySnapshot::read(float* dst) const {
    SnapshotRead r;
    std::uint32_t retries = 0;
    // every attempt restarts from the newest version, so a lapped reader catches up
    while (!copy_version(dst, latest_.load(std::memory_order_acquire), &r)) retries++;
    r.retries = retries;
    return r;
}

bool PolicySnapshot::read_if_newer(float* dst, std::uint64_t have, SnapshotRead* info) const {
    SnapshotRead r;
    std::uint32_t retries = 0;
    for (;;) {
        const std::uint64_t v = latest_.load(std::memory_order_acquire);
        if (v == have) return false;
        if (copy_version(dst, v, &r)) break;
        retries++;
    }
    r.retries = retries;
    if (info) *info = r;
    return true;
}

}  // namespace hsac::rl
