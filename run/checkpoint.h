// The checkpoint file of a run and the checkpoints/ folder that holds them. A checkpoint is a blob
// (rl/blob.h: magic "hsac-checkpoint", version, checksum) of two strings: the run's resolved
// configuration as JSON text and the trainer's state. The run library keeps both opaque, so it
// needs no apps/ type; apps/ turns the JSON back into its configuration.
//
//   DIR/checkpoints/ckpt-<env steps>.bin   the newest three, numbered by env steps
//   DIR/checkpoints/latest.bin             the newest again, a hard link to its numbered file where
//                                          the filesystem has them (what --resume and eval read)
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace hsac::nn {
class BlobWriter;  // nn/blob.h
}

namespace hsac::run {

inline constexpr char kCheckpointMagic[] = "hsac-checkpoint";
inline constexpr std::uint32_t kCheckpointVersion = 1;
inline constexpr int kCheckpointsKept = 3;  // numbered checkpoints kept beside latest.bin
// the largest checkpoint file read: apps/ refuses a replay over 8 GiB, and the networks, their Adam
// moments and the env states are far smaller than the 4 GiB of slack on top
inline constexpr std::size_t kCheckpointMaxBytes = std::size_t(12) << 30;

struct Checkpoint {
    std::string config_json;    // the resolved configuration (what config.json holds), as JSON text
    std::string trainer_state;  // rl::Trainer::save_state
};

// the checkpoint as file bytes
std::string checkpoint_encode(const Checkpoint& ckpt);

// the same bytes as checkpoint_encode({config_json, state}), where put_state writes the state as a
// string field of the writer it is given (rl::Trainer::save_state_to): a trainer state of 100 MB
// (its replay) is written once, in place, instead of being built and then copied in
std::string checkpoint_encode_with(std::string_view config_json,
                                   const std::function<void(nn::BlobWriter&)>& put_state);

// the checkpoint in blob; throws InputError naming `what` (e.g. "checkpoint 'path'") for wrong
// magic, an unsupported version, a checksum mismatch, truncation or trailing bytes
Checkpoint checkpoint_decode(std::string_view blob, const std::string& what);

// checkpoint_decode of a file; errors name the path (an unreadable file: "cannot open 'path': ...";
// a directory, a device or a file over kCheckpointMaxBytes is refused before it is read)
Checkpoint checkpoint_read(const std::string& path);

// removes what a killed writer left in DIR and DIR/checkpoints (run/files.h remove_stale_temporaries)
void checkpoint_clean_stale(const std::string& run_dir);

// DIR/checkpoints/latest.bin of a run directory
std::string checkpoint_latest_path(const std::string& run_dir);

// writes DIR/checkpoints/ckpt-<env_steps>.bin, then latest.bin (each atomically; latest.bin as a
// hard link to the numbered file, written out again only where links fail), then removes the
// numbered checkpoints older than the newest kCheckpointsKept (those of an earlier, resumed part
// included); throws std::runtime_error naming the file that could not be written
void checkpoint_write(const std::string& run_dir, std::string_view blob, std::int64_t env_steps);

// the env steps of DIR's numbered checkpoints, ascending (none: empty)
std::vector<std::int64_t> checkpoint_list(const std::string& run_dir);

}  // namespace hsac::run
