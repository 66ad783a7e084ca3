// Two-sensor joint estimation of both sensors' biases and the target trajectory: the fit, the
// covariance and the status rules, and the planner. The model is in internal/two_sensor_model.h;
// both are documented in two_sensor.h, the observability argument in docs/two_sensor.md.
#include "goniobias/core/two_sensor.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "goniobias/core/synthetic_two_sensor.h"
#include "internal/levenberg_marquardt.h"
#include "internal/two_sensor_model.h"
#include "internal/validity.h"

namespace goniobias::core {
namespace {

using internal::ChiSquareUpperQuantile;
using internal::LmOptions;
using internal::LmOutcome;
using internal::MinimiseLevenbergMarquardt;
using internal::two_sensor::BaselineTiltRad;
using internal::two_sensor::BuildProblem;
using internal::two_sensor::ClampEpochs;
using internal::two_sensor::ClockOffsetS;
using internal::two_sensor::Evaluate;
using internal::two_sensor::kMinStartPoints;
using internal::two_sensor::kP0;
using internal::two_sensor::kQ;
using internal::two_sensor::kSAlpha;
using internal::two_sensor::kSBeta;
using internal::two_sensor::kW;
using internal::two_sensor::MatP;
using internal::two_sensor::MedianParallaxRad;
using internal::two_sensor::Normal;
using internal::two_sensor::Overlap;
using internal::two_sensor::Problem;
using internal::two_sensor::Span;
using internal::two_sensor::StartTrajectory;
using internal::two_sensor::VecP;
using Mat3 = Eigen::Matrix3d;

constexpr std::string_view kReasonVertical =
    "vertical baseline: a common azimuth rotation of "
    "both sensors about the shared vertical is "
    "unobservable";
constexpr std::string_view kReasonParallax =
    "small parallax: the two rays are nearly parallel (target near the baseline line, or a "
    "baseline short for the range), range poorly observable";
constexpr std::string_view kReasonOverlap =
    "short overlap: the biases rest on extrapolating the trajectory model";
constexpr std::string_view kReasonSigma = "a bias sigma is above the limit (max_sigma_rad)";
constexpr std::string_view kReasonSingular = "singular Fisher information";
constexpr std::string_view kReasonChi2 =
    "chi-square rejects the joint trajectory: mis-association or clock offset?";
constexpr std::string_view kReasonClock =
    "the clock-offset score test rejects a zero offset between the sensors' clocks: check the "
    "time stamps or estimate the offset (estimate_clock_offset)";

// The shared damping and stopping rule (internal/levenberg_marquardt.h). No prior bound on the
// trial states: a bias that leaves max_abs_bias_rad is judged after convergence (kFitDiverged).
LmOutcome Minimise(const Problem& pr, const TwoSensorOptions& options, VecP* x, Normal* at_x,
                   int* iterations) {
  return MinimiseLevenbergMarquardt(
      LmOptions{options.max_iterations, options.min_chi2_decrement},
      [&](const VecP& at, Normal* normal) { return Evaluate(pr, at, normal); },
      [](const VecP& from, const VecP& d) { return VecP(from + d); },
      [](const VecP&) { return true; }, x, at_x, iterations);
}

struct Covariance {
  MatP cov;
  double rcond = 0.0;
};
// (J^T J)^-1 through the unit-diagonal scaling, which also gives the unit-free condition number.
Covariance InvertFisher(const MatP& h) {
  Covariance out;
  const int np = static_cast<int>(h.rows());
  VecP inv_sqrt(np);
  for (int i = 0; i < np; ++i) {
    if (!(h(i, i) > 0.0) || !std::isfinite(h(i, i))) return out;  // a parameter without information
    inv_sqrt[i] = 1.0 / std::sqrt(h(i, i));
  }
  const MatP c = inv_sqrt.asDiagonal() * h * inv_sqrt.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<MatP> eig(c);
  if (eig.info() != Eigen::Success) return out;
  const VecP& lambda = eig.eigenvalues();
  out.rcond = lambda[0] / lambda[np - 1];
  if (!(lambda[0] > 0.0)) {
    out.rcond = 0.0;
    return out;
  }
  const MatP c_inv =
      eig.eigenvectors() * lambda.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  out.cov = inv_sqrt.asDiagonal() * c_inv * inv_sqrt.asDiagonal();
  return out;
}

// The geometric weak-geometry tests, in the order of the status rules.
std::string_view GeometricReason(const TwoSensorOptions& o, double tilt_rad, double parallax_rad,
                                 double overlap_fraction) {
  if (tilt_rad < o.min_baseline_tilt_rad) return kReasonVertical;
  if (parallax_rad < o.min_parallax_rad) return kReasonParallax;
  if (overlap_fraction < o.min_overlap_fraction) return kReasonOverlap;
  return {};
}

// Rao's score statistic for a clock offset at the solution of a fit that held it fixed:
// g^T H^-1 g of the problem extended by the offset column (g is ~0 in the other components at
// convergence). Chi-square(1) under "no offset" and asymptotically the likelihood ratio; it needs
// no second fit. NaN when the extended information is singular (offset unobservable).
double ClockScoreChi2(const Problem& pr, const VecP& x, double min_rcond) {
  Problem ext = pr;
  ext.clock_index = pr.n_params;
  ext.n_params = pr.n_params + 1;
  VecP x_ext(ext.n_params);
  x_ext.head(pr.n_params) = x;
  x_ext[ext.clock_index] = pr.fixed_clock_s;
  Normal normal;
  if (!Evaluate(ext, x_ext, &normal)) return kNaN;
  const Covariance cov = InvertFisher(normal.h);
  if (!(cov.rcond >= min_rcond)) return kNaN;
  return normal.g.dot(cov.cov * normal.g);
}

}  // namespace

Result<TwoSensorEstimate> EstimateTwoSensor(const SensorTrack& sensor0, const SensorTrack& sensor1,
                                            const TwoSensorOptions& options) {
  Result<Problem> built = BuildProblem(sensor0, sensor1, options);
  if (!built.ok()) return built.error();
  const Problem& pr = built.value();
  const int epochs = ClampEpochs(options.start_epochs);

  VecP x = VecP::Zero(pr.n_params);
  x[kSBeta[0]] = sensor0.s_beta_start_rad;
  x[kSBeta[1]] = sensor1.s_beta_start_rad;
  if (pr.clock_index >= 0) x[pr.clock_index] = pr.fixed_clock_s;
  TwoSensorEstimate out;
  out.n_start_points =
      StartTrajectory(pr, {sensor0.s_beta_start_rad, sensor1.s_beta_start_rad}, epochs, &x);
  if (out.n_start_points < kMinStartPoints) return Error{ErrorCode::kTooFewSamples, -1};

  Normal normal;
  const LmOutcome outcome = Minimise(pr, options, &x, &normal, &out.iterations);
  if (outcome != LmOutcome::kConverged) return Error{ErrorCode::kFitDiverged, -1};
  for (int k = 0; k < 2; ++k) {
    if (std::abs(x[kSBeta[k]]) > options.max_abs_bias_rad ||
        std::abs(x[kSAlpha[k]]) > options.max_abs_bias_rad) {
      return Error{ErrorCode::kFitDiverged, -1};
    }
  }

  // Diagnostics.
  const double clock_s = ClockOffsetS(pr, x);
  const Span span = Overlap(pr, clock_s);
  out.t_ref_ns = pr.t_ref_ns;
  out.baseline_m = pr.station_w[1].norm();
  out.baseline_tilt_rad = BaselineTiltRad(pr);
  out.median_parallax_rad = MedianParallaxRad(pr, x, epochs);
  out.overlap_s = std::max(0.0, span.hi_s - span.lo_s);
  out.overlap_fraction = span.union_s > 0.0 ? out.overlap_s / span.union_s : 0.0;
  out.chi2 = normal.cost;
  int n_rows = 0;
  for (int k = 0; k < 2; ++k) {
    out.sensors[static_cast<std::size_t>(k)].n_samples =
        static_cast<int>(pr.samples[static_cast<std::size_t>(k)].size());
    out.sensors[static_cast<std::size_t>(k)].chi2 = normal.chi2[static_cast<std::size_t>(k)];
    n_rows += 2 * out.sensors[static_cast<std::size_t>(k)].n_samples;
  }
  out.dof = n_rows - pr.n_params;
  out.chi2_threshold =
      out.dof > 0 ? ChiSquareUpperQuantile(out.dof, options.chi2_false_alarm) : kNaN;
  out.clock_offset_estimated = pr.clock_index >= 0;
  out.clock_offset_s = clock_s;

  const Covariance cov = InvertFisher(normal.h);
  out.reciprocal_condition = cov.rcond;
  const std::string_view geometric = GeometricReason(options, out.baseline_tilt_rad,
                                                     out.median_parallax_rad, out.overlap_fraction);
  if (!(cov.rcond >= options.min_reciprocal_condition)) {
    out.status = EstimateStatus::kDegenerateGeometry;
    out.reason = geometric.empty() ? kReasonSingular : geometric;
    return out;
  }

  for (int k = 0; k < 2; ++k) {
    SensorBiases& s = out.sensors[static_cast<std::size_t>(k)];
    s.s_beta_rad = x[kSBeta[k]];
    s.s_alpha_rad = x[kSAlpha[k]];
    s.sigma_s_beta_rad = std::sqrt(cov.cov(kSBeta[k], kSBeta[k]));
    s.sigma_s_alpha_rad = std::sqrt(cov.cov(kSAlpha[k], kSAlpha[k]));
  }
  out.bias_covariance_rad2 = cov.cov.topLeftCorner<4, 4>();
  if (pr.clock_index >= 0) {
    out.sigma_clock_offset_s = std::sqrt(cov.cov(pr.clock_index, pr.clock_index));
  }
  const Mat3& r0 = pr.frame0.enu_to_ecef;
  out.position_ecef_m = pr.frame0.ecef_m + r0 * x.segment<3>(kP0);
  out.velocity_ecef_mps = r0 * x.segment<3>(kW) / pr.t_half_s;
  if (pr.quadratic) {
    out.acceleration_ecef_mps2 = r0 * x.segment<3>(kQ) * (2.0 / (pr.t_half_s * pr.t_half_s));
  }

  double max_sigma = 0.0;
  for (const SensorBiases& s : out.sensors) {
    max_sigma = std::max({max_sigma, s.sigma_s_beta_rad, s.sigma_s_alpha_rad});
  }
  if (pr.clock_index < 0) {
    out.clock_score_chi2 = ClockScoreChi2(pr, x, options.min_reciprocal_condition);
    out.clock_score_threshold = ChiSquareUpperQuantile(1, options.clock_false_alarm);
  }
  if (out.dof > 0 && out.chi2 > out.chi2_threshold) {
    out.status = EstimateStatus::kNonPlanar;
    out.reason = kReasonChi2;
  } else if (out.clock_score_chi2 > out.clock_score_threshold) {  // false when NaN
    out.status = EstimateStatus::kNonPlanar;
    out.reason = kReasonClock;
  } else if (!geometric.empty()) {
    out.status = EstimateStatus::kWeakGeometry;
    out.reason = geometric;
  } else if (max_sigma > options.max_sigma_rad) {
    out.status = EstimateStatus::kWeakGeometry;
    out.reason = kReasonSigma;
  } else {
    out.status = EstimateStatus::kOk;
    out.reason = {};
  }
  return out;
}

Result<TwoSensorPlan> PlanTwoSensor(const TwoSensorPlanInput& input) {
  if (!(input.sigma_beta_rad > 0.0) || !(input.sigma_alpha_rad > 0.0) ||
      !std::isfinite(input.sigma_beta_rad) || !std::isfinite(input.sigma_alpha_rad) ||
      !(input.rate_hz > 0.0) || !std::isfinite(input.rate_hz)) {
    return Error{ErrorCode::kInvalidSigma, -1};
  }
  if (!input.leg.start_enu_m.allFinite() || !input.leg.velocity_enu_mps.allFinite() ||
      !input.leg.acceleration_enu_mps2.allFinite() || !std::isfinite(input.leg.duration_s)) {
    return Error{ErrorCode::kNonFinite, -1};
  }
  TwoSensorOptions options = input.options;
  options.clock_offset_start_s = 0.0;
  TwoSensorScenario scenario;
  scenario.sensors = input.sensors;
  scenario.leg = input.leg;
  if (options.model == TrajectoryModel::kConstantVelocity) {
    scenario.leg.acceleration_enu_mps2.setZero();
  }
  scenario.rate_hz = input.rate_hz;
  scenario.t0_ns = 0;
  scenario.sensor1_phase_ns = 0;
  scenario.sigma_beta_rad = input.sigma_beta_rad;
  scenario.sigma_alpha_rad = input.sigma_alpha_rad;
  scenario.add_noise = false;
  std::mt19937_64 unused_rng(0);
  const TwoSensorTracks tracks = MakeTwoSensorTracks(scenario, unused_rng);
  const SensorTrack t0{input.sensors[0], tracks.samples[0], 0.0};
  const SensorTrack t1{input.sensors[1], tracks.samples[1], 0.0};
  Result<Problem> built = BuildProblem(t0, t1, options);
  if (!built.ok()) return built.error();
  const Problem& pr = built.value();

  // The truth in the problem's parameters: the leg at t_ref (leg time c), scaled by T_half.
  const double c_s = static_cast<double>(pr.t_ref_ns - scenario.t0_ns) * 1e-9;
  const TwoSensorLeg& leg = scenario.leg;
  VecP x = VecP::Zero(pr.n_params);
  x.segment<3>(kP0) = LegPositionEnu(leg, c_s);
  x.segment<3>(kW) = (leg.velocity_enu_mps + leg.acceleration_enu_mps2 * c_s) * pr.t_half_s;
  if (pr.quadratic) x.segment<3>(kQ) = 0.5 * leg.acceleration_enu_mps2 * pr.t_half_s * pr.t_half_s;
  Normal normal;
  if (!Evaluate(pr, x, &normal)) return Error{ErrorCode::kDegenerateGeometry, -1};

  TwoSensorPlan out;
  out.n_samples_per_sensor = static_cast<int>(tracks.samples[0].size());
  out.baseline_tilt_rad = BaselineTiltRad(pr);
  const int epochs = ClampEpochs(options.start_epochs);
  out.median_parallax_rad = MedianParallaxRad(pr, x, epochs);
  const Covariance cov = InvertFisher(normal.h);
  out.reciprocal_condition = cov.rcond;
  const std::string_view geometric =
      GeometricReason(options, out.baseline_tilt_rad, out.median_parallax_rad, 1.0);
  if (!(cov.rcond >= options.min_reciprocal_condition)) {
    out.status = EstimateStatus::kDegenerateGeometry;
    out.reason = geometric.empty() ? kReasonSingular : geometric;
    return out;
  }
  double max_sigma = 0.0;
  for (int k = 0; k < 2; ++k) {
    out.sigma_s_beta_rad[static_cast<std::size_t>(k)] = std::sqrt(cov.cov(kSBeta[k], kSBeta[k]));
    out.sigma_s_alpha_rad[static_cast<std::size_t>(k)] = std::sqrt(cov.cov(kSAlpha[k], kSAlpha[k]));
    max_sigma = std::max({max_sigma, out.sigma_s_beta_rad[static_cast<std::size_t>(k)],
                          out.sigma_s_alpha_rad[static_cast<std::size_t>(k)]});
  }
  out.bias_covariance_rad2 = cov.cov.topLeftCorner<4, 4>();
  if (pr.clock_index >= 0)
    out.sigma_clock_offset_s = std::sqrt(cov.cov(pr.clock_index, pr.clock_index));
  if (!geometric.empty()) {
    out.status = EstimateStatus::kWeakGeometry;
    out.reason = geometric;
  } else if (max_sigma > options.max_sigma_rad) {
    out.status = EstimateStatus::kWeakGeometry;
    out.reason = kReasonSigma;
  } else {
    out.status = EstimateStatus::kOk;
  }
  return out;
}

}  // namespace goniobias::core