// `estimate --station`: the two-sensor joint fits of the associated channels (association.h,
// core/two_sensor.h) and what they add to the report: a top-level "joint_tracks" list, a
// "not_joint_tracked" list, and per sensor its S_alpha (and S_beta, when the joint fit is better
// than the combination of its passes). docs/two_sensor.md, "Offline: estimate --station".
#pragma once

#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "cli/association.h"
#include "cli/station_file.h"
#include "goniobias/core/estimator.h"
#include "goniobias/core/two_sensor.h"
#include "goniobias/core/types.h"

namespace goniobias::cli {

// One channel as the joint fit needs it (in the order of the report's "channels").
struct JointTrackInput {
  std::string channel_id;
  std::span<const core::Sample> samples;  // time order, sigmas filled in, alpha normalised
  core::BiasEstimate single;              // its single-sensor estimate: the S_beta start
  bool sigmas_declared = true;            // false: placeholder sigmas (sigma source residuals)
};

// The S_beta start of a channel: its single-sensor estimate when that has a finite number,
// else 0 (the joint fit converges from 0 too; the start only saves iterations).
double SBetaStartRad(const core::BiasEstimate& single);

// Associates `channels`, runs core::EstimateTwoSensor on every joint track and updates *report
// (which has "sensors" from EstimateChannels): adds "joint_tracks" and "not_joint_tracked", and
// to every sensor "s_alpha_rad", "sigma_s_alpha_rad" (and _arcsec), "joint_track" (index or
// null) and "method". A sensor takes S_alpha from its ok joint track with the smallest S_alpha
// sigma (fits sharing a channel are correlated: not combined), and S_beta from the same fit when
// that sigma is below the pass combination's ("method": "two_sensor"; the combination's numbers
// move to "pass_combination"). A fit on placeholder sigmas is reported but never used. NaN is
// written as null. Never throws on data.
void AddJointTracks(const std::vector<JointTrackInput>& channels, const core::SensorMap& sensor_map,
                    const StationSensors& station, const core::TwoSensorOptions& options,
                    nlohmann::json* report);

// One line per joint track and per channel not joint-tracked, for `estimate --table`.
std::string JointTracksTable(const nlohmann::json& report);

}  // namespace goniobias::cli
