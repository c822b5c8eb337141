// The replay column table: every column of HSAC_REPLAY_COLUMNS round-trips through insert,
// sample_at, read_range and replay_ring_save/load, and a damaged or mismatched blob is refused by
// column name. The tests walk the table itself, so a new column is covered without editing them.
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "nn/blob.h"
#include "rl/replay_ring.h"
#include "rl/rng.h"
#include "tests/rl/ring_rows.h"
#include "tests/support/catch.h"

namespace hr = hsac::rl;
namespace ht = hsac::test;

namespace {

hr::ReplaySpec spec_of(std::size_t capacity, int n_discrete, int cont_dim) {
    hr::ReplaySpec s;
    s.capacity = capacity;
    s.obs_dim = 4;
    s.n_discrete = n_discrete;
    s.cont_dim = cont_dim;
    s.max_insert = 8;
    return s;
}

// element j of column `col` of transition seq, valid for its type (flags 0/1, actions in [0, 2))
template <class T>
T column_value(std::uint64_t seq, std::uint32_t col, std::size_t j) {
    const std::uint32_t h = ht::stamp_hash(seq, 100 * col + std::uint32_t(j));
    if constexpr (std::is_same_v<T, float>) return static_cast<float>(h);
    if constexpr (std::is_same_v<T, std::uint8_t>) return static_cast<std::uint8_t>(h & 1u);
    if constexpr (std::is_same_v<T, std::int32_t>) return static_cast<std::int32_t>(h & 1u);
    if constexpr (std::is_same_v<T, std::int64_t>) return static_cast<std::int64_t>((seq << 24) | h);
}

// rows first … first + rows − 1 stamped column by column, straight from the table
void fill(hr::BatchStorage& st, const hr::ReplaySpec& s, std::uint64_t first, std::size_t rows) {
    std::uint32_t col = 0;
#define FILL_COLUMN(name, T, width, what)                                                            \
    for (std::size_t r = 0, w = hr::detail::replay_width_##name(s); r < rows; r++)                   \
        for (std::size_t j = 0; j < w; j++) st.name[r * w + j] = column_value<T>(first + r, col, j); \
    col++;
    HSAC_REPLAY_COLUMNS(FILL_COLUMN)
#undef FILL_COLUMN
}

// the columns of row `row` of out that do not hold transition out.seq[row] (empty: all do)
std::string wrong_columns(const hr::BatchStorage& out, const hr::ReplaySpec& s, std::size_t row) {
    std::string bad;
    std::uint32_t col = 0;
    const std::uint64_t seq = out.seq[row];
#define CHECK_COLUMN(name, T, width, what)                                      \
    for (std::size_t j = 0, w = hr::detail::replay_width_##name(s); j < w; j++) \
        if (out.name[row * w + j] != column_value<T>(seq, col, j)) {            \
            bad += std::string(#name) + " ";                                    \
            break;                                                              \
        }                                                                       \
    col++;
    HSAC_REPLAY_COLUMNS(CHECK_COLUMN)
#undef CHECK_COLUMN
    return bad;
}

// a ring of spec holding transitions 0 … n − 1 (inserted in uneven pieces)
void insert_stamped(hr::ReplayRing& ring, std::uint64_t n) {
    const hr::ReplaySpec& s = ring.spec();
    for (std::uint64_t at = ring.total_inserted(); at < n;) {
        const std::size_t rows = std::size_t(std::min<std::uint64_t>(n - at, 1 + at % 13));
        hr::BatchStorage st(s, rows);
        fill(st, s, at, rows);
        ring.insert(st.rows_view(rows));
        at += rows;
    }
}

}  // namespace

TEST_CASE("the column table lists every column with its width and element size", "[rl][replay][columns]") {
    const hr::ReplaySpec s = spec_of(16, 2, 3);
    const std::vector<hr::ReplayColumn> cols = hr::replay_columns(s);
    REQUIRE(cols.size() == 16);
    const std::vector<std::string> names = {
        "obs",    "next_obs", "action_d", "action_c", "reward", "terminated", "truncated", "logp_d",
        "logp_c", "episode",  "discount", "pen_d",    "pen_c",  "mc_return",  "mc_pen_d",  "mc_pen_c"};
    for (std::size_t c = 0; c < cols.size(); c++) CHECK(cols[c].name == names[c]);
    CHECK(cols[0].width == 4);
    CHECK(cols[2].width == 2);
    CHECK(cols[2].elem_bytes == 4);
    CHECK(cols[3].width == 3);
    CHECK(cols[5].elem_bytes == 1);
    CHECK(cols[9].elem_bytes == 8);
    // the staged-return columns are absent unless the spec asks for them
    for (std::size_t c = 10; c < 16; c++) CHECK(cols[c].width == 0);
    hr::ReplaySpec sr = s;
    sr.returns = 1;
    for (const hr::ReplayColumn& c : hr::replay_columns(sr))
        if (c.name == std::string("mc_return")) CHECK(c.width == 1);
    // BatchStorage sizes every column from the same widths
    hr::BatchStorage st(s, 5);
    CHECK(st.obs.size() == 20);
    CHECK(st.action_d.size() == 10);
    CHECK(st.action_c.size() == 15);
    CHECK(st.episode.size() == 5);
}

TEST_CASE("every column round-trips through insert, sample_at and read_range", "[rl][replay][columns]") {
    for (int nd : {0, 1, 3}) {
        CAPTURE(nd);
        hr::ReplaySpec s = spec_of(50, nd, nd == 0 ? 0 : 2);
        s.returns = nd == 1 ? 1 : 0;  // with and without the staged-return columns
        hr::ReplayRing ring(s);
        insert_stamped(ring, 137);  // wraps twice
        hr::BatchStorage out(s, 64);
        hr::RngStream rng(5, 1);
        REQUIRE(ring.sample_at(out.view(), 64, rng, 137));
        for (std::size_t r = 0; r < 64; r++) {
            CHECK(out.seq[r] >= 87);
            CHECK(wrong_columns(out, s, r).empty());
        }
        hr::BatchStorage all(s, 50);
        REQUIRE(ring.read_range(all.view(), 87, 50));
        for (std::size_t r = 0; r < 50; r++) {
            CHECK(all.seq[r] == 87 + r);
            CHECK(wrong_columns(all, s, r).empty());
        }
    }
}

TEST_CASE("replay_ring_save and replay_ring_load keep every column and the transition numbers",
          "[rl][replay][columns][resume]") {
    hr::ReplaySpec s = spec_of(50, 2, 3);
    s.returns = 1;
    hr::ReplayRing a(s);
    insert_stamped(a, 173);
    const std::string blob = hr::replay_ring_save(a);
    const int bounds[] = {2, 5};
    auto b = hr::replay_ring_load(s, blob, bounds);
    CHECK(b->start() == 123);
    CHECK(b->total_inserted() == 173);
    CHECK(b->size() == 50);
    hr::BatchStorage all(s, 50);
    REQUIRE(b->read_range(all.view(), 123, 50));
    for (std::size_t r = 0; r < 50; r++) CHECK(wrong_columns(all, s, r).empty());
    // the same draws from the same window, and the reloaded ring saves to the same bytes
    hr::BatchStorage sa(s, 64), sb(s, 64);
    hr::RngStream ra(9, 9), rb(9, 9);
    REQUIRE(a.sample_at(sa.view(), 64, ra, 173));
    REQUIRE(b->sample_at(sb.view(), 64, rb, 173));
    CHECK(sa.seq == sb.seq);
    CHECK(sa.action_d == sb.action_d);
    CHECK(sa.logp_c == sb.logp_c);
    CHECK(hr::replay_ring_save(*b) == blob);
    // written in place as a field of another blob: the same bytes as the blob put as a string
    hsac::nn::BlobWriter wa("hsac-test", 1), wb("hsac-test", 1);
    wa.put_string(blob);
    hr::replay_ring_put(wb, a);
    CHECK(wa.finish() == wb.finish());
    // a ring that never wrapped, a ring of a larger capacity, and an empty ring
    hr::ReplayRing young(s);
    insert_stamped(young, 20);
    hr::ReplaySpec larger = spec_of(80, 2, 3);
    larger.returns = 1;
    auto y = hr::replay_ring_load(larger, hr::replay_ring_save(young));
    CHECK(y->start() == 0);
    CHECK(y->size() == 20);
    hr::ReplayRing empty(s);
    auto e = hr::replay_ring_load(s, hr::replay_ring_save(empty));
    CHECK(e->size() == 0);
    CHECK(e->total_inserted() == 0);
}

TEST_CASE("a damaged or mismatched replay blob is refused by column name", "[rl][replay][columns][resume]") {
    const hr::ReplaySpec s = spec_of(50, 2, 3);
    hr::ReplayRing a(s);
    insert_stamped(a, 60);
    const std::string blob = hr::replay_ring_save(a);
    using Catch::Matchers::Contains;

    std::string bad = blob;
    bad[bad.size() / 2] ^= 4;
    CHECK_THROWS_WITH(hr::replay_ring_load(s, bad), Contains("replay") && Contains("checksum"));
    CHECK_THROWS_WITH(hr::replay_ring_load(s, blob.substr(0, 100)), Contains("replay"));
    CHECK_THROWS_WITH(hr::replay_ring_load(s, hsac::nn::BlobWriter("hsac-other", 1).finish()),
                      Contains("not a hsac-replay file"));
    // widths that differ from the ring's spec name the column
    CHECK_THROWS_WITH(hr::replay_ring_load(spec_of(50, 2, 2), blob),
                      Contains("replay action_c: 3 elements per row, this ring's spec has 2"));
    CHECK_THROWS_WITH(hr::replay_ring_load(spec_of(50, 1, 3), blob), Contains("replay action_d"));
    hr::ReplaySpec wide = s;
    wide.obs_dim = 5;
    CHECK_THROWS_WITH(hr::replay_ring_load(wide, blob), Contains("replay obs"));
    CHECK_THROWS_WITH(hr::replay_ring_load(spec_of(40, 2, 3), blob),
                      Contains("50 rows, more than this ring's capacity of 40"));
    // a blob of another column layout
    hsac::nn::BlobWriter other("hsac-replay", 1);
    other.put<std::uint64_t>(0);
    other.put<std::uint64_t>(0);
    other.put_string("observation");
    CHECK_THROWS_WITH(hr::replay_ring_load(s, other.finish()),
                      Contains("column 'observation' where 'obs' was expected"));

    // actions outside their component's range, by row and component
    const int tight[] = {2, 1};
    REQUIRE_THROWS_WITH(
        hr::replay_ring_load(s, blob, tight),
        Contains("replay action_d row") && Contains("component 1 = 1 is out of range [0, 1)"));
    const int wrong_count[] = {2};
    CHECK_THROWS_AS(hr::replay_ring_load(s, blob, wrong_count), std::invalid_argument);

    // flags that are not 0/1, and floats that are not finite
    auto single_row = [&](auto edit) {
        hr::ReplayRing r(s);
        hr::BatchStorage st(s, 3);
        fill(st, s, 0, 3);
        edit(st);
        r.insert(st.rows_view(3));
        return hr::replay_ring_save(r);
    };
    CHECK_THROWS_WITH(hr::replay_ring_load(s, single_row([](hr::BatchStorage& st) { st.truncated[2] = 2; })),
                      Contains("replay truncated row 2 = 2 is not 0 or 1"));
    CHECK_THROWS_WITH(hr::replay_ring_load(s, single_row([](hr::BatchStorage& st) { st.terminated[0] = 7; })),
                      Contains("replay terminated row 0 = 7"));
    CHECK_THROWS_WITH(hr::replay_ring_load(s, single_row([](hr::BatchStorage& st) {
                                               st.next_obs[5] = std::numeric_limits<float>::quiet_NaN();
                                           })),
                      Contains("replay next_obs row 1 element 1 is not finite"));
    CHECK_THROWS_WITH(hr::replay_ring_load(s, single_row([](hr::BatchStorage& st) {
                                               st.reward[1] = std::numeric_limits<float>::infinity();
                                           })),
                      Contains("replay reward row 1 element 0 is not finite"));
    CHECK_NOTHROW(hr::replay_ring_load(s, single_row([](hr::BatchStorage&) {})));
}
