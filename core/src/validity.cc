// Chi-square and normal quantiles (Boost.Math) and the change-point search; see
// internal/validity.h.
#include "internal/validity.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>
#include <cmath>
#include <limits>

#include "internal/expects.h"

namespace goniobias::core::internal {
namespace {

namespace bmp = boost::math::policies;

// Core never throws on data and keeps no global state: every Boost.Math error is ignored (the
// preconditions exclude the domain errors; the others cannot occur for dof >= 1, 0 < p < 1), so
// nothing throws and nothing writes errno. promote_double<false>: evaluate in double, not long
// double. It is ~5x faster (0.4 us against 2 us at dof ~250) and still within 1e-15 relative of
// the long-double result over the range used (validity_test.cc), far below what a threshold needs.
using QuantilePolicy =
    bmp::policy<bmp::domain_error<bmp::ignore_error>, bmp::pole_error<bmp::ignore_error>,
                bmp::overflow_error<bmp::ignore_error>, bmp::underflow_error<bmp::ignore_error>,
                bmp::denorm_error<bmp::ignore_error>, bmp::evaluation_error<bmp::ignore_error>,
                bmp::rounding_error<bmp::ignore_error>,
                bmp::indeterminate_result_error<bmp::ignore_error>, bmp::promote_double<false>>;

}  // namespace

double NormalUpperQuantile(double p) {
  GONIOBIAS_EXPECTS(p > 0.0 && p < 1.0);
  const boost::math::normal_distribution<double, QuantilePolicy> standard(0.0, 1.0);
  return boost::math::quantile(boost::math::complement(standard, p));
}

double ChiSquareUpperQuantile(int dof, double p) {
  GONIOBIAS_EXPECTS(dof >= 1 && p > 0.0 && p < 1.0);
  // Closed forms where they exist: exact for dof = 2, and for dof = 1 as accurate as the normal
  // quantile and ~10x cheaper than the incomplete-gamma inversion (both run on every estimate).
  if (dof == 2) return -2.0 * std::log(p);
  if (dof == 1) {
    const double z = NormalUpperQuantile(0.5 * p);
    return z * z;
  }
  const boost::math::chi_squared_distribution<double, QuantilePolicy> chi2(dof);
  return boost::math::quantile(boost::math::complement(chi2, p));
}

ChangePoint FindPlaneChangePoint(std::span<const Sample> samples, double s_beta_rad,
                                 const Eigen::Vector3d& normal, int min_segment) {
  GONIOBIAS_EXPECTS(AreValidWithResolvedSigmas(samples));
  GONIOBIAS_EXPECTS(normal.squaredNorm() > 0.0);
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

}  // namespace goniobias::core::internal
