// Checkpoints of the channels' windows, so that a restarted service estimates from full windows
// at once instead of waiting for window_samples new samples per channel (docs/service.md,
// "Restarts"). One file holds every channel of one service instance; it is written whole to a
// temporary file and renamed over the previous one, so a crash mid-write leaves the old file.
//
// Format (little-endian, version 1): the magic "GBWINDOWS1\n" (11 bytes), u32 channel count,
// then per channel: u16 id length, the id's bytes, u64 last accepted seq, u8 flags (bit 0: the
// seq is valid), u32 sample count, then per sample i64 t_ns, f64 beta_rad, alpha_rad,
// sigma_beta_rad, sigma_alpha_rad, u8 sigma-defaulted; the file ends with the u64 FNV-1a hash of
// every byte before it. A file that does not parse whole, or whose hash does not match, is
// refused as a whole with the offset where it failed: a half-read checkpoint could put one
// channel's samples into another's window.
// No Fast DDS, no JSON, no logging here: the caller reports.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "goniobias/core/types.h"

namespace goniobias::service {

struct ChannelCheckpoint {
  std::string channel_id;
  std::uint64_t last_seq = 0;
  bool has_seq = false;
  std::vector<core::Sample> window;           // oldest first, as the estimator stores them
  std::vector<std::uint8_t> sigma_defaulted;  // per sample (same size as window)
};

struct CheckpointReadResult {
  std::vector<ChannelCheckpoint> channels;
  std::string error;  // empty: read whole; else what was wrong and at which byte offset
};

// Serialises `channels` (the format above). Never fails; allocates the buffer.
std::string EncodeCheckpoint(const std::vector<ChannelCheckpoint>& channels);

// Parses EncodeCheckpoint's output; on any defect returns no channel and the error.
CheckpointReadResult DecodeCheckpoint(const std::string& bytes);

// Writes `path` atomically (path + ".tmp", fsync, rename). Returns "" or the error (with the
// path and the system's message).
std::string WriteCheckpointFile(const std::string& path,
                                const std::vector<ChannelCheckpoint>& channels);

// Reads `path`. A missing file is not an error (no channels, error empty, *missing = true).
CheckpointReadResult ReadCheckpointFile(const std::string& path, bool* missing);

}  // namespace goniobias::service
