// The stages of the per-window pipeline (internal/estimate_stages.h) but the drift tests
// (estimate_drift.cc): the noise level, the report of the planar fit and its chi-square test, the
// change-point split, and the ends of a window.
#include "internal/estimate_stages.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <span>
#include <vector>

#include "internal/fit.h"
#include "internal/validity.h"

namespace goniobias::core::internal {
namespace {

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
// Rounds of noise estimation and refit, and the change of the beta/alpha scale ratio in a round
// below which it has settled.
constexpr int kNoiseRounds = 6;
constexpr double kNoiseRatioSettled = 0.01;
// kModelSensitive when the consider sigma exceeds the fit sigma by this factor.
constexpr double kModelSensitiveInflation = 2.0;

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

}  // namespace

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

WindowRefitter::WindowRefitter(std::span<const Sample> samples, std::vector<Sample>& rescaled,
                               FitWorkspace& trig, const FitOptions& fit_options, FitWorkspace& ws)
    : samples_(samples), rescaled_(rescaled), trig_(trig), fit_options_(fit_options), ws_(ws) {
  rescaled_.assign(samples.begin(), samples.end());
  trig.Prepare(samples);
}

Result<PlaneFit> WindowRefitter::FitDeclared(double s_start_rad) {
  return FitPlaneWithTrig(samples_, trig_.rows, s_start_rad,
                          AlgebraicPlaneNormalOfRows(trig_.rows, s_start_rad), fit_options_, ws_);
}

std::optional<PlaneFit> WindowRefitter::operator()(double kb, double ka, const PlaneFit& from) {
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    rescaled_[i].sigma_beta_rad = samples_[i].sigma_beta_rad * kb;
    rescaled_[i].sigma_alpha_rad = samples_[i].sigma_alpha_rad * ka;
  }
  auto r = FitPlaneWithTrig(rescaled_, trig_.rows, from.s_beta_rad, from.normal, fit_options_, ws_);
  if (!r) return std::nullopt;
  return *r;
}

// The drift tests are only as good as the weights. The Sampson weights depend on the plane, so
// a per-axis variance off by a relative e biases the drift step coherently over the window (by
// ~e sqrt(N) of its sigma): a declared sigma far off on one axis fires the tests at large N.
// So the noise is estimated per axis from the residuals (internal::EstimateAxisNoise; a common
// scale where the window cannot separate the axes), the plane refitted with it, and every
// validity test below runs on that refit and its samples. A wrong split biases the planar fit
// too (its cost prefers planes that move weight to where the residuals are small), and so its
// residuals: estimate, refit and re-estimate until the ratio settles, then put the a
// posteriori variance of unit weight at 1.
std::optional<PlaneFit> EstimateNoiseLevel(const PlaneFit& declared, WindowRefitter& refit,
                                           std::vector<double>& scratch, NoiseLevel* noise) {
  double scale_beta = 1.0, scale_alpha = 1.0;
  std::optional<PlaneFit> tested = declared;
  for (int round = 0; round < kNoiseRounds && tested; ++round) {
    const AxisNoise axis =
        EstimateAxisNoise(refit.rescaled(), tested->s_beta_rad, tested->normal, scratch);
    scale_beta *= axis.scale_beta;
    scale_alpha *= axis.scale_alpha;
    noise->per_axis = axis.per_axis;
    noise->relative_variance_cov = axis.relative_variance_cov;
    noise->axis_split = axis.relative_variances;
    tested = refit(scale_beta, scale_alpha, *tested);
    if (std::abs(axis.scale_beta / axis.scale_alpha - 1.0) < kNoiseRatioSettled) break;
  }
  // The a posteriori variance of unit weight of the last refit puts the level at 1.
  if (tested && tested->dof > 0) {
    const double unit = std::sqrt(tested->chi2 / tested->dof);
    if (std::isfinite(unit) && unit > 0.0) {
      scale_beta *= unit;
      scale_alpha *= unit;
      tested = refit(scale_beta, scale_alpha, *tested);
    }
  }
  if (!tested) {
    // The reweighted fit failed (rare: the declared one converged): the validity tests run on the
    // declared fit with one common scale, sqrt(chi2 / dof).
    scale_beta = scale_alpha = std::sqrt(declared.chi2 / std::max(1, declared.dof));
    noise->relative_variance_cov.setZero();
    noise->per_axis = false;
    tested = refit(scale_beta, scale_alpha, declared);
  }
  noise->scale_beta = scale_beta;
  noise->scale_alpha = scale_alpha;
  return tested;
}

