// Synthetic tracks of one target seen by two angle sensors, with known biases, noise and clock
// offset: the ground truth for the two-sensor tests and benchmark. Deterministic for a seed
// (std::mt19937_64 and the libstdc++ normal distribution).
//
// Each sensor samples at its own epochs: sensor 0 at t0 + i / rate, sensor 1 at t0 + phase +
// start + i / rate (not simultaneous with sensor 0). The true directions come from the leg
// (two_sensor.h) through the exact WGS-84 geometry (geodesy.h); the measured angles are true +
// bias + noise (bias = measured - true), azimuth normalised to (-pi, pi].
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <random>
#include <vector>

#include "goniobias/core/geodesy.h"
#include "goniobias/core/two_sensor.h"
#include "goniobias/core/types.h"

namespace goniobias::core {

struct TwoSensorScenario {
  // Default: 8 km east-west baseline at 45 deg N.
  std::array<GeodeticPosition, 2> sensors{GeodeticPosition{45.0, 7.0, 300.0},
                                          GeodeticPosition{45.0, 7.1014625, 350.0}};
  TwoSensorLeg leg;  // the target both sensors see
  std::optional<TwoSensorLeg>
      leg_sensor1;        // set: sensor 1 sees this other target (mis-association)
  double rate_hz = 10.0;  // per sensor
  std::int64_t t0_ns = 1'000'000'000'000;
  std::int64_t sensor1_phase_ns = 37'000'000;  // sensor 1's epochs are not sensor 0's
  double sensor1_start_s = 0.0;      // sensor 1's span within the leg: [start, start + duration]
  double sensor1_duration_s = -1.0;  // < 0: to the leg's end
  std::array<double, 2> s_beta_rad{0.0, 0.0};
  std::array<double, 2> s_alpha_rad{0.0, 0.0};
  double sigma_beta_rad = 5.0 * kArcsecToRad;  // noise added, and the sigma reported
  double sigma_alpha_rad = 5.0 * kArcsecToRad;
  bool add_noise = true;        // false: report the sigmas, add no noise
  double clock_offset_s = 0.0;  // sensor 1 stamps = true time + this
};

struct TwoSensorTracks {
  std::array<std::vector<Sample>, 2> samples;
};

// True position of the leg at time t_s after its start, in sensor 0's ENU frame (origin there).
Eigen::Vector3d LegPositionEnu(const TwoSensorLeg& leg, double t_s);

TwoSensorTracks MakeTwoSensorTracks(const TwoSensorScenario& scenario, std::mt19937_64& rng);

}  // namespace goniobias::core
