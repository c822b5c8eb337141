#include "run/checkpoint.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "nn/blob.h"
#include "run/files.h"
#include "run/input_error.h"

namespace hsac::run {

namespace {

std::string numbered_path(const std::string& run_dir, std::int64_t env_steps) {
    return run_dir + "/checkpoints/ckpt-" + std::to_string(env_steps) + ".bin";
}

// the env steps in a name "ckpt-<digits>.bin", or -1
std::int64_t numbered_steps(const std::string& name) {
    const std::string head = "ckpt-", tail = ".bin";
    if (name.size() <= head.size() + tail.size() || name.rfind(head, 0) != 0 ||
        name.compare(name.size() - tail.size(), tail.size(), tail) != 0)
        return -1;
    const std::string digits = name.substr(head.size(), name.size() - head.size() - tail.size());
    if (digits.size() > 18 || digits.find_first_not_of("0123456789") != std::string::npos) return -1;
    return std::stoll(digits);
}

}  // namespace

std::string checkpoint_encode(const Checkpoint& ckpt) {
    nn::BlobWriter w(kCheckpointMagic, kCheckpointVersion);
    w.put_string(ckpt.config_json);
    w.put_string(ckpt.trainer_state);
    return w.finish();
}

std::string checkpoint_encode_with(std::string_view config_json,
                                   const std::function<void(nn::BlobWriter&)>& put_state) {
    nn::BlobWriter w(kCheckpointMagic, kCheckpointVersion);
    w.put_string(config_json);
    put_state(w);
    return w.finish();
}

Checkpoint checkpoint_decode(std::string_view blob, const std::string& what) {
    try {
        nn::BlobReader rd(blob, kCheckpointMagic, kCheckpointVersion, what);
        Checkpoint c;
        c.config_json = rd.get_string();
        c.trainer_state = rd.get_string();
        rd.expect_end();
        return c;
    } catch (const std::runtime_error& e) {
        // the blob reader names what is wrong (magic, version, checksum, truncation) and `what`
        throw InputError(e.what());
    }
}

Checkpoint checkpoint_read(const std::string& path) {
    std::string blob;
    try {
        blob = read_file(path, kCheckpointMaxBytes);
    } catch (const std::runtime_error& e) {
        throw InputError(e.what());
    }
    return checkpoint_decode(blob, "checkpoint '" + path + "'");
}

void checkpoint_clean_stale(const std::string& run_dir) {
    remove_stale_temporaries(run_dir);
    remove_stale_temporaries(run_dir + "/checkpoints");
}

std::string checkpoint_latest_path(const std::string& run_dir) {
    return run_dir + "/checkpoints/latest.bin";
}

void checkpoint_write(const std::string& run_dir, std::string_view blob, std::int64_t env_steps) {
    make_dirs(run_dir + "/checkpoints");
    // the numbered file first: a crash between the two leaves latest.bin at the previous checkpoint,
    // which is still whole
    const std::string numbered = numbered_path(run_dir, env_steps);
    atomic_write(numbered, blob);
    // latest.bin as a second name of the numbered file: neither is ever changed in place (a new
    // checkpoint is a new file, renamed over the old name), so sharing the bytes is safe, and a
    // 100 MB checkpoint is written and flushed once instead of twice
    if (!atomic_link(numbered, checkpoint_latest_path(run_dir)))
        atomic_write(checkpoint_latest_path(run_dir), blob);
    const std::vector<std::int64_t> all = checkpoint_list(run_dir);
    for (std::size_t k = 0; k + kCheckpointsKept < all.size(); k++)
        std::remove(numbered_path(run_dir, all[k]).c_str());
}

std::vector<std::int64_t> checkpoint_list(const std::string& run_dir) {
    std::vector<std::int64_t> steps;
    std::error_code ec;
    for (std::filesystem::directory_iterator it(run_dir + "/checkpoints", ec), end; !ec && it != end;
         it.increment(ec)) {
        const std::int64_t s = numbered_steps(it->path().filename().string());
        if (s >= 0) steps.push_back(s);
    }
    std::sort(steps.begin(), steps.end());
    return steps;
}

}  // namespace hsac::run
