#include "goniobias/core/synthetic_nonplanar.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace goniobias::core {
namespace {

Eigen::Vector3d ToVector(const Direction& d) {
  return {std::cos(d.beta_rad) * std::cos(d.alpha_rad),
          std::cos(d.beta_rad) * std::sin(d.alpha_rad), std::sin(d.beta_rad)};
}
Eigen::Vector3d NormalOf(double theta, double mu) {
  return {std::sin(theta) * std::sin(mu), std::sin(theta) * std::cos(mu), -std::cos(theta)};
}

}  // namespace

std::vector<Sample> MakeNonPlanarTrack(const NonPlanarSpec& spec, std::mt19937_64& rng) {
  const TrackSpec& b = spec.base;
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<Sample> out;
  out.reserve(static_cast<std::size_t>(std::max(b.n_samples, 0)));
  const bool manoeuvre = spec.manoeuvre_fraction > 0.0 && spec.manoeuvre_fraction < 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // applied after the manoeuvre
  bool turned = false;
  for (int i = 0; i < b.n_samples; ++i) {
    const double f = b.n_samples > 1 ? static_cast<double>(i) / (b.n_samples - 1) : 0.0;
    const double theta = b.inclination_rad + (f - 0.5) * spec.inclination_turn_rad;
    const double mu = b.node_rad + (f - 0.5) * spec.node_turn_rad;
    const double phase = b.phase_start_rad + f * b.arc_rad;
    if (manoeuvre && !turned && f >= spec.manoeuvre_fraction) {
      // Turn the plane about the current direction: the object keeps its position, its path
      // continues on the rotated great circle.
      const Eigen::Vector3d axis = ToVector(PlaneDirection(theta, mu, phase));
      rotation = Eigen::AngleAxisd(spec.manoeuvre_turn_rad, axis).toRotationMatrix();
      turned = true;
    }
    Eigen::Vector3d u = rotation * ToVector(PlaneDirection(theta, mu, phase));
    if (spec.wobble_amplitude_rad != 0.0) {
      const double eps = spec.wobble_amplitude_rad *
                         std::sin(2.0 * kPi * spec.wobble_cycles * f + spec.wobble_phase_rad);
      const Eigen::Vector3d n = rotation * NormalOf(theta, mu);
      u = (std::cos(eps) * (u - n * n.dot(u)).normalized() + std::sin(eps) * n).eval();
    }
    Sample s;
    s.t_ns = b.t0_ns + static_cast<std::int64_t>(i) * b.dt_ns;
    const double nb = b.add_noise ? b.sigma_beta_rad * unit(rng) : 0.0;
    const double na = b.add_noise ? b.sigma_alpha_rad * unit(rng) : 0.0;
    s.beta_rad = std::asin(std::clamp(u[2], -1.0, 1.0)) + b.s_beta_rad + nb;
    s.alpha_rad = NormalizeAlphaRad(std::atan2(u[1], u[0]) + b.s_alpha_rad + na);
    s.sigma_beta_rad = b.sigma_beta_rad;
    s.sigma_alpha_rad = b.sigma_alpha_rad;
    out.push_back(s);
  }
  return out;
}

}  // namespace goniobias::core
