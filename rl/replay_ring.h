// ReplayRing: fixed-capacity transition store, one writer, any number of concurrent samplers.
//
// Design note
// -----------
// Memory. One allocation at construction holds every column of the column table
// (HSAC_REPLAY_COLUMNS below) as a structure of arrays over P = capacity + guard physical slots
// (guard = spec.max_insert): obs and next_obs (P × obs_dim f32), action_d (P × n_discrete i32),
// action_c (P × cont_dim f32), reward, logp_d, logp_c (P f32), terminated, truncated (P u8),
// episode (P i64), with staged returns (spec.returns = 1) discount, pen_d, pen_c, mc_return,
// mc_pen_d, mc_pen_c (P f32 each), plus one u64 stamp per slot. Transition number
// `seq` (0, 1, 2, … over the ring's lifetime, or from start() after restore_start) lives in slot seq mod P.
//
// Protocol (a per-slot seqlock under a published prefix):
//   writer, row seq in slot i:   stamp[i] = 2·seq+1 (relaxed)      "being written"
//                                every field of the row = value (release stores)
//                                stamp[i] = 2·seq+2 (release)       "holds seq"
//   writer, after ≤ guard rows:  committed = seq+1 (release)
//   sampler, per row:            end = committed (acquire); n = min(end − start, capacity)
//                                seq = end − n + uniform_below(n)   (drawn from the caller's RngStream)
//                                s1 = stamp[seq mod P] (acquire); s1 must equal 2·seq+2
//                                copy every field (acquire loads) into the caller's row
//                                s2 = stamp[seq mod P] (relaxed); s2 must equal s1
//                                on any mismatch: reload committed and redraw that row (concurrent
//                                mode) or fail (sample_at, deterministic mode)
//
//          oldest sampleable                 committed (published)
//                 │◄──────── capacity ────────►│◄─ guard ─►│
//   seq:  ... ────┼────────────────────────────┼───────────┼──── ...
//                 │  samplers draw from here   │ the writer │
//                 │  (every stamp = 2·seq+2)   │ fills these│  (their slots last held seqs that
//                                                              are older than the window)
//
// Invariants. (1) A sampler draws only seqs below a committed value it acquired, so every drawn row
// was completely written before the draw. (2) The writer publishes at most `guard` rows at a time,
// so the rows it is writing (committed … committed+guard−1) overwrite slots of seqs below
// committed − capacity: a sampler that finishes its row before the writer's next publication can
// never meet a slot being written. (3) A sampler that stalls longer than that is caught by the stamp
// check: if any field load saw a value of a later write, that load synchronises with the writer's
// release store, which is sequenced after the odd stamp, so s2 ≥ 2·seq'+1 ≠ s1. A returned row
// therefore always carries every field of exactly transition `seq`; a mixed row cannot escape.
//
// Why per-element release/acquire atomics (std::atomic_ref) and no fences. The classic seqlock
// needs an acquire fence before the re-check; ThreadSanitizer does not model fences and would
// report the data copy as a race. Release stores and acquire loads of aligned words are plain
// `mov`s on x86-64 (TSO), so the protocol is formally race-free and TSan-clean at the cost of
// element-by-element copies (no SIMD memcpy). Measured on the 2-core dev machine (obs 17, batch
// 256, tests/rl/test_rl_perf.cpp): ~3·10⁷ inserted rows/s, and ~2·10⁶ sampled rows/s from a 2²⁰-row
// ring, where a random row costs a cache/TLB miss in each of its ~11 columns (that, not the atomic
// copies, dominates: a cache-resident ring samples ~9·10⁶ rows/s; software prefetch of 16 rows
// ahead gave no measurable gain, so the loop stays simple). A 256-row minibatch thus costs ~30 µs
// (cache-resident) to ~130 µs (2²⁰ rows): small beside a 2×256 update, but a visible share of a
// 2×64 update's budget (the rltools preset has ~100 µs per update); wider copies or a row-major
// hot block would be the next step if a profile says so.
// The writer never waits (wait-free insert); samplers are lock-free (a redraw happens only when the
// writer made progress). A redraw re-selects uniformly from the newer window, which biases a lapped
// sampler slightly toward newer rows; with guard ≥ one insert batch it needs a sampler stalled
// across a whole publication, and SampleInfo::redraws counts it.
//
// Determinism. Indices are a pure function of the caller's RngStream and the window end: sample_at()
// takes the end explicitly (the trainer passes the count it knows was inserted at that logical time),
// never redraws, and so gives the same rows for the same (stream position, end), whatever the
// thread timing. It reports failure instead if the writer has lapped a drawn row (committed − end
// > guard while sampling).
//
// Hot path. insert(), sample() and sample_at() allocate nothing, take no lock and make no virtual
// call; per row they do one modulo, one or two RNG draws and straight column copies.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "nn/blob.h"
#include "rl/rng.h"

