// Synthetic two-sensor tracks; the conventions are in synthetic_two_sensor.h.
#include "goniobias/core/synthetic_two_sensor.h"

#include <algorithm>
#include <cmath>

namespace goniobias::core {

Eigen::Vector3d LegPositionEnu(const TwoSensorLeg& leg, double t_s) {
  return leg.start_enu_m + leg.velocity_enu_mps * t_s + 0.5 * leg.acceleration_enu_mps2 * t_s * t_s;
}

TwoSensorTracks MakeTwoSensorTracks(const TwoSensorScenario& scenario, std::mt19937_64& rng) {
  std::normal_distribution<double> unit(0.0, 1.0);
  const StationFrame frame0 = MakeStationFrame(scenario.sensors[0]);
  TwoSensorTracks out;
  for (int k = 0; k < 2; ++k) {
    const StationFrame frame = MakeStationFrame(scenario.sensors[k]);
    const TwoSensorLeg& leg =
        k == 1 && scenario.leg_sensor1.has_value() ? *scenario.leg_sensor1 : scenario.leg;
    const double start_s = k == 0 ? 0.0 : scenario.sensor1_start_s;
    const double duration_s = k == 0 || scenario.sensor1_duration_s < 0.0
                                  ? leg.duration_s - start_s
                                  : scenario.sensor1_duration_s;
    const double phase_s = k == 0 ? 0.0 : static_cast<double>(scenario.sensor1_phase_ns) * 1e-9;
    const int n = scenario.rate_hz > 0.0 && duration_s >= 0.0
                      ? static_cast<int>(std::floor((duration_s - phase_s) * scenario.rate_hz)) + 1
                      : 0;
    std::vector<Sample>& samples = out.samples[static_cast<std::size_t>(k)];
    samples.reserve(static_cast<std::size_t>(std::max(n, 0)));
    for (int i = 0; i < n; ++i) {
      const double t_s = start_s + phase_s + i / scenario.rate_hz;  // true time after t0
      const Eigen::Vector3d p_ecef = frame0.ecef_m + frame0.enu_to_ecef * LegPositionEnu(leg, t_s);
      const AzEl truth = AzElOfPoint(frame, p_ecef);
      const double stamp_s = t_s + (k == 1 ? scenario.clock_offset_s : 0.0);
      Sample s;
      s.t_ns = scenario.t0_ns + static_cast<std::int64_t>(std::llround(stamp_s * 1e9));
      const double nb = scenario.add_noise ? scenario.sigma_beta_rad * unit(rng) : 0.0;
      const double na = scenario.add_noise ? scenario.sigma_alpha_rad * unit(rng) : 0.0;
      s.beta_rad = truth.el_rad + scenario.s_beta_rad[static_cast<std::size_t>(k)] + nb;
      s.alpha_rad =
          NormalizeAlphaRad(truth.az_rad + scenario.s_alpha_rad[static_cast<std::size_t>(k)] + na);
      s.sigma_beta_rad = scenario.sigma_beta_rad;
      s.sigma_alpha_rad = scenario.sigma_alpha_rad;
      samples.push_back(s);
    }
  }
  return out;
}

}  // namespace goniobias::core
