// `goniobias estimate`: the offline estimator over a recorded CSV file or CCSDS TDM, one JSON
// report per channel; and `goniobias example`: writes a synthetic recorded file with known truth.
#pragma once

#include <CLI/CLI.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cli/estimate_report.h"
#include "cli/station_file.h"
#include "goniobias/core/estimator.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/sensor_estimate.h"
#include "goniobias/core/sensor_id.h"
#include "goniobias/core/two_sensor.h"
#include "io/csv_reader.h"

namespace goniobias::cli {

struct EstimateSettings {
  double default_sigma_beta_rad = 10.0 * core::kArcsecToRad;
  double default_sigma_alpha_rad = 10.0 * core::kArcsecToRad;
  // The defaults above were given by the user (--sigma-*-arcsec): they then declare the noise.
  bool default_sigma_beta_declared = false;
  bool default_sigma_alpha_declared = false;
  // Unset (--sigma-source auto): per channel, residuals when a sample had no sigma from the file
  // and none was declared by a flag, declared otherwise. Set: that source for every channel.
  std::optional<core::SigmaSource> sigma_source;
  core::EstimatorOptions estimator;
  // Passes and sensors (docs/sensors.md): passes.estimator is replaced by `estimator` above.
  core::PassConfig passes;
  core::SensorCombinerConfig sensor;
  core::SensorMap sensor_map;  // explicit channel -> sensor; others by the '/' prefix rule
  // Set (--station): the channels are associated into joint tracks and fitted two by two
  // (joint_tracks.h); the report gains "joint_tracks", "not_joint_tracked" and per sensor S_alpha.
  std::optional<StationSensors> station;
  core::TwoSensorOptions two_sensor;
};

// Estimates every channel of parsed CSV or TDM data. Channels appear in order of first appearance;
// a channel's rows are taken in time order. Refused rows (the reader's and the estimator's) are
// counted per channel with their reason and line numbers. Each channel says its "input_format";
// a TDM channel adds "angle_type", "tdm_segments" and "corrections_applied"
// {"angle_1_deg","angle_2_deg","added_by_reader"} (null numbers and a "sets" list when its
// segments disagree); a TDM report adds top-level "skipped_observables" {KEYWORD: lines} and
// "time_scale". Never throws on data.
//
// Each channel also reports "passes": its samples split at gaps and manoeuvres, one estimate per
// pass (core/pass.h); and the report has "sensors": per sensor (core/sensor_id.h) the combination
// of its channels' ok passes (core/sensor_estimate.h), fed in the order the service closes them
// (pipeline/pass_order.h), so that a replay of the file gives the same sensor numbers.
//
// With settings.station: the joint tracks of the two-sensor estimate (joint_tracks.h).
//
// *estimated (when given) receives, per channel in the same order, the samples the estimator was
// given and its estimate: what `--tdm-out` writes.
struct EstimatedChannel {
  std::string channel_id;
  std::vector<core::Sample> samples;  // time order; sigma defaults filled in; alpha as read
  core::BiasEstimate estimate;
  std::size_t n_refused = 0;  // rows refused by the reader or the estimator
  bool from_passes = false;   // `estimate` is the combination of the channel's passes
};
nlohmann::json EstimateChannels(const io::CsvData& data, const EstimateSettings& settings,
                                std::vector<EstimatedChannel>* estimated = nullptr);

// The report ("channels" and "sensors") of finished channel streams, in the order given (first
// appearance): what EstimateChannels returns for the same rows, whether they were held in memory
// or streamed (estimate_stream.h). `format` is "csv" or "tdm"; `sources` TDM's, else empty.
class ChannelStream;
nlohmann::json ReportChannels(const std::vector<const ChannelStream*>& streams,
                              const EstimateSettings& settings, const std::string& format,
                              const std::map<std::string, io::ChannelSource>& sources);

void RegisterEstimateCommand(CLI::App& app, int* exit_code);
void RegisterExampleCommand(CLI::App& app, int* exit_code);

}  // namespace goniobias::cli