namespace hsac::rl {

// shape of a ring; dims may be 0 (then the column is absent and its pointers may be null)
struct ReplaySpec {
    std::size_t capacity = 0;      // transitions kept and sampleable (1 … 2³² − 1 − max_insert)
    int obs_dim = 0;               // floats per observation (and per next observation), ≥ 1
    int n_discrete = 0;            // discrete action components per transition (int32 each)
    int cont_dim = 0;              // continuous parameters per transition, all flattened (f32)
    std::size_t max_insert = 256;  // guard rows: the writer publishes after at most this many rows
    int returns = 0;               // 1: the staged-return columns (discount … mc_pen_c) are present
};

// The column table: X(name, element type, elements per row as an expression of the ReplaySpec `s`,
// what it holds). It is the only place a column is spelled out: the fields of TransitionView,
// BatchView and BatchStorage, the ring's column pointers and carve-up, the row copies and
// replay_ring_save/load are generated from it, so adding a column is one line here. Why a macro:
// this table generates *named fields* of several structs (v.obs, tv.action_d, ...), which C++20
// cannot derive from a constexpr array; it is the one X-macro of the project. Row order is the
// member order, which brace-initialised TransitionView/BatchView rely on: append, don't reorder.
#define HSAC_REPLAY_COLUMNS(X)                                                         \
    X(obs, float, s.obs_dim, "state s")                                                \
    X(next_obs, float, s.obs_dim, "state s'")                                          \
    X(action_d, std::int32_t, s.n_discrete, "discrete choices a^d, one per component") \
    X(action_c, float, s.cont_dim, "continuous parameters a^c")                        \
    X(reward, float, 1, "reward r")                                                    \
    X(terminated, std::uint8_t, 1, "1 if s' is terminal (no bootstrap)")               \
    X(truncated, std::uint8_t, 1, "1 if the episode was cut at s' (bootstrap)")        \
    X(logp_d, float, 1, "behaviour log-probability of a^d (summed over components)")   \
    X(logp_c, float, 1, "behaviour log-density of a^c")                                \
    X(episode, std::int64_t, 1, "episode id")                                          \
    X(discount, float, s.returns, "bootstrap discount of s' (gamma^m after m steps)")  \
    X(pen_d, float, s.returns, "n-step discrete entropy penalty (rl/staging.h)")       \
    X(pen_c, float, s.returns, "n-step continuous entropy penalty")                    \
    X(mc_return, float, s.returns, "Monte-Carlo return in critic units")               \
    X(mc_pen_d, float, s.returns, "Monte-Carlo discrete entropy penalty")              \
    X(mc_pen_c, float, s.returns, "Monte-Carlo continuous entropy penalty")

namespace detail {
// replay_width_<column>(spec): elements per row of that column
#define HSAC_REPLAY_WIDTH(name, T, width, what)                                       \
    constexpr std::size_t replay_width_##name([[maybe_unused]] const ReplaySpec& s) { \
        return std::size_t(width);                                                    \
    }
HSAC_REPLAY_COLUMNS(HSAC_REPLAY_WIDTH)
#undef HSAC_REPLAY_WIDTH
}  // namespace detail

