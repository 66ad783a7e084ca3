#include "goniobias/core/synthetic.h"

#include <algorithm>
#include <cmath>

namespace goniobias::core {

Direction PlaneDirection(double inclination_rad, double node_rad, double phase_rad) {
  const double st = std::sin(inclination_rad), ct = std::cos(inclination_rad);
  const double sm = std::sin(node_rad), cm = std::cos(node_rad);
  const double n[3] = {st * sm, st * cm, -ct};
  const double e1[3] = {-cm, sm, 0.0};
  const double e2[3] = {n[1] * e1[2] - n[2] * e1[1], n[2] * e1[0] - n[0] * e1[2],
                        n[0] * e1[1] - n[1] * e1[0]};
  const double c = std::cos(phase_rad), s = std::sin(phase_rad);
  const double u[3] = {c * e1[0] + s * e2[0], c * e1[1] + s * e2[1], c * e1[2] + s * e2[2]};
  return {std::asin(std::clamp(u[2], -1.0, 1.0)), std::atan2(u[1], u[0])};
}

std::vector<Sample> MakeTrack(const TrackSpec& spec, std::mt19937_64& rng) {
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<Sample> out;
  out.reserve(static_cast<std::size_t>(std::max(spec.n_samples, 0)));
  for (int i = 0; i < spec.n_samples; ++i) {
    const double f = spec.n_samples > 1 ? static_cast<double>(i) / (spec.n_samples - 1) : 0.0;
    const Direction d = PlaneDirection(spec.inclination_rad, spec.node_rad,
                                       spec.phase_start_rad + f * spec.arc_rad);
    Sample s;
    s.t_ns = spec.t0_ns + static_cast<std::int64_t>(i) * spec.dt_ns;
    const double nb =
        spec.add_noise && spec.sigma_beta_rad > 0.0 ? spec.sigma_beta_rad * unit(rng) : 0.0;
    const double na =
        spec.add_noise && spec.sigma_alpha_rad > 0.0 ? spec.sigma_alpha_rad * unit(rng) : 0.0;
    s.beta_rad = d.beta_rad + spec.s_beta_rad + nb;
    s.alpha_rad = NormalizeAlphaRad(d.alpha_rad + spec.s_alpha_rad + na);
    s.sigma_beta_rad = spec.sigma_beta_rad;
    s.sigma_alpha_rad = spec.sigma_alpha_rad;
    out.push_back(s);
  }
  return out;
}

}  // namespace goniobias::core
