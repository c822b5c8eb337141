// The lock on a directory that one process works in: `hsac train` on its run directory
// (DIR/.train.lock), `hsac sweep` on its sweep directory (DIR/.sweep.lock). An exclusive flock on a
// lock file: the kernel releases it when the process ends however it ends (SIGKILL included), so a
// stale lock never needs cleaning up, and the file itself stays behind, empty. The descriptor is
// close-on-exec: a child process (a sweep's trainings) does not inherit the parent's lock.
#pragma once

#include <string>

namespace hsac::run {

class DirLock {
public:
    DirLock() = default;
    ~DirLock();
    DirLock(DirLock&& other) noexcept;
    DirLock& operator=(DirLock&& other) noexcept;
    DirLock(const DirLock&) = delete;
    DirLock& operator=(const DirLock&) = delete;

    // locks DIR/.<holder>.lock (DIR must exist): true when this object holds it now, false when
    // another process (or another DirLock of this one) does; throws std::runtime_error naming the
    // lock file when it cannot be created. A held lock is released first.
    bool try_lock(const std::string& dir, const std::string& holder);

    void unlock();

    bool held() const { return fd_ >= 0; }

    const std::string& path() const { return path_; }

private:
    int fd_ = -1;
    std::string path_;
};

}  // namespace hsac::run
