// Validation of the service config as a whole (service_config.h): the checks across keys, and
// the memory the configuration needs (EstimatedMemoryBytes) against its budget.
#include <iterator>
#include <string>
#include <vector>

#include "config/service_config.h"
#include "config/service_config_internal.h"

namespace goniobias::service {
namespace config_internal {
namespace {

constexpr std::uint32_t kMaxShards = 4096;
constexpr std::uint64_t kMiB = 1024 * 1024;

bool IsLogLevel(const std::string& s) {
  return s == "trace" || s == "debug" || s == "info" || s == "warn" || s == "error" ||
         s == "critical" || s == "off";
}

}  // namespace

void Validate(const ServiceConfig& c, std::vector<std::string>* errors) {
  if (const auto valid = core::Validate(c.channel); !valid) {
    for (const core::ConfigProblem& p : valid.error()) {
      errors->push_back("estimator." + std::string(p.field) + ": " + std::string(p.message));
    }
  }
  if (c.dds.domain_id < 0 || c.dds.domain_id > 232) errors->push_back("dds.domain_id: 0..232");
  if (!IsLogLevel(c.log_level))
    errors->push_back("log.level: one of trace debug info warn error critical off");
  if (c.fastdds_log_level != "error" && c.fastdds_log_level != "warning" &&
      c.fastdds_log_level != "info") {
    errors->push_back("log.fastdds_level: one of error warning info");
  }
  const auto& t = c.dds.topics;
  const std::string names[] = {t.samples,        t.batches,        t.estimates,
                               t.channel_status, t.service_status, t.corrected_samples};
  constexpr std::size_t kNames = std::size(names);
  for (std::size_t i = 0; i < kNames; ++i) {
    if (names[i].empty()) errors->push_back("dds.topics: topic names must not be empty");
    for (std::size_t j = i + 1; j < kNames; ++j) {
      if (names[i] == names[j]) errors->push_back("dds.topics: duplicate topic name " + names[i]);
    }
  }
  const std::uint64_t need_bytes = EstimatedMemoryBytes(c);
  if (need_bytes > c.memory_budget_mb * kMiB) {
    errors->push_back(
        "pool.memory_budget_mb: this config needs about " + std::to_string(need_bytes / kMiB) +
        " MiB (max_channels " + std::to_string(c.max_channels) + " x window_samples " +
        std::to_string(c.channel.window_samples) + " x 40 B, plus per-worker scratch, queues and " +
        "reader history), above the budget of " + std::to_string(c.memory_budget_mb) +
        " MiB: lower estimator.window_samples or pool.max_channels, or raise the budget");
  }
  if (c.channel_expiry_s > 0 &&
      c.channel_expiry_s * 1000 <= c.stale_after_ms + c.status_period_ms) {
    errors->push_back("pool.channel_expiry_s: " + std::to_string(c.channel_expiry_s) +
                      " s must exceed status.stale_after_ms + status.period_ms (" +
                      std::to_string(c.stale_after_ms + c.status_period_ms) +
                      " ms), so that a channel's stale status is published before its slot is "
                      "freed; 0 = never expire");
  }
  if (c.estimate_defer_depth >= c.queue_capacity) {
    errors->push_back("pool.estimate_defer_depth: " + std::to_string(c.estimate_defer_depth) +
                      " must be below pool.queue_capacity (" + std::to_string(c.queue_capacity) +
                      "): estimates would be deferred only once samples overflow; 0 = "
                      "queue_capacity / 16");
  }
  if (c.max_channels_per_sensor > c.max_channels) {
    errors->push_back("pool.max_channels_per_sensor: " + std::to_string(c.max_channels_per_sensor) +
                      " exceeds pool.max_channels (" + std::to_string(c.max_channels) +
                      "); 0 = no quota");
  }
  for (const auto& [sensor, position] : c.station.sensors) {
    if (sensor.size() > kMaxChannelIdLength) {
      errors->push_back("station.sensors." + sensor + ": a sensor id has at most " +
                        std::to_string(kMaxChannelIdLength) + " bytes");
    }
  }
  if (c.station.sensors.size() == 1) {
    errors->push_back("station.sensors: one sensor (\"" + c.station.sensors.begin()->first +
                      "\") cannot form a joint track; name at least two, or none to turn the "
                      "joint fit off");
  }
  if (!c.station.sensors.empty() && !c.passes.enabled) {
    errors->push_back(
        "station.sensors: the joint fit works on closed passes: needs passes.enabled = true");
  }
  if (c.dds.service_name.size() > 64) errors->push_back("dds.service_name: at most 64 characters");
  if (c.passes.max_pass_bins < 64 || c.passes.max_pass_bins % 2 != 0) {
    errors->push_back("passes.max_pass_bins: must be even and >= 64, got " +
                      std::to_string(c.passes.max_pass_bins));
  }
  if (!(c.passes.gap_s > 0.0 && c.passes.gap_s <= 1e7)) {
    errors->push_back("passes.gap_s: must be in (0, 1e7]");
  }
  for (const auto& [channel, sensor] : c.sensors.map) {
    if (channel.empty() || channel.size() > kMaxChannelIdLength || sensor.empty() ||
        sensor.size() > kMaxChannelIdLength) {
      errors->push_back("sensors.map." + channel + ": channel and sensor ids must have 1 to " +
                        std::to_string(kMaxChannelIdLength) + " bytes");
    }
  }
  if (c.shard.count < 1 || c.shard.count > kMaxShards) {
    errors->push_back("shard.count: must be in [1, " + std::to_string(kMaxShards) + "], got " +
                      std::to_string(c.shard.count));
  } else if (c.shard.index >= c.shard.count) {
    errors->push_back("shard.index: must be in [0, shard.count - 1] = [0, " +
                      std::to_string(c.shard.count - 1) + "], got " +
                      std::to_string(c.shard.index));
  }
  if (c.ownership.liveliness_lease_ms < 100 || c.ownership.liveliness_lease_ms > kMaxMs) {
    errors->push_back("ownership.liveliness_lease_ms: must be in [100, " + std::to_string(kMaxMs) +
                      "]");
  }
  if (c.ownership.warmup_ms < 0 || c.ownership.warmup_ms > kMaxMs) {
    errors->push_back("ownership.warmup_ms: must be in [0, " + std::to_string(kMaxMs) + "]");
  }
  for (std::string& p : ValidateSecurity(c.security, "security.")) errors->push_back(std::move(p));
  if (!c.ownership.exclusive && c.ownership.strength != 0) {
    errors->push_back(
        "ownership.strength: only meaningful with ownership.exclusive = true (serve "
        "--exclusive-ownership)");
  }
}

}  // namespace config_internal

bool ValidateServiceConfig(const ServiceConfig& config, std::string* errors) {
  std::vector<std::string> errs;
  config_internal::Validate(config, &errs);
  if (errs.empty()) return true;
  *errors = config_internal::Join(errs);
  return false;
}

std::uint64_t EstimatedMemoryBytes(const ServiceConfig& c) {
  constexpr std::uint64_t kRingBytesPerSample = sizeof(core::Sample);
  constexpr std::uint64_t kScratchBytesPerSample = 220;
  constexpr std::uint64_t kQueueBytesPerMessage = 56;
  constexpr std::uint64_t kHistoryBytesPerSample = 128;
  // A pass tracker reserves its bins up front (pass.h).
  constexpr std::uint64_t kPassBytesPerBin = core::PassTracker::kHeapBytesPerBin;
  const std::uint64_t window = c.channel.window_samples;
  const std::uint64_t workers = ToPoolOptions(c).workers;
  return c.max_channels * window * kRingBytesPerSample +
         workers * (window * kScratchBytesPerSample + c.queue_capacity * kQueueBytesPerMessage) +
         std::uint64_t{c.max_channels} * c.dds.sample_history_depth * kHistoryBytesPerSample +
         (c.passes.enabled
              ? std::uint64_t{c.max_channels} * c.passes.max_pass_bins * kPassBytesPerBin
              : 0) +
         // Joint tracks: every station channel's open pass keeps up to max_pass_samples raw
         // samples, and the stage holds copies of recent closed passes (as many again, bounded
         // by JointTrackStage's per-target limit): counted twice, for all channel slots.
         (c.passes.enabled && !c.station.sensors.empty()
              ? 2 * std::uint64_t{c.max_channels} * c.station.max_pass_samples *
                    sizeof(core::Sample)
              : 0) +
         // A checkpoint holds a copy of every window and its encoded file at once (41 B per
         // sample each) while it is written.
         (c.checkpoint.dir.empty() ? 0 : 2 * c.max_channels * window * (kRingBytesPerSample + 1));
}

}  // namespace goniobias::service
