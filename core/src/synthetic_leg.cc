// Straight-line flights seen from a sensor (synthetic_leg.h).
#include "goniobias/core/synthetic_leg.h"

#include <algorithm>
#include <cmath>

namespace goniobias::core {

StraightLegSpec PeakingLeg(double peak_elevation_rad, double height_m, double heading_rad,
                           double speed_mps, double duration_s) {
  // Closest approach at t = duration / 2, `offset` to the right of the track.
  const double offset_m = height_m / std::tan(peak_elevation_rad);
  const double half_m = 0.5 * speed_mps * duration_s;
  const double de = std::sin(heading_rad), dn = std::cos(heading_rad);  // along track (E, N)
  StraightLegSpec spec;
  spec.start_enu_m = {-half_m * de + offset_m * dn, -half_m * dn - offset_m * de, height_m};
  spec.velocity_enu_mps = {speed_mps * de, speed_mps * dn, 0.0};
  spec.duration_s = duration_s;
  return spec;
}

std::vector<Sample> MakeStraightLeg(const StraightLegSpec& spec, std::mt19937_64& rng) {
  std::normal_distribution<double> unit(0.0, 1.0);
  const auto n_samples = static_cast<std::int64_t>(
                             std::floor(spec.duration_s * 1e9 / static_cast<double>(spec.dt_ns))) +
                         1;
  std::vector<Sample> out;
  out.reserve(static_cast<std::size_t>(std::max<std::int64_t>(n_samples, 0)));
  const bool with_pointing = std::any_of(spec.pointing.rad.begin(), spec.pointing.rad.end(),
                                         [](double v) { return v != 0.0; });
  for (std::int64_t i = 0; i < n_samples; ++i) {
    const double t_s = static_cast<double>(i * spec.dt_ns) * 1e-9;
    const double e = spec.start_enu_m[0] + spec.velocity_enu_mps[0] * t_s;
    const double n = spec.start_enu_m[1] + spec.velocity_enu_mps[1] * t_s;
    const double u = spec.start_enu_m[2] + spec.velocity_enu_mps[2] * t_s;
    const double horizontal = std::hypot(e, n);
    double el = std::atan2(u, horizontal);
    double az = horizontal > 0.0 ? std::atan2(e, n) : 0.0;
    if (with_pointing) {
      if (!(el > 0.0 && el < kPi / 2.0)) continue;
      const PointingDirection measured = ApplyPointing(spec.pointing, el, az);
      el = measured.beta_rad;
      az = measured.alpha_rad;
    }
    const double nb = spec.add_noise ? spec.sigma_beta_rad * unit(rng) : 0.0;
    const double na = spec.add_noise ? spec.sigma_alpha_rad * unit(rng) : 0.0;
    Sample s;
    s.t_ns = spec.t0_ns + i * spec.dt_ns;
    s.beta_rad = el + spec.s_beta_rad + nb;
    s.alpha_rad = az + spec.s_alpha_rad + na;
    // Past the zenith the bias model itself ends (a mount reports 180 deg - beta and turns its
    // azimuth, or stops): such a sample is not reported, as the service would refuse it.
    if (std::abs(s.beta_rad) > kPi / 2.0) continue;
    s.alpha_rad = NormalizeAlphaRad(s.alpha_rad);
    s.sigma_beta_rad = spec.sigma_beta_rad;
    s.sigma_alpha_rad = spec.sigma_alpha_rad;
    out.push_back(s);
  }
  return out;
}

StraightLegSpec RandomStationLeg(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  StraightLegSpec s;
  const double r0 = 10e3 + 30e3 * u01(rng), b0 = 2.0 * kPi * u01(rng);
  s.start_enu_m = {r0 * std::sin(b0), r0 * std::cos(b0), 1.5e3 + 7.5e3 * u01(rng)};
  const double h = b0 + kPi + (-0.9 + 1.8 * u01(rng));
  s.velocity_enu_mps = {200.0 * std::sin(h), 200.0 * std::cos(h), -8.0 + 16.0 * u01(rng)};
  s.duration_s = 180.0 + 120.0 * u01(rng);
  s.sigma_beta_rad = s.sigma_alpha_rad = 5.0 * kArcsecToRad;
  return s;
}

std::array<double, 3> StraightLegNormal(const StraightLegSpec& spec) {
  // (north, east, up) components of start and velocity.
  const double p[3] = {spec.start_enu_m[1], spec.start_enu_m[0], spec.start_enu_m[2]};
  const double v[3] = {spec.velocity_enu_mps[1], spec.velocity_enu_mps[0],
                       spec.velocity_enu_mps[2]};
  std::array<double, 3> c = {p[1] * v[2] - p[2] * v[1], p[2] * v[0] - p[0] * v[2],
                             p[0] * v[1] - p[1] * v[0]};
  const double norm = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
  for (double& x : c) x /= norm;
  return c;
}

}  // namespace goniobias::core
