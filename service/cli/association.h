// Association of channels into joint tracks for the two-sensor estimate (docs/two_sensor.md):
// channels of different sensors that name the same target and overlap in time saw one target from
// two places, so their rays must meet on one trajectory. Pure functions, no I/O.
//
// Rule. A channel's sensor is core::SensorIdOf (an explicit sensor map, else the id prefix before
// the first '/'); its target is the part of the id after the first '/' ("A/TGT-1" -> "TGT-1"), so
// that a map can move a channel to another sensor while the id still names the target. An id
// without '/' names no target and is never joint-tracked. Every pair of channels of one target
// whose sensors differ, are both in the station file and whose sample spans overlap is a joint
// track, in order of first appearance of its channels. With three or more sensors on one target,
// each pair is its own joint track (a fit of more than two sensors is not implemented); the pairs
// then share data, so their estimates are correlated and are not combined with each other.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "cli/station_file.h"
#include "goniobias/core/sensor_id.h"

namespace goniobias::cli {

// One channel as the association sees it: its id and the time span of its usable samples.
struct ChannelSpan {
  std::string channel_id;
  std::int64_t t_first_ns = 0;
  std::int64_t t_last_ns = 0;
  bool has_samples = false;  // false: no usable sample, never joint-tracked
};

struct JointTrackPair {
  std::string target_id;
  std::array<std::size_t, 2> channel{};  // indices into the spans given; channel[0] first seen
  std::array<std::string, 2> sensor_id;
  std::int64_t overlap_ns = 0;  // common span of the two channels' samples
};

// A channel in no joint track, and why.
struct NotJointTracked {
  std::size_t channel = 0;  // index into the spans given
  std::string sensor_id;
  std::string reason;  // for people: "sensor not in the station file", ...
};

struct Association {
  std::vector<JointTrackPair> pairs;
  std::vector<NotJointTracked> not_joint;  // in channel order
};

// The target part of a channel id: core::TargetIdOf (shared with the live joint-track stage).
using core::TargetIdOf;

// Forms the joint tracks of `channels` (see the rule above). Every channel is either in at least
// one pair or listed once in not_joint. Deterministic; allocates the result.
Association AssociateChannels(const std::vector<ChannelSpan>& channels,
                              const core::SensorMap& sensor_map, const StationSensors& station);

}  // namespace goniobias::cli
