#include "config/service_config.h"

#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "config/station.h"
#include "config/strict_json.h"

namespace goniobias::service {

namespace {

using nlohmann::json;

// Walks one JSON object: each Get* consumes a key; Finish() reports keys nobody consumed.
class ObjectReader {
 public:
  ObjectReader(const json& obj, std::string path, std::vector<std::string>* errors)
      : obj_(obj), path_(std::move(path)), errors_(errors) {}

  template <typename T>
  void GetInt(const char* key, T* out, long long lo, long long hi) {
    const json* v = Take(key);
    if (v == nullptr) return;
    if (!v->is_number_integer()) {
      Error(key, "must be an integer");
      return;
    }
    const long long x = v->get<long long>();
    if (x < lo || x > hi) {
      Error(key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                     std::to_string(x));
      return;
    }
    *out = static_cast<T>(x);
  }

  void GetDouble(const char* key, double* out, double lo, double hi, bool lo_open) {
    const json* v = Take(key);
    if (v == nullptr) return;
    if (!v->is_number()) {
      Error(key, "must be a number");
      return;
    }
    const double x = v->get<double>();
    if (!std::isfinite(x) || x > hi || x < lo || (lo_open && x == lo)) {
      std::ostringstream os;
      os << "must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "], got " << x;
      Error(key, os.str());
      return;
    }
    *out = x;
  }

  void GetBool(const char* key, bool* out) {
    const json* v = Take(key);
    if (v == nullptr) return;
    if (!v->is_boolean()) {
      Error(key, "must be true or false");
      return;
    }
    *out = v->get<bool>();
  }

  void GetString(const char* key, std::string* out, bool allow_empty) {
    const json* v = Take(key);
    if (v == nullptr) return;
    if (!v->is_string()) {
      Error(key, "must be a string");
      return;
    }
    std::string s = v->get<std::string>();
    if (!allow_empty && s.empty()) {
      Error(key, "must not be empty");
      return;
    }
    *out = std::move(s);
  }

  // An object of strings, e.g. {"CHANNEL": "SENSOR"}: every value a non-empty string.
  void GetStringMap(const char* key, core::SensorMap* out) {
    const json* v = Take(key);
    if (v == nullptr) return;
    if (!v->is_object()) {
      Error(key, "must be an object of strings");
      return;
    }
    for (auto it = v->begin(); it != v->end(); ++it) {
      if (!it->is_string() || it->get_ref<const std::string&>().empty()) {
        errors_->push_back(path_ + key + "." + it.key() + ": must be a non-empty string");
        continue;
      }
      (*out)[it.key()] = it->get<std::string>();
    }
  }

  // The raw value of `key`, for a parser of its own (f gets the value and this object's path).
  void GetRaw(const char* key, const std::function<void(const json&, const std::string&)>& f) {
    const json* v = Take(key);
    if (v != nullptr) f(*v, path_ + key + ": ");
  }

  void GetObject(const char* key, const std::function<void(ObjectReader&)>& f) {
    const json* v = Take(key);
    if (v == nullptr) return;
    if (!v->is_object()) {
      Error(key, "must be an object");
      return;
    }
    ObjectReader sub(*v, path_ + key + ".", errors_);
    f(sub);
    sub.Finish();
  }

  void Finish() {
    for (auto it = obj_.begin(); it != obj_.end(); ++it) {
      if (!seen_.count(it.key())) errors_->push_back(path_ + it.key() + ": unknown key");
    }
  }

 private:
  const json* Take(const char* key) {
    seen_[key] = true;
    auto it = obj_.find(key);
    return it == obj_.end() ? nullptr : &*it;
  }
  void Error(const char* key, const std::string& what) {
    errors_->push_back(path_ + key + ": " + what);
  }

  const json& obj_;
  std::string path_;
  std::vector<std::string>* errors_;
  std::map<std::string, bool> seen_;
};

constexpr long long kMaxMs = 24LL * 3600 * 1000;
constexpr std::uint32_t kMaxShards = 4096;
constexpr std::uint64_t kMiB = 1024 * 1024;

bool IsLogLevel(const std::string& s) {
  return s == "trace" || s == "debug" || s == "info" || s == "warn" || s == "error" ||
         s == "critical" || s == "off";
}

// The config's spelling of ChannelConfig::sigma_source (unset: "auto").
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

}  // namespace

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

bool ValidateServiceConfig(const ServiceConfig& config, std::string* errors) {
  std::vector<std::string> errs;
  Validate(config, &errs);
  if (errs.empty()) return true;
  *errors = Join(errs);
  return false;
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

std::string ResolveServiceName(const ServiceConfig& c) {
  if (!c.dds.service_name.empty()) return c.dds.service_name;
  if (c.shard.count <= 1) return "goniobias";
  return "goniobias-" + std::to_string(c.shard.index) + "-of-" + std::to_string(c.shard.count);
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
                  {"consistency_false_alarm", c.sensors.consistency_false_alarm}};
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
