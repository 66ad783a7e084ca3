// A station file through the live service, as the parity tests drive it: a monitor of every topic
// until the service's shutdown announcement, the file replayed unbatched and as fast as possible,
// the samples the service accepted, and the latest sensor estimate the monitor saw.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "integration/process_util.h"

namespace goniobias::service::testing {

inline std::vector<std::string> StationMonitorArgs(const std::string& exe, int domain) {
  return {exe,        "monitor",   "--domain",         std::to_string(domain), "--json",
          "--status", "--sensors", "--until-shutdown", "--duration-s",         "90"};
}

// The file replayed as fast as possible and unbatched: its rows arrive in time order (ties in the
// file's order), the order in which offline the sensors take their passes.
inline std::vector<std::string> UnbatchedReplayArgs(const std::string& exe, const std::string& csv,
                                                    int domain) {
  return {exe,
          "replay",
          "--input",
          csv,
          "--domain",
          std::to_string(domain),
          "--as-fast-as-possible",
          "--batch",
          "1",
          "--wait-match-s",
          "30"};
}

// The samples the service accepted, summed over the latest channel_status of each channel.
inline std::uint64_t AcceptedSamples(const Child& monitor) {
  std::map<std::string, std::uint64_t> accepted;
  for (const nlohmann::json& j : ReadJsonLines(monitor.Stdout())) {
    if (j.value("type", "") == "channel_status") accepted[j["channel_id"]] = j["samples_accepted"];
  }
  std::uint64_t n = 0;
  for (const auto& [id, k] : accepted) n += k;
  return n;
}

// The sensor estimate with the highest estimate_seq the monitor printed (null: none).
inline nlohmann::json LatestSensorEstimate(const Child& monitor) {
  nlohmann::json live;
  for (const nlohmann::json& j : ReadJsonLines(monitor.Stdout())) {
    if (j.value("type", "") == "sensor_estimate" &&
        (live.is_null() || live["estimate_seq"] < j["estimate_seq"])) {
      live = j;
    }
  }
  return live;
}

}  // namespace goniobias::service::testing
