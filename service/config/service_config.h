// Configuration of `goniobias serve`: one JSON file (all keys optional, defaults below), then
// command-line flags override single keys. The file is validated as a whole: every unknown key,
// wrong type and out-of-range value is reported in one message (docs/style.md "Errors").
// Example with every key: deploy/config/goniobias.json. Reference: docs/service.md.
#pragma once

#include <cstdint>
#include <string>

#include "config/security.h"
#include "config/station.h"
#include "goniobias/core/channel_estimator.h"
#include "goniobias/core/pointing_model.h"
#include "goniobias/core/two_sensor.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

struct TopicNames {
  std::string samples = "AngleSamples";
  std::string batches = "AngleSampleBatches";
  std::string estimates = "BiasEstimates";
  std::string channel_status = "ChannelStatus";
  std::string service_status = "ServiceStatus";
  std::string sensor_estimates = "SensorBiasEstimates";
  std::string pass_estimates = "PassBiasEstimates";
  std::string corrected_samples = "CorrectedAngleSamples";
};

struct DdsConfig {
  int domain_id = 0;     // 0..232
  std::string qos_file;  // XML profiles; "" = built-in default path
  std::string participant_profile = "goniobias_udp_loopback";
  // Key of the ServiceStatus topic (and the participant name). "" = "goniobias", or
  // "goniobias-<k>-of-<n>" when sharded (resolved by ResolveServiceName).
  std::string service_name;
  std::uint32_t sample_history_depth = 64;  // reader KEEP_LAST depth per channel
  // 0: the input reader is BEST_EFFORT + VOLATILE (any publisher matches; an outage loses what
  // was sent meanwhile). N > 0: RELIABLE + TRANSIENT_LOCAL, so that publishers keeping their last
  // N samples per channel (or fewer) refill the outage of a restart; only such publishers match.
  std::uint32_t refill_history_depth = 0;
  TopicNames topics;
};

// Sharding across instances: instance `index` of `count` processes exactly the channels with
// ShardOfChannel(channel_id, count) == index (service/shard/shard_filter.h); the others are counted
// as samples_other_shard and get no state. count = 1: every channel.
struct ShardConfig {
  std::uint32_t index = 0;  // 0 <= index < count
  std::uint32_t count = 1;  // >= 1
};

// Default: SHARED estimate and status writers, which any consumer with default QoS matches.
// Hot standby (docs/deploy.md "Standby pair") turns `exclusive` on: the writers are then
// EXCLUSIVE owners with `strength`, readers take each channel from the strongest writer that is
// alive, and every consumer must request EXCLUSIVE too (docs/service.md).
struct OwnershipConfig {
  bool exclusive = false;                   // true: EXCLUSIVE writers (then readers too)
  std::uint32_t strength = 0;               // higher wins; primary > standby
  std::int64_t liveliness_lease_ms = 1000;  // AUTOMATIC; a dead owner is replaced after this
  // > 0: a channel's estimates are held back until its window is full (window_samples) or spans
  // this much sample time, so a restarted primary takes over only with a full window (the
  // standby keeps the channel meanwhile). 0 = publish from the first estimate.
  std::int64_t warmup_ms = 0;
};

// Window checkpoints (docs/service.md, "Restarts"): the channels' windows written to
// dir/windows.ckpt every interval_s and at the drain, read back at start, so that a restarted
// service estimates from full windows at once. Empty dir = off.
struct CheckpointConfig {
  std::string dir;
  std::int64_t interval_s = 60;  // 0 = only at the drain (SIGTERM)
};

// Passes of each channel (docs/sensors.md): split at a gap in sample time (and at manoeuvres),
// each estimated as a whole, as `goniobias estimate` does with the same keys.
struct PassesConfig {
  bool enabled = true;
  double gap_s = 60.0;  // a larger step in sample time starts a new pass (--pass-gap-s offline)
  // A pass also ends after this long without a sample (wall clock); 0 = gap_s.
  std::int64_t idle_timeout_ms = 0;
  // Memory bound of one pass (even, >= 64): every channel reserves this many bins (44 B each)
  // when its first sample arrives. 512 (22 KiB per channel) keeps 10,000 channels inside the
  // default memory budget; `goniobias estimate` bins at 2048, so passes of more than 512 samples
  // give the offline numbers exactly only with 2048 here (docs/sensors.md).
  std::uint32_t max_pass_bins = 512;
  bool split_manoeuvres = true;
};

// Sensors: which channels share a bias, and how their passes combine (core/sensor_estimate.h).
struct SensorsConfig {
  // channel_id -> sensor_id; a channel not named takes the part of its id before the first '/'.
  // Shards and workers follow it.
  core::SensorMap map;
  double process_noise_rad2_per_s = 0.0;  // random walk of S_beta across passes; 0 = constant
  double pass_false_alarm = 1e-3;
  double consistency_false_alarm = 1e-3;
  // Each sensor's pointing model (docs/sensors.md "Pointing model"): the terms fitted and the
  // candidates a likelihood-ratio test may add; s_beta alone fits nothing beyond the combination.
  core::PointingTermSet pointing_terms = {core::PointingTerm::kSBeta};
  core::PointingTermSet pointing_candidates;
};

// Compensated angles (docs/service.md): every accepted sample republished on CorrectedAngleSamples
// with beta - S_beta of its sensor (else of its channel's latest ok estimate).
struct CompensationConfig {
  bool enabled = false;
};

