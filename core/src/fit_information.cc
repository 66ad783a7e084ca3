// Fisher information of (S, plane) and the Cramer-Rao bound of S_beta (fit.h; docs/method.md
// §5.4): over given samples, and over a pass geometry without samples (the planner).
#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "goniobias/core/fit.h"
#include "internal/expects.h"
#include "internal/fit.h"
#include "internal/sampson_kernel.h"

namespace goniobias::core {

using internal::Correct;
using internal::EvaluateRow;
using internal::kMaxVarianceInflation;
using internal::kMinRelativeInformation;
using internal::Residual;
using internal::Row;
using internal::TangentBasis;

namespace {
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
}  // namespace

Eigen::Matrix3d internal::PlaneFisherInformation(std::span<const Sample> samples, double s_beta_rad,
                                                 const Eigen::Vector3d& normal) {
  GONIOBIAS_EXPECTS(internal::AreValidWithResolvedSigmas(samples));
  const Vec3 n = normal.normalized();
  Vec3 t1, t2;
  TangentBasis(n, &t1, &t2);
  const double cs = std::cos(s_beta_rad), ss = std::sin(s_beta_rad);
  Mat3 h = Mat3::Zero();
  for (const Sample& s : samples) {
    const Row w = MakeRow(s, 0.0);
    const Residual res = EvaluateRow(w, Correct(w, cs, ss), n, t1, t2);
    const Eigen::Vector3d j(res.dr_ds, res.dr_dc[0], res.dr_dc[1]);
    h.noalias() += j * j.transpose();
  }
  return h;
}

namespace {
double SigmaFromInformation(const Mat3& h) {
  const Eigen::LDLT<Mat3> ldlt(h);
  const Mat3 cov = ldlt.solve(Mat3::Identity());
  if (ldlt.info() != Eigen::Success || !cov.allFinite() || !(cov(0, 0) > 0.0) ||
      cov(0, 0) * h(0, 0) > kMaxVarianceInflation ||
      h(0, 0) < kMinRelativeInformation * h.diagonal().maxCoeff()) {
    return std::numeric_limits<double>::infinity();
  }
  return std::sqrt(cov(0, 0));
}
}  // namespace

double CrlbSigmaSBetaRad(std::span<const Sample> samples, double s_beta_rad,
                         const Eigen::Vector3d& normal) {
  return SigmaFromInformation(internal::PlaneFisherInformation(samples, s_beta_rad, normal));
}

double CrlbSigmaSBetaRad(const PassGeometry& g) {
  if (g.n_samples < 4 || !(g.sigma_beta_rad > 0.0) || !(g.sigma_alpha_rad > 0.0) ||
      !std::isfinite(g.arc_rad) || !std::isfinite(g.inclination_rad)) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  const Vec3 n = PlaneNormalFromAngles(g.inclination_rad, g.node_rad);
  Vec3 t1, t2;
  TangentBasis(n, &t1, &t2);
  // Directions straight from the plane basis (synthetic.h): u = cos(phi) e1 + sin(phi) e2, and
  // the row's trig from u itself, so each sample costs two trig calls.
  const double sm = std::sin(g.node_rad), cm = std::cos(g.node_rad);
  const Vec3 e1(-cm, sm, 0.0);
  const Vec3 e2 = n.cross(e1);
  Mat3 h = Mat3::Zero();
  for (int i = 0; i < g.n_samples; ++i) {
    const double f = static_cast<double>(i) / (g.n_samples - 1);
    const double phi = g.phase_start_rad + f * g.arc_rad;
    const Vec3 u = std::cos(phi) * e1 + std::sin(phi) * e2;
    const double cb = std::sqrt(u[0] * u[0] + u[1] * u[1]);  // unit vector: no overflow
    if (!(cb > 0.0)) continue;  // the pole: no alpha, no information from this sample
    Row w;
    const double ca = u[0] / cb, sa = u[1] / cb, sb = u[2];
    w.u[0] = u[0];
    w.u[1] = u[1];
    w.u[2] = u[2];
    w.ub[0] = -sb * ca;
    w.ub[1] = -sb * sa;
    w.ub[2] = cb;
    w.ea[0] = -sa;
    w.ea[1] = ca;
    w.cb = cb;
    w.sb = sb;
    w.var_b = g.sigma_beta_rad * g.sigma_beta_rad;
    w.var_a = g.sigma_alpha_rad * g.sigma_alpha_rad;
    w.tau = 0.0;
    w.weight = 1.0;
    const Residual res = EvaluateRow(w, Correct(w, 1.0, 0.0), n, t1, t2);
    const Eigen::Vector3d j(res.dr_ds, res.dr_dc[0], res.dr_dc[1]);
    h.noalias() += j * j.transpose();
  }
  return SigmaFromInformation(h);
}

}  // namespace goniobias::core
