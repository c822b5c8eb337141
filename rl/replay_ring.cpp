#include "rl/replay_ring.h"

#include <algorithm>
#include <new>
#include <stdexcept>
#include <string>

namespace hsac::rl {

namespace {

constexpr std::size_t kColumnAlign = 64;

static_assert(std::atomic_ref<float>::is_always_lock_free);
static_assert(std::atomic_ref<std::int32_t>::is_always_lock_free);
static_assert(std::atomic_ref<std::int64_t>::is_always_lock_free);
static_assert(std::atomic_ref<std::uint8_t>::is_always_lock_free);
static_assert(std::atomic_ref<std::uint64_t>::is_always_lock_free);

// seqlock payload writes: release so that a reader that sees the new value also sees the odd stamp
template <class T>
inline void store_release(T* dst, const T* src, std::size_t n) {
    for (std::size_t k = 0; k < n; k++) std::atomic_ref<T>(dst[k]).store(src[k], std::memory_order_release);
}

// seqlock payload reads: acquire keeps the stamp re-check after every one of them
template <class T>
inline void load_acquire(T* dst, T* src, std::size_t n) {
    for (std::size_t k = 0; k < n; k++) dst[k] = std::atomic_ref<T>(src[k]).load(std::memory_order_acquire);
}

constexpr std::uint64_t stamp_writing(std::uint64_t seq) {
    return 2 * seq + 1;
}

constexpr std::uint64_t stamp_done(std::uint64_t seq) {
    return 2 * seq + 2;
}

std::size_t round_up(std::size_t n) {
    return (n + kColumnAlign - 1) / kColumnAlign * kColumnAlign;
}

void validate(const ReplaySpec& s) {
    auto fail = [](const std::string& what) { throw std::invalid_argument("ReplaySpec: " + what); };
    if (s.capacity == 0) fail("capacity must be at least 1");
    if (s.max_insert == 0) fail("max_insert must be at least 1");
    // sampled offsets are drawn as 32-bit integers
    if (s.capacity > 0xFFFFFFFFull - s.max_insert) fail("capacity + max_insert must be below 2^32");
    if (s.obs_dim < 1) fail("obs_dim must be at least 1");
    if (s.n_discrete < 0) fail("n_discrete must be non-negative");
    if (s.cont_dim < 0) fail("cont_dim must be non-negative");
}

}  // namespace

BatchStorage::BatchStorage(const ReplaySpec& spec, std::size_t max_rows)
    : max_batch(max_rows),
      obs(max_rows * spec.obs_dim),
      next_obs(max_rows * spec.obs_dim),
      action_c(max_rows * spec.cont_dim),
      reward(max_rows),
      logp_d(max_rows),
      logp_c(max_rows),
      action_d(max_rows * spec.n_discrete),
      terminated(max_rows),
      truncated(max_rows),
      episode(max_rows),
      seq(max_rows) {}

BatchView BatchStorage::view() {
    return BatchView{obs.data(),    next_obs.data(),   action_d.data(),  action_c.data(),
                     reward.data(), terminated.data(), truncated.data(), logp_d.data(),
                     logp_c.data(), episode.data(),    seq.data()};
}

void ReplayRing::AlignedFree::operator()(std::byte* p) const {
    ::operator delete[](p, std::align_val_t{kColumnAlign});
}

ReplayRing::ReplayRing(const ReplaySpec& spec) : spec_(spec) {
    validate(spec_);
    slots_ = spec_.capacity + spec_.max_insert;
    const std::size_t P = slots_, od = spec_.obs_dim, nd = spec_.n_discrete, cd = spec_.cont_dim;

    // one block; each column starts on its own cache line
    const std::size_t sizes[] = {
        P * sizeof(std::uint64_t),      // stamp
        P * od * sizeof(float),         // obs
        P * od * sizeof(float),         // next_obs
        P * nd * sizeof(std::int32_t),  // action_d
        P * cd * sizeof(float),         // action_c
        P * sizeof(float),              // reward
        P * sizeof(float),              // logp_d
        P * sizeof(float),              // logp_c
        P * sizeof(std::uint8_t),       // terminated
        P * sizeof(std::uint8_t),       // truncated
        P * sizeof(std::int64_t),       // episode
    };
    std::size_t total = 0;
    for (std::size_t s : sizes) total += round_up(s);
    block_.reset(static_cast<std::byte*>(::operator new[](total, std::align_val_t{kColumnAlign})));
    // zero stamps mark never-written slots; zeroed payload keeps every byte initialised
    std::fill(block_.get(), block_.get() + total, std::byte{0});

    std::byte* cursor = block_.get();
    auto carve = [&cursor](std::size_t bytes) {
        std::byte* p = cursor;
        cursor += round_up(bytes);
        return p;
    };
    stamp_ = reinterpret_cast<std::uint64_t*>(carve(sizes[0]));
    obs_ = reinterpret_cast<float*>(carve(sizes[1]));
    next_obs_ = reinterpret_cast<float*>(carve(sizes[2]));
    action_d_ = reinterpret_cast<std::int32_t*>(carve(sizes[3]));
    action_c_ = reinterpret_cast<float*>(carve(sizes[4]));
    reward_ = reinterpret_cast<float*>(carve(sizes[5]));
    logp_d_ = reinterpret_cast<float*>(carve(sizes[6]));
    logp_c_ = reinterpret_cast<float*>(carve(sizes[7]));
    terminated_ = reinterpret_cast<std::uint8_t*>(carve(sizes[8]));
    truncated_ = reinterpret_cast<std::uint8_t*>(carve(sizes[9]));
    episode_ = reinterpret_cast<std::int64_t*>(carve(sizes[10]));
}

std::size_t ReplayRing::size() const {
    return static_cast<std::size_t>(std::min<std::uint64_t>(total_inserted() - origin_, spec_.capacity));
}

void ReplayRing::write_row(std::size_t slot, std::uint64_t seq, const TransitionView& in, std::size_t row) {
    const std::size_t od = spec_.obs_dim, nd = spec_.n_discrete, cd = spec_.cont_dim;
    std::atomic_ref<std::uint64_t> stamp(stamp_[slot]);
    // odd stamp first: every payload store below is a release that carries it to a racing reader
    stamp.store(stamp_writing(seq), std::memory_order_relaxed);
    store_release(obs_ + slot * od, in.obs + row * od, od);
    store_release(next_obs_ + slot * od, in.next_obs + row * od, od);
    if (nd) store_release(action_d_ + slot * nd, in.action_d + row * nd, nd);
    if (cd) store_release(action_c_ + slot * cd, in.action_c + row * cd, cd);
    store_release(reward_ + slot, in.reward + row, 1);
    store_release(logp_d_ + slot, in.logp_d + row, 1);
    store_release(logp_c_ + slot, in.logp_c + row, 1);
    store_release(terminated_ + slot, in.terminated + row, 1);
    store_release(truncated_ + slot, in.truncated + row, 1);
    store_release(episode_ + slot, in.episode + row, 1);
    stamp.store(stamp_done(seq), std::memory_order_release);
}

void ReplayRing::insert(const TransitionView& in) {
    // single writer: committed_ is only ever stored by this thread, so a relaxed load is exact
    std::uint64_t seq = committed_.load(std::memory_order_relaxed);
    std::size_t slot = write_slot_;
    for (std::size_t done = 0; done < in.rows;) {
        // publishing every max_insert rows keeps in-flight writes inside the guard band
        const std::size_t chunk = std::min(spec_.max_insert, in.rows - done);
        for (std::size_t r = 0; r < chunk; r++) {
            write_row(slot, seq, in, done + r);
            seq++;
            if (++slot == slots_) slot = 0;
        }
        done += chunk;
        committed_.store(seq, std::memory_order_release);
    }
    write_slot_ = slot;
}

bool ReplayRing::read_row(const BatchView& out, std::size_t row, std::uint64_t seq) const {
    const std::size_t od = spec_.obs_dim, nd = spec_.n_discrete, cd = spec_.cont_dim;
    const std::size_t slot = static_cast<std::size_t>(seq % slots_);
    std::atomic_ref<std::uint64_t> stamp(stamp_[slot]);
    const std::uint64_t s1 = stamp.load(std::memory_order_acquire);
    // older content cannot appear (committed was acquired); newer means the writer lapped us
    if (s1 != stamp_done(seq)) return false;
    if (out.obs) load_acquire(out.obs + row * od, obs_ + slot * od, od);
    if (out.next_obs) load_acquire(out.next_obs + row * od, next_obs_ + slot * od, od);
    if (out.action_d && nd) load_acquire(out.action_d + row * nd, action_d_ + slot * nd, nd);
    if (out.action_c && cd) load_acquire(out.action_c + row * cd, action_c_ + slot * cd, cd);
    if (out.reward) load_acquire(out.reward + row, reward_ + slot, 1);
    if (out.logp_d) load_acquire(out.logp_d + row, logp_d_ + slot, 1);
    if (out.logp_c) load_acquire(out.logp_c + row, logp_c_ + slot, 1);
    if (out.terminated) load_acquire(out.terminated + row, terminated_ + slot, 1);
    if (out.truncated) load_acquire(out.truncated + row, truncated_ + slot, 1);
    if (out.episode) load_acquire(out.episode + row, episode_ + slot, 1);
    // the acquire loads above cannot sink below this re-check; a changed stamp means a torn copy
    if (stamp.load(std::memory_order_relaxed) != s1) return false;
    if (out.seq) out.seq[row] = seq;
    return true;
}

bool ReplayRing::sample(const BatchView& out, std::size_t batch, RngStream& rng, SampleInfo* info) const {
    std::uint64_t end = committed_.load(std::memory_order_acquire);
    if (end == origin_) return false;
    std::uint32_t redraws = 0;
    for (std::size_t i = 0; i < batch;) {
        const std::uint64_t n = std::min<std::uint64_t>(end - origin_, spec_.capacity);
        const std::uint64_t seq = end - n + rng.uniform_below(static_cast<std::uint32_t>(n));
        if (read_row(out, i, seq)) {
            i++;
            continue;
        }
        // lapped: the window has moved on, draw again from the newer one
        redraws++;
        end = committed_.load(std::memory_order_acquire);
    }
    if (info) *info = SampleInfo{end, redraws};
    return true;
}

bool ReplayRing::sample_at(const BatchView& out, std::size_t batch, RngStream& rng, std::uint64_t end) const {
    if (end <= origin_ || end > committed_.load(std::memory_order_acquire)) return false;
    const std::uint64_t n = std::min<std::uint64_t>(end - origin_, spec_.capacity);
    bool ok = true;
    for (std::size_t i = 0; i < batch; i++) {
        // keep drawing after a failure so the rng advances by the same amount either way
        const std::uint64_t seq = end - n + rng.uniform_below(static_cast<std::uint32_t>(n));
        if (ok && !read_row(out, i, seq)) ok = false;
    }
    return ok;
}

bool ReplayRing::read_range(const BatchView& out, std::uint64_t first, std::size_t rows) const {
    if (first < origin_ || first + rows > committed_.load(std::memory_order_acquire)) return false;
    for (std::size_t i = 0; i < rows; i++)
        if (!read_row(out, i, first + i)) return false;
    return true;
}

void ReplayRing::restore_start(std::uint64_t first) {
    if (committed_.load(std::memory_order_relaxed) != origin_)
        throw std::logic_error("ReplayRing::restore_start: the ring already holds transitions");
    origin_ = first;
    write_slot_ = static_cast<std::size_t>(first % slots_);
    committed_.store(first, std::memory_order_release);
}

}  // namespace hsac::rl
