// Files of a run directory, written so that a crash or a full disk never leaves a half-written
// file behind: write to a temporary sibling, fsync, rename over the target, fsync the directory.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace hsac::run {

// writes bytes to path atomically; throws std::runtime_error naming the path and the OS error.
// On failure the previous file at path (if any) is untouched and the temporary is removed.
void atomic_write(const std::string& path, std::string_view bytes);

// makes path a second name of the file at existing, atomically (a link to a temporary sibling renamed
// over path, then the directory flushed). Returns false, with path untouched, where the filesystem
// refuses the link (no hard links, another device): write the bytes instead. Throws
// std::runtime_error naming the path when the rename fails.
bool atomic_link(const std::string& existing, const std::string& path);

// the whole file; throws std::runtime_error naming the path when it cannot be read
std::string read_file(const std::string& path);

// the whole file when it is a regular file of at most max_bytes; refuses a directory, a device or
// stream (/dev/zero), and a larger file by name before reading it (std::runtime_error)
std::string read_file(const std::string& path, std::size_t max_bytes);

// creates dir and its parents (mode 0755); throws on failure
void make_dirs(const std::string& dir);

// a file or directory exists at path
bool path_exists(const std::string& path);

// a directory exists at path
bool is_directory(const std::string& path);

// removes the temporaries "NAME.tmp.<pid>" that atomic_write leaves in dir when its process was
// killed mid-write: those of processes no longer alive (call it holding the directory's lock)
void remove_stale_temporaries(const std::string& dir);

}  // namespace hsac::run
