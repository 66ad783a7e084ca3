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

namespace {

// Fills ws.rows from the samples, each row from make(i, tau) with tau the time normalised to
// [-1, 1] over the window (by index when the window has no time span).
template <typename MakeAt>
void FillRows(std::span<const Sample> samples, std::vector<Row>& rows, MakeAt make) {
  rows.resize(samples.size());
  if (samples.empty()) return;
  const double t0 = static_cast<double>(samples.front().t_ns);
  const double t1 = static_cast<double>(samples.back().t_ns);
  const bool by_time = t1 > t0;
  const double n_minus_1 = std::max<double>(1.0, static_cast<double>(samples.size() - 1));
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double f = by_time ? (static_cast<double>(samples[i].t_ns) - t0) / (t1 - t0)
                             : static_cast<double>(i) / n_minus_1;
    rows[i] = make(i, 2.0 * f - 1.0);
  }
}

}  // namespace

void FitWorkspace::Prepare(std::span<const Sample> samples) {
  FillRows(samples, rows, [&](std::size_t i, double tau) { return MakeRow(samples[i], tau); });
}

void FitWorkspace::Prepare(std::span<const Sample> samples, std::span<const Row> trig) {
  GONIOBIAS_EXPECTS(trig.size() == samples.size());
  FillRows(samples, rows, [&](std::size_t i, double tau) {
    Row w = trig[i];
    w.var_b = samples[i].sigma_beta_rad * samples[i].sigma_beta_rad;
    w.var_a = samples[i].sigma_alpha_rad * samples[i].sigma_alpha_rad;
    w.tau = tau;
    w.weight = 1.0;
    return w;
  });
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

namespace {

// The smallest eigenvector of the scatter of the n directions direction(i), oriented along the
// motion (the first, middle and last direction).
template <typename DirectionAt>
Vec3 AlgebraicNormalOf(std::size_t n, DirectionAt direction) {
  Mat3 scatter = Mat3::Zero();
  Vec3 first = Vec3::Zero(), mid = Vec3::Zero(), last = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 u = direction(i);
    scatter.noalias() += u * u.transpose();
    if (i == 0) first = u;
    if (i == n / 2) mid = u;
    if (i + 1 == n) last = u;
  }
  Eigen::SelfAdjointEigenSolver<Mat3> eig;
  eig.computeDirect(scatter);
  Vec3 normal = eig.eigenvectors().col(0);
  if (normal.dot(first.cross(mid) + mid.cross(last)) < 0.0) normal = -normal;
  return normal;
}

}  // namespace

Eigen::Vector3d AlgebraicPlaneNormal(std::span<const Sample> samples, double s_beta_rad) {
  return AlgebraicNormalOf(samples.size(), [&](std::size_t i) {
    const double b = samples[i].beta_rad - s_beta_rad, a = samples[i].alpha_rad;
    return Vec3(std::cos(b) * std::cos(a), std::cos(b) * std::sin(a), std::sin(b));
  });
}

namespace internal {

Eigen::Vector3d AlgebraicPlaneNormalOfRows(std::span<const Row> rows, double s_beta_rad) {
  const double cs = std::cos(s_beta_rad), ss = std::sin(s_beta_rad);
  return AlgebraicNormalOf(rows.size(), [&](std::size_t i) { return Correct(rows[i], cs, ss).u; });
}

}  // namespace internal

}  // namespace goniobias::core
