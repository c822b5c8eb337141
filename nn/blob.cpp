#include "nn/blob.h"

#include <utility>

namespace hsac::nn {

std::uint64_t fnv1a64(std::string_view bytes) {
    std::uint64_t h = 0xcbf29ce484222325ull;  // offset basis
    for (unsigned char c : bytes) {
        h ^= c;
        h *= 0x100000001b3ull;  // FNV prime
    }
    return h;
}

BlobWriter::BlobWriter(std::string_view magic, std::uint32_t version) {
    put_string(magic);
    put(version);
}

std::size_t BlobWriter::begin_blob(std::string_view magic, std::uint32_t version) {
    const std::size_t mark = buf_.size();
    put<std::uint64_t>(0);  // the field's length, set by end_blob
    put_string(magic);
    put(version);
    return mark;
}

void BlobWriter::end_blob(std::size_t mark) {
    const std::size_t body = mark + sizeof(std::uint64_t);
    if (mark > buf_.size() || buf_.size() - mark < sizeof(std::uint64_t))
        throw std::logic_error("BlobWriter::end_blob: the mark is not one of begin_blob's");
    put(fnv1a64(std::string_view(buf_).substr(body)));
    const std::uint64_t n = buf_.size() - body;
    std::memcpy(buf_.data() + mark, &n, sizeof n);
}

std::string BlobWriter::finish() {
    put(fnv1a64(buf_));
    std::string out = std::move(buf_);
    buf_.clear();
    return out;
}

BlobReader::BlobReader(std::string_view blob, std::string_view magic, std::uint32_t max_version,
                       std::string what)
    : what_(std::move(what)) {
    if (blob.size() < sizeof(std::uint64_t)) throw std::runtime_error(what_ + ": truncated (too short)");
    data_ = blob.substr(0, blob.size() - sizeof(std::uint64_t));
    std::uint64_t stored;
    std::memcpy(&stored, blob.data() + data_.size(), sizeof stored);
    // the magic first, so a file of another kind is named as such rather than as corrupt
    std::uint64_t n = 0;
    if (data_.size() >= 8) std::memcpy(&n, data_.data(), sizeof n);
    if (data_.size() < 8 + magic.size() || n != magic.size() || data_.substr(8, magic.size()) != magic)
        throw std::runtime_error(what_ + ": not a " + std::string(magic) + " file (wrong magic)");
    if (fnv1a64(data_) != stored)
        throw std::runtime_error(what_ + ": checksum mismatch (corrupted or truncated)");
    pos_ = 8 + magic.size();
    version_ = get<std::uint32_t>();
    if (version_ == 0 || version_ > max_version)
        throw std::runtime_error(what_ + ": format version " + std::to_string(version_) +
                                 " is not supported (max " + std::to_string(max_version) + ")");
}

std::string BlobReader::get_string() {
    const auto n = get<std::uint64_t>();
    need(n);
    std::string s(data_.substr(pos_, n));
    pos_ += n;
    return s;
}

void BlobReader::expect_end() const {
    if (pos_ != data_.size())
        throw std::runtime_error(what_ + ": " + std::to_string(data_.size() - pos_) +
                                 " unexpected trailing bytes");
}

void BlobReader::need(std::size_t n) const {
    if (n > data_.size() - pos_) throw std::runtime_error(what_ + ": truncated (a field runs past the end)");
}

}  // namespace hsac::nn