void ReportPlanarFit(const PlaneFit& planar, const PlaneFit& declared, const PlaneFit& tested,
                     const NoiseLevel& noise, BiasEstimate& out) {
  out.noise_scale_beta = noise.scale_beta;
  out.noise_scale_alpha = noise.scale_alpha;
  out.noise_per_axis = noise.per_axis;
  out.method = EstimateMethod::kFit;
  out.fit_s_beta_rad = out.s_beta_rad = planar.s_beta_rad;
  out.fit_sigma_s_beta_rad = out.sigma_s_beta_rad = planar.sigma_s_beta_rad;
  out.crlb_sigma_s_beta_rad = planar.sigma_s_beta_rad;
  out.chi2 = planar.chi2;
  out.dof = planar.dof;
  out.n_samples = planar.n_used;
  out.n_outliers = planar.n_outliers;
  out.fit_iterations = declared.iterations + tested.iterations;
  out.plane_inclination_rad = planar.inclination_rad;
  out.plane_node_rad = planar.node_rad;
  out.plane_inclination_sigma_rad = planar.sigma_inclination_rad;
  out.plane_node_sigma_rad = planar.sigma_node_rad;
  out.arc_rad = planar.arc_rad;
}

// kResiduals: chi2 ~ dof by construction, no test. kDeclared: the declared noise may be off by
// declared_sigma_tolerance per axis, which scales chi2 by up to its square.
bool Chi2Rejects(const PlaneFit& declared, const EstimatorOptions& options, BiasEstimate& out) {
  out.chi2_test_applied = options.sigma_source != SigmaSource::kResiduals;
  if (out.chi2_test_applied) {
    out.chi2_threshold =
        options.declared_sigma_tolerance * options.declared_sigma_tolerance *
        ChiSquareUpperQuantile(std::max(1, declared.dof), options.chi2_false_alarm);
  }
  return out.chi2_test_applied && declared.chi2 > out.chi2_threshold;
}

int FindManoeuvreSplit(const PlaneFit& tested, const Result<DriftFit>& drift,
                       WindowRefitter& refit) {
  const std::span<const Sample> tested_samples = refit.rescaled();
  const FitOptions& fit_options = refit.fit_options();
  FitWorkspace& ws = refit.ws();
  const int n = static_cast<int>(tested_samples.size());
  const int min_segment =
      std::max(kMinSegmentSamples, static_cast<int>(kMinSegmentFraction * static_cast<double>(n)));
  // The one-plane S is biased by the manoeuvre, and the corrected directions it gives are not
  // planar on either side: locate, fit both sides, relocate with their combined S. On the
  // reweighted samples, like the tests that rejected the window.
  double s_locate = tested.s_beta_rad;
  int split = -1;
  PlaneFit fit_first, fit_latest;
  bool fits_ok = false;
  for (int pass = 0; pass < kChangePointPasses; ++pass) {
    const ChangePoint cp =
        FindPlaneChangePoint(tested_samples, s_locate, tested.normal, min_segment);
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
  if (split <= 0 || !fits_ok) return -1;
  const double chi2_split = fit_first.chi2 + fit_latest.chi2;
  const double drift_chi2 = drift ? drift->chi2 : tested.chi2;
  const bool beats_one_plane =
      tested.chi2 - chi2_split > ChiSquareUpperQuantile(3, kSplitFalseAlarm);
  const bool beats_drift = drift_chi2 - chi2_split > kSplitOverDriftMinGain;
  return beats_one_plane && beats_drift ? split : -1;
}

BiasEstimate AcceptPlanar(const PlaneFit& planar, const EstimatorOptions& options,
                          BiasEstimate out) {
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

BiasEstimate ReportNonPlanar(const PlaneFit& planar, const PlaneFit& tested,
                             const DriftVerdict& drift, BiasEstimate out) {
  out.status = EstimateStatus::kNonPlanar;
  // The planar estimate is kept (it is the efficient one if the rejection is a false alarm, and
  // the drift model's own S is often nearly unobservable: docs/method.md, validity tests); its
  // sigma grows to cover the residual misfit (sqrt(chi2 / dof) when above 1) and the disagreement
  // with the drift model.
  const double scale = std::sqrt(std::max(1.0, planar.chi2 / std::max(1, planar.dof)));
  double sigma = planar.sigma_s_beta_rad * scale;
  if (drift.rejects && drift.drift) {
    sigma = std::hypot(sigma, drift.drift->s_beta_rad - tested.s_beta_rad);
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

BiasEstimate ReportTriplesWithoutFit(const EstimatorOptions& options, BiasEstimate out) {
  out.reason = "the likelihood fit did not converge; the triple estimate is reported";
  ApplyObservability(out, options);
  return out;
}

}  // namespace goniobias::core::internal
