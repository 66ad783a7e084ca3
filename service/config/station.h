// Station geometry: where each sensor stands (WGS-84 geodetic, core/geodesy.h), for the
// two-sensor estimate. One parser for both places that read it, the offline station file
// (cli/station_file.h) and the service config's `station.sensors` (config/service_config.h), so
// that a position the one accepts the other accepts too, with the same messages.
#pragma once

#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "goniobias/core/geodesy.h"
#include "pipeline/station_sensors.h"

namespace goniobias::service {

// Reads the object {"ID": {"lat_deg", "lon_deg", "height_m"}, ...}. Every problem is appended to
// *errors, prefixed with `where` (e.g. "" or "station.sensors: "), naming the sensor and the
// field: not an object or empty, an empty id, a missing key, a value that is not a finite number,
// lat_deg outside [-90, 90], lon_deg outside [-180, 360), an unknown key ("height_km" is refused,
// not ignored). Heights are only checked for finiteness (a mountain, a mine, a balloon). Returns
// true and fills *sensors (cleared first) only when nothing was wrong. Never throws.
bool ParseStationSensors(const nlohmann::json& sensors, const std::string& where,
                         StationSensors* out, std::vector<std::string>* errors);

}  // namespace goniobias::service
