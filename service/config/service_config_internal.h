// Internal to the service config (service_config.h): what its parser (service_config.cc), its
// validation (service_config_validate.cc) and its outputs (service_config_out.cc) share. Not for
// other callers.
#pragma once

#include <cmath>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "common/pointing_terms.h"
#include "config/service_config.h"

namespace goniobias::service::config_internal {

using nlohmann::json;

// The longest period a key in ms may give: a day.
inline constexpr long long kMaxMs = 24LL * 3600 * 1000;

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
  // A comma-separated list of pointing-model terms (common/pointing_terms.h).
  void GetPointingTerms(const char* key, core::PointingTermSet* out, bool allow_empty) {
    const json* v = Take(key);
    if (v == nullptr) return;
    if (!v->is_string()) {
      Error(key, "must be a string of comma-separated term names");
      return;
    }
    std::string error;
    core::PointingTermSet set;
    if (!ParsePointingTerms(v->get<std::string>(), &set, &error)) {
      Error(key, error);
    } else if (!allow_empty && set.Count() == 0) {
      Error(key, "names no term (s_beta at least)");
    } else {
      *out = set;
    }
  }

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

// The config's spelling of ChannelConfig::sigma_source (unset: "auto").
std::string SigmaSourceName(const std::optional<core::SigmaSource>& s);
// The config's spelling of StationConfig::joint_model.
std::string JointModelName(core::TrajectoryModel m);
// The problems, one a line.
std::string Join(const std::vector<std::string>& v);

// Appends to *errors every problem of a config whose keys each parsed: the checks across keys
// and those of ranges no single key states (docs/style.md "Errors": reported all at once).
void Validate(const ServiceConfig& c, std::vector<std::string>* errors);

}  // namespace goniobias::service::config_internal
