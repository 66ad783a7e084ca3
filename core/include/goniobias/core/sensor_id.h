// Which sensor a channel belongs to. A sensor (one theodolite, radar, camera mount) has one
// elevation bias; its channels (one per target, track or flight) all measure it, so the sensor
// estimate combines the passes of all its channels (sensor_estimate.h).
//
// Rule (the same offline and live): an explicit map, when it names the channel, wins; otherwise
// the part of channel_id before the first '/' ("THEO-2/FLIGHT-17" -> "THEO-2"); an id without '/'
// is its own sensor. The map is plain data: reading it from a file is the caller's business (core
// has no JSON).
#pragma once

#include <functional>
#include <map>
#include <string>
#include <string_view>

namespace goniobias::core {

// channel_id -> sensor_id. std::less<> so that a string_view looks up without allocating.
using SensorMap = std::map<std::string, std::string, std::less<>>;

// The default rule: the prefix before the first '/', or the whole id. The view aliases
// `channel_id`. constexpr, never allocates.
constexpr std::string_view DefaultSensorId(std::string_view channel_id) {
  const std::size_t slash = channel_id.find('/');
  return slash == std::string_view::npos ? channel_id : channel_id.substr(0, slash);
}

// The map's sensor when it names the channel, else DefaultSensorId. The view aliases either
// `channel_id` or the map's value (valid while both live). Never allocates.
inline std::string_view SensorIdOf(std::string_view channel_id, const SensorMap& map) {
  if (const auto it = map.find(channel_id); it != map.end()) return it->second;
  return DefaultSensorId(channel_id);
}

// The target part of a channel id (after the first '/'), or "" when the id has none
// ("A/TGT-1" -> "TGT-1"): channels of different sensors naming one target saw it from two places
// (the two-sensor association, docs/two_sensor.md). The view aliases `channel_id`. Never
// allocates.
constexpr std::string_view TargetIdOf(std::string_view channel_id) {
  const std::size_t slash = channel_id.find('/');
  return slash == std::string_view::npos ? std::string_view{} : channel_id.substr(slash + 1);
}

}  // namespace goniobias::core
