// Versioned binary blobs for learner state and checkpoints: a magic tag, a format version, typed
// little-endian fields, and a 64-bit FNV-1a checksum over everything before it. Readers check
// every length against what is left, so a truncated or corrupted blob is an error, never a crash.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace hsac::nn {

// 64-bit FNV-1a (test vectors: "" → cbf29ce484222325, "a" → af63dc4c8601ec8c)
std::uint64_t fnv1a64(std::string_view bytes);

class BlobWriter {
public:
    BlobWriter(std::string_view magic, std::uint32_t version);

    template <class V>
    void put(const V& v) {
        static_assert(std::is_trivially_copyable_v<V>);
        buf_.append(reinterpret_cast<const char*>(&v), sizeof(V));
    }

    // n elements, preceded by their count
    template <class V>
    void put_array(const V* data, std::size_t n) {
        static_assert(std::is_trivially_copyable_v<V>);
        put<std::uint64_t>(n);
        buf_.append(reinterpret_cast<const char*>(data), n * sizeof(V));
    }

    void put_string(std::string_view s) { put_array(s.data(), s.size()); }

    // room for n more bytes: one allocation for a blob whose size is known (a replay of 100 MB grown
    // by doubling is copied twice more, each time into fresh pages)
    void reserve_more(std::size_t n) { buf_.reserve(buf_.size() + n); }

    // A blob as a string field, written in place: begin_blob(magic, version), the inner blob's fields
    // through this writer, then end_blob(mark) give the bytes of put_string(inner.finish()) for a
    // BlobWriter inner(magic, version) with the same fields, without building the inner blob apart.
    // A checkpoint nests the trainer's state, which nests the replay, this way.
    std::size_t begin_blob(std::string_view magic, std::uint32_t version);
    void end_blob(std::size_t mark);

    // the blob with its checksum appended; the writer is left empty
    std::string finish();

private:
    std::string buf_;
};

class BlobReader {
public:
    // verifies magic, version (≤ max_version) and checksum; throws std::runtime_error naming the
    // problem with `what` (e.g. "checkpoint") as the subject
    BlobReader(std::string_view blob, std::string_view magic, std::uint32_t max_version, std::string what);

    std::uint32_t version() const { return version_; }

    template <class V>
    V get() {
        static_assert(std::is_trivially_copyable_v<V>);
        V v;
        need(sizeof(V));
        std::memcpy(&v, data_.data() + pos_, sizeof(V));
        pos_ += sizeof(V);
        return v;
    }

    // reads an array whose count must equal n (a shape check), into dst
    template <class V>
    void get_array(V* dst, std::size_t n, const char* field) {
        const auto count = get<std::uint64_t>();
        if (count != n)
            throw std::runtime_error(what_ + ": field '" + field + "' has " + std::to_string(count) +
                                     " entries, expected " + std::to_string(n));
        need(n * sizeof(V));
        if (n) std::memcpy(dst, data_.data() + pos_, n * sizeof(V));
        pos_ += n * sizeof(V);
    }

    // reads an array of any count up to max_n (refused by name beyond it, before anything is allocated)
    template <class V>
    std::vector<V> get_vector(std::size_t max_n, const char* field) {
        const auto count = get<std::uint64_t>();
        if (count > max_n)
            throw std::runtime_error(what_ + ": field '" + field + "' has " + std::to_string(count) +
                                     " entries, at most " + std::to_string(max_n) + " allowed");
        need(std::size_t(count) * sizeof(V));
        std::vector<V> v(static_cast<std::size_t>(count));
        if (count) std::memcpy(v.data(), data_.data() + pos_, v.size() * sizeof(V));
        pos_ += v.size() * sizeof(V);
        return v;
    }

    std::string get_string();

    // the unread bytes must be exactly the checksum
    void expect_end() const;

    // nothing but the checksum is left (an optional trailing field is absent)
    bool at_end() const { return pos_ == data_.size(); }

private:
    void need(std::size_t n) const;

    std::string_view data_;  // without the checksum
    std::size_t pos_ = 0;
    std::uint32_t version_ = 0;
    std::string what_;
};

}  // namespace hsac::nn
