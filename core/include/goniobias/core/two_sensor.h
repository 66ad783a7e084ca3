// Joint estimation of both biases of two angle sensors that watch the same target: the rays of the
// two sensors must meet on one trajectory, which makes S_beta and S_alpha of both sensors
// observable (a single sensor's S_alpha is not; see docs/two_sensor.md).
//
// Measurement model. Sensor k (k = 0, 1) sits at a known WGS-84 position with its own local ENU
// frame (geodesy.h). Its sample i, taken at its own epoch t_i (the sensors need not sample at the
// same instants), measures
//   el_i = el(R_k (p(t_i - d_k) - s_k)) + S_beta_k + noise,   az_i = az(...) + S_alpha_k + noise,
// (bias = measured - true, types.h) with white Gaussian noise of the sample's sigmas; az, el of a
// vector are as in AzElFromEnu; s_k, R_k are the station's position and ENU rotation; d_0 = 0 and
// d_1 = the clock offset of sensor 1 against sensor 0 (stamp - true time; a parameter only when
// asked for, else 0). The target moves on
//   p(t) = p0 + w tau + q tau^2,  tau = (t - t_ref) / T_half,
// p0, w, q in metres in sensor 0's ENU frame with its origin at sensor 0 (numbers of the size of
// the geometry: well conditioned), t_ref the middle of the data, T_half half its span; q = 0 for
// the constant-velocity model (velocity w / T_half), free for the quadratic one (a short curved
// span: acceleration 2 q / T_half^2).
//
// Estimator: maximum likelihood = least squares of the normalised residuals
//   r_el = (el_i - S_beta_k - el_pred) / sigma_beta_i,  r_az = wrap(az_i - S_alpha_k - az_pred) /
//   sigma_alpha_i
// over all samples of both sensors, by Gauss-Newton with Levenberg-Marquardt damping and the exact
// analytic Jacobian (d az / d l = (n, -e, 0) / h^2, d el / d l = (-e u / h, -n u / h, h) / rho^2
// for l = (e, n, u), h = |(e, n)|, rho = |l|). Start: the rays of both sensors (corrected by the
// caller's S_beta starts, S_alpha = 0) interpolated to common instants of the overlap and
// triangulated (midpoint of their closest approach, rays meeting behind a sensor or nearly
// parallel skipped), then a least-squares line through those points.
//
// Accuracy. The covariance is the inverse Fisher information (J^T J)^-1 at the estimate. For the
// ML estimate this is the Cramer-Rao bound evaluated at the estimate, which the ML estimator
// attains at these signal-to-noise ratios (Monte Carlo: tests/core/two_sensor_test.cc). Under the
// model sum r^2 is chi-square with 2 (N0 + N1) - n_params degrees of freedom: a fit above the
// 1e-3 false-alarm quantile rejects the joint trajectory (two targets under one id, an unmodelled
// clock offset, a manoeuvre).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "goniobias/core/estimator.h"
#include "goniobias/core/geodesy.h"
#include "goniobias/core/types.h"

