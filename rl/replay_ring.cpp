#include "rl/replay_ring.h"

#include <algorithm>
#include <cmath>
#include <new>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "nn/blob.h"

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
    if (s.returns != 0 && s.returns != 1) fail("returns must be 0 or 1");
}

}  // namespace

std::vector<ReplayColumn> replay_columns(const ReplaySpec& spec) {
    return {
#define HSAC_REPLAY_INFO(name, T, width, what) {#name, sizeof(T), detail::replay_width_##name(spec)},
        HSAC_REPLAY_COLUMNS(HSAC_REPLAY_INFO)
#undef HSAC_REPLAY_INFO
    };
}

BatchStorage::BatchStorage(const ReplaySpec& spec, std::size_t max_rows)
    : max_batch(max_rows),
#define HSAC_REPLAY_INIT(name, T, width, what) name(max_rows* detail::replay_width_##name(spec)),
      HSAC_REPLAY_COLUMNS(HSAC_REPLAY_INIT)
#undef HSAC_REPLAY_INIT
          seq(max_rows) {
}

BatchView BatchStorage::view() {
    BatchView v;
#define HSAC_REPLAY_VIEW(name, T, width, what) v.name = name.data();
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_VIEW)
#undef HSAC_REPLAY_VIEW
    v.seq = seq.data();
    return v;
}

TransitionView BatchStorage::rows_view(std::size_t rows) const {
    TransitionView tv;
    tv.rows = rows;
#define HSAC_REPLAY_VIEW(name, T, width, what) tv.name = name.data();
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_VIEW)
#undef HSAC_REPLAY_VIEW
    return tv;
}

void ReplayRing::AlignedFree::operator()(std::byte* p) const {
    ::operator delete[](p, std::align_val_t{kColumnAlign});
}

ReplayRing::ReplayRing(const ReplaySpec& spec) : spec_(spec) {
    validate(spec_);
    slots_ = spec_.capacity + spec_.max_insert;
    const std::size_t P = slots_;

    // one block; each column starts on its own cache line
    std::size_t total = round_up(P * sizeof(std::uint64_t));
#define HSAC_REPLAY_SIZE(name, T, width, what) \
    total += round_up(P * detail::replay_width_##name(spec_) * sizeof(T));
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_SIZE)
#undef HSAC_REPLAY_SIZE
    block_.reset(static_cast<std::byte*>(::operator new[](total, std::align_val_t{kColumnAlign})));
    // zero stamps mark never-written slots; zeroed payload keeps every byte initialised
    std::fill(block_.get(), block_.get() + total, std::byte{0});

    std::byte* cursor = block_.get();
    auto carve = [&cursor, P]<class T>(T*& column, std::size_t width) {
        column = reinterpret_cast<T*>(cursor);
        cursor += round_up(P * width * sizeof(T));
    };
    carve(stamp_, 1);
#define HSAC_REPLAY_CARVE(name, T, width, what) carve(name##_, detail::replay_width_##name(spec_));
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_CARVE)
#undef HSAC_REPLAY_CARVE
}

std::size_t ReplayRing::size() const {
    return static_cast<std::size_t>(std::min<std::uint64_t>(total_inserted() - origin_, spec_.capacity));
}

