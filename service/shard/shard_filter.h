// Channel sharding across service instances: instance k of n processes exactly the channels with
// ShardOfChannel(channel_id, n) == k, so n instances on one DDS domain split the channels without
// coordination (every process computes the same mapping from the id alone).
//
// Shards follow sensors: the hash is taken over the channel's sensor id (core/sensor_id.h: the
// part before the first '/', or an explicit map), so one instance owns every channel of a sensor
// and the sensor's passes meet in one place (docs/sensors.md). An id without '/' is its own sensor
// and keeps the shard it always had.
//
// Why not a DDS ContentFilteredTopic: Fast DDS 2.9's SQL filter grammar has comparisons, LIKE and
// MATCH on fields, but no hash or modulo of a string, so "hash(channel_id) % n == k" cannot be
// written as a filter expression. The equivalent is this check in the ingest thread, before the
// channel registry: a sample of another shard is counted (samples_other_shard) and dropped before
// any channel state exists for it. The cost is that every instance still receives and
// deserialises every sample (DDS delivers the whole topic); see docs/service.md "Sharding".
//
// The shard hash is FNV-1a 64 (service/pool/channel_hash.h, the same bytes the pool hashes) passed
// through the murmur3 fmix64 finaliser. The finaliser decorrelates shards from workers: inside an
// instance the worker is ShardOf(Fnv1a64(id), workers), and with the same function for shards,
// every channel of shard k would land on worker k mod workers whenever the two counts share a
// factor (3 shards x 3 workers: one busy worker per instance).
#pragma once

#include <atomic>
#include <cstdint>
#include <string_view>

#include "goniobias/core/sensor_id.h"
#include "pool/channel_hash.h"
#include "pool/channel_registry.h"

namespace goniobias::service {

// murmur3 fmix64: a bijective avalanche mix of 64 bits. constexpr, never allocates.
constexpr std::uint64_t Fmix64(std::uint64_t h) {
  h ^= h >> 33;
  h *= 0xff51afd7ed558ccdULL;
  h ^= h >> 33;
  h *= 0xc4ceb9fe1a85ec53ULL;
  h ^= h >> 33;
  return h;
}

// Shard in [0, shard_count) of a sensor id; shard_count >= 1. Stable across processes, runs and
// platforms (bytes of the id only). Thread-safe, never allocates.
constexpr std::uint32_t ShardOfSensor(std::string_view sensor_id, std::uint32_t shard_count) {
  return ShardOf(Fmix64(Fnv1a64(sensor_id)), shard_count);
}

// Shard of a channel: that of its sensor by the default rule (core::DefaultSensorId).
constexpr std::uint32_t ShardOfChannel(std::string_view channel_id, std::uint32_t shard_count) {
  return ShardOfSensor(core::DefaultSensorId(channel_id), shard_count);
}

// Shard of a channel whose sensor an explicit map may name (core::SensorIdOf).
inline std::uint32_t ShardOfChannel(std::string_view channel_id, const core::SensorMap& map,
                                    std::uint32_t shard_count) {
  return ShardOfSensor(core::SensorIdOf(channel_id, map), shard_count);
}

// The ingest thread's shard check. Owns() is called by ONE thread (the ingest thread, the single
// writer of the counter); other_shard_samples() by any thread (relaxed: a total for /metrics).
class ShardFilter {
 public:
  // Preconditions (validated config): count >= 1, index < count.
  // `sensor_map` (optional, must outlive the filter): explicit channel -> sensor assignments.
  ShardFilter(std::uint32_t index, std::uint32_t count, const core::SensorMap* sensor_map = nullptr)
      : index_(index), count_(count), sensor_map_(sensor_map) {}

  // True when this instance owns `channel_id` (its sensor's shard); otherwise counts `samples`
  // other-shard samples.
  // A bounded id (<= kMaxChannelIdLength bytes) is hashed in place: no allocation, no lock. An
  // invalid id (empty, or longer than the bound) belongs to no shard: every instance passes it
  // on, so that the pool refuses and counts it (invalid_channel_id) wherever it arrives.
  bool Owns(std::string_view channel_id, std::uint64_t samples = 1) {
    if (count_ == 1 || channel_id.empty() || channel_id.size() > kMaxChannelIdLength) return true;
    const std::uint32_t shard = sensor_map_ != nullptr
                                    ? ShardOfChannel(channel_id, *sensor_map_, count_)
                                    : ShardOfChannel(channel_id, count_);
    if (shard == index_) return true;
    other_shard_.store(other_shard_.load(std::memory_order_relaxed) + samples,
                       std::memory_order_relaxed);  // single writer
    return false;
  }

  std::uint32_t index() const { return index_; }
  std::uint32_t count() const { return count_; }
  std::uint64_t other_shard_samples() const { return other_shard_.load(std::memory_order_relaxed); }

 private:
  std::uint32_t index_;
  std::uint32_t count_;
  const core::SensorMap* sensor_map_;
  std::atomic<std::uint64_t> other_shard_{0};
};

}  // namespace goniobias::service
