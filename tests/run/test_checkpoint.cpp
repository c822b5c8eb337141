#include <string>
#include <vector>

#include "nn/blob.h"
#include "run/checkpoint.h"
#include "run/files.h"
#include "run/input_error.h"
#include "tests/support/catch.h"
#include "tests/support/temp_dir.h"

#include <sys/stat.h>

namespace hr = hsac::run;

namespace {

// a trainer state with every byte value, so nothing is text-mangled on the way
std::string binary_state() {
    std::string s;
    for (int k = 0; k < 1000; k++) s.push_back(static_cast<char>(k * 37 % 256));
    return s;
}

}  // namespace

TEST_CASE("a checkpoint round-trips its configuration and trainer state", "[run][checkpoint]") {
    const hsac::tests::TempDir tmp;
    const hr::Checkpoint c{R"({"env":"x","preset":"default"})", binary_state()};
    const std::string blob = hr::checkpoint_encode(c);
    const hr::Checkpoint back = hr::checkpoint_decode(blob, "mem");
    CHECK(back.config_json == c.config_json);
    CHECK(back.trainer_state == c.trainer_state);
    // the file layout is rl/blob.h's: the magic, then the version
    hsac::nn::BlobReader rd(blob, hr::kCheckpointMagic, hr::kCheckpointVersion, "t");
    CHECK(rd.version() == 1);
    hr::atomic_write(tmp / "c.bin", blob);
    CHECK(hr::checkpoint_read(tmp / "c.bin").trainer_state == c.trainer_state);
}

TEST_CASE("damaged, truncated and foreign checkpoint files are refused by name", "[run][checkpoint]") {
    const hsac::tests::TempDir tmp;
    const std::string blob = hr::checkpoint_encode({"{}", binary_state()});
    const std::string path = tmp / "ckpt.bin";
    auto refused = [&](const std::string& bytes) {
        hr::atomic_write(path, bytes);
        try {
            hr::checkpoint_read(path);
        } catch (const hr::InputError& e) {
            return std::string(e.what());
        }
        return std::string("accepted");
    };
    std::string flipped = blob;
    flipped[blob.size() / 2] ^= 0x10;
    const std::string damaged = refused(flipped);
    CHECK_THAT(damaged, Catch::Contains(path) && Catch::Contains("checksum mismatch"));
    const std::string truncated = refused(blob.substr(0, blob.size() - 100));
    CHECK_THAT(truncated,
               Catch::Contains(path) && Catch::Contains("checksum mismatch (corrupted or truncated)"));
    CHECK_THAT(refused(blob.substr(0, 5)), Catch::Contains(path) && Catch::Contains("truncated"));
    CHECK_THAT(refused(std::string(100, 'x')), Catch::Contains(path) && Catch::Contains("wrong magic"));
    hsac::nn::BlobWriter other("hsac-learner", 1);
    other.put_string("{}");
    CHECK_THAT(refused(other.finish()), Catch::Contains("not a hsac-checkpoint file (wrong magic)"));
    // a later format version than this build reads: named as such
    hsac::nn::BlobWriter newer(hr::kCheckpointMagic, hr::kCheckpointVersion + 1);
    newer.put_string("{}");
    newer.put_string("s");
    CHECK_THAT(refused(newer.finish()), Catch::Contains("format version 2 is not supported"));
    // a valid blob with bytes after the two fields
    hsac::nn::BlobWriter longer(hr::kCheckpointMagic, hr::kCheckpointVersion);
    longer.put_string("{}");
    longer.put_string("s");
    longer.put<int>(7);
    CHECK_THAT(refused(longer.finish()), Catch::Contains("unexpected trailing bytes"));
    CHECK_THROWS_WITH(hr::checkpoint_read(tmp / "missing.bin"),
                      Catch::Contains("cannot open") && Catch::Contains("missing.bin"));
    CHECK_THROWS_AS(hr::checkpoint_read(tmp / "missing.bin"), hr::InputError);
}

TEST_CASE("checkpoint_write keeps latest.bin and the three newest numbered checkpoints",
          "[run][checkpoint]") {
    const hsac::tests::TempDir tmp;
    const std::string dir = tmp / "run";
    // a resumed run: numbered checkpoints of an earlier part are already there
    hr::make_dirs(dir + "/checkpoints");
    hr::atomic_write(dir + "/checkpoints/ckpt-100.bin", "old");
    hr::atomic_write(dir + "/checkpoints/ckpt-notanumber.bin", "keep");
    for (std::int64_t steps : {200, 300, 1000, 1200}) {
        const std::string blob = hr::checkpoint_encode({"{}", std::to_string(steps)});
        hr::checkpoint_write(dir, blob, steps);
        CHECK(hr::read_file(hr::checkpoint_latest_path(dir)) == blob);
        CHECK(hr::read_file(dir + "/checkpoints/ckpt-" + std::to_string(steps) + ".bin") == blob);
    }
    // numerically newest, not by name (ckpt-300 sorts after ckpt-1200 as text)
    CHECK(hr::checkpoint_list(dir) == std::vector<std::int64_t>{300, 1000, 1200});
    CHECK(hr::path_exists(dir + "/checkpoints/ckpt-notanumber.bin"));
    CHECK(hr::checkpoint_read(hr::checkpoint_latest_path(dir)).trainer_state == "1200");
    CHECK(hr::checkpoint_list(tmp / "nothing").empty());

    // latest.bin is the newest numbered file under a second name (written once)

    struct stat sl {
    }, sn{};

    REQUIRE(::stat(hr::checkpoint_latest_path(dir).c_str(), &sl) == 0);
    REQUIRE(::stat((dir + "/checkpoints/ckpt-1200.bin").c_str(), &sn) == 0);
    CHECK(sl.st_ino == sn.st_ino);
}

TEST_CASE("checkpoint_encode_with writes the bytes of checkpoint_encode", "[run][checkpoint]") {
    hsac::nn::BlobWriter state("hsac-trainer", 6);
    state.put_array(std::vector<float>(1000, 0.25f).data(), 1000);
    const std::string bytes = state.finish();
    const std::string with = hr::checkpoint_encode_with(R"({"env":"x"})", [](hsac::nn::BlobWriter& w) {
        const std::size_t mark = w.begin_blob("hsac-trainer", 6);
        w.put_array(std::vector<float>(1000, 0.25f).data(), 1000);
        w.end_blob(mark);
    });
    CHECK(with == hr::checkpoint_encode({R"({"env":"x"})", bytes}));
    CHECK(hr::checkpoint_decode(with, "c").trainer_state == bytes);
}
