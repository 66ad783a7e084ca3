// Geometry of the likelihood fit (fit.h): the tangent basis of the plane steps, one sample's
// Sampson residual for the tests, the workspace's per-sample precomputation, the plane angles of
// eq. (5) and the algebraic start normal.
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "goniobias/core/fit.h"
#include "internal/expects.h"
#include "internal/fit.h"
#include "internal/sampson_kernel.h"

namespace goniobias::core {

using internal::MakeRow;
using internal::Row;

namespace {
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
}  // namespace

// Built from the coordinate axis least aligned with n, so never degenerate.
void internal::TangentBasis(const Eigen::Vector3d& n, Eigen::Vector3d* t1, Eigen::Vector3d* t2) {
  GONIOBIAS_EXPECTS(t1 != nullptr && t2 != nullptr);
  Eigen::Index i = 0;
  n.cwiseAbs().minCoeff(&i);
  const Vec3 axis = Vec3::Unit(i);
  *t1 = axis.cross(n).normalized();
  *t2 = n.cross(*t1);
}

internal::SampsonResidual internal::EvaluateSampsonResidual(const Sample& sample, double s_beta_rad,
                                                            const Eigen::Vector3d& normal) {
  GONIOBIAS_EXPECTS(sample.sigma_beta_rad > 0.0 && sample.sigma_alpha_rad > 0.0);
  const Vec3 n = normal.normalized();
  Vec3 t1, t2;
  TangentBasis(n, &t1, &t2);
  const Row w = MakeRow(sample, 0.0);
  const Residual res =
      EvaluateRow(w, Correct(w, std::cos(s_beta_rad), std::sin(s_beta_rad)), n, t1, t2);
  SampsonResidual out;
  out.r = res.r;
  out.gradient = Eigen::Vector3d(res.dr_ds, res.dr_dc[0], res.dr_dc[1]);
  return out;
}

void FitWorkspace::Prepare(std::span<const Sample> samples) {
  rows.resize(samples.size());
  if (samples.empty()) return;
  const double t0 = static_cast<double>(samples.front().t_ns);
  const double t1 = static_cast<double>(samples.back().t_ns);
  const bool by_time = t1 > t0;
  const double n_minus_1 = std::max<double>(1.0, static_cast<double>(samples.size() - 1));
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double f = by_time ? (static_cast<double>(samples[i].t_ns) - t0) / (t1 - t0)
                             : static_cast<double>(i) / n_minus_1;
    rows[i] = MakeRow(samples[i], 2.0 * f - 1.0);
  }
}

Eigen::Vector3d PlaneNormalFromAngles(double inclination_rad, double node_rad) {
  const double st = std::sin(inclination_rad);
  return {st * std::sin(node_rad), st * std::cos(node_rad), -std::cos(inclination_rad)};
}

void PlaneAnglesFromNormal(const Eigen::Vector3d& normal, double* inclination_rad,
                           double* node_rad) {
  GONIOBIAS_EXPECTS(inclination_rad != nullptr && node_rad != nullptr);
  const Vec3 n = normal.normalized();
  *inclination_rad = std::atan2(std::hypot(n[0], n[1]), -n[2]);
  *node_rad = std::atan2(n[0], n[1]);
}

Eigen::Vector3d AlgebraicPlaneNormal(std::span<const Sample> samples, double s_beta_rad) {
  Mat3 scatter = Mat3::Zero();
  Vec3 first = Vec3::Zero(), mid = Vec3::Zero(), last = Vec3::Zero();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double b = samples[i].beta_rad - s_beta_rad, a = samples[i].alpha_rad;
    const Vec3 u(std::cos(b) * std::cos(a), std::cos(b) * std::sin(a), std::sin(b));
    scatter.noalias() += u * u.transpose();
    if (i == 0) first = u;
    if (i == samples.size() / 2) mid = u;
    if (i + 1 == samples.size()) last = u;
  }
  Eigen::SelfAdjointEigenSolver<Mat3> eig;
  eig.computeDirect(scatter);
  Vec3 n = eig.eigenvectors().col(0);
  if (n.dot(first.cross(mid) + mid.cross(last)) < 0.0) n = -n;
  return n;
}

}  // namespace goniobias::core
