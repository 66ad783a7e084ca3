// The sensors of a station by id, each at its surveyed geodetic position: what the two-sensor
// joint fit needs of the station file (config/station.h parses it; the pool's joint-track stage
// and `goniobias estimate` use it).
#pragma once

#include <functional>
#include <map>
#include <string>

#include "goniobias/core/geodesy.h"

namespace goniobias::service {

using StationSensors = std::map<std::string, core::GeodeticPosition, std::less<>>;

}  // namespace goniobias::service
