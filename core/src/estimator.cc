// The per-window pipeline (estimator.h): triples -> planar ML fit -> validity (chi-square,
// drifting plane, change point) -> observability. The decision rules are listed in estimator.h.
#include "goniobias/core/estimator.h"

#include <algorithm>
#include <cmath>

#include "internal/expects.h"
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
  out.method = EstimateMethod::kFit;
  out.fit_s_beta_rad = out.s_beta_rad = fit->s_beta_rad;
  out.fit_sigma_s_beta_rad = out.sigma_s_beta_rad = fit->sigma_s_beta_rad;
  out.crlb_sigma_s_beta_rad = fit->sigma_s_beta_rad;
  out.chi2 = fit->chi2;
  out.dof = fit->dof;
  out.n_samples = fit->n_used;
  out.n_outliers = fit->n_outliers;
  out.fit_iterations = fit->iterations;
  out.plane_inclination_rad = fit->inclination_rad;
  out.plane_node_rad = fit->node_rad;
  out.plane_inclination_sigma_rad = fit->sigma_inclination_rad;
  out.plane_node_sigma_rad = fit->sigma_node_rad;
  out.arc_rad = fit->arc_rad;

  // --- model validity ---
  out.chi2_threshold = ChiSquareUpperQuantile(std::max(1, fit->dof), options.chi2_false_alarm);
  out.drift_lr_threshold = ChiSquareUpperQuantile(2, options.drift_false_alarm);
  out.drift_shift_threshold = ChiSquareUpperQuantile(1, options.drift_false_alarm);
  const bool chi2_rejects = fit->chi2 > out.chi2_threshold;
  bool drift_rejects = false;
  // Drift model: score test and one-step estimate on every window (one pass); the iterated fit
  // and its likelihood ratio when asked for, or when a test rejects (the reported drift S).
  auto drift =
      FitDriftingPlane(samples, *fit, fit_options, ws,
                       options.iterate_drift_fit ? DriftFitMode::kIterate : DriftFitMode::kOneStep);
  const auto drift_tests = [&](const DriftFit& d) {
    out.drift_s_beta_rad = d.s_beta_rad;
    out.drift_sigma_s_beta_rad = d.sigma_s_beta_rad;
    out.drift_turn_rad = d.turn_rad;
    out.drift_score_chi2 = d.score_chi2;
    if (d.iterations > 0) out.drift_lr_chi2 = std::max(0.0, fit->chi2 - d.chi2);
    const double var_diff =
        d.sigma_s_beta_rad * d.sigma_s_beta_rad - fit->sigma_s_beta_rad * fit->sigma_s_beta_rad;
    if (var_diff > 0.0) {
      const double diff = d.s_beta_rad - fit->s_beta_rad;
      out.drift_shift_chi2 = diff * diff / var_diff;
    }
    return d.score_chi2 > out.drift_lr_threshold ||
           (std::isfinite(out.drift_lr_chi2) && out.drift_lr_chi2 > out.drift_lr_threshold) ||
           (std::isfinite(out.drift_shift_chi2) &&
            out.drift_shift_chi2 > out.drift_shift_threshold);
  };
  if (drift) {
    drift_rejects = drift_tests(*drift);
    const double k = drift->ds_db.norm();
    if (k > 0.0) out.equivalent_turn_rad = 2.0 * fit->sigma_s_beta_rad / k;
    if (options.plane_turn_prior_rad > 0.0) {
      const double shift = k * 0.5 * options.plane_turn_prior_rad;
      out.consider_sigma_s_beta_rad = std::hypot(fit->sigma_s_beta_rad, shift);
    }
    if ((drift_rejects || chi2_rejects) && drift->iterations == 0) {
      auto iterated = FitDriftingPlane(samples, *fit, fit_options, ws, DriftFitMode::kIterate);
      if (iterated) {
        drift = iterated;
        drift_rejects = drift_tests(*drift) || drift_rejects;
      }
    }
  }

  if (!chi2_rejects && !drift_rejects) {
    if (std::isfinite(out.consider_sigma_s_beta_rad)) {
      out.sigma_s_beta_rad = out.consider_sigma_s_beta_rad;
      if (out.consider_sigma_s_beta_rad > kModelSensitiveInflation * fit->sigma_s_beta_rad) {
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
    // planar on either side: locate, fit both sides, relocate with their combined S.
    double s_locate = fit->s_beta_rad;
    int split = -1;
    PlaneFit fit_first, fit_latest;
    bool fits_ok = false;
    for (int pass = 0; pass < kChangePointPasses; ++pass) {
      const ChangePoint cp = FindPlaneChangePoint(samples, s_locate, fit->normal, min_segment);
      if (cp.split <= 0 || cp.split == split) break;
      split = cp.split;
      const std::span<const Sample> first = samples.first(split);
      const std::span<const Sample> latest = samples.subspan(split);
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
        const double drift_chi2 = drift ? drift->chi2 : fit->chi2;
        const bool beats_one_plane =
            fit->chi2 - chi2_split > ChiSquareUpperQuantile(3, kSplitFalseAlarm);
        const bool beats_drift = drift_chi2 - chi2_split > kSplitOverDriftMinGain;
        if (beats_one_plane && beats_drift) {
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
  const double scale = std::sqrt(std::max(1.0, fit->chi2 / std::max(1, fit->dof)));
  double sigma = fit->sigma_s_beta_rad * scale;
  if (drift_rejects && drift) {
    sigma = std::hypot(sigma, drift->s_beta_rad - fit->s_beta_rad);
    out.reason =
        "the drifting-plane test rejects a fixed plane: sigma covers the drift model's "
        "S_beta (drift_s_beta_rad)";
  } else {
    out.reason =
        "chi-square of the residuals rejects the planar model: sigma scaled by "
        "sqrt(chi2 / dof)";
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
