#include "run/dir_lock.h"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <stdexcept>
#include <unistd.h>
#include <utility>

#include <sys/file.h>

namespace hsac::run {

DirLock::~DirLock() {
    unlock();
}

DirLock::DirLock(DirLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), path_(std::move(other.path_)) {}

DirLock& DirLock::operator=(DirLock&& other) noexcept {
    if (this != &other) {
        unlock();
        fd_ = std::exchange(other.fd_, -1);
        path_ = std::move(other.path_);
    }
    return *this;
}

bool DirLock::try_lock(const std::string& dir, const std::string& holder) {
    unlock();
    path_ = dir + "/." + holder + ".lock";
    const int fd = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) throw std::runtime_error("cannot create '" + path_ + "': " + std::strerror(errno));
    // flock locks belong to the open file description: a second open, even in this process, is
    // refused, which is what lets the tests check refusal without a second process
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        const int err = errno;
        ::close(fd);
        if (err == EWOULDBLOCK) return false;
        throw std::runtime_error("cannot lock '" + path_ + "': " + std::strerror(err));
    }
    fd_ = fd;
    return true;
}

void DirLock::unlock() {
    if (fd_ < 0) return;
    ::close(fd_);  // closing the only descriptor releases the flock
    fd_ = -1;
}

}  // namespace hsac::run