// one column of the table at run time (tests, errors, sizes)
struct ReplayColumn {
    const char* name;
    std::size_t elem_bytes;
    std::size_t width;  // elements per row for the spec asked about
};

// the table's columns, in order, with their widths for spec
std::vector<ReplayColumn> replay_columns(const ReplaySpec& spec);

// Caller-owned rows to append, SoA: column c is (rows, width_c) row-major (widths from the table).
// Every pointer is required (non-null) except those of columns whose width is 0 (action_d when
// n_discrete = 0, action_c when cont_dim = 0).
struct TransitionView {
    std::size_t rows = 0;
#define HSAC_REPLAY_FIELD(name, T, width, what) const T* name = nullptr;
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_FIELD)
#undef HSAC_REPLAY_FIELD
};

// Caller-owned sample destination with room for at least `batch` rows, same layout as
// TransitionView. Any pointer may be null: that column is not copied (a learner that never reads
// episode ids skips them). seq receives the transition numbers drawn.
struct BatchView {
#define HSAC_REPLAY_FIELD(name, T, width, what) T* name = nullptr;
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_FIELD)
#undef HSAC_REPLAY_FIELD
    std::uint64_t* seq = nullptr;  // (batch) transition numbers (0-based insertion order)
};

// Owning buffers for a BatchView (one vector per column, sized max_batch × width), allocated once
// in setup code (learner, tests, checkpoints).
struct BatchStorage {
    BatchStorage(const ReplaySpec& spec, std::size_t max_batch);

    // a view over every column of this storage
    BatchView view();

    // the first `rows` rows as rows to insert
    TransitionView rows_view(std::size_t rows) const;

    std::size_t max_batch;
#define HSAC_REPLAY_FIELD(name, T, width, what) std::vector<T> name;
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_FIELD)
#undef HSAC_REPLAY_FIELD
    std::vector<std::uint64_t> seq;
};

// what one sample call saw
struct SampleInfo {
    std::uint64_t window_end = 0;  // committed count the last row was drawn against
    std::uint32_t redraws = 0;     // rows redrawn because the writer lapped them (0 when quiescent)
};

class ReplayRing {
public:
    // Allocates every column once. Throws std::invalid_argument for a spec outside the ranges above.
    explicit ReplayRing(const ReplaySpec& spec);

    ReplayRing(const ReplayRing&) = delete;
    ReplayRing& operator=(const ReplayRing&) = delete;

    // Appends in.rows transitions (any count; published in chunks of at most spec.max_insert rows).
    // Single writer: at most one thread may call insert at a time. O(rows · row width), wait-free.
    void insert(const TransitionView& in);

    // Draws `batch` rows uniformly from the newest size() transitions with
    // replacement and writes them into out (=); a lapped row is redrawn against the newer window.
    // Returns false, writing nothing, if nothing has been inserted yet. Safe concurrently with
    // insert and with other samplers (each with its own rng). info may be null.
    bool sample(const BatchView& out, std::size_t batch, RngStream& rng, SampleInfo* info = nullptr) const;

    // Deterministic variant: draws from the window as it was when `end` transitions had been published
    // (start() < end ≤ total_inserted()), never redraws, so the rows are a pure function of
    // (rng position, end).
    // Returns false if end is out of range or a drawn row was already overwritten (the writer ran
    // more than max_insert rows past end); out is then partly written and rng still advanced.
    bool sample_at(const BatchView& out, std::size_t batch, RngStream& rng, std::uint64_t end) const;

    // The rows of the given transition numbers (batch of them, each in the window of `end`:
    // [end − min(end − start(), capacity), end)) into out, validated like sample_at; for samplers that
    // choose their own rows (prioritised replay). Returns false, out partly written, if a number is
    // outside that window or its row was already overwritten.
    bool gather_at(const BatchView& out, const std::uint64_t* seqs, std::size_t batch,
                   std::uint64_t end) const;

