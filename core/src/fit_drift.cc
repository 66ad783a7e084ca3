// The drifting-plane fit FitDriftingPlane (fit.h; docs/method.md §6.2): the score statistic and
// one Gauss-Newton step at the planar solution, and optionally a capped Levenberg-Marquardt fit of
// the 5-parameter model.
#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "goniobias/core/fit.h"
#include "internal/fit.h"
#include "internal/levenberg_marquardt.h"
#include "internal/sampson_kernel.h"

namespace goniobias::core {

using internal::Angle;
using internal::Correct;
using internal::EvaluateRow;
using internal::IrlsWeight;
using internal::kMaxVarianceInflation;
using internal::LmOptions;
using internal::LmOutcome;
using internal::Loss;
using internal::MinimiseLevenbergMarquardt;
using internal::Residual;
using internal::Row;
using internal::TangentBasis;

namespace {

using Vec3 = Eigen::Vector3d;
using Vec5 = Eigen::Matrix<double, 5, 1>;
using Mat5 = Eigen::Matrix<double, 5, 5>;

// Iterations of the drifting-plane fit (see FitDriftingPlane).
constexpr int kMaxDriftIterations = 12;

}  // namespace

Result<DriftFit> FitDriftingPlane(std::span<const Sample> samples, const PlaneFit& planar,
                                  const FitOptions& options, FitWorkspace& ws, DriftFitMode mode) {
  if (ws.rows.size() != samples.size()) ws.Prepare(samples);
  if (planar.n_used < 6) return Error{ErrorCode::kTooFewSamples, -1};
  const Vec3 np = planar.normal;
  Vec3 t1, t2;
  TangentBasis(np, &t1, &t2);
  // Parameters x = (S, a1, a2, b1, b2); normal at tau: normalise(np + (a + b tau) . t).
  struct Acc {
    Mat5 h = Mat5::Zero();
    Vec5 g = Vec5::Zero();
    double cost = 0.0, chi2 = 0.0;
  };
  const auto accumulate = [&](const Vec5& x) {
    Acc acc;
    const double cs = std::cos(x[0]), ss = std::sin(x[0]);
    for (const Row& w : ws.rows) {
      if (w.weight == 0.0) continue;
      const Vec3 m = np + (x[1] + x[3] * w.tau) * t1 + (x[2] + x[4] * w.tau) * t2;
      const double inv_norm = 1.0 / m.norm();
      const Vec3 n = m * inv_norm;
      const Vec3 d1 = (t1 - n * n.dot(t1)) * inv_norm;
      const Vec3 d2 = (t2 - n * n.dot(t2)) * inv_norm;
      const Residual res = EvaluateRow(w, Correct(w, cs, ss), n, d1, d2);
      Vec5 j;
      j << res.dr_ds, res.dr_dc[0], res.dr_dc[1], res.dr_dc[0] * w.tau, res.dr_dc[1] * w.tau;
      const double irls = IrlsWeight(res.r, options);
      acc.h.noalias() += irls * j * j.transpose();
      acc.g.noalias() += irls * res.r * j;
      acc.cost += Loss(res.r, options);
      acc.chi2 += res.r * res.r;
    }
    return acc;
  };
  Vec5 x = Vec5::Zero();
  x[0] = planar.s_beta_rad;
  Acc acc = accumulate(x);
  DriftFit out;
  {
    const Eigen::Matrix<double, 3, 2> k =
        -acc.h.topLeftCorner<3, 3>().ldlt().solve(acc.h.topRightCorner<3, 2>());
    out.ds_db = k.row(0).transpose();
    // Rao score statistic at the planar solution: g^T H^-1 g (its planar components vanish there).
    const Eigen::LDLT<Mat5> ldlt0(acc.h);
    const Vec5 step0 = ldlt0.solve(acc.g);
    if (ldlt0.info() != Eigen::Success || !step0.allFinite())
      return Error{ErrorCode::kDegenerateGeometry, -1};
    out.score_chi2 = std::max(0.0, acc.g.dot(step0));
    out.one_step_b = -step0.tail<2>();
    out.one_step_b_cov = ldlt0.solve(Mat5::Identity()).bottomRightCorner<2, 2>();
    out.one_step_ds_rad = -step0[0];
    if (mode == DriftFitMode::kOneStep) {
      // One Gauss-Newton step from the planar solution: asymptotically efficient under the
      // planar model and local alternatives; its chi2 is the quadratic model's prediction.
      x -= step0;
      acc.chi2 -= out.score_chi2;
    }
  }
  if (mode == DriftFitMode::kIterate) {
    // The drift direction is often nearly confounded with S (docs/method.md, validity tests): the
    // likelihood is then flat and curved along it, and Gauss-Newton creeps. The best state after a
    // few iterations is kept (its likelihood ratio is a lower bound of the converged one; the score
    // statistic above does not depend on it).
    const LmOptions lm{std::min(options.max_iterations, kMaxDriftIterations),
                       options.min_chi2_decrement};
    out.converged = MinimiseLevenbergMarquardt(
                        lm,
                        [&](const Vec5& s, Acc* at) {
                          *at = accumulate(s);
                          return true;
                        },
                        [](const Vec5& s, const Vec5& d) { return Vec5(s + d); },
                        [&](const Vec5& s) { return std::abs(s[0]) <= options.max_abs_bias_rad; },
                        &x, &acc, &out.iterations) == LmOutcome::kConverged;
  }
  const Eigen::LDLT<Mat5> ldlt(acc.h);
  const Mat5 cov = ldlt.solve(Mat5::Identity());
  if (!cov.allFinite() || !(cov(0, 0) > 0.0) || cov(0, 0) * acc.h(0, 0) > kMaxVarianceInflation)
    return Error{ErrorCode::kDegenerateGeometry, -1};
  out.s_beta_rad = x[0];
  out.sigma_s_beta_rad = std::sqrt(cov(0, 0));
  out.normal_mid = (np + x[1] * t1 + x[2] * t2).normalized();
  const Vec3 n_first = (np + (x[1] - x[3]) * t1 + (x[2] - x[4]) * t2).normalized();
  const Vec3 n_last = (np + (x[1] + x[3]) * t1 + (x[2] + x[4]) * t2).normalized();
  out.turn_rad = Angle(n_first, n_last);
  const double b_norm = std::hypot(x[3], x[4]);
  if (b_norm > 0.0) {  // turn ~ 2 |b|: delta method along b
    Vec5 jb = Vec5::Zero();
    jb[3] = 2.0 * x[3] / b_norm;
    jb[4] = 2.0 * x[4] / b_norm;
    out.sigma_turn_rad = std::sqrt(jb.dot(cov * jb));
  } else {
    out.sigma_turn_rad = 2.0 * std::sqrt(0.5 * (cov(3, 3) + cov(4, 4)));
  }
  out.chi2 = acc.chi2;
  out.dof = planar.n_used - 5;
  return out;
}

}  // namespace goniobias::core
