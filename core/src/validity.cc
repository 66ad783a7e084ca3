// Chi-square quantiles and the change-point search; see validity.h.
#include "goniobias/core/validity.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

namespace goniobias::core {

double NormalUpperQuantile(double p) {
  // Start from the tail asymptote, then Newton on Q(z) = erfc(z / sqrt 2) / 2 = p.
  const bool upper = p < 0.5;
  const double q = upper ? p : 1.0 - p;
  double z = std::sqrt(-2.0 * std::log(q));
  z -= (2.515517 + 0.802853 * z + 0.010328 * z * z) /
       (1.0 + 1.432788 * z + 0.189269 * z * z + 0.001308 * z * z * z);  // Abramowitz-Stegun 26.2.23
  for (int i = 0; i < 4; ++i) {
    const double f = 0.5 * std::erfc(z / std::sqrt(2.0)) - q;
    const double pdf = std::exp(-0.5 * z * z) / std::sqrt(2.0 * kPi);
    z += f / pdf;
  }
  return upper ? z : -z;
}

double ChiSquareUpperQuantile(int dof, double p) {
  if (dof == 2) return -2.0 * std::log(p);
  if (dof == 1) {
    const double z = NormalUpperQuantile(0.5 * p);
    return z * z;
  }
  const double k = static_cast<double>(dof);
  const double c = 2.0 / (9.0 * k);
  const double t = 1.0 - c + NormalUpperQuantile(p) * std::sqrt(c);
  return k * t * t * t;
}

ChangePoint FindPlaneChangePoint(std::span<const Sample> samples, double s_beta_rad,
                                 const Eigen::Vector3d& normal, int min_segment) {
  ChangePoint out;
  const int n = static_cast<int>(samples.size());
  if (min_segment < 3 || n < 2 * min_segment) return out;
  const Eigen::Vector3d nn = normal.normalized();
  const auto weighted = [&](const Sample& s) {
    const double b = s.beta_rad - s_beta_rad;
    const double cb = std::cos(b), sb = std::sin(b), ca = std::cos(s.alpha_rad),
                 sa = std::sin(s.alpha_rad);
    const Eigen::Vector3d u(cb * ca, cb * sa, sb);
    const double gb = nn.dot(Eigen::Vector3d(-sb * ca, -sb * sa, cb));
    const double ga = cb * (nn[1] * ca - nn[0] * sa);
    const double w2 = s.sigma_beta_rad * s.sigma_beta_rad * gb * gb +
                      s.sigma_alpha_rad * s.sigma_alpha_rad * ga * ga;
    return Eigen::Matrix3d(u * u.transpose() / w2);
  };
  const auto lambda_min = [](const Eigen::Matrix3d& m) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(m, Eigen::EigenvaluesOnly);
    return std::max(0.0, eig.eigenvalues()[0]);
  };
  Eigen::Matrix3d total = Eigen::Matrix3d::Zero();
  for (const Sample& s : samples) total += weighted(s);
  const int step = std::max(1, n / 128);
  Eigen::Matrix3d left = Eigen::Matrix3d::Zero();
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < n - min_segment; ++k) {
    left += weighted(samples[k]);
    const int split = k + 1;
    if (split < min_segment || (split - min_segment) % step != 0) continue;
    const double misfit = lambda_min(left) + lambda_min(total - left);
    if (misfit < best) {
      best = misfit;
      out.split = split;
    }
  }
  if (out.split >= 0) out.misfit_drop = lambda_min(total) - best;
  return out;
}

}  // namespace goniobias::core
