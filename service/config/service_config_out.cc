// What a parsed service config becomes (service_config.h): the worker pool's options, the
// service's name, and the config as JSON (every key, as ParseServiceConfig reads it back).
#include <algorithm>
#include <cmath>
#include <string>
#include <thread>

#include "common/pointing_terms.h"
#include "config/service_config.h"
#include "config/service_config_internal.h"

namespace goniobias::service {

using config_internal::JointModelName;
using config_internal::SigmaSourceName;
using nlohmann::json;

std::string ResolveServiceName(const ServiceConfig& c) {
  if (!c.dds.service_name.empty()) return c.dds.service_name;
  if (c.shard.count <= 1) return "goniobias";
  return "goniobias-" + std::to_string(c.shard.index) + "-of-" + std::to_string(c.shard.count);
}

PoolOptions ToPoolOptions(const ServiceConfig& c) {
  PoolOptions p;
  p.workers = c.workers != 0 ? c.workers : std::max(1u, std::thread::hardware_concurrency());
  p.queue_capacity = c.queue_capacity;
  p.max_channels = c.max_channels;
  p.channel = c.channel;
  p.estimate_period_ms = c.estimate_period_ms;
  p.max_future_skew_ns = c.max_future_skew_ms * 1'000'000;
  p.timeline_reset_after = c.timeline_reset_after;
  p.channel_expiry_ns = c.channel_expiry_s * 1'000'000'000;
  p.max_channels_per_sensor = c.max_channels_per_sensor;
  p.estimate_defer_depth = c.estimate_defer_depth;
  p.estimate_forced_every = c.estimate_forced_every;
  p.sensor_map = c.sensors.map;
  p.passes.enabled = c.passes.enabled;
  // As `goniobias estimate --pass-gap-s` rounds it: the same gap, the same passes.
  p.passes.config.gap_ns = static_cast<std::int64_t>(std::llround(c.passes.gap_s * 1e9));
  p.passes.config.max_pass_bins = c.passes.max_pass_bins;
  p.passes.config.split_manoeuvres = c.passes.split_manoeuvres;
  p.passes.idle_timeout_ms = c.passes.idle_timeout_ms;
  p.passes.sensor.process_noise_rad2_per_s = c.sensors.process_noise_rad2_per_s;
  p.passes.sensor.pass_false_alarm = c.sensors.pass_false_alarm;
  p.passes.sensor.pointing.terms = c.sensors.pointing_terms;
  p.passes.sensor.pointing.candidates = c.sensors.pointing_candidates;
  p.passes.sensor.consistency_false_alarm = c.sensors.consistency_false_alarm;
  p.compensation = c.compensation.enabled;
  if (c.passes.enabled) {
    for (const auto& [sensor, position] : c.station.sensors) p.passes.joint_sensors.insert(sensor);
  }
  p.passes.max_pass_samples = c.station.max_pass_samples;
  p.refill_samples = c.dds.refill_history_depth;
  return p;
}

std::string ToJson(const ServiceConfig& c) {
  json j;
  j["dds"] = {{"domain_id", c.dds.domain_id},
              {"qos_file", c.dds.qos_file},
              {"participant_profile", c.dds.participant_profile},
              {"service_name", c.dds.service_name},
              {"sample_history_depth", c.dds.sample_history_depth},
              {"refill_history_depth", c.dds.refill_history_depth},
              {"topics",
               {{"samples", c.dds.topics.samples},
                {"batches", c.dds.topics.batches},
                {"estimates", c.dds.topics.estimates},
                {"channel_status", c.dds.topics.channel_status},
                {"service_status", c.dds.topics.service_status},
                {"sensor_estimates", c.dds.topics.sensor_estimates},
                {"pass_estimates", c.dds.topics.pass_estimates},
                {"corrected_samples", c.dds.topics.corrected_samples}}}};
  j["shard"] = {{"index", c.shard.index}, {"count", c.shard.count}};
  j["ownership"] = {{"exclusive", c.ownership.exclusive},
                    {"strength", c.ownership.strength},
                    {"liveliness_lease_ms", c.ownership.liveliness_lease_ms},
                    {"warmup_ms", c.ownership.warmup_ms}};
  j["security"] = {
      {"identity_ca", c.security.identity_ca}, {"certificate", c.security.certificate},
      {"private_key", c.security.private_key}, {"permissions_ca", c.security.permissions_ca},
      {"governance", c.security.governance},   {"permissions", c.security.permissions}};
  j["pool"] = {{"workers", c.workers},
               {"queue_capacity", c.queue_capacity},
               {"max_channels", c.max_channels},
               {"channel_expiry_s", c.channel_expiry_s},
               {"max_channels_per_sensor", c.max_channels_per_sensor},
               {"estimate_defer_depth", c.estimate_defer_depth},
               {"estimate_forced_every", c.estimate_forced_every},
               {"memory_budget_mb", c.memory_budget_mb}};
  j["estimator"] = {{"window_samples", c.channel.window_samples},
                    {"window_ms", c.channel.window_ns / 1'000'000},
                    {"min_samples", c.channel.min_samples},
                    {"recompute_every_samples", c.channel.recompute_every_samples},
                    {"recompute_every_sample_ms", c.channel.recompute_every_ns / 1'000'000},
                    {"estimate_period_ms", c.estimate_period_ms},
                    {"default_sigma_beta_rad", c.channel.default_sigma_beta_rad},
                    {"default_sigma_alpha_rad", c.channel.default_sigma_alpha_rad},
                    {"max_abs_bias_rad", c.channel.estimator.window.max_abs_bias_rad},
                    {"max_sigma_rad", c.channel.estimator.max_sigma_rad},
                    {"use_fit", c.channel.estimator.use_fit},
                    {"max_future_skew_ms", c.max_future_skew_ms},
                    {"timeline_reset_after", c.timeline_reset_after},
                    {"min_sample_sigma_rad", c.channel.bounds.min_sigma_rad},
                    {"max_sample_sigma_rad", c.channel.bounds.max_sigma_rad},
                    {"max_abs_alpha_rad", c.channel.bounds.max_abs_alpha_rad},
                    {"sigma_source", SigmaSourceName(c.channel.sigma_source)}};
  j["passes"] = {{"enabled", c.passes.enabled},
                 {"gap_s", c.passes.gap_s},
                 {"idle_timeout_ms", c.passes.idle_timeout_ms},
                 {"max_pass_bins", c.passes.max_pass_bins},
                 {"split_manoeuvres", c.passes.split_manoeuvres}};
  json sensor_map = json::object();
  for (const auto& [channel, sensor] : c.sensors.map) sensor_map[channel] = sensor;
  j["sensors"] = {{"map", sensor_map},
                  {"process_noise_rad2_per_s", c.sensors.process_noise_rad2_per_s},
                  {"pass_false_alarm", c.sensors.pass_false_alarm},
                  {"consistency_false_alarm", c.sensors.consistency_false_alarm},
                  {"pointing_terms", PointingTermNames(c.sensors.pointing_terms)},
                  {"pointing_candidates", PointingTermNames(c.sensors.pointing_candidates)}};
  j["compensation"] = {{"enabled", c.compensation.enabled}};
  j["store"] = {{"dir", c.store.dir}};
  json station_sensors = json::object();
  for (const auto& [sensor, p] : c.station.sensors) {
    station_sensors[sensor] = {
        {"lat_deg", p.lat_deg}, {"lon_deg", p.lon_deg}, {"height_m", p.height_m}};
  }
  j["station"] = {{"sensors", station_sensors},
                  {"joint_model", JointModelName(c.station.joint_model)},
                  {"estimate_clock_offset", c.station.estimate_clock_offset},
                  {"max_pass_samples", c.station.max_pass_samples}};
  j["status"] = {{"period_ms", c.status_period_ms}, {"stale_after_ms", c.stale_after_ms}};
  j["http"] = {{"port", c.http_port}, {"address", c.http_address}};
  j["checkpoint"] = {{"dir", c.checkpoint.dir}, {"interval_s", c.checkpoint.interval_s}};
  j["log"] = {{"level", c.log_level}, {"fastdds_level", c.fastdds_log_level}};
  return j.dump(2);
}

}  // namespace goniobias::service
