#include "cli/association.h"

#include <algorithm>
#include <map>

namespace goniobias::cli {

Association AssociateChannels(const std::vector<ChannelSpan>& channels,
                              const core::SensorMap& sensor_map, const StationSensors& station) {
  Association out;
  std::vector<std::string> sensors(channels.size());
  std::vector<std::string> why_not(channels.size());  // "" = candidate
  // Target -> candidate channels in input order; std::map keeps the output deterministic, the
  // pairs are then ordered by their channels' positions.
  std::map<std::string_view, std::vector<std::size_t>> by_target;
  for (std::size_t c = 0; c < channels.size(); ++c) {
    const std::string& id = channels[c].channel_id;
    sensors[c] = std::string(core::SensorIdOf(id, sensor_map));
    const std::string_view target = TargetIdOf(id);
    if (target.empty()) {
      why_not[c] = "no target in the channel id (expected SENSOR/TARGET)";
    } else if (!station.contains(sensors[c])) {
      why_not[c] = "sensor \"" + sensors[c] + "\" not in the station file";
    } else if (!channels[c].has_samples) {
      why_not[c] = "no usable sample";
    } else {
      by_target[target].push_back(c);
    }
  }
  for (const auto& [target, members] : by_target) {
    for (std::size_t i = 0; i < members.size(); ++i) {
      for (std::size_t j = i + 1; j < members.size(); ++j) {
        const ChannelSpan& a = channels[members[i]];
        const ChannelSpan& b = channels[members[j]];
        if (sensors[members[i]] == sensors[members[j]]) continue;
        const std::int64_t overlap_ns =
            std::min(a.t_last_ns, b.t_last_ns) - std::max(a.t_first_ns, b.t_first_ns);
        if (overlap_ns <= 0) continue;
        out.pairs.push_back({std::string(target),
                             {members[i], members[j]},
                             {sensors[members[i]], sensors[members[j]]},
                             overlap_ns});
      }
    }
  }
  std::sort(out.pairs.begin(), out.pairs.end(),
            [](const JointTrackPair& x, const JointTrackPair& y) { return x.channel < y.channel; });
  std::vector<bool> paired(channels.size(), false);
  for (const JointTrackPair& p : out.pairs) paired[p.channel[0]] = paired[p.channel[1]] = true;
  for (const auto& [target, members] : by_target) {
    for (std::size_t c : members) {
      if (paired[c]) continue;
      const bool other_sensor = std::any_of(
          members.begin(), members.end(), [&](std::size_t o) { return sensors[o] != sensors[c]; });
      why_not[c] = other_sensor ? "no time overlap with another sensor's channel of target \"" +
                                      std::string(target) + "\""
                                : "no other sensor in the station file sees target \"" +
                                      std::string(target) + "\"";
    }
  }
  for (std::size_t c = 0; c < channels.size(); ++c) {
    if (!paired[c]) out.not_joint.push_back({c, sensors[c], why_not[c]});
  }
  return out;
}

}  // namespace goniobias::cli
