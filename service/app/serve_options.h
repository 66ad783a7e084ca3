// `serve`'s command line and how it maps onto the configuration and the DDS endpoints: every
// flag overrides one config key (docs/service.md "Configuration"); the config file is validated
// as a whole.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <optional>
#include <string>

#include "config/service_config.h"
#include "dds/estimate_publisher.h"
#include "dds/participant.h"
#include "dds/sample_ingest.h"

namespace goniobias::service {

struct ServeFlags {
  std::string config_file;
  std::optional<int> domain;
  std::optional<std::string> profile, qos_file, log_level;
  std::optional<std::uint32_t> workers, max_channels, max_channels_per_sensor;
  std::optional<std::int64_t> channel_expiry_s;
  std::optional<std::string> checkpoint_dir;
  std::optional<std::size_t> queue_capacity;
  std::optional<int> http_port;
  std::optional<std::int64_t> estimate_period_ms, status_period_ms;
  std::optional<std::uint32_t> recompute_every_samples;
  std::optional<std::uint32_t> shard_index, shard_count, ownership_strength;
  std::optional<std::string> service_name;
  std::optional<std::int64_t> liveliness_lease_ms, warmup_ms;
  SecurityOptions security;  // set fields override the config's "security" keys
  double max_runtime_s = 0.0;
  bool print_config = false;
  bool exclusive_ownership = false;  // true sets ownership.exclusive; false leaves the config's
  // Passes and sensors (passes.*, sensors.*).
  std::optional<double> pass_gap_s, sensor_process_noise_rad2_per_s;
  std::optional<std::string> pointing_terms, pointing_candidates;  // sensors.pointing_*
  std::optional<std::int64_t> pass_idle_timeout_ms;
  std::optional<bool> passes;
  std::optional<bool> compensation;      // compensation.enabled
  std::string sensor_map_file;           // merged over sensors.map (the file's entries win)
  std::optional<std::string> store_dir;  // store.dir
};

// Declares every flag of `serve` on `cmd`, writing into `*flags` (which must outlive parsing).
void AddServeFlags(CLI::App* cmd, ServeFlags* flags);

// The config file (if any) with the flags applied, validated, service name resolved. Throws
// std::runtime_error listing every problem.
ServiceConfig ResolveServeConfig(const ServeFlags& flags);

ParticipantOptions ParticipantOptionsFor(const ServiceConfig& cfg);
SampleIngestOptions SampleIngestOptionsFor(const ServiceConfig& cfg);
EstimatePublisherOptions EstimatePublisherOptionsFor(const ServiceConfig& cfg);

}  // namespace goniobias::service
