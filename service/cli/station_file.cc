#include "cli/station_file.h"

#include <fstream>
#include <sstream>
#include <vector>

#include "config/station.h"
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
  StationSensors parsed;
  if (!service::ParseStationSensors(doc["sensors"], "", &parsed, &errors) || !errors.empty()) {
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