void ReplayRing::write_row(std::size_t slot, std::uint64_t seq, const TransitionView& in, std::size_t row) {
    std::atomic_ref<std::uint64_t> stamp(stamp_[slot]);
    // odd stamp first: every payload store below is a release that carries it to a racing reader
    stamp.store(stamp_writing(seq), std::memory_order_relaxed);
    // widths are constants (1) or spec fields: the copies compile to what hand-written ones would
#define HSAC_REPLAY_WRITE(name, T, width, what)                             \
    if (const std::size_t w = detail::replay_width_##name(spec_); w != 0) { \
        store_release(name##_ + slot * w, in.name + row * w, w);            \
    }
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_WRITE)
#undef HSAC_REPLAY_WRITE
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
    const std::size_t slot = static_cast<std::size_t>(seq % slots_);
    std::atomic_ref<std::uint64_t> stamp(stamp_[slot]);
    const std::uint64_t s1 = stamp.load(std::memory_order_acquire);
    // older content cannot appear (committed was acquired); newer means the writer lapped us
    if (s1 != stamp_done(seq)) return false;
#define HSAC_REPLAY_READ(name, T, width, what)                                          \
    if (const std::size_t w = detail::replay_width_##name(spec_); out.name && w != 0) { \
        load_acquire(out.name + row * w, name##_ + slot * w, w);                        \
    }
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_READ)
#undef HSAC_REPLAY_READ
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

bool ReplayRing::gather_at(const BatchView& out, const std::uint64_t* seqs, std::size_t batch,
                           std::uint64_t end) const {
    if (end <= origin_ || end > committed_.load(std::memory_order_acquire)) return false;
    const std::uint64_t n = std::min<std::uint64_t>(end - origin_, spec_.capacity);
    for (std::size_t i = 0; i < batch; i++)
        if (seqs[i] < end - n || seqs[i] >= end || !read_row(out, i, seqs[i])) return false;
    return true;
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

namespace {

constexpr char kReplayMagic[] = "hsac-replay";
constexpr std::uint32_t kReplayVersion = 2;  // 2: the staged-return columns

// one column of a replay blob: its name and width first, so a blob of another layout is refused
// by column rather than misread
template <class T>
void replay_column_read(T* dst, nn::BlobReader& rd, const char* name, std::size_t width, std::size_t rows) {
    const std::string got = rd.get_string();
    if (got != name)
        throw std::runtime_error("replay: column '" + got + "' where '" + name +
                                 "' was expected (another replay layout)");
    const auto w = rd.get<std::uint64_t>();
    if (w != width)
        throw std::runtime_error("replay " + std::string(name) + ": " + std::to_string(w) +
                                 " elements per row, this ring's spec has " + std::to_string(width));
    rd.get_array(dst, rows * width, name);
    if constexpr (std::is_floating_point_v<T>) {
        for (std::size_t k = 0; k < rows * width; k++)
            if (!std::isfinite(dst[k]))
                throw std::runtime_error("replay " + std::string(name) + " row " + std::to_string(k / width) +
                                         " element " + std::to_string(k % width) + " is not finite");
    }
}

void replay_flags_check(const std::vector<std::uint8_t>& v, const char* name) {
    for (std::size_t r = 0; r < v.size(); r++)
        if (v[r] > 1)
            throw std::runtime_error("replay " + std::string(name) + " row " + std::to_string(r) + " = " +
                                     std::to_string(int(v[r])) + " is not 0 or 1");
}

}  // namespace

namespace {

// the replay blob's fields (after its magic and version), written through w
void replay_fields_write(nn::BlobWriter& w, const ReplayRing& ring) {
    const ReplaySpec& s = ring.spec();
    // one load of the window end, so first and rows describe the same window
    const std::uint64_t end = ring.total_inserted();
    const std::size_t rows =
        static_cast<std::size_t>(std::min<std::uint64_t>(end - ring.start(), s.capacity));
    const std::uint64_t first = end - rows;
    BatchStorage all(s, rows);
    if (rows > 0 && !ring.read_range(all.view(), first, rows))
        throw std::runtime_error("replay: rows were overwritten while being saved");
    w.reserve_more(replay_blob_bytes(s, rows));
    w.put<std::uint64_t>(first);
    w.put<std::uint64_t>(rows);
#define HSAC_REPLAY_SAVE(name, T, width, what)            \
    w.put_string(#name);                                  \
    w.put<std::uint64_t>(detail::replay_width_##name(s)); \
    w.put_array(all.name.data(), rows* detail::replay_width_##name(s));
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_SAVE)
#undef HSAC_REPLAY_SAVE
}

}  // namespace

std::size_t replay_blob_bytes(const ReplaySpec& spec, std::size_t rows) {
    // the window (first, rows), then per column its name, width and count (64 bytes is ample) and rows
    std::size_t bytes = 2 * sizeof(std::uint64_t);
#define HSAC_REPLAY_SIZE(name, T, width, what) \
    bytes += 64 + rows * detail::replay_width_##name(spec) * sizeof(T);
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_SIZE)
#undef HSAC_REPLAY_SIZE
    return bytes;
}

std::string replay_ring_save(const ReplayRing& ring) {
    nn::BlobWriter w(kReplayMagic, kReplayVersion);
    replay_fields_write(w, ring);
    return w.finish();
}

void replay_ring_put(nn::BlobWriter& w, const ReplayRing& ring) {
    const std::size_t mark = w.begin_blob(kReplayMagic, kReplayVersion);
    replay_fields_write(w, ring);
    w.end_blob(mark);
}

std::unique_ptr<ReplayRing> replay_ring_load(const ReplaySpec& spec, std::string_view blob,
                                             std::span<const int> action_d_bounds) {
    if (!action_d_bounds.empty() && action_d_bounds.size() != std::size_t(spec.n_discrete))
        throw std::invalid_argument("replay_ring_load: " + std::to_string(action_d_bounds.size()) +
                                    " action bounds for " + std::to_string(spec.n_discrete) +
                                    " discrete components");
    validate(spec);
    nn::BlobReader rd(blob, kReplayMagic, kReplayVersion, "replay");
    const auto first = rd.get<std::uint64_t>(), n = rd.get<std::uint64_t>();
    if (n > spec.capacity)
        throw std::runtime_error("replay: " + std::to_string(n) +
                                 " rows, more than this ring's capacity of " + std::to_string(spec.capacity));
    if (first > ~std::uint64_t(0) - n) throw std::runtime_error("replay: corrupt first transition number");
    const std::size_t rows = static_cast<std::size_t>(n);
    BatchStorage all(spec, rows);
#define HSAC_REPLAY_LOAD(name, T, width, what) \
    replay_column_read(all.name.data(), rd, #name, detail::replay_width_##name(spec), rows);
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_LOAD)
#undef HSAC_REPLAY_LOAD
    rd.expect_end();
    replay_flags_check(all.terminated, "terminated");
    replay_flags_check(all.truncated, "truncated");
    const std::size_t D = action_d_bounds.size();
    for (std::size_t r = 0; r < rows && D > 0; r++)
        for (std::size_t i = 0; i < D; i++) {
            const std::int32_t a = all.action_d[r * D + i];
            if (a < 0 || a >= action_d_bounds[i])
                throw std::runtime_error("replay action_d row " + std::to_string(r) + " component " +
                                         std::to_string(i) + " = " + std::to_string(a) +
                                         " is out of range [0, " + std::to_string(action_d_bounds[i]) + ")");
        }
    auto ring = std::make_unique<ReplayRing>(spec);
    ring->restore_start(first);
    ring->insert(all.rows_view(rows));
    return ring;
}

}  // namespace hsac::rl
