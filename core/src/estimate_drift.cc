// The drift tests of the per-window pipeline (internal/estimate_stages.h, RunDriftTests;
// docs/method.md §6.2-6.3 and §6.8): the drifting-plane statistics against the planar fit, with
// the allowance for the uncertainty of the noise estimated from the residuals, and the axis ratios
// a window with one common noise scale cannot tell.
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <optional>

#include "internal/estimate_stages.h"
#include "internal/validity.h"

namespace goniobias::core::internal {
namespace {

// Relative variance step of the noise Jacobian of the drift step.
constexpr double kNoiseJacobianStep = 0.1;
// Confidence of the set of axis ratios the drift tests are put to (per window).
constexpr double kAxisRatioExclusion = 1e-2;

// The drift statistics of drift fit d against planar fit base; factor (the corrected / raw score
// statistic, <= 1) and extra_var (the variance the noise estimate adds to S_drift - S_fit) allow
// for the uncertainty of the noise estimate. Sets the drift fields of out, returns reject.
bool DriftTestsReject(const DriftFit& d, const PlaneFit& base, double factor, double extra_var,
                      BiasEstimate& out) {
  out.drift_s_beta_rad = d.s_beta_rad;
  out.drift_sigma_s_beta_rad = d.sigma_s_beta_rad;
  out.drift_turn_rad = d.turn_rad;
  out.drift_score_chi2 = d.score_chi2 * factor;
  out.drift_lr_chi2 = kNaN;
  out.drift_shift_chi2 = kNaN;
  if (d.iterations > 0) out.drift_lr_chi2 = std::max(0.0, base.chi2 - d.chi2) * factor;
  const double var_diff = d.sigma_s_beta_rad * d.sigma_s_beta_rad -
                          base.sigma_s_beta_rad * base.sigma_s_beta_rad + extra_var;
  if (var_diff > 0.0) {
    const double diff = d.s_beta_rad - base.s_beta_rad;
    out.drift_shift_chi2 = diff * diff / var_diff;
  }
  return out.drift_score_chi2 > out.drift_lr_threshold ||
         (std::isfinite(out.drift_lr_chi2) && out.drift_lr_chi2 > out.drift_lr_threshold) ||
         (std::isfinite(out.drift_shift_chi2) && out.drift_shift_chi2 > out.drift_shift_threshold);
}

// Drift model: score test and one-step estimate on every window (one pass); the iterated fit
// and its likelihood ratio when asked for, or when a test rejects (the reported drift S). On
// the reweighted samples: FitDriftingPlane reuses the workspace the last FitPlane prepared.
// The noise estimate is itself uncertain, and the drift statistics are sensitive to it (above):
// a relative error e of the variances moves the drift step by J e. J is measured by refitting
// with each variance 10 % up; the tests then use C + J V J^T in place of the step's covariance
// C (V: covariance of the relative variance errors, from the regression; for a common scale,
// that of the split it stands for).
struct NoiseJacobian {
  Eigen::Vector2d b_up[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  Eigen::Vector2d ds_up = Eigen::Vector2d::Zero();
  bool valid = false;
};
NoiseJacobian MeasureNoiseJacobian(const NoiseLevel& noise, const PlaneFit& tested,
                                   WindowRefitter& refit) {
  NoiseJacobian out;
  out.valid =
      noise.relative_variance_cov.allFinite() && noise.relative_variance_cov.squaredNorm() > 0.0;
  for (int axis = 0; axis < 2 && out.valid; ++axis) {
    const double up = std::sqrt(1.0 + kNoiseJacobianStep);
    auto f = refit(noise.scale_beta * (axis == 0 ? up : 1.0),
                   noise.scale_alpha * (axis == 1 ? up : 1.0), tested);
    auto d = f ? FitDriftingPlane(refit.rescaled(), *f, refit.fit_options(), refit.ws(),
                                  DriftFitMode::kOneStep)
               : Result<DriftFit>(Error{ErrorCode::kFitDiverged, -1});
    if (!d) {
      out.valid = false;
      break;
    }
    out.b_up[axis] = d->one_step_b;
    out.ds_up[axis] = d->one_step_ds_rad + f->s_beta_rad;
  }
  return out;
}

// The tests' allowance C + J V J^T from the Jacobian at the drift fit's one-step solution.
struct NoiseAllowance {
  double score_factor = 1.0;     // corrected / raw score statistic (<= 1)
  double shift_extra_var = 0.0;  // variance the noise estimate adds to S_drift - S_fit
};
NoiseAllowance AllowanceOf(const NoiseJacobian& jac, const DriftFit& drift, const PlaneFit& tested,
                           const Eigen::Matrix2d& noise_cov) {
  NoiseAllowance out;
  Eigen::Matrix2d jb;
  jb.col(0) = (jac.b_up[0] - drift.one_step_b) / kNoiseJacobianStep;
  jb.col(1) = (jac.b_up[1] - drift.one_step_b) / kNoiseJacobianStep;
  const double s_one_step = drift.one_step_ds_rad + tested.s_beta_rad;
  const Eigen::Vector2d js =
      (jac.ds_up - Eigen::Vector2d::Constant(s_one_step)) / kNoiseJacobianStep;
  const Eigen::Matrix2d c = drift.one_step_b_cov + jb * noise_cov * jb.transpose();
  const Eigen::LDLT<Eigen::Matrix2d> ldlt(c);
  const double corrected = drift.one_step_b.dot(ldlt.solve(drift.one_step_b));
  if (ldlt.info() == Eigen::Success && std::isfinite(corrected) && drift.score_chi2 > 0.0)
    out.score_factor = std::clamp(corrected / drift.score_chi2, 0.0, 1.0);
  // S_fit moves too; only the difference matters, and its sensitivity is that of the step.
  const double ds_js = js.dot(noise_cov * js);
  if (std::isfinite(ds_js)) out.shift_extra_var = std::max(0.0, ds_js);
  return out;
}

// With one common scale (the window cannot separate the axes' noise) the ratio of the axes'
// sigmas stays the declared one, and that may be off by declared_sigma_tolerance per axis, so
// by its square between the axes. The drift statistics lean on that ratio (a mis-weighted
// window tilts coherently) further than the first-order allowance C + J V J^T covers at a 4x
// error: measured, those windows were most of the false alarms. So a drift rejection stands
// only if the planar model is rejected under every ratio of that range (a composite null,
// tested at its least favourable member: the false-alarm rate is at most drift_false_alarm for
// any ratio on the grid, whatever the declared one). A ratio the window's own residuals exclude
// is not tried (the regression's split and its covariance, at the drift tests' false-alarm
// rate: a confidence set, so the two rates add), so a longer window keeps the tests' power.
// Runs only after a rejection.
// True when some ratio of the grid the residuals do not exclude explains the window as planar
// (out then holds that ratio's drift statistics and drift_axis_ratio).
bool SomeAxisRatioExplains(const EstimatorOptions& options, const NoiseLevel& noise,
                           const PlaneFit& tested, WindowRefitter& refit, BiasEstimate& out) {
  const double t = options.declared_sigma_tolerance;
  const double exclude_chi2 = ChiSquareUpperQuantile(1, kAxisRatioExclusion);
  const auto excluded = [&](double sigma_ratio) {
    // Variance ratio h: is (kb, ka) of the regression consistent with ka = h kb?
    const double h = sigma_ratio * sigma_ratio;
    const Eigen::Vector2d c(h, -1.0);
    const double var = c.dot(noise.relative_variance_cov * c);
    const double d = c.dot(noise.axis_split);
    return var > 0.0 && std::isfinite(var) && d * d > exclude_chi2 * var;
  };
  for (const double ratio : {1.0 / (t * t), 1.0 / t, t, t * t}) {
    if (excluded(ratio)) continue;
    auto f = refit(noise.scale_beta, noise.scale_alpha * ratio, tested);
    if (!f || f->dof <= 0) continue;
    const double unit = std::sqrt(f->chi2 / f->dof);
    if (!std::isfinite(unit) || unit <= 0.0) continue;
    f = refit(noise.scale_beta * unit, noise.scale_alpha * ratio * unit, *f);
    if (!f) continue;
    auto d = FitDriftingPlane(refit.rescaled(), *f, refit.fit_options(), refit.ws(),
                              DriftFitMode::kIterate);
    if (d && !DriftTestsReject(*d, *f, 1.0, 0.0, out)) {
      out.drift_axis_ratio = ratio;
      return true;
    }
  }
  return false;
}

}  // namespace

DriftVerdict RunDriftTests(const EstimatorOptions& options, const NoiseLevel& noise,
                           bool chi2_rejects, const PlaneFit& planar, WindowRefitter& refit,
                           std::optional<PlaneFit>& tested, BiasEstimate& out) {
  out.drift_lr_threshold = ChiSquareUpperQuantile(2, options.drift_false_alarm);
  out.drift_shift_threshold = ChiSquareUpperQuantile(1, options.drift_false_alarm);
  DriftVerdict verdict;
  const NoiseJacobian jacobian = MeasureNoiseJacobian(noise, *tested, refit);
  if (noise.relative_variance_cov.squaredNorm() > 0.0) {
    tested = refit(noise.scale_beta, noise.scale_alpha, *tested);  // back to the estimated noise
    if (!tested) {
      verdict.refit_failed = true;
      return verdict;
    }
  }
  verdict.drift =
      FitDriftingPlane(refit.rescaled(), *tested, refit.fit_options(), refit.ws(),
                       options.iterate_drift_fit ? DriftFitMode::kIterate : DriftFitMode::kOneStep);
  Result<DriftFit>& drift = verdict.drift;
  NoiseAllowance allowance;
  if (drift && jacobian.valid) {
    allowance = AllowanceOf(jacobian, *drift, *tested, noise.relative_variance_cov);
  }
  const auto drift_tests = [&](const DriftFit& d) {
    return DriftTestsReject(d, *tested, allowance.score_factor, allowance.shift_extra_var, out);
  };
  if (drift) {
    verdict.rejects = drift_tests(*drift);
    const double k = drift->ds_db.norm();
    if (k > 0.0) out.equivalent_turn_rad = 2.0 * planar.sigma_s_beta_rad / k;
    if (options.plane_turn_prior_rad > 0.0) {
      const double shift = k * 0.5 * options.plane_turn_prior_rad;
      out.consider_sigma_s_beta_rad = std::hypot(planar.sigma_s_beta_rad, shift);
    }
    if ((verdict.rejects || chi2_rejects) && drift->iterations == 0) {
      auto iterated = FitDriftingPlane(refit.rescaled(), *tested, refit.fit_options(), refit.ws(),
                                       DriftFitMode::kIterate);
      if (iterated) {
        drift = iterated;
        verdict.rejects = drift_tests(*drift) || verdict.rejects;
      }
    }
  }
  if (verdict.rejects && drift && !noise.per_axis && options.declared_sigma_tolerance > 1.0) {
    if (SomeAxisRatioExplains(options, noise, *tested, refit, out)) {
      verdict.rejects = false;
    } else {
      // Every ratio rejects: the reported statistics are the estimated noise's again, and the
      // change-point search runs on those samples.
      tested = refit(noise.scale_beta, noise.scale_alpha, *tested);
      if (!tested) {
        verdict.refit_failed = true;
        return verdict;
      }
      drift_tests(*drift);
    }
  }
  return verdict;
}

}  // namespace goniobias::core::internal
