#include <string>
#include <unistd.h>
#include <utility>

#include "run/dir_lock.h"
#include "run/files.h"
#include "tests/support/catch.h"
#include "tests/support/temp_dir.h"

#include <sys/wait.h>

namespace hr = hsac::run;

TEST_CASE("a directory lock refuses a second holder until the first lets go", "[run][lock]") {
    const hsac::tests::TempDir tmp;
    hr::DirLock a, b;
    REQUIRE(a.try_lock(tmp.path(), "train"));
    CHECK(a.held());
    CHECK(a.path() == tmp / ".train.lock");
    // flock is per open file: a second lock in the same process is refused like another process's
    CHECK_FALSE(b.try_lock(tmp.path(), "train"));
    CHECK_FALSE(b.held());
    // another holder name is another lock
    hr::DirLock sweep;
    CHECK(sweep.try_lock(tmp.path(), "sweep"));
    a.unlock();
    CHECK(b.try_lock(tmp.path(), "train"));
    // moving keeps it held; destroying releases it
    {
        hr::DirLock moved = std::move(b);
        CHECK(moved.held());
        CHECK_FALSE(b.held());
        CHECK_FALSE(a.try_lock(tmp.path(), "train"));
    }
    CHECK(a.try_lock(tmp.path(), "train"));
}

TEST_CASE("a directory lock is refused to another process and released when its holder dies", "[run][lock]") {
    const hsac::tests::TempDir tmp;
    int ready[2], go[2];
    REQUIRE(::pipe(ready) == 0);
    REQUIRE(::pipe(go) == 0);
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        // the child holds the lock until told to exit (and is then killed, not closed cleanly)
        hr::DirLock held;
        const char ok = held.try_lock(tmp.path(), "train") ? '1' : '0';
        [[maybe_unused]] ssize_t n = ::write(ready[1], &ok, 1);
        char c;
        n = ::read(go[0], &c, 1);
        ::_exit(0);
    }
    char ok = 0;
    REQUIRE(::read(ready[0], &ok, 1) == 1);
    REQUIRE(ok == '1');
    hr::DirLock mine;
    CHECK_FALSE(mine.try_lock(tmp.path(), "train"));
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    CHECK(mine.try_lock(tmp.path(), "train"));
    for (int fd : {ready[0], ready[1], go[0], go[1]}) ::close(fd);
}

TEST_CASE("a lock in a directory that does not exist names the lock file", "[run][lock]") {
    hr::DirLock l;
    CHECK_THROWS_WITH(l.try_lock("/nonexistent/dir", "train"),
                      Catch::Contains("/nonexistent/dir/.train.lock"));
}
