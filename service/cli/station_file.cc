#include "cli/station_file.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include "config/strict_json.h"

namespace goniobias::cli {
namespace {

using nlohmann::json;

std::string Join(const std::vector<std::string>& parts) {
  std::string out;
  for (const std::string& p : parts) {
    if (!out.empty()) out += "; ";
    out += p;
  }
  return out;
}

// A number as written in an error message (shortest round-trip form, as the file would show it).
std::string NumberText(const json& v) { return v.dump(); }

// One field of a sensor: a finite number within [lo, hi) (hi_inclusive: [lo, hi]); appends the
// problem to *errors and returns false when it is not.
bool ReadField(const std::string& sensor_id, const json& sensor, const char* key, double lo,
               double hi, bool hi_inclusive, double* value, std::vector<std::string>* errors) {
  const std::string where = "sensor \"" + sensor_id + "\": ";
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
    errors->push_back(where + "\"" + key + "\" " + NumberText(*it) + " outside " + range.str());
    return false;
  }
  *value = v;
  return true;
}

// Heights are not range-checked beyond finiteness: a sensor on a mountain, in a mine or on a
// balloon is legitimate, and core/geodesy.h is exact for all of them.
constexpr double kUnboundedM = HUGE_VAL;

}  // namespace

bool ParseStationFile(std::string_view json_text, StationSensors* sensors, std::string* error) {
  sensors->clear();
  json doc;
  if (!service::ParseStrictJson(json_text, &doc, error)) return false;
  if (!doc.is_object() || !doc.contains("sensors")) {
    *error = R"(the top level must be an object {"sensors": {"ID": {"lat_deg", "lon_deg", )"
             R"("height_m"}, ...}})";
    return false;
  }
  std::vector<std::string> errors;
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (it.key() != "sensors") errors.push_back("unknown top-level key \"" + it.key() + "\"");
  }
  const json& all = doc["sensors"];
  if (!all.is_object() || all.empty()) {
    errors.emplace_back("\"sensors\" must be an object with at least one sensor");
    *error = Join(errors);
    return false;
  }
  StationSensors parsed;
  for (auto it = all.begin(); it != all.end(); ++it) {
    const std::string& id = it.key();
    if (id.empty()) {
      errors.emplace_back("a sensor id must not be empty");
      continue;
    }
    if (!it->is_object()) {
      errors.push_back("sensor \"" + id + R"(": must be an object {"lat_deg", "lon_deg", )" +
                       R"("height_m"})");
      continue;
    }
    for (auto f = it->begin(); f != it->end(); ++f) {
      if (f.key() != "lat_deg" && f.key() != "lon_deg" && f.key() != "height_m") {
        errors.push_back("sensor \"" + id + "\": unknown key \"" + f.key() +
                         "\" (expected lat_deg, lon_deg, height_m)");
      }
    }
    core::GeodeticPosition p;
    bool ok = ReadField(id, *it, "lat_deg", -90.0, 90.0, true, &p.lat_deg, &errors);
    ok = ReadField(id, *it, "lon_deg", -180.0, 360.0, false, &p.lon_deg, &errors) && ok;
    ok =
        ReadField(id, *it, "height_m", -kUnboundedM, kUnboundedM, true, &p.height_m, &errors) && ok;
    if (ok) parsed.emplace(id, p);
  }
  if (!errors.empty()) {
    *error = Join(errors);
    return false;
  }
  *sensors = std::move(parsed);
  return true;
}

bool LoadStationFile(const std::string& path, StationSensors* sensors, std::string* error) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) {
    *error = path + ": cannot read";
    return false;
  }
  std::string problems;
  if (!ParseStationFile(text.str(), sensors, &problems)) {
    *error = path + ": " + problems;
    return false;
  }
  return true;
}

}  // namespace goniobias::cli
