// PolicySnapshot: the learner publishes a flat float parameter vector, acting threads copy it.
//
// Design note
// -----------
// A versioned multi-buffer (B ≥ 2 buffers, double by default) where every buffer is a seqlock.
// Version v (0 at construction, then 1, 2, … per publish) lives in buffer v mod B.
//
//   publish (one writer):   b = v mod B
//                           stamp[b] = 2·v+1 (relaxed)            "being written"
//                           params[b][·] = src, tag[b] = tag       (release stores)
//                           stamp[b] = 2·v+2 (release)            "holds v"
//                           latest = v (release)
//   read (any threads):     v = latest (acquire); b = v mod B
//                           s1 = stamp[b] (acquire); s1 must be 2·v+2
//                           copy params[b] and tag[b] (acquire loads) into the caller's buffer
//                           s2 = stamp[b] (relaxed); s2 must equal s1, else retry from latest
//
//        latest ──► v                      writer's next target
//                   │                      │
//   buffers:   [ v−1 (complete) ]   [ v (complete) ]  (B = 2: the writer rewrites v−1's buffer)
//
// Invariants. The writer only ever writes the buffer of the version after `latest`, so with B
// buffers a reader copying version v is disturbed only once B − 1 newer versions have been fully
// published *and* the next one has started, within one copy. Then some field load observes a
// release store sequenced after the odd stamp, the re-check sees s2 ≠ s1, and the reader retries
// on the newest version. A successful read therefore returns every float of exactly one version
// (never a torn mix) together with that version's number and tag.
//
// Publishing faster than readers copy. The writer never waits for readers (wait-free publish,
// no allocation, no lock). A reader retries only when the writer lapped it, and every retry starts
// from the newest version, so readers are lock-free and always end with the latest data when the
// writer pauses; a reader starves only while B − 1 publishes keep completing inside every copy.
// For a learner that publishes after every update, choose B = 3; read() reports its retries.
// Intermediate versions may be skipped by a reader: it sees the newest, not every one.
//
// Cost. Element-wise release/acquire accesses through std::atomic_ref (plain `mov`s on x86-64; no
// fence, so ThreadSanitizer understands the protocol). A reader that already holds the newest
// version can skip the copy with read_if_newer().
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>

namespace hsac::rl {

// what one successful read returned
struct SnapshotRead {
    std::uint64_t version = 0;  // version copied (0 = the initial parameters)
    std::uint64_t tag = 0;      // caller tag published with it (e.g. the learner's update count)
    std::uint32_t retries = 0;  // attempts discarded because the writer lapped the copy
};

class PolicySnapshot {
public:
    // n_params floats per version; version 0 holds `initial` (n_params floats) or zeros when null.
    // buffers ≥ 2. Allocates once; throws std::invalid_argument for n_params = 0 or buffers < 2.
    explicit PolicySnapshot(std::size_t n_params, const float* initial = nullptr, int buffers = 2);

    PolicySnapshot(const PolicySnapshot&) = delete;
    PolicySnapshot& operator=(const PolicySnapshot&) = delete;

    // Publishes params (n_params floats) with a caller tag and returns the new version (previous + 1).
    // Single writer: at most one thread may publish at a time. O(n_params), wait-free.
    std::uint64_t publish(const float* params, std::uint64_t tag = 0);

    // Copies the newest consistent version into dst (n_params floats, =), retrying until one copy
    // validates. Safe from any number of threads concurrently with publish.
    SnapshotRead read(float* dst) const;

    // One attempt: true and *info filled on a consistent copy; false if the writer lapped it
    // (dst then holds garbage). info may be null.
    bool try_read(float* dst, SnapshotRead* info = nullptr) const;

    // As read(), but returns false without copying when the newest version is `have` (the caller
    // already holds it); dst and *info are only written when it returns true. info may be null.
    bool read_if_newer(float* dst, std::uint64_t have, SnapshotRead* info = nullptr) const;

    // newest published version (acquire)
    std::uint64_t version() const { return latest_.load(std::memory_order_acquire); }

    std::size_t size() const { return n_; }

    int buffers() const { return buffers_; }

private:
    // one cache line per buffer header, so readers of one buffer do not share the writer's line
    struct alignas(64) Header {
        std::uint64_t stamp = 0;  // accessed through std::atomic_ref
        std::uint64_t tag = 0;
    };

    bool copy_version(float* dst, std::uint64_t v, SnapshotRead* info) const;

    std::size_t n_;
    std::size_t stride_;  // floats between buffers (n_ rounded up to a cache line)
    int buffers_;
    std::unique_ptr<Header[]> headers_;
    std::unique_ptr<float[]> data_;
    alignas(64) std::atomic<std::uint64_t> latest_{0};
};

}  // namespace hsac::rl