namespace goniobias::core {

enum class TrajectoryModel : std::uint8_t {
  kConstantVelocity,  // straight line at constant speed: 6 trajectory parameters
  kQuadratic,         // constant acceleration (a short curved span): 9 trajectory parameters
};

struct TwoSensorOptions {
  TrajectoryModel model = TrajectoryModel::kConstantVelocity;
  // Estimate the clock offset of sensor 1 against sensor 0 (stamp of sensor 1 - true time).
  bool estimate_clock_offset = false;
  double clock_offset_start_s = 0.0;  // also used, fixed, when the offset is not estimated
  int max_iterations = 50;
  // Converged when the Gauss-Newton step would lower chi2 by less than this (chi2 ~ 2N; a change
  // of 1 is a one-sigma move of the parameters).
  double min_chi2_decrement = 1e-8;
  double max_abs_bias_rad = 5.0 * kDegToRad;  // a bias leaving this bound: the fit diverged
  double chi2_false_alarm = 1e-3;             // of the joint chi-square test per fit
  // Of the clock-offset score test (run when the offset is not estimated). The omnibus chi-square
  // cannot see an offset whose effect the biases and the trajectory mostly absorb (0.5 s adds
  // ~30 to a chi2 of ~12000 in the typical case); this directed test can.
  double clock_false_alarm = 1e-3;
  // Observability (kWeakGeometry with the reason; see EstimateTwoSensor).
  double max_sigma_rad = 30.0 * kArcsecToRad;  // any bias sigma above: no useful calibration
  double min_parallax_rad = 1.0 * kDegToRad;   // median angle between the two rays at the target
  double min_baseline_tilt_rad = 1.0 * kDegToRad;  // baseline closer than this to the vertical
  double min_overlap_fraction = 0.2;  // common time span / union span of the two sensors
  // Reciprocal condition number of the Fisher information scaled to unit diagonal (a
  // correlation matrix: independent of units). Below this a combination of parameters has no
  // information at all (exact degeneracies give ~1e-16, rounding): kDegenerateGeometry.
  double min_reciprocal_condition = 1e-12;
  int start_epochs = 24;  // common instants triangulated for the start
};

struct SensorTrack {
  GeodeticPosition position;
  std::span<const Sample> samples;  // time ordered (by the sensor's own clock), sigmas > 0
  double s_beta_start_rad = 0.0;    // e.g. the single-sensor great-circle estimate
};

struct SensorBiases {
  double s_beta_rad = kNaN, s_alpha_rad = kNaN;              // measured - true
  double sigma_s_beta_rad = kNaN, sigma_s_alpha_rad = kNaN;  // sqrt(CRLB) at the estimate
  double chi2 = kNaN;  // this sensor's share of the joint chi2 (expected ~ 2 n_samples)
  int n_samples = 0;
};

struct TwoSensorEstimate {
  // kOk; kWeakGeometry (reason: vertical baseline, small parallax, short overlap, a sigma above
  // max_sigma_rad); kNonPlanar, meaning here "model rejected" (chi-square test);
  // kDegenerateGeometry (singular information: the numbers below are NaN except the diagnostics).
  EstimateStatus status = EstimateStatus::kDegenerateGeometry;
  std::string_view reason;  // "" when ok
  std::array<SensorBiases, 2> sensors;
  // Covariance of (S_beta_0, S_alpha_0, S_beta_1, S_alpha_1), rad^2: (J^T J)^-1 at the estimate,
  // i.e. the Cramer-Rao bound there.
  Eigen::Matrix4d bias_covariance_rad2 = Eigen::Matrix4d::Constant(kNaN);
  bool clock_offset_estimated = false;
  double clock_offset_s = 0.0;  // the start value when not estimated
  double sigma_clock_offset_s = kNaN;
  // Trajectory at t_ref_ns, in ECEF.
  std::int64_t t_ref_ns = 0;
  Eigen::Vector3d position_ecef_m = Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d velocity_ecef_mps = Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d acceleration_ecef_mps2 = Eigen::Vector3d::Zero();
  // Model test.
  double chi2 = kNaN;
  int dof = 0;                   // 2 (N0 + N1) - number of parameters
  double chi2_threshold = kNaN;  // ChiSquareUpperQuantile(dof, chi2_false_alarm)
  // Rao score statistic of a clock offset (chi-square(1) when the clocks agree), when the offset
  // is not estimated; NaN when estimated or unobservable.
  double clock_score_chi2 = kNaN;
  double clock_score_threshold = kNaN;  // ChiSquareUpperQuantile(1, clock_false_alarm)
  int iterations = 0;
  // Observability diagnostics.
  double reciprocal_condition = kNaN;  // of the unit-diagonal Fisher information
  double baseline_m = kNaN;
  double baseline_tilt_rad = kNaN;    // angle of the baseline from sensor 0's vertical
  double median_parallax_rad = kNaN;  // angle between the two rays at the fitted target
  double overlap_s = kNaN;            // common time span of the two sensors
  double overlap_fraction = kNaN;     // overlap_s / union span
  int n_start_points = 0;             // triangulated start points used
};

// Fits the two sensors' biases and the trajectory. Sample indices in errors count sensor 0's
// samples first, then sensor 1's (index N0 + i).
// Errors: kNonFinite, kBetaOutOfRange, kInvalidSigma (also a sigma of 0: resolve them first),
// kTimeBackwards (per sensor), kTooFewSamples (a sensor with fewer than 3 samples, or fewer than 3
// common instants where the rays could be triangulated: no usable overlap), kFitDiverged (no
// convergence, a bias beyond max_abs_bias_rad, or a trajectory through a station).
// Status rules, first match wins:
//  1. reciprocal condition < min_reciprocal_condition -> kDegenerateGeometry (reason from the
//     geometric tests below when one fires, else "singular Fisher information");
//  2. chi2 > chi2_threshold -> kNonPlanar "chi-square rejects the joint trajectory:
//     mis-association or clock offset?"; else clock_score_chi2 > clock_score_threshold ->
//     kNonPlanar ("the clock-offset score test rejects a zero offset ...");
//  3. baseline tilt < min_baseline_tilt_rad ("vertical baseline"), median parallax <
//     min_parallax_rad ("small parallax": target near the baseline line, or a baseline short for
//     the range), overlap fraction < min_overlap_fraction ("short overlap"), a bias sigma >
//     max_sigma_rad ("bias sigma above the limit") -> kWeakGeometry;
//  4. kOk.
// Thread-safe. Allocates nothing proportional to N (the normal equations are accumulated per
// sample into fixed-capacity matrices).
Result<TwoSensorEstimate> EstimateTwoSensor(const SensorTrack& sensor0, const SensorTrack& sensor1,
                                            const TwoSensorOptions& options = {});

// A target leg, in sensor 0's ENU frame with the origin at sensor 0:
//   p(t) = start + velocity (t - t0) + acceleration (t - t0)^2 / 2,  t - t0 in [0, duration_s].
struct TwoSensorLeg {
  Eigen::Vector3d start_enu_m = Eigen::Vector3d(-30000.0, 20000.0, 6000.0);
  Eigen::Vector3d velocity_enu_mps = Eigen::Vector3d(200.0, 0.0, 0.0);
  Eigen::Vector3d acceleration_enu_mps2 = Eigen::Vector3d::Zero();
  double duration_s = 300.0;
};

struct TwoSensorPlanInput {
  std::array<GeodeticPosition, 2> sensors;
  TwoSensorLeg leg;       // both sensors sample it over its whole duration
  double rate_hz = 10.0;  // per sensor
  double sigma_beta_rad = 5.0 * kArcsecToRad;
  double sigma_alpha_rad = 5.0 * kArcsecToRad;
  TwoSensorOptions options;  // model (the leg's acceleration is ignored for kConstantVelocity),
                             // clock offset, thresholds for the weak-geometry tests
};

struct TwoSensorPlan {
  // Achievable sigmas: sqrt of the Cramer-Rao bound at the truth (expected Fisher information of
  // noise-free samples at zero biases; the bound moves with the biases only at second order).
  std::array<double, 2> sigma_s_beta_rad{kNaN, kNaN};
  std::array<double, 2> sigma_s_alpha_rad{kNaN, kNaN};
  double sigma_clock_offset_s = kNaN;  // when options.estimate_clock_offset
  Eigen::Matrix4d bias_covariance_rad2 = Eigen::Matrix4d::Constant(kNaN);
  int n_samples_per_sensor = 0;
  EstimateStatus status = EstimateStatus::kDegenerateGeometry;  // kOk, kWeakGeometry, kDegenerate
  std::string_view reason;
  double reciprocal_condition = kNaN;
  double baseline_tilt_rad = kNaN;
  double median_parallax_rad = kNaN;
};

// The achievable sigmas of the four biases for a baseline, a leg, a rate and a noise, with no
// data. Errors: kInvalidSigma (a sigma or the rate not > 0 / not finite), kTooFewSamples (fewer
// than 3 samples per sensor), kNonFinite (a non-finite leg), kDegenerateGeometry (the target passes
// through a station). Thread-safe; allocates the noise-free samples (O(rate x duration)).
Result<TwoSensorPlan> PlanTwoSensor(const TwoSensorPlanInput& input);

}  // namespace goniobias::core
