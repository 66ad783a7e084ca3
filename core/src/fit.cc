// The planar likelihood fit FitPlane: Levenberg-Marquardt on (S, plane) over the Sampson residuals,
// residual rejection, and the covariance at the solution. The math is in fit.h and docs/method.md
// §5.5; the per-sample kernel in internal/sampson_kernel.h.
#include "goniobias/core/fit.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "internal/expects.h"
#include "internal/fit.h"
#include "internal/levenberg_marquardt.h"
#include "internal/sampson_kernel.h"

namespace goniobias::core {

using internal::Angle;
using internal::Correct;
using internal::EvaluateRow;
using internal::IrlsWeight;
using internal::kMaxVarianceInflation;
using internal::kMinRelativeInformation;
using internal::LmOptions;
using internal::LmOutcome;
using internal::Loss;
using internal::MinimiseLevenbergMarquardt;
using internal::Residual;
using internal::Row;
using internal::TangentBasis;

namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Rounds of residual rejection (each drops samples and refits from the current solution).
constexpr int kMaxRejectionRounds = 3;

// Angular momentum direction of the track (first -> middle -> last). Precondition: rows not empty.
Vec3 MotionAxis(std::span<const Row> rows) {
  GONIOBIAS_EXPECTS(!rows.empty());
  const std::size_t n = rows.size();
  const Vec3 a(rows[0].u[0], rows[0].u[1], rows[0].u[2]);
  const Vec3 m(rows[n / 2].u[0], rows[n / 2].u[1], rows[n / 2].u[2]);
  const Vec3 b(rows[n - 1].u[0], rows[n - 1].u[1], rows[n - 1].u[2]);
  return a.cross(m) + m.cross(b);
}

struct PlanarState {
  double s = 0.0;
  Vec3 n = Vec3::Zero();
};
struct PlanarAccum {
  Mat3 h = Mat3::Zero();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  double cost = 0.0;
  double chi2 = 0.0;
  int n_used = 0;
};

PlanarAccum AccumulatePlanar(std::span<const Row> rows, const PlanarState& st,
                             const FitOptions& o) {
  Vec3 t1, t2;
  TangentBasis(st.n, &t1, &t2);
  const double cs = std::cos(st.s), ss = std::sin(st.s);
  PlanarAccum acc;
  for (const Row& w : rows) {
    if (w.weight == 0.0) continue;
    const Residual res = EvaluateRow(w, Correct(w, cs, ss), st.n, t1, t2);
    const Eigen::Vector3d j(res.dr_ds, res.dr_dc[0], res.dr_dc[1]);
    const double irls = IrlsWeight(res.r, o);
    acc.h.noalias() += irls * j * j.transpose();
    acc.g.noalias() += irls * res.r * j;
    acc.cost += Loss(res.r, o);
    acc.chi2 += res.r * res.r;
    ++acc.n_used;
  }
  return acc;
}

PlanarState StepPlanar(const PlanarState& st, const Eigen::Vector3d& delta) {
  Vec3 t1, t2;
  TangentBasis(st.n, &t1, &t2);
  PlanarState out;
  out.s = st.s + delta[0];
  out.n = (st.n + delta[1] * t1 + delta[2] * t2).normalized();
  return out;
}

LmOptions LmOptionsOf(const FitOptions& o) {
  return LmOptions{o.max_iterations, o.min_chi2_decrement};
}

// The planar fit from *st: trial states with |S| beyond the prior bound are rejected.
LmOutcome RunPlanar(std::span<const Row> rows, const FitOptions& o, PlanarState* st,
                    PlanarAccum* acc, int* iterations) {
  return MinimiseLevenbergMarquardt(
      LmOptionsOf(o),
      [&](const PlanarState& x, PlanarAccum* at) {
        *at = AccumulatePlanar(rows, x, o);
        return true;
      },
      StepPlanar, [&](const PlanarState& x) { return std::abs(x.s) <= o.max_abs_bias_rad; }, st,
      acc, iterations);
}

// FitPlane on the rows already in ws (Prepare'd from the samples).
Result<PlaneFit> FitPreparedPlane(std::span<const Sample> samples, double s_start_rad,
                                  const Eigen::Vector3d& normal_start, const FitOptions& options,
                                  FitWorkspace& ws) {
  const std::span<const Row> rows(ws.rows);
  PlanarState st{s_start_rad, normal_start.normalized()};
  PlanarAccum acc;
  PlaneFit out;
  const int max_drop =
      static_cast<int>(options.max_outlier_fraction * static_cast<double>(samples.size()));
  const PlanarState start = st;
  if (RunPlanar(rows, options, &st, &acc, &out.iterations) != LmOutcome::kConverged)
    return Error{ErrorCode::kFitDiverged, -1};
  // Residual rejection. Gross outliers pull a least-squares solution until good samples look bad
  // too, so the suspects are judged against a Huber solution (started where this fit started),
  // dropped within the cap, and the fit is redone on the rest. Clean windows skip all of this.
  const auto count_beyond = [&](const PlanarState& at, bool mark) {
    Vec3 t1, t2;
    TangentBasis(at.n, &t1, &t2);
    const double cs = std::cos(at.s), ss = std::sin(at.s);
    int count = 0;
    for (Row& w : ws.rows) {
      if (w.weight == 0.0) continue;
      if (std::abs(EvaluateRow(w, Correct(w, cs, ss), at.n, t1, t2).r) >
          options.outlier_threshold) {
        ++count;
        if (mark) w.weight = 0.0;
      }
    }
    return count;
  };
  if (options.outlier_threshold > 0.0 && options.loss == FitLoss::kSquared) {
    for (int round = 0; round < kMaxRejectionRounds; ++round) {
      if (count_beyond(st, false) == 0) break;
      FitOptions huber = options;
      huber.loss = FitLoss::kHuber;
      PlanarState robust = round == 0 ? start : st;
      PlanarAccum robust_acc;
      if (RunPlanar(rows, huber, &robust, &robust_acc, &out.iterations) != LmOutcome::kConverged)
        break;
      const int beyond = count_beyond(robust, false);
      if (beyond == 0 || out.n_outliers + beyond > max_drop) break;
      out.n_outliers += count_beyond(robust, true);
      st = robust;
      if (RunPlanar(rows, options, &st, &acc, &out.iterations) != LmOutcome::kConverged)
        return Error{ErrorCode::kFitDiverged, -1};
    }
  }
  if (acc.n_used < 4) return Error{ErrorCode::kTooFewSamples, -1};
  // Orient along the motion; the accumulation (and with it the tangent basis of the covariance)
  // is redone at the flipped normal so that (theta, mu) below use the same basis.
  if (st.n.dot(MotionAxis(rows)) < 0.0) {
    st.n = -st.n;
    acc = AccumulatePlanar(rows, st, options);
  }
  // Covariance: the inverse Fisher information at the solution (undamped). For the Huber loss, the
  // M-estimator sandwich A^-1 B A^-1 with A = sum over |r| <= k of j j^T, B = sum psi(r)^2 j j^T
  // (Huber 1981, ch. 6): on Gaussian data it is the 5 % larger variance of a k = 1.345 estimator.
  const Eigen::LDLT<Mat3> ldlt(acc.h);
  Mat3 cov = ldlt.solve(Mat3::Identity());
  if (options.loss == FitLoss::kHuber && ldlt.info() == Eigen::Success) {
    Vec3 t1h, t2h;
    TangentBasis(st.n, &t1h, &t2h);
    const double cs = std::cos(st.s), ss = std::sin(st.s);
    Mat3 a = Mat3::Zero(), b = Mat3::Zero();
    for (const Row& w : rows) {
      if (w.weight == 0.0) continue;
      const Residual res = EvaluateRow(w, Correct(w, cs, ss), st.n, t1h, t2h);
      const Eigen::Vector3d j(res.dr_ds, res.dr_dc[0], res.dr_dc[1]);
      const bool inside = std::abs(res.r) <= options.huber_k;
      const double psi = inside ? res.r : std::copysign(options.huber_k, res.r);
      if (inside) a.noalias() += j * j.transpose();
      b.noalias() += (psi * psi) * j * j.transpose();
    }
    const Eigen::LDLT<Mat3> a_ldlt(a);
    const Mat3 a_inv = a_ldlt.solve(Mat3::Identity());
    const Mat3 sandwich = a_inv * b * a_inv;
    if (a_ldlt.info() == Eigen::Success && sandwich.allFinite()) cov = sandwich;
  }
  if (ldlt.info() != Eigen::Success || !cov.allFinite() || !(cov(0, 0) > 0.0) ||
      cov(0, 0) * acc.h(0, 0) > kMaxVarianceInflation ||
      acc.h(0, 0) < kMinRelativeInformation * acc.h.diagonal().maxCoeff()) {
    return Error{ErrorCode::kDegenerateGeometry, -1};
  }
  out.s_beta_rad = st.s;
  out.sigma_s_beta_rad = std::sqrt(cov(0, 0));
  out.normal = st.n;
  PlaneAnglesFromNormal(st.n, &out.inclination_rad, &out.node_rad);
  // (theta, mu) sensitivities to the tangent steps: dtheta = dn_z / sin(theta) (n_z = -cos theta),
  // dmu = (n_y dn_x - n_x dn_y) / (n_x^2 + n_y^2).
  Vec3 t1, t2;
  TangentBasis(st.n, &t1, &t2);
  const double rho2 = st.n[0] * st.n[0] + st.n[1] * st.n[1];
  const double rho = std::sqrt(rho2);
  const Eigen::Vector3d j_theta(0.0, t1[2] / rho, t2[2] / rho);
  const Eigen::Vector3d j_mu(0.0, (st.n[1] * t1[0] - st.n[0] * t1[1]) / rho2,
                             (st.n[1] * t2[0] - st.n[0] * t2[1]) / rho2);
  out.sigma_inclination_rad = std::sqrt(j_theta.dot(cov * j_theta));
  out.sigma_node_rad = std::sqrt(j_mu.dot(cov * j_mu));
  const Eigen::Vector3d e_s(1.0, 0.0, 0.0);
  out.corr_s_inclination =
      e_s.dot(cov * j_theta) / (out.sigma_s_beta_rad * out.sigma_inclination_rad);
  out.chi2 = acc.chi2;
  out.n_used = acc.n_used;
  out.dof = acc.n_used - 3;
  {  // arc of the corrected directions projected on the fitted plane
    const double cs = std::cos(st.s), ss = std::sin(st.s);
    const auto on_plane = [&](const Row& w) {
      const Vec3 u = Correct(w, cs, ss).u;
      return Vec3(u - st.n * st.n.dot(u));
    };
    const Vec3 a = on_plane(rows.front()), m = on_plane(rows[rows.size() / 2]),
               b = on_plane(rows.back());
    out.arc_rad = Angle(a, m) + Angle(m, b);
  }
  return out;
}

}  // namespace