// The sensor store (service/store, docs/sensors.md "Store"): passes and sensor states in
// <dir>/goniobias.sqlite3, reloaded and republished at start. "" = off (nothing persists: a test
// or a throw-away run needs no writable directory); a station sets it to a persistent volume.
struct StoreConfig {
  std::string dir;
};

// The station (docs/two_sensor.md "Live"): with passes on and at least one sensor here, the
// closed passes of channels of these sensors go to the joint-track stage, which fits two
// sensors' overlapping passes of one target (core::EstimateTwoSensor) and publishes both biases
// of both sensors. No sensors = off.
struct StationConfig {
  StationSensors sensors;  // the same keys as the station file (config/station.h)
  core::TrajectoryModel joint_model = core::TrajectoryModel::kConstantVelocity;
  bool estimate_clock_offset = false;
  // Raw samples kept per open pass of a station channel for the joint fit (16 B... see
  // EstimatedMemoryBytes); beyond this the pass stops recording and is not joint-fitted.
  std::uint32_t max_pass_samples = 8192;
};

struct ServiceConfig {
  DdsConfig dds;
  ShardConfig shard;
  OwnershipConfig ownership;
  // "security": the six files of the secure profile (docs/security.md); none set: plain DDS.
  SecurityOptions security;
  std::uint32_t workers = 0;           // 0 = hardware concurrency
  std::size_t queue_capacity = 65536;  // per worker
  // What the windows, queues and reader history may take together (EstimatedMemoryBytes); a
  // config needing more is refused at start rather than dying under a container's memory limit.
  std::uint64_t memory_budget_mb = 1024;
  std::uint32_t max_channels = 1024;
  // A channel without a sample for this long gives its slot back (final estimate and status
  // stay published; counted channels_expired). 10 min: far beyond a pause within a pass (the
  // window restarts if the channel comes back) and beyond stale_after + a status period (its
  // stale status is out before the slot goes), short enough that a flood of one-off ids is gone
  // within minutes. 0 = never (a fixed channel set whose windows must survive long gaps).
  std::int64_t channel_expiry_s = 600;
  // A sensor may hold at most this many slots (0 = no quota): one misbehaving source then cannot
  // take every slot.
  std::uint32_t max_channels_per_sensor = 0;
  // Overload: a worker whose queue holds at least this many messages defers due estimates (their
  // cadence stretches, counted estimates_deferred) to drain samples first; 0 = queue_capacity/16.
  std::uint64_t estimate_defer_depth = 0;
  // While deferring, one estimate still runs per this many messages, so none waits forever.
  std::uint32_t estimate_forced_every = 16384;
  std::int64_t estimate_period_ms = 1000;  // wall-clock cadence for channels with news
  std::int64_t status_period_ms = 1000;    // ChannelStatus / ServiceStatus cadence
  std::int64_t stale_after_ms = 5000;      // no sample for longer: stale
  // A sample stamped further ahead of the receive clock is refused time_in_future (0 = off).
  std::int64_t max_future_skew_ms = 10000;
  // Consecutive time_backwards refusals, in order among themselves, that restart a channel's
  // window on the new timeline (0 = never).
  std::uint32_t timeline_reset_after = 16;
  core::ChannelConfig channel;  // window, cadence, default sigmas, max bias
  PassesConfig passes;
  SensorsConfig sensors;
  CheckpointConfig checkpoint;
  CompensationConfig compensation;
  StoreConfig store;
  StationConfig station;
  int http_port = 0;  // 0 = no HTTP endpoint
  std::string http_address = "127.0.0.1";
  std::string log_level = "info";             // trace debug info warn error critical off
  std::string fastdds_log_level = "warning";  // error warning info
};

// Parses a JSON document (the whole file) over the defaults. On any problem returns false and
// writes every problem, one per line, to *errors. Never throws.
bool ParseServiceConfig(const std::string& json_text, ServiceConfig* config, std::string* errors);

// Cross-field validation after flag overrides; same contract.
bool ValidateServiceConfig(const ServiceConfig& config, std::string* errors);

// A sensor map file's text, {"CHANNEL_ID": "SENSOR_ID", ...} (the format of `goniobias estimate
// --sensor-map`), into *map. On a problem returns false with what and where in *error.
bool ParseSensorMap(const std::string& json_text, core::SensorMap* map, std::string* error);

// Reads and parses a file; on failure throws std::runtime_error with all problems (edge only).
ServiceConfig LoadServiceConfigFile(const std::string& path);

// "goniobias", or "goniobias-<k>-of-<n>" when sharded, unless dds.service_name is set.
std::string ResolveServiceName(const ServiceConfig& config);

// Heap the config commits the service to once every channel slot is in use, in bytes: the
// windows (max_channels x window_samples x 40 B), each worker's estimation scratch for one full
// window (about 220 B per sample: a copy of the window, the fit's workspace, the triples), the
// worker queues (56 B per message) and the reader history (max_channels x sample_history_depth,
// about 128 B per sample with its id). An upper estimate, checked against memory_budget_mb.
std::uint64_t EstimatedMemoryBytes(const ServiceConfig& config);

// The pool options implied by a validated config (workers resolved).
PoolOptions ToPoolOptions(const ServiceConfig& config);

// The whole effective configuration as JSON (logged at startup, `serve --print-config`).
std::string ToJson(const ServiceConfig& config);

}  // namespace goniobias::service
