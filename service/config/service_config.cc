// Parsing of the service config (service_config.h): the JSON file walked section by section,
// every key of its type and range, then the whole validated (service_config_validate.cc).
#include "config/service_config.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "config/service_config_internal.h"
#include "config/station.h"
#include "config/strict_json.h"

namespace goniobias::service {
namespace config_internal {

std::string SigmaSourceName(const std::optional<core::SigmaSource>& s) {
  return s ? std::string(core::ToString(*s)) : std::string("auto");
}

std::string JointModelName(core::TrajectoryModel m) {
  return m == core::TrajectoryModel::kQuadratic ? "quadratic" : "constant_velocity";
}

std::string Join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) {
    if (!out.empty()) out += "\n";
    out += s;
  }
  return out;
}

}  // namespace config_internal

using config_internal::Join;
using config_internal::JointModelName;
using config_internal::kMaxMs;
using config_internal::ObjectReader;
using config_internal::SigmaSourceName;
using config_internal::Validate;
using nlohmann::json;

bool ParseServiceConfig(const std::string& json_text, ServiceConfig* c, std::string* errors) {
  std::vector<std::string> errs;
  json doc;
  std::string parse_error;
  if (!ParseStrictJson(json_text, &doc, &parse_error)) {
    *errors = "config: " + parse_error;
    return false;
  }
  if (!doc.is_object()) {
    *errors = "config: the top level must be a JSON object";
    return false;
  }
  ObjectReader root(doc, "", &errs);
  root.GetObject("dds", [&](ObjectReader& r) {
    r.GetInt("domain_id", &c->dds.domain_id, 0, 232);
    r.GetString("qos_file", &c->dds.qos_file, true);
    r.GetString("participant_profile", &c->dds.participant_profile, false);
    r.GetString("service_name", &c->dds.service_name, true);
    r.GetInt("sample_history_depth", &c->dds.sample_history_depth, 1, 100000);
    r.GetInt("refill_history_depth", &c->dds.refill_history_depth, 0, 100000);
    r.GetObject("topics", [&](ObjectReader& t) {
      t.GetString("samples", &c->dds.topics.samples, false);
      t.GetString("batches", &c->dds.topics.batches, false);
      t.GetString("estimates", &c->dds.topics.estimates, false);
      t.GetString("channel_status", &c->dds.topics.channel_status, false);
      t.GetString("service_status", &c->dds.topics.service_status, false);
      t.GetString("sensor_estimates", &c->dds.topics.sensor_estimates, false);
      t.GetString("pass_estimates", &c->dds.topics.pass_estimates, false);
      t.GetString("corrected_samples", &c->dds.topics.corrected_samples, false);
    });
  });
  root.GetObject("shard", [&](ObjectReader& r) {
    // Ranges checked against each other in Validate (index < count), reported once there.
    r.GetInt("index", &c->shard.index, 0, 1 << 30);
    r.GetInt("count", &c->shard.count, 0, 1 << 30);
  });
  root.GetObject("ownership", [&](ObjectReader& r) {
    r.GetBool("exclusive", &c->ownership.exclusive);
    r.GetInt("strength", &c->ownership.strength, 0, 0x7FFFFFFF);
    r.GetInt("liveliness_lease_ms", &c->ownership.liveliness_lease_ms, 100, kMaxMs);
    r.GetInt("warmup_ms", &c->ownership.warmup_ms, 0, kMaxMs);
  });
  root.GetObject("security", [&](ObjectReader& r) {
    r.GetString("identity_ca", &c->security.identity_ca, true);
    r.GetString("certificate", &c->security.certificate, true);
    r.GetString("private_key", &c->security.private_key, true);
    r.GetString("permissions_ca", &c->security.permissions_ca, true);
    r.GetString("governance", &c->security.governance, true);
    r.GetString("permissions", &c->security.permissions, true);
  });
  root.GetObject("pool", [&](ObjectReader& r) {
    r.GetInt("workers", &c->workers, 0, 256);
    r.GetInt("queue_capacity", &c->queue_capacity, 64, 1 << 22);  // 56 B per message
    r.GetInt("max_channels", &c->max_channels, 1, 1 << 22);
    r.GetInt("channel_expiry_s", &c->channel_expiry_s, 0, kMaxMs / 1000);
    r.GetInt("max_channels_per_sensor", &c->max_channels_per_sensor, 0, 1 << 22);
    r.GetInt("estimate_defer_depth", &c->estimate_defer_depth, 0, 1 << 22);
    r.GetInt("estimate_forced_every", &c->estimate_forced_every, 1, 1 << 30);
    r.GetInt("memory_budget_mb", &c->memory_budget_mb, 16, 1 << 24);
  });
  root.GetObject("estimator", [&](ObjectReader& r) {
    r.GetInt("window_samples", &c->channel.window_samples, 3, 1 << 20);
    long long window_ms = c->channel.window_ns / 1'000'000;
    r.GetInt("window_ms", &window_ms, 0, kMaxMs);
    c->channel.window_ns = window_ms * 1'000'000;
    r.GetInt("min_samples", &c->channel.min_samples, 3, 1 << 20);
    r.GetInt("recompute_every_samples", &c->channel.recompute_every_samples, 0, 1 << 20);
    long long every_ms = c->channel.recompute_every_ns / 1'000'000;
    r.GetInt("recompute_every_sample_ms", &every_ms, 0, kMaxMs);
    c->channel.recompute_every_ns = every_ms * 1'000'000;
    r.GetInt("estimate_period_ms", &c->estimate_period_ms, 0, kMaxMs);
    r.GetDouble("default_sigma_beta_rad", &c->channel.default_sigma_beta_rad, 0.0, 0.1, true);
    r.GetDouble("default_sigma_alpha_rad", &c->channel.default_sigma_alpha_rad, 0.0, 0.1, true);
    r.GetDouble("max_abs_bias_rad", &c->channel.estimator.window.max_abs_bias_rad, 0.0, 0.78, true);
    r.GetDouble("max_sigma_rad", &c->channel.estimator.max_sigma_rad, 0.0, 1.0, true);
    r.GetBool("use_fit", &c->channel.estimator.use_fit);
    r.GetInt("max_future_skew_ms", &c->max_future_skew_ms, 0, kMaxMs);
    r.GetInt("timeline_reset_after", &c->timeline_reset_after, 0, 1 << 20);
    r.GetDouble("min_sample_sigma_rad", &c->channel.bounds.min_sigma_rad, 0.0, 1.0, true);
    r.GetDouble("max_sample_sigma_rad", &c->channel.bounds.max_sigma_rad, 0.0, 1.0, true);
    r.GetDouble("max_abs_alpha_rad", &c->channel.bounds.max_abs_alpha_rad, 0.0, 1e6, true);
    // auto: declared while the samples carry their sigmas, residuals when one took a default.
    std::string sigma_source = SigmaSourceName(c->channel.sigma_source);
    r.GetString("sigma_source", &sigma_source, false);
    if (sigma_source == "auto") {
      c->channel.sigma_source.reset();
    } else if (sigma_source == "declared") {
      c->channel.sigma_source = core::SigmaSource::kDeclared;
    } else if (sigma_source == "residuals") {
      c->channel.sigma_source = core::SigmaSource::kResiduals;
    } else {
      errs.push_back("estimator.sigma_source: must be auto, declared or residuals (got '" +
                     sigma_source + "')");
    }
  });
  root.GetObject("status", [&](ObjectReader& r) {
    r.GetInt("period_ms", &c->status_period_ms, 10, kMaxMs);
    r.GetInt("stale_after_ms", &c->stale_after_ms, 1, kMaxMs);
  });
  root.GetObject("http", [&](ObjectReader& r) {
    r.GetInt("port", &c->http_port, 0, 65535);
    r.GetString("address", &c->http_address, false);
  });
  root.GetObject("passes", [&](ObjectReader& r) {
    r.GetBool("enabled", &c->passes.enabled);
    r.GetDouble("gap_s", &c->passes.gap_s, 0.0, 1e7, true);
    r.GetInt("idle_timeout_ms", &c->passes.idle_timeout_ms, 0, kMaxMs);
    r.GetInt("max_pass_bins", &c->passes.max_pass_bins, 64, 1 << 20);
    r.GetBool("split_manoeuvres", &c->passes.split_manoeuvres);
  });
  root.GetObject("compensation",
                 [&](ObjectReader& r) { r.GetBool("enabled", &c->compensation.enabled); });
  root.GetObject("sensors", [&](ObjectReader& r) {
    r.GetStringMap("map", &c->sensors.map);
    r.GetDouble("process_noise_rad2_per_s", &c->sensors.process_noise_rad2_per_s, 0.0, 1.0, false);
    r.GetDouble("pass_false_alarm", &c->sensors.pass_false_alarm, 0.0, 0.5, true);
    r.GetDouble("consistency_false_alarm", &c->sensors.consistency_false_alarm, 0.0, 0.5, true);
    r.GetPointingTerms("pointing_terms", &c->sensors.pointing_terms, false);
    r.GetPointingTerms("pointing_candidates", &c->sensors.pointing_candidates, true);
  });
  root.GetObject("checkpoint", [&](ObjectReader& r) {
    r.GetString("dir", &c->checkpoint.dir, true);
    r.GetInt("interval_s", &c->checkpoint.interval_s, 0, kMaxMs / 1000);
  });
  root.GetObject("store", [&](ObjectReader& r) { r.GetString("dir", &c->store.dir, true); });
  root.GetObject("station", [&](ObjectReader& r) {
    r.GetRaw("sensors", [&](const json& v, const std::string& where) {
      // {} = no station (the deploy config lists the key without sensors): the stage is off.
      if (v.is_object() && v.empty()) {
        c->station.sensors.clear();
        return;
      }
      ParseStationSensors(v, where, &c->station.sensors, &errs);
    });
    std::string model = JointModelName(c->station.joint_model);
    r.GetString("joint_model", &model, false);
    if (model == "constant_velocity") {
      c->station.joint_model = core::TrajectoryModel::kConstantVelocity;
    } else if (model == "quadratic") {
      c->station.joint_model = core::TrajectoryModel::kQuadratic;
    } else {
      errs.push_back("station.joint_model: one of constant_velocity quadratic, got \"" + model +
                     "\"");
    }
    r.GetBool("estimate_clock_offset", &c->station.estimate_clock_offset);
    r.GetInt("max_pass_samples", &c->station.max_pass_samples, 16, 1 << 22);
  });
  root.GetObject("log", [&](ObjectReader& r) {
    r.GetString("level", &c->log_level, false);
    r.GetString("fastdds_level", &c->fastdds_log_level, false);
  });
  root.Finish();
  if (errs.empty()) Validate(*c, &errs);
  if (!errs.empty()) {
    *errors = Join(errs);
    return false;
  }
  return true;
}

bool ParseSensorMap(const std::string& json_text, core::SensorMap* map, std::string* error) {
  json doc;
  std::string parse_error;
  if (!ParseStrictJson(json_text, &doc, &parse_error)) {
    *error = parse_error;
    return false;
  }
  if (!doc.is_object()) {
    *error = "the top level must be an object {\"CHANNEL_ID\": \"SENSOR_ID\", ...}";
    return false;
  }
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (!it->is_string() || it->get_ref<const std::string&>().empty()) {
      *error = "channel \"" + it.key() + "\": the sensor id must be a non-empty string";
      return false;
    }
    (*map)[it.key()] = it->get<std::string>();
  }
  return true;
}

ServiceConfig LoadServiceConfigFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("config: cannot read " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  ServiceConfig c;
  std::string errors;
  if (!ParseServiceConfig(ss.str(), &c, &errors)) {
    throw std::runtime_error("config " + path + " is invalid:\n" + errors);
  }
  return c;
}

}  // namespace goniobias::service
