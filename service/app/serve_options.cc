// `serve` flags and option mapping (see serve_options.h).
#include "app/serve_options.h"

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "app/security_flags.h"
#include "common/pointing_terms.h"

namespace goniobias::service {

void AddServeFlags(CLI::App* cmd, ServeFlags* flags) {
  cmd->add_option("--config", flags->config_file, "JSON config file (deploy/config/goniobias.json)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--domain", flags->domain, "DDS domain id (0..232), overrides dds.domain_id");
  cmd->add_option("--profile", flags->profile,
                  "participant QoS profile: goniobias_udp_loopback, goniobias_udp, goniobias_shm, "
                  "goniobias_default");
  cmd->add_option("--qos-file", flags->qos_file, "XML profiles file (default deploy/qos/...)");
  cmd->add_option("--workers", flags->workers, "worker threads (0 = cores)");
  cmd->add_option("--max-channels", flags->max_channels, "channels beyond this are refused");
  cmd->add_option("--channel-expiry-s", flags->channel_expiry_s,
                  "a channel without a sample for this long frees its slot (0 = never; "
                  "pool.channel_expiry_s)");
  cmd->add_option("--checkpoint-dir", flags->checkpoint_dir,
                  "directory of the window checkpoint (windows.ckpt: written every "
                  "checkpoint.interval_s and at SIGTERM, read at start; empty = off; "
                  "checkpoint.dir)");
  cmd->add_option("--max-channels-per-sensor", flags->max_channels_per_sensor,
                  "slots one sensor may hold (0 = no quota; pool.max_channels_per_sensor)");
  cmd->add_option("--queue-capacity", flags->queue_capacity, "messages per worker queue");
  cmd->add_option("--http-port", flags->http_port, "HTTP /healthz and /metrics port (0 = off)");
  cmd->add_option("--estimate-period-ms", flags->estimate_period_ms,
                  "wall-clock re-estimation period for channels with new samples");
  cmd->add_option("--recompute-every", flags->recompute_every_samples,
                  "re-estimate every K accepted samples");
  cmd->add_option("--status-period-ms", flags->status_period_ms, "status topic period");
  cmd->add_option("--log-level", flags->log_level, "trace debug info warn error critical off");
  cmd->add_option("--shard-index", flags->shard_index,
                  "this instance's shard K in [0, N): it estimates the channels whose stable hash "
                  "maps to K (shard.index)");
  cmd->add_option("--shard-count", flags->shard_count, "number of shards N >= 1 (shard.count)");
  cmd->add_option("--service-name", flags->service_name,
                  "ServiceStatus key and participant name (dds.service_name; default goniobias, "
                  "or goniobias-K-of-N when sharded)");
  cmd->add_flag(
      "--exclusive-ownership", flags->exclusive_ownership,
      "EXCLUSIVE estimate/status writers, for a standby pair; consumers must then request "
      "EXCLUSIVE too (ownership.exclusive; default SHARED)");
  cmd->add_option("--ownership-strength", flags->ownership_strength,
                  "OWNERSHIP_STRENGTH of the estimate/status writers; the strongest live replica "
                  "of a shard is the one readers see (ownership.strength)");
  cmd->add_option("--liveliness-lease-ms", flags->liveliness_lease_ms,
                  "AUTOMATIC liveliness lease of those writers: fail-over time to a standby "
                  "(ownership.liveliness_lease_ms)");
  cmd->add_option("--warmup-ms", flags->warmup_ms,
                  "hold a channel's estimates until its window is full or spans this much sample "
                  "time (ownership.warmup_ms; 0 = off)");
  cmd->add_option("--max-runtime-s", flags->max_runtime_s,
                  "stop by itself after this long (0 = run until a signal)");
  cmd->add_flag("--print-config", flags->print_config,
                "print the effective configuration as JSON and exit");
  cmd->add_option("--passes", flags->passes,
                  "split each channel into passes and publish PassBiasEstimates and "
                  "SensorBiasEstimates (passes.enabled; true/false)");
  cmd->add_option("--pass-gap-s", flags->pass_gap_s,
                  "a step in sample time above this starts a new pass of the channel, as "
                  "`estimate --pass-gap-s` (passes.gap_s)");
  cmd->add_option("--pass-idle-timeout-ms", flags->pass_idle_timeout_ms,
                  "a channel with no sample for this long (wall clock) finishes its pass "
                  "(passes.idle_timeout_ms; 0 = the gap)");
  cmd->add_option("--sensor-map", flags->sensor_map_file,
                  "JSON file {\"CHANNEL_ID\": \"SENSOR_ID\", ...}, as `estimate --sensor-map`: "
                  "merged over sensors.map")
      ->check(CLI::ExistingFile);
  cmd->add_option("--sensor-process-noise-rad2-per-s", flags->sensor_process_noise_rad2_per_s,
                  "random-walk variance rate of a sensor's S_beta across passes; 0 = constant "
                  "(sensors.process_noise_rad2_per_s)");
  cmd->add_option("--pointing-terms", flags->pointing_terms,
                  "each sensor's pointing model, as `estimate --pointing-terms`: comma-separated "
                  "s_beta, refraction, flexure, collimation, axis_skew (sensors.pointing_terms)");
  cmd->add_option("--pointing-candidates", flags->pointing_candidates,
                  "terms a likelihood-ratio test may add, as `estimate --pointing-candidates` "
                  "(sensors.pointing_candidates)");
  cmd->add_option("--compensation", flags->compensation,
                  "republish every accepted sample on CorrectedAngleSamples with beta - S_beta of "
                  "its sensor, else of its channel (compensation.enabled; true/false)");
  cmd->add_option("--store-dir", flags->store_dir,
                  "keep passes and sensor states in DIR/goniobias.sqlite3 and republish them at "
                  "start (store.dir; \"\" = off)");
  AddSecurityFlags(cmd, &flags->security);
}

ServiceConfig ResolveServeConfig(const ServeFlags& f) {
  ServiceConfig cfg;
  if (!f.config_file.empty()) cfg = LoadServiceConfigFile(f.config_file);
  if (f.domain) cfg.dds.domain_id = *f.domain;
  if (f.profile) cfg.dds.participant_profile = *f.profile;
  if (f.qos_file) cfg.dds.qos_file = *f.qos_file;
  if (f.log_level) cfg.log_level = *f.log_level;
  if (f.workers) cfg.workers = *f.workers;
  if (f.max_channels) cfg.max_channels = *f.max_channels;
  if (f.channel_expiry_s) cfg.channel_expiry_s = *f.channel_expiry_s;
  if (f.checkpoint_dir) cfg.checkpoint.dir = *f.checkpoint_dir;
  if (f.max_channels_per_sensor) cfg.max_channels_per_sensor = *f.max_channels_per_sensor;
  if (f.queue_capacity) cfg.queue_capacity = *f.queue_capacity;
  if (f.http_port) cfg.http_port = *f.http_port;
  if (f.estimate_period_ms) cfg.estimate_period_ms = *f.estimate_period_ms;
  if (f.status_period_ms) cfg.status_period_ms = *f.status_period_ms;
  if (f.recompute_every_samples) cfg.channel.recompute_every_samples = *f.recompute_every_samples;
  if (f.shard_index) cfg.shard.index = *f.shard_index;
  if (f.shard_count) cfg.shard.count = *f.shard_count;
  if (f.service_name) cfg.dds.service_name = *f.service_name;
  if (f.exclusive_ownership) cfg.ownership.exclusive = true;
  if (f.ownership_strength) cfg.ownership.strength = *f.ownership_strength;
  if (f.liveliness_lease_ms) cfg.ownership.liveliness_lease_ms = *f.liveliness_lease_ms;
  if (f.warmup_ms) cfg.ownership.warmup_ms = *f.warmup_ms;
  if (f.passes) cfg.passes.enabled = *f.passes;
  if (f.compensation) cfg.compensation.enabled = *f.compensation;
  if (f.pass_gap_s) cfg.passes.gap_s = *f.pass_gap_s;
  if (f.pass_idle_timeout_ms) cfg.passes.idle_timeout_ms = *f.pass_idle_timeout_ms;
  if (f.sensor_process_noise_rad2_per_s) {
    cfg.sensors.process_noise_rad2_per_s = *f.sensor_process_noise_rad2_per_s;
  }
  if (f.store_dir) cfg.store.dir = *f.store_dir;
  for (const auto& [flag, value, out, allow_empty] :
       {std::tuple{"--pointing-terms", &f.pointing_terms, &cfg.sensors.pointing_terms, false},
        std::tuple{"--pointing-candidates", &f.pointing_candidates,
                   &cfg.sensors.pointing_candidates, true}}) {
    if (!*value) continue;
    std::string error;
    core::PointingTermSet set;
    if (!ParsePointingTerms(**value, &set, &error) || (!allow_empty && set.Count() == 0)) {
      throw std::runtime_error(std::string(flag) + ": " +
                               (error.empty() ? "names no term (s_beta at least)" : error));
    }
    *out = set;
  }
  if (!f.sensor_map_file.empty()) {
    std::ifstream in(f.sensor_map_file);
    std::stringstream text;
    text << in.rdbuf();
    std::string error;
    if (!in || !ParseSensorMap(text.str(), &cfg.sensors.map, &error)) {
      throw std::runtime_error("--sensor-map " + f.sensor_map_file + ": " +
                               (error.empty() ? "cannot read" : error));
    }
  }
  MergeSecurity(f.security, &cfg.security);
  std::string errors;
  if (!ValidateServiceConfig(cfg, &errors)) {
    throw std::runtime_error("invalid configuration:\n" + errors);
  }
  cfg.dds.service_name = ResolveServiceName(cfg);
  return cfg;
}

ParticipantOptions ParticipantOptionsFor(const ServiceConfig& cfg) {
  ParticipantOptions o;
  o.domain_id = cfg.dds.domain_id;
  o.qos_file = cfg.dds.qos_file;
  o.participant_profile = cfg.dds.participant_profile;
  o.participant_name = cfg.dds.service_name;
  // The liveliness lease on the participant too: what moves ownership to a standby in Fast DDS
  // 2.9 (dds/participant.h).
  if (cfg.ownership.exclusive) o.participant_lease_ms = cfg.ownership.liveliness_lease_ms;
  o.security = cfg.security;
  // Secure: the sample readers read every sensor's partition, which the service's grant allows
  // (deploy/security/grant_service.xml.in); the estimate writers stay in the default partition.
  if (cfg.security.enabled()) o.subscriber_partitions = {kAllSensorsPartition};
  return o;
}

SampleIngestOptions SampleIngestOptionsFor(const ServiceConfig& cfg) {
  SampleIngestOptions o;
  o.topics.samples = cfg.dds.topics.samples;
  o.topics.batches = cfg.dds.topics.batches;
  o.max_channels = cfg.max_channels;
  o.sample_history_depth = cfg.dds.sample_history_depth;
  o.refill = cfg.dds.refill_history_depth > 0;
  o.check_sensor = cfg.security.enabled();
  return o;
}

EstimatePublisherOptions EstimatePublisherOptionsFor(const ServiceConfig& cfg) {
  EstimatePublisherOptions o;
  o.topics.estimates = cfg.dds.topics.estimates;
  o.topics.channel_status = cfg.dds.topics.channel_status;
  o.topics.service_status = cfg.dds.topics.service_status;
  o.topics.sensor_estimates = cfg.dds.topics.sensor_estimates;
  o.topics.pass_estimates = cfg.dds.topics.pass_estimates;
  o.passes = cfg.passes.enabled;
  o.topics.corrected_samples = cfg.dds.topics.corrected_samples;
  o.compensation = cfg.compensation.enabled;
  o.max_channels = cfg.max_channels;
  o.ownership.exclusive = cfg.ownership.exclusive;
  o.ownership.strength = cfg.ownership.strength;
  o.ownership.liveliness_lease_ms = cfg.ownership.liveliness_lease_ms;
  return o;
}

}  // namespace goniobias::service