Result<PlaneFit> FitPlane(std::span<const Sample> samples, double s_start_rad,
                          const Eigen::Vector3d& normal_start, const FitOptions& options,
                          FitWorkspace& ws) {
  GONIOBIAS_EXPECTS(internal::IsTimeOrdered(samples));
  GONIOBIAS_EXPECTS(internal::AreValidWithResolvedSigmas(samples));
  if (samples.size() < 4) return Error{ErrorCode::kTooFewSamples, -1};
  ws.Prepare(samples);
  return FitPreparedPlane(samples, s_start_rad, normal_start, options, ws);
}

Result<PlaneFit> internal::FitPlaneWithTrig(std::span<const Sample> samples,
                                            std::span<const Row> trig, double s_start_rad,
                                            const Eigen::Vector3d& normal_start,
                                            const FitOptions& options, FitWorkspace& ws) {
  GONIOBIAS_EXPECTS(internal::IsTimeOrdered(samples));
  GONIOBIAS_EXPECTS(internal::AreValidWithResolvedSigmas(samples));
  if (samples.size() < 4) return Error{ErrorCode::kTooFewSamples, -1};
  ws.Prepare(samples, trig);
  return FitPreparedPlane(samples, s_start_rad, normal_start, options, ws);
}

}  // namespace goniobias::core
