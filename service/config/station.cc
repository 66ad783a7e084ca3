#include "config/station.h"

#include <cmath>
#include <sstream>

namespace goniobias::service {
namespace {

using nlohmann::json;

// One field of a sensor: a finite number within [lo, hi) (hi_inclusive: [lo, hi]); appends the
// problem to *errors and returns false when it is not.
bool ReadField(const std::string& where, const json& sensor, const char* key, double lo, double hi,
               bool hi_inclusive, double* value, std::vector<std::string>* errors) {
  const auto it = sensor.find(key);
  if (it == sensor.end()) {
    errors->push_back(where + "missing \"" + key + "\"");
    return false;
  }
  if (!it->is_number()) {
    errors->push_back(where + "\"" + key + "\" must be a number, not " + it->dump());
    return false;
  }
  const double v = it->get<double>();
  if (!std::isfinite(v)) {
    errors->push_back(where + "\"" + key + "\" is not finite");
    return false;
  }
  const bool above = hi_inclusive ? v > hi : v >= hi;
  if (v < lo || above) {
    std::ostringstream range;
    range << "[" << lo << ", " << hi << (hi_inclusive ? "]" : ")");
    // The number as written (shortest round-trip form, as the file shows it).
    errors->push_back(where + "\"" + key + "\" " + it->dump() + " outside " + range.str());
    return false;
  }
  *value = v;
  return true;
}

constexpr double kUnboundedM = HUGE_VAL;

}  // namespace

bool ParseStationSensors(const json& all, const std::string& where, StationSensors* out,
                         std::vector<std::string>* errors) {
  out->clear();
  if (!all.is_object() || all.empty()) {
    errors->push_back(where + "\"sensors\" must be an object with at least one sensor");
    return false;
  }
  const std::size_t errors_before = errors->size();
  StationSensors parsed;
  for (auto it = all.begin(); it != all.end(); ++it) {
    const std::string& id = it.key();
    if (id.empty()) {
      errors->push_back(where + "a sensor id must not be empty");
      continue;
    }
    std::string sensor_where = where;
    sensor_where.append("sensor \"").append(id).append("\": ");
    if (!it->is_object()) {
      errors->push_back(sensor_where + R"(must be an object {"lat_deg", "lon_deg", "height_m"})");
      continue;
    }
    for (auto f = it->begin(); f != it->end(); ++f) {
      if (f.key() != "lat_deg" && f.key() != "lon_deg" && f.key() != "height_m") {
        errors->push_back(sensor_where + "unknown key \"" + f.key() +
                          "\" (expected lat_deg, lon_deg, height_m)");
      }
    }
    core::GeodeticPosition p;
    bool ok = ReadField(sensor_where, *it, "lat_deg", -90.0, 90.0, true, &p.lat_deg, errors);
    ok = ReadField(sensor_where, *it, "lon_deg", -180.0, 360.0, false, &p.lon_deg, errors) && ok;
    ok = ReadField(sensor_where, *it, "height_m", -kUnboundedM, kUnboundedM, true, &p.height_m,
                   errors) &&
         ok;
    if (ok) parsed.emplace(id, p);
  }
  if (errors->size() != errors_before) return false;
  *out = std::move(parsed);
  return true;
}

}  // namespace goniobias::service
