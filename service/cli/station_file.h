// The station file: where each sensor stands, for the two-sensor estimate (`estimate --station`)
// and the two-sensor plan (`plan --station`). JSON, WGS-84 geodetic (core/geodesy.h):
//   {"sensors": {"THEO-1": {"lat_deg": 45.0, "lon_deg": 7.0, "height_m": 300.0}, ...}}
// Parsed strictly (config/strict_json.h: comments allowed, a key given twice refused) and
// validated as a whole: every problem names the sensor and the field, so that a surveyed position
// typed wrong (a latitude of 450, a height in km) is refused before it becomes a silent bias.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <string_view>

#include "config/station.h"

namespace goniobias::cli {

// sensor_id -> surveyed position (the service config reads the same, config/station.h).
using StationSensors = service::StationSensors;

// Parses the text of a station file. On success returns true and fills *sensors (cleared first).
// On failure returns false and sets *error to the problems, "; "-separated, e.g.
//   sensor "B": missing "height_m"; sensor "C": "lat_deg" 95 outside [-90, 90]
// Rules: the top level is an object with exactly the key "sensors", an object of at least one
// sensor; each sensor is an object with exactly lat_deg in [-90, 90], lon_deg in [-180, 360) and
// height_m, all finite numbers; no other keys (a typo such as "height_km" is refused, not
// ignored). Never throws.
bool ParseStationFile(std::string_view json_text, StationSensors* sensors, std::string* error);

// Reads and parses the file at `path`; on failure *error is "PATH: problems" (or
// "PATH: cannot read"). Never throws.
bool LoadStationFile(const std::string& path, StationSensors* sensors, std::string* error);

}  // namespace goniobias::cli