    // Copies transitions first … first+rows−1 in order into out (=), validated like sample_at; for
    // checkpoints (export [total_inserted() − size(), total_inserted())). Returns false if any of them
    // is not held (never published, or already overwritten). Safe concurrently with insert.
    bool read_range(const BatchView& out, std::uint64_t first, std::size_t rows) const;

    // Resume support: numbers the next inserted transition `first` instead of 0, so a ring refilled
    // from a checkpoint export holds the same transitions under the same numbers and sample_at gives
    // the same rows as before the checkpoint. Only on a ring that has never been inserted into, and
    // before it is shared with samplers; throws std::logic_error otherwise.
    void restore_start(std::uint64_t first);

    // transitions a sampler may draw now: min(total_inserted − start, capacity)
    std::size_t size() const;

    // number of the first transition this ring was given (0 unless restore_start was called)
    std::uint64_t start() const { return origin_; }

    std::size_t capacity() const { return spec_.capacity; }

    // number one past the newest published transition (acquire): the count since construction, plus
    // start()
    std::uint64_t total_inserted() const { return committed_.load(std::memory_order_acquire); }

    const ReplaySpec& spec() const { return spec_; }

private:
    struct AlignedFree {
        void operator()(std::byte* p) const;
    };

    void write_row(std::size_t slot, std::uint64_t seq, const TransitionView& in, std::size_t row);
    bool read_row(const BatchView& out, std::size_t row, std::uint64_t seq) const;

    ReplaySpec spec_;
    std::size_t slots_;  // P = capacity + max_insert
    std::unique_ptr<std::byte[], AlignedFree> block_;
    // columns carved from block_ (64-byte aligned each); all access goes through std::atomic_ref
    std::uint64_t* stamp_ = nullptr;
#define HSAC_REPLAY_FIELD(name, T, width, what) T* name##_ = nullptr;
    HSAC_REPLAY_COLUMNS(HSAC_REPLAY_FIELD)
#undef HSAC_REPLAY_FIELD
    std::size_t write_slot_ = 0;  // writer-private: slot of the next row
    std::uint64_t origin_ = 0;    // first transition number; fixed before the ring is shared
    // samplers hammer this line with loads; keep the writer-private fields above off it
    alignas(64) std::atomic<std::uint64_t> committed_{0};
};

// The ring's sampleable rows, oldest first, and the number of the first of them, as one versioned
// blob with a checksum (rl/blob.h; every column of the table by name, with its width). For
// checkpoints; O(size() · row width); safe concurrently with insert, but throws std::runtime_error
// if the writer overwrote a row while it was being copied.
std::string replay_ring_save(const ReplayRing& ring);

// at least the bytes of replay_ring_save's fields for a window of `rows` rows (a reservation size)
std::size_t replay_blob_bytes(const ReplaySpec& spec, std::size_t rows);

// the same blob as a string field of w, written in place (w.put_string(replay_ring_save(ring))
// without the two copies)
void replay_ring_put(nn::BlobWriter& w, const ReplayRing& ring);

// A new ring of `spec` holding the rows of a replay_ring_save blob under their original transition
// numbers, so sample_at gives the same rows as the saved ring did. Throws std::runtime_error naming
// the column ("replay action_c ...") when the blob is damaged, holds more rows than spec.capacity, a
// column is missing or its width differs from spec, terminated/truncated is not 0 or 1, a float is
// not finite, or (when action_d_bounds is not empty: K_i per discrete component, one per action_d
// element) an action is outside [0, K_i); std::invalid_argument for bounds of the wrong size.
std::unique_ptr<ReplayRing> replay_ring_load(const ReplaySpec& spec, std::string_view blob,
                                             std::span<const int> action_d_bounds = {});

}  // namespace hsac::rl
