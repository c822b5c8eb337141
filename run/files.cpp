#include "run/files.h"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <signal.h>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <unistd.h>

#include <sys/stat.h>

namespace hsac::run {

namespace {

[[noreturn]] void fail(const std::string& what, const std::string& path, int err) {
    throw std::runtime_error(what + " '" + path + "': " + std::strerror(err));
}

std::string parent_of(const std::string& path) {
    const auto slash = path.rfind('/');
    if (slash == std::string::npos) return ".";
    return slash == 0 ? "/" : path.substr(0, slash);
}

// renames the finished temporary over path (removing it if that fails), then makes the rename
// durable by flushing the directory
void rename_into(const std::string& tmp, const std::string& path) {
    if (::rename(tmp.c_str(), path.c_str()) != 0) {
        const int err = errno;
        ::unlink(tmp.c_str());
        fail("cannot rename into", path, err);
    }
    const int dfd = ::open(parent_of(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
}

}  // namespace

void atomic_write(const std::string& path, std::string_view bytes) {
    // HSAC_FAULT_WRITE_AFTER=N simulates a full disk after N bytes of any atomic write (for tests)
    std::size_t limit = bytes.size() + 1;
    if (const char* f = std::getenv("HSAC_FAULT_WRITE_AFTER")) limit = std::strtoull(f, nullptr, 10);
    // HSAC_FAULT_WRITE_PAUSE_MS=M pauses every atomic write halfway through its temporary file, so a
    // test can kill the process inside a write (tests/apps/kill_anywhere.sh)
    const char* pause = std::getenv("HSAC_FAULT_WRITE_PAUSE_MS");
    const std::size_t pause_at = pause ? bytes.size() / 2 : bytes.size() + 1;
    const std::string tmp = path + ".tmp." + std::to_string(::getpid());
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) fail("cannot create", tmp, errno);
    std::size_t done = 0;
    while (done < bytes.size()) {
        if (done >= limit) {
            ::close(fd);
            ::unlink(tmp.c_str());
            fail("cannot write", path, ENOSPC);
        }
        if (done == pause_at) ::usleep(static_cast<useconds_t>(1000 * std::strtoul(pause, nullptr, 10)));
        std::size_t chunk = std::min(bytes.size() - done, limit > done ? limit - done : std::size_t(0));
        if (done < pause_at) chunk = std::min(chunk, pause_at - done);
        const ssize_t n = ::write(fd, bytes.data() + done, chunk);
        if (n < 0) {
            if (errno == EINTR) continue;
            const int err = errno;
            ::close(fd);
            ::unlink(tmp.c_str());
            fail("cannot write", path, err);
        }
        done += static_cast<std::size_t>(n);
    }
    if (::fsync(fd) != 0 || ::close(fd) != 0) {
        const int err = errno;
        ::unlink(tmp.c_str());
        fail("cannot flush", path, err);
    }
    rename_into(tmp, path);
}

bool atomic_link(const std::string& existing, const std::string& path) {
    const std::string tmp = path + ".tmp." + std::to_string(::getpid());
    ::unlink(tmp.c_str());  // this process's own leftover, if any
    if (::link(existing.c_str(), tmp.c_str()) != 0) return false;
    rename_into(tmp, path);
    return true;
}

std::string read_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) fail("cannot open", path, errno ? errno : ENOENT);
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) fail("cannot read", path, errno ? errno : EIO);
    return ss.str();
}

std::string read_file(const std::string& path, std::size_t max_bytes) {
    struct stat st {};

    if (::stat(path.c_str(), &st) != 0) fail("cannot open", path, errno);
    if (S_ISDIR(st.st_mode)) throw std::runtime_error("'" + path + "' is a directory, not a file");
    if (!S_ISREG(st.st_mode)) throw std::runtime_error("'" + path + "' is not a regular file");
    if (std::size_t(st.st_size) > max_bytes)
        throw std::runtime_error("'" + path + "' has " + std::to_string(st.st_size) +
                                 " bytes, more than the " + std::to_string(max_bytes) +
                                 " such a file can have");
    return read_file(path);
}

void make_dirs(const std::string& dir) {
    if (dir.empty()) return;
    std::string cur;
    std::size_t pos = 0;
    while (pos != std::string::npos) {
        pos = dir.find('/', pos + 1);
        cur = dir.substr(0, pos);
        if (cur.empty()) continue;
        if (::mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST) fail("cannot create directory", cur, errno);
    }

    struct stat st {};

    if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) fail("not a directory:", dir, ENOTDIR);
}

bool is_directory(const std::string& path) {
    struct stat st {};

    return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

void remove_stale_temporaries(const std::string& dir) {
    std::error_code ec;
    for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        const auto at = name.rfind(".tmp.");
        if (at == std::string::npos || at == 0) continue;
        const std::string digits = name.substr(at + 5);
        if (digits.empty() || digits.size() > 9 ||
            digits.find_first_not_of("0123456789") != std::string::npos)
            continue;
        const pid_t pid = static_cast<pid_t>(std::stol(digits));
        // alive (or not ours to signal) unless kill says there is no such process
        if (pid != ::getpid() && (::kill(pid, 0) == 0 || errno != ESRCH)) continue;
        std::error_code rm;
        std::filesystem::remove(it->path(), rm);
    }
}

bool path_exists(const std::string& path) {
    struct stat st {};

    return ::stat(path.c_str(), &st) == 0;
}

}  // namespace hsac::run
