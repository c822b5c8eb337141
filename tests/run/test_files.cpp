#include <cstdlib>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "nn/blob.h"
#include "run/files.h"
#include "tests/support/catch.h"
#include "tests/support/temp_dir.h"

#include <sys/stat.h>
#include <sys/wait.h>

TEST_CASE("atomic_write replaces a file and leaves no temporary", "[run][files]") {
    const hsac::tests::TempDir tmp;
    const std::string dir = tmp.path(), path = dir + "/a.txt";
    hsac::run::atomic_write(path, "first");
    REQUIRE(hsac::run::read_file(path) == "first");
    hsac::run::atomic_write(path, "second, longer");
    REQUIRE(hsac::run::read_file(path) == "second, longer");
    REQUIRE(::access((path + ".tmp." + std::to_string(::getpid())).c_str(), F_OK) != 0);
}

TEST_CASE("a full disk during atomic_write keeps the previous file intact", "[run][files]") {
    const hsac::tests::TempDir tmp;
    const std::string dir = tmp.path(), path = dir + "/ckpt.bin";
    hsac::run::atomic_write(path, "the good checkpoint");
    ::setenv("HSAC_FAULT_WRITE_AFTER", "4", 1);
    REQUIRE_THROWS_WITH(hsac::run::atomic_write(path, "a new checkpoint that does not fit"),
                        Catch::Matchers::Contains("No space left"));
    ::unsetenv("HSAC_FAULT_WRITE_AFTER");
    REQUIRE(hsac::run::read_file(path) == "the good checkpoint");
    REQUIRE(::access((path + ".tmp." + std::to_string(::getpid())).c_str(), F_OK) != 0);
}

TEST_CASE("file errors name the path", "[run][files]") {
    REQUIRE_THROWS_WITH(hsac::run::read_file("/nonexistent/x.json"),
                        Catch::Matchers::Contains("/nonexistent/x.json"));
    REQUIRE_THROWS_WITH(hsac::run::atomic_write("/nonexistent/dir/x.json", "x"),
                        Catch::Matchers::Contains("/nonexistent/dir"));
    const hsac::tests::TempDir tmp;
    const std::string dir = tmp.path();
    hsac::run::make_dirs(dir + "/a/b/c");

    struct stat st {};

    REQUIRE(::stat((dir + "/a/b/c").c_str(), &st) == 0);
    hsac::run::atomic_write(dir + "/file", "x");
    REQUIRE_THROWS(hsac::run::make_dirs(dir + "/file/sub"));
}

TEST_CASE("fnv1a64 matches the published test vectors", "[run][files]") {
    REQUIRE(hsac::nn::fnv1a64("") == 0xcbf29ce484222325ull);
    REQUIRE(hsac::nn::fnv1a64("a") == 0xaf63dc4c8601ec8cull);
    REQUIRE(hsac::nn::fnv1a64("foobar") == 0x85944171f73967e8ull);
}

TEST_CASE("a blob nested in place is the bytes of the inner blob as a string field", "[run][files]") {
    hsac::nn::BlobWriter inner("hsac-inner", 3);
    inner.put<std::uint32_t>(7);
    inner.put_string("payload");
    hsac::nn::BlobWriter outer("hsac-outer", 1), nested("hsac-outer", 1);
    outer.put<double>(0.5);
    nested.put<double>(0.5);
    outer.put_string(inner.finish());
    CHECK(inner.finish().size() == 8);  // finish leaves the writer empty: a second one is a hash alone
    const std::size_t mark = nested.begin_blob("hsac-inner", 3);
    nested.put<std::uint32_t>(7);
    nested.put_string("payload");
    nested.end_blob(mark);
    outer.put<std::uint8_t>(1);
    nested.put<std::uint8_t>(1);
    const std::string a = outer.finish(), b = nested.finish();
    CHECK(a == b);
    // and it reads back as a blob of its own
    hsac::nn::BlobReader rd(b, "hsac-outer", 1, "outer");
    CHECK(rd.get<double>() == 0.5);
    const std::string inner_bytes = rd.get_string();  // the reader views its bytes: keep them alive
    hsac::nn::BlobReader in(inner_bytes, "hsac-inner", 3, "inner");
    CHECK(in.get<std::uint32_t>() == 7);
    CHECK(in.get_string() == "payload");
    in.expect_end();
    CHECK(rd.get<std::uint8_t>() == 1);
    rd.expect_end();
    hsac::nn::BlobWriter bad("x", 1);
    CHECK_THROWS_AS(bad.end_blob(1000), std::logic_error);
}

TEST_CASE("atomic_link gives a file a second name, replacing what was there", "[run][files]") {
    const hsac::tests::TempDir tmp;
    const std::string dir = tmp.path(), a = dir + "/a.bin", b = dir + "/b.bin";
    hsac::run::atomic_write(a, "the bytes");
    hsac::run::atomic_write(b, "an older file");
    REQUIRE(hsac::run::atomic_link(a, b));
    CHECK(hsac::run::read_file(b) == "the bytes");

    struct stat sa {
    }, sb{};

    REQUIRE(::stat(a.c_str(), &sa) == 0);
    REQUIRE(::stat(b.c_str(), &sb) == 0);
    CHECK(sa.st_ino == sb.st_ino);
    CHECK(::access((b + ".tmp." + std::to_string(::getpid())).c_str(), F_OK) != 0);
    // the first name can go: the second keeps the bytes; a new file at a leaves b alone
    REQUIRE(::unlink(a.c_str()) == 0);
    CHECK(hsac::run::read_file(b) == "the bytes");
    hsac::run::atomic_write(a, "new");
    CHECK(hsac::run::read_file(b) == "the bytes");
    // no file to link: false, the target untouched
    CHECK_FALSE(hsac::run::atomic_link(dir + "/missing.bin", b));
    CHECK(hsac::run::read_file(b) == "the bytes");
}

TEST_CASE("remove_stale_temporaries removes a dead writer's temporaries and keeps the rest", "[run][files]") {
    const hsac::tests::TempDir tmp;
    const std::string dir = tmp.path();
    // a pid that has just exited (and been reaped): no process has it now
    const pid_t child = ::fork();
    if (child == 0) ::_exit(0);
    int status = 0;
    ::waitpid(child, &status, 0);
    const std::string dead = dir + "/latest.bin.tmp." + std::to_string(child);
    const std::string alive = dir + "/config.json.tmp.1";  // init: alive, and not ours to signal
    for (const std::string& p : {dead, alive, dir + "/ckpt-10.bin", dir + "/notes.tmp.x"})
        hsac::run::atomic_write(p, "x");
    hsac::run::remove_stale_temporaries(dir);
    CHECK(!hsac::run::path_exists(dead));
    CHECK(hsac::run::path_exists(alive));
    CHECK(hsac::run::path_exists(dir + "/ckpt-10.bin"));
    CHECK(hsac::run::path_exists(dir + "/notes.tmp.x"));
}

TEST_CASE("is_directory tells a directory from a file and a missing path", "[run][files]") {
    const hsac::tests::TempDir tmp;
    hsac::run::atomic_write(tmp.path() + "/f", "x");
    CHECK(hsac::run::is_directory(tmp.path()));
    CHECK(!hsac::run::is_directory(tmp.path() + "/f"));
    CHECK(!hsac::run::is_directory(tmp.path() + "/missing"));
}
