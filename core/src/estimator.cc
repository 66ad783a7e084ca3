// The per-window pipeline (estimator.h): triples -> planar ML fit -> validity (chi-square,
// drifting plane, change point) -> observability. The decision rules are listed in estimator.h.
#include "goniobias/core/estimator.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "internal/expects.h"
#include "internal/fit.h"
#include "internal/validity.h"

namespace goniobias::core {
namespace {

using internal::ChangePoint;
using internal::ChiSquareUpperQuantile;
using internal::FindPlaneChangePoint;

// A split must beat the single plane by more than the 1e-7 upper quantile of chi2(3) (~35.6; the
// second segment's own plane and S add three parameters). Stricter than a Bonferroni 1e-3 over
// the ~100 locations searched because the search only runs after a test has rejected the window,
// which biases the gain upward on planar data: at 1e-5 the accuracy grid saw 2 false splits in
// 316k planar windows, each leaving a short, weak segment. Manoeuvres that move S_beta by more
// than its sigma give gains in the thousands.
constexpr double kSplitFalseAlarm = 1e-7;
// ... and must explain the window better than the drifting plane by this much chi2 (the split has
// one parameter more than the drift model plus its location): otherwise a slow turn, which both
// models fit, is reported as a drift (kNonPlanar) rather than cut in two.
constexpr double kSplitOverDriftMinGain = 10.0;
// Each segment of a split keeps at least this many samples and this fraction of the window.
constexpr int kMinSegmentSamples = 20;
constexpr double kMinSegmentFraction = 0.1;
// Locate-fit-relocate passes of the change-point search.
constexpr int kChangePointPasses = 4;
// Nested splits (a window with two manoeuvres) handled before giving up.
constexpr int kMaxSplitDepth = 2;
// Rounds of noise estimation and refit, and the change of the beta/alpha scale ratio in a round
// below which it has settled.
constexpr int kNoiseRounds = 6;
constexpr double kNoiseRatioSettled = 0.01;
// Relative variance step of the noise Jacobian of the drift step.
constexpr double kNoiseJacobianStep = 0.1;
// Confidence of the set of axis ratios the drift tests are put to (per window).
constexpr double kAxisRatioExclusion = 1e-2;
// kModelSensitive when the consider sigma exceeds the fit sigma by this factor.
constexpr double kModelSensitiveInflation = 2.0;

EstimateStatus StatusOf(ErrorCode code) {
  switch (code) {
    case ErrorCode::kTooFewSamples:
      return EstimateStatus::kTooFewSamples;
    case ErrorCode::kNoRootInBound:
      return EstimateStatus::kNoRootInBound;
    case ErrorCode::kFitDiverged:
      return EstimateStatus::kFitDiverged;
    default:
      return EstimateStatus::kDegenerateGeometry;
  }
}

std::string_view ReasonOf(ErrorCode code) {
  switch (code) {
    case ErrorCode::kTooFewSamples:
      return "fewer than 3 usable samples";
    case ErrorCode::kNoRootInBound:
      return "no root of the cubic within the prior bound on |S_beta|";
    case ErrorCode::kFitDiverged:
      return "the likelihood fit did not converge";
    default:
      return "S_beta is unobservable: alphas coincide mod 180 deg, beta near +-90 deg, or the "
             "plane contains the pole axis";
  }
}

FitWorkspace& ThreadWorkspace() {
  thread_local FitWorkspace ws;
  return ws;
}

// Weak-geometry cause, or "" when the geometry is fine.
std::string_view WeakGeometryReason(const BiasEstimate& e, const EstimatorOptions& o) {
  if (std::isfinite(e.arc_rad) && e.arc_rad < o.min_arc_rad)
    return "short arc: the track spans less than min_arc_rad along its plane";
  if (std::isfinite(e.plane_inclination_rad)) {
    const double theta = e.plane_inclination_rad;
    if (theta < o.min_inclination_rad || kPi - theta < o.min_inclination_rad)
      return "near-equatorial plane: inclination below min_inclination_rad, a small circle "
             "mimics the great circle";
    if (std::abs(theta - kPi / 2.0) < o.pole_axis_margin_rad)
      return "plane near the pole axis: inclination within pole_axis_margin_rad of 90 deg, "
             "S_beta barely observable";
  }
  const double predicted =
      std::isfinite(e.crlb_sigma_s_beta_rad) ? e.crlb_sigma_s_beta_rad : e.sigma_s_beta_rad;
  if (!(predicted <= o.max_sigma_rad))
    return "predicted sigma of S_beta above max_sigma_rad (short arc, near-equatorial plane or "
           "few samples)";
  return {};
}

void ApplyObservability(BiasEstimate& e, const EstimatorOptions& o) {
  if (e.status != EstimateStatus::kOk && e.status != EstimateStatus::kSegmented &&
      e.status != EstimateStatus::kModelSensitive) {
    return;
  }
  const std::string_view why = WeakGeometryReason(e, o);
  if (!why.empty()) {
    e.status = EstimateStatus::kWeakGeometry;
    e.reason = why;
  }
}

BiasEstimate EstimateWindow(std::span<const Sample> samples, const EstimatorOptions& options,
                            int depth) {
  BiasEstimate out;
  out.sigma_source = options.sigma_source;
  out.n_samples = static_cast<int>(samples.size());
  out.n_samples_window = out.n_samples;
  if (!samples.empty()) {
    out.t_first_ns = samples.front().t_ns;
    out.t_last_ns = samples.back().t_ns;
  }
  auto triples = EstimateByTriples(samples, options.window);
  if (!triples) {
    out.status = StatusOf(triples.error().code);
    out.reason = ReasonOf(triples.error().code);
    return out;
  }
  out.triple_s_beta_rad = triples->s_beta_rad;
  out.triple_sigma_s_beta_rad = triples->sigma_s_beta_rad;
  out.n_triples_used = triples->n_triples_used;
  out.n_triples_rejected = triples->n_triples_rejected;
  out.method = EstimateMethod::kTriples;
  out.s_beta_rad = triples->s_beta_rad;
  out.sigma_s_beta_rad = triples->sigma_s_beta_rad;
  out.status = EstimateStatus::kOk;
  if (!options.use_fit) {
    ApplyObservability(out, options);
    return out;
  }

  // --- planar maximum-likelihood fit ---
  FitOptions fit_options = options.fit;
  fit_options.max_abs_bias_rad = options.window.max_abs_bias_rad;
  FitWorkspace& ws = ThreadWorkspace();
  auto fit = FitPlane(samples, triples->s_beta_rad,
                      AlgebraicPlaneNormal(samples, triples->s_beta_rad), fit_options, ws);
  if (!fit) {
    // Without a converged fit the triples' number stands only if the triples agree with each
    // other within their sigmas: a window spanning several planes gives disagreeing triples
    // whose weighted mean means nothing.
    if (triples->chi2_dof < 1 ||
        triples->chi2 > ChiSquareUpperQuantile(triples->chi2_dof, options.chi2_false_alarm)) {
      out.status = EstimateStatus::kFitDiverged;
      out.method = EstimateMethod::kNone;
      out.s_beta_rad = out.sigma_s_beta_rad = kNaN;
      out.reason =
          "the likelihood fit did not converge and the triples disagree beyond their sigmas "
          "(or are too few to test): the samples are not one plane";
      return out;
    }
    out.reason = "the likelihood fit did not converge; the triple estimate is reported";
    ApplyObservability(out, options);
    return out;
  }
  // --- noise level from the residuals ---
  // The drift tests are only as good as the weights. The Sampson weights depend on the plane, so
  // a per-axis variance off by a relative e biases the drift step coherently over the window (by
  // ~e sqrt(N) of its sigma): a declared sigma far off on one axis fires the tests at large N.
  // So the noise is estimated per axis from the residuals (internal::EstimateAxisNoise; a common
  // scale where the window cannot separate the axes), the plane refitted with it, and every
  // validity test below runs on that refit and its samples. A wrong split biases the planar fit
  // too (its cost prefers planes that move weight to where the residuals are small), and so its
  // residuals: estimate, refit and re-estimate until the ratio settles, then put the a
  // posteriori variance of unit weight at 1.
  // Thread-local like the fit's workspace (no allocation once warm), one per split depth: a
  // segment is estimated while its parent's samples are still in use.
  thread_local std::vector<Sample> rescaled_at_depth[kMaxSplitDepth + 1];
  thread_local std::vector<double> noise_scratch;
  std::vector<Sample>& rescaled = rescaled_at_depth[depth];
  rescaled.assign(samples.begin(), samples.end());
  double scale_beta = 1.0, scale_alpha = 1.0;
  bool per_axis = false;
  Eigen::Matrix2d noise_cov = Eigen::Matrix2d::Zero();   // relative variance errors (beta, alpha)
  Eigen::Vector2d axis_split = Eigen::Vector2d::Ones();  // common scale: the split it stands for
  const auto refit_with = [&](double kb, double ka,
                              const PlaneFit& from) -> std::optional<PlaneFit> {
    for (std::size_t i = 0; i < samples.size(); ++i) {
      rescaled[i].sigma_beta_rad = samples[i].sigma_beta_rad * kb;
      rescaled[i].sigma_alpha_rad = samples[i].sigma_alpha_rad * ka;
    }
    auto r = FitPlane(rescaled, from.s_beta_rad, from.normal, fit_options, ws);
    if (!r) return std::nullopt;
    return *r;
  };
  std::optional<PlaneFit> tested = *fit;
  for (int round = 0; round < kNoiseRounds && tested; ++round) {
    const internal::AxisNoise noise =
        internal::EstimateAxisNoise(rescaled, tested->s_beta_rad, tested->normal, noise_scratch);
    scale_beta *= noise.scale_beta;
    scale_alpha *= noise.scale_alpha;
    per_axis = noise.per_axis;
    noise_cov = noise.relative_variance_cov;
    axis_split = noise.relative_variances;
    tested = refit_with(scale_beta, scale_alpha, *tested);
    if (std::abs(noise.scale_beta / noise.scale_alpha - 1.0) < kNoiseRatioSettled) break;
  }
  // The a posteriori variance of unit weight of the last refit puts the level at 1.
  if (tested && tested->dof > 0) {
    const double unit = std::sqrt(tested->chi2 / tested->dof);
    if (std::isfinite(unit) && unit > 0.0) {
      scale_beta *= unit;
      scale_alpha *= unit;
      tested = refit_with(scale_beta, scale_alpha, *tested);
    }
  }
  if (!tested) {
    // The reweighted fit failed (rare: the declared one converged): the validity tests run on the
    // declared fit with one common scale, sqrt(chi2 / dof).
    scale_beta = scale_alpha = std::sqrt(fit->chi2 / std::max(1, fit->dof));
    noise_cov.setZero();
    per_axis = false;
    tested = refit_with(scale_beta, scale_alpha, *fit);
  }
  if (!tested) {
    out.reason = "the likelihood fit did not converge; the triple estimate is reported";
    ApplyObservability(out, options);
    return out;
  }
  out.noise_scale_beta = scale_beta;
  out.noise_scale_alpha = scale_alpha;
  out.noise_per_axis = per_axis;
  const bool from_residuals = options.sigma_source == SigmaSource::kResiduals;
  // The reported planar fit: the declared one, or the one with the noise from the residuals.
  const PlaneFit& planar = from_residuals ? *tested : *fit;
  const std::span<const Sample> tested_samples(rescaled);

  out.method = EstimateMethod::kFit;
  out.fit_s_beta_rad = out.s_beta_rad = planar.s_beta_rad;
  out.fit_sigma_s_beta_rad = out.sigma_s_beta_rad = planar.sigma_s_beta_rad;
  out.crlb_sigma_s_beta_rad = planar.sigma_s_beta_rad;
  out.chi2 = planar.chi2;
  out.dof = planar.dof;
  out.n_samples = planar.n_used;
  out.n_outliers = planar.n_outliers;
  out.fit_iterations = fit->iterations + tested->iterations;
  out.plane_inclination_rad = planar.inclination_rad;
  out.plane_node_rad = planar.node_rad;
  out.plane_inclination_sigma_rad = planar.sigma_inclination_rad;
  out.plane_node_sigma_rad = planar.sigma_node_rad;
  out.arc_rad = planar.arc_rad;

  // --- model validity ---
  // kResiduals: chi2 ~ dof by construction, no test. kDeclared: the declared noise may be off by
  // declared_sigma_tolerance per axis, which scales chi2 by up to its square.
  out.chi2_test_applied = !from_residuals;
  if (out.chi2_test_applied) {
    out.chi2_threshold = options.declared_sigma_tolerance * options.declared_sigma_tolerance *
                         ChiSquareUpperQuantile(std::max(1, fit->dof), options.chi2_false_alarm);
  }
  out.drift_lr_threshold = ChiSquareUpperQuantile(2, options.drift_false_alarm);
  out.drift_shift_threshold = ChiSquareUpperQuantile(1, options.drift_false_alarm);
  const bool chi2_rejects = out.chi2_test_applied && fit->chi2 > out.chi2_threshold;
  bool drift_rejects = false;
  // Drift model: score test and one-step estimate on every window (one pass); the iterated fit
  // and its likelihood ratio when asked for, or when a test rejects (the reported drift S). On
  // the reweighted samples: FitDriftingPlane reuses the workspace the last FitPlane prepared.
  // The noise estimate is itself uncertain, and the drift statistics are sensitive to it (above):
  // a relative error e of the variances moves the drift step by J e. J is measured by refitting
  // with each variance 10 % up; the tests then use C + J V J^T in place of the step's covariance
  // C (V: covariance of the relative variance errors, from the regression; for a common scale,
  // that of the split it stands for).
  Eigen::Vector2d b_up[2], ds_up = Eigen::Vector2d::Zero();
  bool have_noise_jacobian = noise_cov.allFinite() && noise_cov.squaredNorm() > 0.0;
  for (int axis = 0; axis < 2 && have_noise_jacobian; ++axis) {
    const double up = std::sqrt(1.0 + kNoiseJacobianStep);
    auto f = refit_with(scale_beta * (axis == 0 ? up : 1.0), scale_alpha * (axis == 1 ? up : 1.0),
                        *tested);
    auto d = f ? FitDriftingPlane(tested_samples, *f, fit_options, ws, DriftFitMode::kOneStep)
               : Result<DriftFit>(Error{ErrorCode::kFitDiverged, -1});
    if (!d) {
      have_noise_jacobian = false;
      break;
    }
    b_up[axis] = d->one_step_b;
    ds_up[axis] = d->one_step_ds_rad + f->s_beta_rad;
  }
  if (noise_cov.squaredNorm() > 0.0) {
    tested = refit_with(scale_beta, scale_alpha, *tested);  // back to the estimated noise
    if (!tested) {
      out.reason = "the likelihood fit did not converge; the triple estimate is reported";
      ApplyObservability(out, options);
      return out;
    }
  }
  auto drift =
      FitDriftingPlane(tested_samples, *tested, fit_options, ws,
                       options.iterate_drift_fit ? DriftFitMode::kIterate : DriftFitMode::kOneStep);
  double score_factor = 1.0;     // corrected / raw score statistic (<= 1)
  double shift_extra_var = 0.0;  // variance the noise estimate adds to S_drift - S_fit
  if (drift && have_noise_jacobian) {
    Eigen::Matrix2d jb;
    jb.col(0) = (b_up[0] - drift->one_step_b) / kNoiseJacobianStep;
    jb.col(1) = (b_up[1] - drift->one_step_b) / kNoiseJacobianStep;
    const double s_one_step = drift->one_step_ds_rad + tested->s_beta_rad;
    const Eigen::Vector2d js = (ds_up - Eigen::Vector2d::Constant(s_one_step)) / kNoiseJacobianStep;
    const Eigen::Matrix2d c = drift->one_step_b_cov + jb * noise_cov * jb.transpose();
    const Eigen::LDLT<Eigen::Matrix2d> ldlt(c);
    const double corrected = drift->one_step_b.dot(ldlt.solve(drift->one_step_b));
    if (ldlt.info() == Eigen::Success && std::isfinite(corrected) && drift->score_chi2 > 0.0)
      score_factor = std::clamp(corrected / drift->score_chi2, 0.0, 1.0);
    // S_fit moves too; only the difference matters, and its sensitivity is that of the step.
    const double ds_js = js.dot(noise_cov * js);
    if (std::isfinite(ds_js)) shift_extra_var = std::max(0.0, ds_js);
  }
  // The drift statistics of drift fit d against planar fit base; score_factor and shift_extra_var
  // allow for the uncertainty of the noise estimate (above). Sets the out fields, returns reject.
  const auto drift_tests_against = [&](const DriftFit& d, const PlaneFit& base, double factor,
                                       double extra_var) {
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
           (std::isfinite(out.drift_shift_chi2) &&
            out.drift_shift_chi2 > out.drift_shift_threshold);
  };
  const auto drift_tests = [&](const DriftFit& d) {
    return drift_tests_against(d, *tested, score_factor, shift_extra_var);
  };
  if (drift) {
    drift_rejects = drift_tests(*drift);
    const double k = drift->ds_db.norm();
    if (k > 0.0) out.equivalent_turn_rad = 2.0 * planar.sigma_s_beta_rad / k;
    if (options.plane_turn_prior_rad > 0.0) {
      const double shift = k * 0.5 * options.plane_turn_prior_rad;
      out.consider_sigma_s_beta_rad = std::hypot(planar.sigma_s_beta_rad, shift);
    }
    if ((drift_rejects || chi2_rejects) && drift->iterations == 0) {
      auto iterated =
          FitDriftingPlane(tested_samples, *tested, fit_options, ws, DriftFitMode::kIterate);
      if (iterated) {
        drift = iterated;
        drift_rejects = drift_tests(*drift) || drift_rejects;
      }
    }
  }

  // --- the axis ratio a short window cannot tell ---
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
  if (drift_rejects && drift && !per_axis && options.declared_sigma_tolerance > 1.0) {
    const double t = options.declared_sigma_tolerance;
    const double exclude_chi2 = ChiSquareUpperQuantile(1, kAxisRatioExclusion);
    const auto excluded = [&](double sigma_ratio) {
      // Variance ratio h: is (kb, ka) of the regression consistent with ka = h kb?
      const double h = sigma_ratio * sigma_ratio;
      const Eigen::Vector2d c(h, -1.0);
      const double var = c.dot(noise_cov * c);
      const double d = c.dot(axis_split);
      return var > 0.0 && std::isfinite(var) && d * d > exclude_chi2 * var;
    };
    bool explained = false;
    for (const double ratio : {1.0 / (t * t), 1.0 / t, t, t * t}) {
      if (excluded(ratio)) continue;
      auto f = refit_with(scale_beta, scale_alpha * ratio, *tested);
      if (!f || f->dof <= 0) continue;
      const double unit = std::sqrt(f->chi2 / f->dof);
      if (!std::isfinite(unit) || unit <= 0.0) continue;
      f = refit_with(scale_beta * unit, scale_alpha * ratio * unit, *f);
      if (!f) continue;
      auto d = FitDriftingPlane(tested_samples, *f, fit_options, ws, DriftFitMode::kIterate);
      if (d && !drift_tests_against(*d, *f, 1.0, 0.0)) {
        explained = true;
        out.drift_axis_ratio = ratio;
        break;
      }
    }
    if (explained) {
      drift_rejects = false;
    } else {
      // Every ratio rejects: the reported statistics are the estimated noise's again, and the
      // change-point search below runs on those samples.
      tested = refit_with(scale_beta, scale_alpha, *tested);
      if (!tested) {
        out.reason = "the likelihood fit did not converge; the triple estimate is reported";
        ApplyObservability(out, options);
        return out;
      }
      drift_tests(*drift);
    }
  }

  if (!chi2_rejects && !drift_rejects) {
    if (std::isfinite(out.consider_sigma_s_beta_rad)) {
      out.sigma_s_beta_rad = out.consider_sigma_s_beta_rad;
      if (out.consider_sigma_s_beta_rad > kModelSensitiveInflation * planar.sigma_s_beta_rad) {
        out.status = EstimateStatus::kModelSensitive;
        out.reason =
            "a plane turn as large as plane_turn_prior_rad would move S_beta by more "
            "than the noise does; sigma includes it";
      }
    }
    ApplyObservability(out, options);
    return out;
  }

  // --- rejected: a manoeuvre? ---
  if (options.detect_change_point && depth < kMaxSplitDepth) {
    const int n = static_cast<int>(samples.size());
    const int min_segment = std::max(
        kMinSegmentSamples, static_cast<int>(kMinSegmentFraction * static_cast<double>(n)));
    // The one-plane S is biased by the manoeuvre, and the corrected directions it gives are not
    // planar on either side: locate, fit both sides, relocate with their combined S. On the
    // reweighted samples, like the tests that rejected the window.
    double s_locate = tested->s_beta_rad;
    int split = -1;
    PlaneFit fit_first, fit_latest;
    bool fits_ok = false;
    for (int pass = 0; pass < kChangePointPasses; ++pass) {
      const ChangePoint cp =
          FindPlaneChangePoint(tested_samples, s_locate, tested->normal, min_segment);
      if (cp.split <= 0 || cp.split == split) break;
      split = cp.split;
      const std::span<const Sample> first = tested_samples.first(split);
      const std::span<const Sample> latest = tested_samples.subspan(split);
      auto f1 = FitPlane(first, s_locate, AlgebraicPlaneNormal(first, s_locate), fit_options, ws);
      auto f2 = FitPlane(latest, s_locate, AlgebraicPlaneNormal(latest, s_locate), fit_options, ws);
      fits_ok = f1.ok() && f2.ok();
      if (!fits_ok) break;
      fit_first = *f1;
      fit_latest = *f2;
      const double w1 = 1.0 / (fit_first.sigma_s_beta_rad * fit_first.sigma_s_beta_rad);
      const double w2 = 1.0 / (fit_latest.sigma_s_beta_rad * fit_latest.sigma_s_beta_rad);
      s_locate = (w1 * fit_first.s_beta_rad + w2 * fit_latest.s_beta_rad) / (w1 + w2);
    }
    if (split > 0) {
      const std::span<const Sample> latest = samples.subspan(split);
      if (fits_ok) {
        const double chi2_split = fit_first.chi2 + fit_latest.chi2;
        const double drift_chi2 = drift ? drift->chi2 : tested->chi2;
        const bool beats_one_plane =
            tested->chi2 - chi2_split > ChiSquareUpperQuantile(3, kSplitFalseAlarm);
        const bool beats_drift = drift_chi2 - chi2_split > kSplitOverDriftMinGain;
        if (beats_one_plane && beats_drift) {
          // The segment estimates its own noise from its own residuals (the manoeuvre inflated
          // the whole window's): from the samples as given.
          BiasEstimate seg = EstimateWindow(latest, options, depth + 1);
          seg.n_samples_window = out.n_samples_window;
          if (seg.change_point_t_ns == 0) seg.change_point_t_ns = latest.front().t_ns;
          if (seg.status == EstimateStatus::kOk || seg.status == EstimateStatus::kModelSensitive) {
            seg.status = EstimateStatus::kSegmented;
            seg.reason =
                "the plane changed inside the window (manoeuvre): estimated from the "
                "latest planar segment only";
          }
          return seg;
        }
      }
    }
  }

  // --- non-planar, not a clean split: the honest (larger) uncertainty ---
  out.status = EstimateStatus::kNonPlanar;
  // The planar estimate is kept (it is the efficient one if the rejection is a false alarm, and
  // the drift model's own S is often nearly unobservable: docs/method.md, validity tests); its
  // sigma grows to cover the residual misfit (sqrt(chi2 / dof) when above 1) and the disagreement
  // with the drift model.
  const double scale = std::sqrt(std::max(1.0, planar.chi2 / std::max(1, planar.dof)));
  double sigma = planar.sigma_s_beta_rad * scale;
  if (drift_rejects && drift) {
    sigma = std::hypot(sigma, drift->s_beta_rad - tested->s_beta_rad);
    out.reason =
        "the drifting-plane test rejects a fixed plane: sigma covers the drift model's "
        "S_beta (drift_s_beta_rad)";
  } else {
    out.reason =
        "chi-square of the residuals rejects the planar model with the declared noise (more "
        "than declared_sigma_tolerance off): sigma scaled by sqrt(chi2 / dof)";
  }
  out.sigma_s_beta_rad = sigma;
  return out;
}

}  // namespace

BiasEstimate EstimateBias(std::span<const Sample> samples, const EstimatorOptions& options) {
  GONIOBIAS_EXPECTS(internal::IsTimeOrdered(samples));
  GONIOBIAS_EXPECTS(internal::AreValidWithResolvedSigmas(samples));
  return EstimateWindow(samples, options, 0);
}

}  // namespace goniobias::core
