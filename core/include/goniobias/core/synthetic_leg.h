// Synthetic straight-line flights seen from a sensor: the ground truth for the pass binning, the
// zenith and the station-scale tests and benchmarks. Deterministic for a given seed.
//
// Geometry: the sensor sits at the origin of a local east-north-up frame; the target moves on a
// straight line p(t) = start + velocity t. A line and the origin span a plane, so every true
// direction lies on one great circle, however fast the azimuth turns: an aircraft that passes
// 26 m beside the zenith at 3 km height turns its azimuth by 180 deg within a second. Angles are
// reported as an az/el mount does: beta = elevation, alpha = azimuth clockwise from north, so the
// direction vector u(beta, alpha) of the estimator is (north, east, up) / range.
#pragma once

#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "goniobias/core/pointing_model.h"
#include "goniobias/core/types.h"

namespace goniobias::core {

struct StraightLegSpec {
  std::array<double, 3> start_enu_m = {-30'000.0, 0.0, 3'000.0};
  std::array<double, 3> velocity_enu_mps = {200.0, 0.0, 0.0};
  double duration_s = 300.0;
  std::int64_t t0_ns = 0;
  std::int64_t dt_ns = 100'000'000;             // 10 Hz
  double s_beta_rad = 0.0;                      // added to every elevation (measured - true)
  double s_alpha_rad = 0.0;                     // added to every azimuth
  double sigma_beta_rad = 4.0 * kArcsecToRad;   // noise added, and the sigma reported
  double sigma_alpha_rad = 4.0 * kArcsecToRad;  // noise added, and the sigma reported
  bool add_noise = true;
  // A pointing model applied to the true direction before the biases and the noise
  // (ApplyPointing); a sample at or below the horizon is then left out (the model ends there).
  PointingTerms pointing;
};

// The leg that peaks at `peak_elevation_rad` (in (0, pi/2]) at its middle: height `height_m`,
// ground track `height_m / tan(peak)` beside the sensor, flying along `heading_rad` (clockwise
// from north) at `speed_mps` for `duration_s`.
StraightLegSpec PeakingLeg(double peak_elevation_rad, double height_m, double heading_rad,
                           double speed_mps, double duration_s);

// A measured leg: samples every dt_ns, true elevation and azimuth of p(t) plus biases and Gaussian
// noise. A sample whose measured elevation bias or noise carries past 90 deg is left out (the
// model beta_hat = beta + S ends there; the service refuses it as beta_out_of_range). Alpha
// normalised. A sample at the exact zenith has azimuth 0 before noise (it is undefined there).
std::vector<Sample> MakeStraightLeg(const StraightLegSpec& spec, std::mt19937_64& rng);

// A leg of a station's traffic, drawn from `rng`: it starts 10-40 km out in any direction at
// 1.5-9 km height and flies roughly towards the sensor (heading within 0.9 rad of it) at
// 200 m/s, climbing or sinking up to 8 m/s, for 3-5 minutes at 10 Hz with 5" noise; many pass
// close to overhead, some sink to the horizon. The pointing-model tests and benchmark draw these.
StraightLegSpec RandomStationLeg(std::mt19937_64& rng);

// Unit normal (north, east, up) of the leg's plane through the sensor: start x velocity.
std::array<double, 3> StraightLegNormal(const StraightLegSpec& spec);

}  // namespace goniobias::core
