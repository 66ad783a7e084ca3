// A synthetic station of real scale: many az/el sensors, each with its own constant S_beta and
// S_alpha shared by its channels, watching aircraft on straight legs (synthetic_leg.h) spread over
// days; the ground truth of the station-scale test and benchmark (docs/sensors.md "Station
// scale"). Deterministic for a seed (std::mt19937_64 and the libstdc++ distributions).
//
// Geometry of a leg: the aircraft starts 10-40 km from its sensor (horizontal range, any bearing)
// at 1.5-9 km height and flies level at about 200 m/s on a heading within +-20 deg of the line to
// the sensor, for 3-5 minutes at 10 Hz. It therefore passes close beside the sensor and often
// near the zenith, where the azimuth turns fast: the case that broke angle-space pass bins. Every
// leg is exactly planar through its sensor and no bias changes, so every `ok` pass and every
// sensor must lie within its sigma of the truth (a leg whose plane is within 2 deg of vertical is
// `weak_geometry` by design, and not `ok`).
//
// Channels: sensor k is "S%03d" (S000, S001, ...), its channels "S000/T1", "S000/T2", ... (the
// default sensor rule, sensor_id.h). Its passes are dealt to its channels in turn and placed one
// per equal slot of the time span, so that passes of one sensor never overlap and a channel's
// passes are separated by far more than the pass gap.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "goniobias/core/synthetic_leg.h"
#include "goniobias/core/types.h"

namespace goniobias::core {

struct StationSpec {
  int n_sensors = 100;
  int channels_per_sensor = 2;
  int passes_per_sensor = 12;  // legs per sensor, dealt to its channels in turn
  double days = 30.0;          // the passes spread over [t0, t0 + days)
  std::int64_t t0_ns = 0;
  std::int64_t dt_ns = 100'000'000;  // 10 Hz
  double max_abs_s_beta_rad = 120.0 * kArcsecToRad;
  double max_abs_s_alpha_rad = 120.0 * kArcsecToRad;
  double min_sigma_rad = 3.0 * kArcsecToRad;  // per sensor and axis, uniform in [min, max]
  double max_sigma_rad = 5.0 * kArcsecToRad;
  double min_start_range_m = 10'000.0, max_start_range_m = 40'000.0;
  double min_height_m = 1'500.0, max_height_m = 9'000.0;
  double min_speed_mps = 180.0, max_speed_mps = 220.0;
  double max_heading_offset_rad = 20.0 * kDegToRad;  // off the line to the sensor
  double min_duration_s = 180.0, max_duration_s = 300.0;
};

struct StationSensor {
  std::string sensor_id;                 // "S042"
  std::vector<std::string> channel_ids;  // "S042/T1", "S042/T2", ...
  double s_beta_rad = 0.0, s_alpha_rad = 0.0;
  double sigma_beta_rad = 0.0, sigma_alpha_rad = 0.0;
};

struct StationLeg {
  int sensor = 0;                // index into SyntheticStation::sensors
  int channel = 0;               // index into that sensor's channel_ids
  StraightLegSpec spec;          // geometry, times, the sensor's biases and noise
  std::uint64_t noise_seed = 0;  // MakeStationLeg draws the leg's noise from it
};

struct SyntheticStation {
  std::vector<StationSensor> sensors;
  std::vector<StationLeg> legs;  // in order of start time (ties: sensor order)
};

// The span's slot per pass must hold the longest leg plus two minutes (so that one channel's
// passes are always more than a 60 s gap apart): days * 86400 / passes_per_sensor >=
// max_duration_s + 120. Returns "" when `spec` is usable, else what is wrong.
std::string CheckStationSpec(const StationSpec& spec);

// The station's sensors and legs (no samples yet). Precondition: CheckStationSpec(spec) == "".
// Allocates; thread-safe.
SyntheticStation MakeStation(const StationSpec& spec, std::uint64_t seed);

// The measured samples of one leg (MakeStraightLeg with the leg's own noise seed): the same
// samples whatever order legs are made in. Allocates; thread-safe.
std::vector<Sample> MakeStationLeg(const StationLeg& leg);

// sqrt(CRLB(S_beta)) of one leg at the truth, from its noise-free samples and its plane
// (CrlbSigmaSBetaRad, StraightLegNormal). +inf for a plane that contains the pole axis.
double StationLegCrlbSigmaSBetaRad(const StationLeg& leg);

// Every sample of the station in time order (ties: leg order), as a live recording would hold
// them: sink(leg, sample). Only the legs open at a time are held in memory, so a month of a
// hundred sensors streams in a few megabytes. Allocates.
void ForEachStationSample(const SyntheticStation& station,
                          const std::function<void(const StationLeg&, const Sample&)>& sink);

}  // namespace goniobias::core
