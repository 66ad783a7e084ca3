// Configuration of `goniobias serve`: one JSON file (all keys optional, defaults below), then
// command-line flags override single keys. The file is validated as a whole: every unknown key,
// wrong type and out-of-range value is reported in one message (STYLE.md "Errors").
// Example with every key: deploy/config/goniobias.json. Reference: docs/service.md.
#pragma once

#include <cstdint>
#include <string>

#include "goniobias/core/channel_estimator.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

struct TopicNames {
  std::string samples = "AngleSamples";
  std::string batches = "AngleSampleBatches";
  std::string estimates = "BiasEstimates";
  std::string channel_status = "ChannelStatus";
  std::string service_status = "ServiceStatus";
};

struct DdsConfig {
  int domain_id = 0;                              // 0..232
  std::string qos_file;                           // XML profiles; "" = built-in default path
  std::string participant_profile = "goniobias_udp_loopback";
  std::string service_name = "goniobias";         // key of the ServiceStatus topic
  std::uint32_t sample_history_depth = 64;        // reader KEEP_LAST depth per channel
  TopicNames topics;
};

struct ServiceConfig {
  DdsConfig dds;
  std::uint32_t workers = 0;                      // 0 = hardware concurrency
  std::size_t queue_capacity = 65536;             // per worker
  std::uint32_t max_channels = 1024;
  std::int64_t estimate_period_ms = 1000;         // wall-clock cadence for channels with news
  std::int64_t status_period_ms = 1000;           // ChannelStatus / ServiceStatus cadence
  std::int64_t stale_after_ms = 5000;             // no sample for longer: stale
  core::ChannelConfig channel;                    // window, cadence, default sigmas, max bias
  int http_port = 0;                              // 0 = no HTTP endpoint
  std::string http_address = "127.0.0.1";
  std::string log_level = "info";                 // trace debug info warn error critical off
  std::string fastdds_log_level = "warning";      // error warning info
};

// Parses a JSON document (the whole file) over the defaults. On any problem returns false and
// writes every problem, one per line, to *errors. Never throws.
bool ParseServiceConfig(const std::string& json_text, ServiceConfig* config, std::string* errors);

// Cross-field validation after flag overrides; same contract.
bool ValidateServiceConfig(const ServiceConfig& config, std::string* errors);

// Reads and parses a file; on failure throws std::runtime_error with all problems (edge only).
ServiceConfig LoadServiceConfigFile(const std::string& path);

// The pool options implied by a validated config (workers resolved).
PoolOptions ToPoolOptions(const ServiceConfig& config);

// The whole effective configuration as JSON (logged at startup, `serve --print-config`).
std::string ToJson(const ServiceConfig& config);

}  // namespace goniobias::service
