// Per-axis noise level of a window from the residuals of its planar fit (internal/fit.h,
// EstimateAxisNoise; docs/method.md §6.8).
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "internal/expects.h"
#include "internal/fit.h"
#include "internal/sampson_kernel.h"

namespace goniobias::core {

using internal::Row;

namespace {
using Vec3 = Eigen::Vector3d;
}  // namespace

internal::AxisNoise internal::EstimateAxisNoise(std::span<const Sample> samples, double s_beta_rad,
                                                const Eigen::Vector3d& normal,
                                                std::vector<double>& scratch) {
  GONIOBIAS_EXPECTS(internal::AreValidWithResolvedSigmas(samples));
  const Vec3 n = normal.normalized();
  const double cs = std::cos(s_beta_rad), ss = std::sin(s_beta_rad);
  scratch.resize(3 * samples.size());
  const std::span<double> r2(scratch.data(), samples.size());
  const std::span<double> fb(scratch.data() + samples.size(), samples.size());
  const std::span<double> sorted(scratch.data() + 2 * samples.size(), samples.size());
  std::size_t m = 0;
  for (const Sample& s : samples) {
    const Row w = MakeRow(s, 0.0);
    const Corrected c = Correct(w, cs, ss);
    const double g = n.dot(c.u), gb = n.dot(c.ub);
    const double ga = c.cb * (n[0] * w.ea[0] + n[1] * w.ea[1]);
    const double vb = w.var_b * gb * gb, va = w.var_a * ga * ga;
    if (!(vb + va > 0.0)) continue;
    r2[m] = g * g / (vb + va);
    fb[m] = vb / (vb + va);
    ++m;
  }
  AxisNoise out;
  if (m < 4) return out;
  // Robust level first (the median of chi2(1) is 0.4549), so that outliers the fit rejected do
  // not inflate the noise they are judged against.
  std::copy(r2.begin(), r2.begin() + static_cast<std::ptrdiff_t>(m), sorted.begin());
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(m / 2),
                   sorted.begin() + static_cast<std::ptrdiff_t>(m));
  const double cut = 25.0 * std::max(sorted[m / 2] / 0.4549, std::numeric_limits<double>::min());
  double sum = 0.0;
  int used = 0;
  for (std::size_t i = 0; i < m; ++i) {
    if (r2[i] > cut) continue;
    sum += r2[i];
    ++used;
  }
  out.n_used = used;
  if (used < 4) return out;
  // Each residual took ~3/n of a degree of freedom for the three fitted parameters.
  const double dof_correction = static_cast<double>(used) / static_cast<double>(used - 3);
  const double common = sum / static_cast<double>(used) * dof_correction;
  out.scale_beta = out.scale_alpha = std::sqrt(common);
  if (used < kMinAxisNoiseSamples || !(common > 0.0)) return out;
  // Iteratively reweighted regression of r^2 on (f_beta, f_alpha), started at the common level.
  double kb = common, ka = common;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (int pass = 0; pass < 4; ++pass) {
    Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < m; ++i) {
      if (r2[i] > cut) continue;
      const Eigen::Vector2d x(fb[i], 1.0 - fb[i]);
      const double pred = std::max(kb * x[0] + ka * x[1], 1e-3 * common);
      const double wt = 1.0 / (pred * pred);
      a.noalias() += wt * x * x.transpose();
      b.noalias() += wt * r2[i] * x;
    }
    const Eigen::LDLT<Eigen::Matrix2d> ldlt(a);
    if (ldlt.info() != Eigen::Success) return out;
    const Eigen::Vector2d k = ldlt.solve(b) * dof_correction;
    cov = 2.0 * ldlt.solve(Eigen::Matrix2d::Identity()) * dof_correction * dof_correction;
    if (!k.allFinite() || !cov.allFinite()) return out;
    // An axis with no visible noise of its own keeps a floor of 1 % of the common variance
    // (10 % in sigma), so that its weight stays finite.
    kb = std::max(k[0], kAxisNoiseFloor * common);
    ka = std::max(k[1], kAxisNoiseFloor * common);
  }
  // Only where each variance is determined on its own: elsewhere the split's own error (and the
  // feedback between a wrong split and the plane it biases) does more harm to the drift tests
  // than the declared ratio, and the common scale is kept.
  const double level = std::max(common, 0.5 * (kb + ka));
  if (!(std::sqrt(cov(0, 0)) <= kMaxAxisNoiseRelativeError * level) ||
      !(std::sqrt(cov(1, 1)) <= kMaxAxisNoiseRelativeError * level)) {
    // The common scale, but with the uncertainty of the split it stands for (relative to the
    // common level), which the drift tests then allow for.
    if (cov.allFinite()) {
      out.relative_variance_cov = cov / (common * common);
      out.relative_variances = Eigen::Vector2d(kb, ka) / common;
    }
    return out;
  }
  out.scale_beta = std::sqrt(kb);
  out.scale_alpha = std::sqrt(ka);
  out.per_axis = true;
  out.relative_variance_cov =
      cov.cwiseQuotient(Eigen::Vector2d(kb, ka) * Eigen::Vector2d(kb, ka).transpose());
  return out;
}

}  // namespace goniobias::core
