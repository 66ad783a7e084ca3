// Two-sensor joint estimation of both sensors' biases and the target trajectory; the model and
// the estimator are documented in two_sensor.h, the observability argument in docs/two_sensor.md.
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
#include "internal/validity.h"

namespace goniobias::core {
namespace {

using internal::ChiSquareUpperQuantile;
using internal::LmOptions;
using internal::LmOutcome;
using internal::MinimiseLevenbergMarquardt;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
// 4 biases + 9 trajectory parameters (quadratic) + the clock offset.
constexpr int kMaxParams = 14;
using VecP = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxParams, 1>;
using MatP = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxParams, kMaxParams>;

// Parameter layout: biases first (their covariance is the top-left 4x4 block), then p0, w, q.
constexpr int kSBeta[2] = {0, 2};
constexpr int kSAlpha[2] = {1, 3};
constexpr int kP0 = 4, kW = 7, kQ = 10;

constexpr int kMinSamplesPerSensor = 3;
constexpr int kMinStartPoints = 3;   // a line needs 2; one more makes a single bad pair visible
constexpr int kMaxStartEpochs = 64;  // fixed capacity of the start and parallax scratch
// Ray pairs closer to parallel than this are not triangulated for the start: the closest-approach
// point then moves by (angle error / parallax) x range, metres per arcsecond at 0.05 deg.
constexpr double kMinStartParallaxRad = 0.05 * kDegToRad;
// Horizontal part of a line of sight below this fraction of its length: the target is at the
// zenith, where azimuth is undefined; that sample's azimuth carries no information.
constexpr double kMinHorizontalFraction = 1e-9;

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

struct Problem {
  std::array<std::span<const Sample>, 2> samples;
  std::array<Vec3, 2> station_w;  // station positions in the working frame (sensor 0's ENU)
  std::array<Mat3, 2> w_to_enu;   // working frame -> the station's ENU
  StationFrame frame0;
  std::int64_t t_ref_ns = 0;
  double t_half_s = 1.0;
  bool quadratic = false;
  int clock_index = -1;  // -1: the offset is fixed at fixed_clock_s
  double fixed_clock_s = 0.0;
  int n_params = 0;
};

double ClockOffsetS(const Problem& pr, const VecP& x) {
  return pr.clock_index >= 0 ? x[pr.clock_index] : pr.fixed_clock_s;
}

// A sample's true time (sensor 0's clock) in seconds from t_ref: sensor 1's stamps run ahead by
// the clock offset.
double TrueTimeS(const Problem& pr, int sensor, std::int64_t t_ns, double clock_s) {
  const double t_s = static_cast<double>(t_ns - pr.t_ref_ns) * 1e-9;
  return sensor == 1 ? t_s - clock_s : t_s;
}

Vec3 TrajectoryW(const Problem& pr, const VecP& x, double tau) {
  Vec3 p = x.segment<3>(kP0) + tau * x.segment<3>(kW);
  if (pr.quadratic) p += tau * tau * x.segment<3>(kQ);
  return p;
}

struct Normal {
  MatP h;  // J^T J
  VecP g;  // J^T r
  std::array<double, 2> chi2{0.0, 0.0};
  double cost = 0.0;  // chi2[0] + chi2[1], what the fit minimises
};

// Residuals and normal equations at x. Returns false when a line of sight has zero length (the
// trajectory passes through a station) or a residual is not finite.
bool Evaluate(const Problem& pr, const VecP& x, Normal* out) {
  const int np = pr.n_params;
  out->h.setZero(np, np);
  out->g.setZero(np);
  out->chi2 = {0.0, 0.0};
  const double clock_s = ClockOffsetS(pr, x);
  VecP row(np);
  for (int k = 0; k < 2; ++k) {
    const Mat3& rk = pr.w_to_enu[static_cast<std::size_t>(k)];
    const Vec3& sk = pr.station_w[static_cast<std::size_t>(k)];
    const double sb = x[kSBeta[k]], sa = x[kSAlpha[k]];
    double chi2 = 0.0;
    for (const Sample& s : pr.samples[static_cast<std::size_t>(k)]) {
      const double tau = TrueTimeS(pr, k, s.t_ns, clock_s) / pr.t_half_s;
      const Vec3 l = rk * (TrajectoryW(pr, x, tau) - sk);
      const double e = l.x(), n = l.y(), u = l.z();
      const double h2 = e * e + n * n, rho2 = h2 + u * u;
      if (!(rho2 > 0.0)) return false;
      const double h = std::sqrt(h2);
      // dp/dtau for the clock column: a later true time moves the point along the trajectory.
      Vec3 dp_dtau = x.segment<3>(kW);
      if (pr.quadratic) dp_dtau += 2.0 * tau * x.segment<3>(kQ);
      const auto add_row = [&](double r, const Vec3& dpred_dl, int bias_index, double inv_sigma) {
        // r = (measured - bias - pred(p)) / sigma: dr/dbias = -1/sigma, dr/dp = -dpred/dp / sigma.
        const Vec3 dr_dp = -inv_sigma * (rk.transpose() * dpred_dl);
        row.setZero();
        row[bias_index] = -inv_sigma;
        row.segment<3>(kP0) = dr_dp;
        row.segment<3>(kW) = tau * dr_dp;
        if (pr.quadratic) row.segment<3>(kQ) = tau * tau * dr_dp;
        if (k == 1 && pr.clock_index >= 0) {
          row[pr.clock_index] = -dr_dp.dot(dp_dtau) / pr.t_half_s;  // dtau/dclock = -1/T_half
        }
        out->h.selfadjointView<Eigen::Lower>().rankUpdate(row);  // half the outer product
        out->g.noalias() += r * row;
        chi2 += r * r;
      };
      const double el_pred = std::atan2(u, h);
      const double inv_sb = 1.0 / s.sigma_beta_rad;
      const double r_el = (s.beta_rad - sb - el_pred) * inv_sb;
      add_row(r_el, Vec3(-e * u / (rho2 * h), -n * u / (rho2 * h), h / rho2), kSBeta[k], inv_sb);
      if (h2 > kMinHorizontalFraction * kMinHorizontalFraction * rho2) {
        const double az_pred = std::atan2(e, n);
        const double inv_sa = 1.0 / s.sigma_alpha_rad;
        const double r_az = NormalizeAlphaRad(s.alpha_rad - sa - az_pred) * inv_sa;
        add_row(r_az, Vec3(n / h2, -e / h2, 0.0), kSAlpha[k], inv_sa);
      }
    }
    if (!std::isfinite(chi2)) return false;
    out->chi2[static_cast<std::size_t>(k)] = chi2;
  }
  out->h.triangularView<Eigen::StrictlyUpper>() = out->h.transpose();
  out->cost = out->chi2[0] + out->chi2[1];
  return true;
}

Result<Problem> BuildProblem(const SensorTrack& s0, const SensorTrack& s1,
                             const TwoSensorOptions& options) {
  Problem pr;
  pr.samples = {s0.samples, s1.samples};
  int offset = 0;
  for (int k = 0; k < 2; ++k) {
    const std::span<const Sample> samples = pr.samples[static_cast<std::size_t>(k)];
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const int index = offset + static_cast<int>(i);
      if (const Status check = CheckSample(samples[i]); !check) {
        return Error{check.error().code, index};
      }
      if (!(samples[i].sigma_beta_rad > 0.0) || !(samples[i].sigma_alpha_rad > 0.0)) {
        return Error{ErrorCode::kInvalidSigma, index};
      }
      if (i > 0 && samples[i].t_ns < samples[i - 1].t_ns) {
        return Error{ErrorCode::kTimeBackwards, index};
      }
    }
    if (static_cast<int>(samples.size()) < kMinSamplesPerSensor) {
      return Error{ErrorCode::kTooFewSamples, -1};
    }
    offset += static_cast<int>(samples.size());
  }
  const std::array<const SensorTrack*, 2> tracks = {&s0, &s1};
  for (const SensorTrack* t : tracks) {
    if (!std::isfinite(t->position.lat_deg) || !std::isfinite(t->position.lon_deg) ||
        !std::isfinite(t->position.height_m) || !std::isfinite(t->s_beta_start_rad)) {
      return Error{ErrorCode::kNonFinite, -1};
    }
  }
  if (!std::isfinite(options.clock_offset_start_s)) return Error{ErrorCode::kNonFinite, -1};
  pr.frame0 = MakeStationFrame(s0.position);
  const StationFrame frame1 = MakeStationFrame(s1.position);
  pr.station_w[0] = Vec3::Zero();
  pr.station_w[1] = pr.frame0.enu_to_ecef.transpose() * (frame1.ecef_m - pr.frame0.ecef_m);
  pr.w_to_enu[0] = Mat3::Identity();
  pr.w_to_enu[1] = frame1.enu_to_ecef.transpose() * pr.frame0.enu_to_ecef;
  const std::int64_t t_first = std::min(s0.samples.front().t_ns, s1.samples.front().t_ns);
  const std::int64_t t_last = std::max(s0.samples.back().t_ns, s1.samples.back().t_ns);
  pr.t_ref_ns = t_first + (t_last - t_first) / 2;
  pr.t_half_s = std::max(static_cast<double>(t_last - t_first) * 0.5e-9, 1e-3);
  pr.quadratic = options.model == TrajectoryModel::kQuadratic;
  pr.n_params = pr.quadratic ? 13 : 10;
  pr.fixed_clock_s = options.clock_offset_start_s;
  if (options.estimate_clock_offset) pr.clock_index = pr.n_params++;
  return pr;
}

// Ray of sensor k at true time t_s (relative to t_ref), in the working frame, from the measured
// angles corrected by the given S_beta (linear interpolation between the bracketing samples).
Vec3 InterpolatedRayW(const Problem& pr, int k, double t_s, double clock_s, double s_beta_rad) {
  const std::span<const Sample> samples = pr.samples[static_cast<std::size_t>(k)];
  const auto time_of = [&](const Sample& s) { return TrueTimeS(pr, k, s.t_ns, clock_s); };
  // First sample at or after t_s (stamps are time ordered, so true times are too).
  const std::size_t hi = static_cast<std::size_t>(
      std::partition_point(samples.begin(), samples.end(),
                           [&](const Sample& s) { return time_of(s) < t_s; }) -
      samples.begin());
  const std::size_t i1 = std::min(std::max<std::size_t>(hi, 1), samples.size() - 1);
  const std::size_t i0 = i1 - 1;
  const double t0 = time_of(samples[i0]), t1 = time_of(samples[i1]);
  const double f = t1 > t0 ? std::clamp((t_s - t0) / (t1 - t0), 0.0, 1.0) : 0.0;
  const Vec3 v0 = RayEnu(samples[i0].alpha_rad, samples[i0].beta_rad - s_beta_rad);
  const Vec3 v1 = RayEnu(samples[i1].alpha_rad, samples[i1].beta_rad - s_beta_rad);
  const Vec3 v_enu = ((1.0 - f) * v0 + f * v1).normalized();
  return pr.w_to_enu[static_cast<std::size_t>(k)].transpose() * v_enu;
}

struct Span {
  double lo_s, hi_s;  // overlap in true time relative to t_ref
  double union_s;
};
Span Overlap(const Problem& pr, double clock_s) {
  const auto& a = pr.samples[0];
  const auto& b = pr.samples[1];
  const double a0 = TrueTimeS(pr, 0, a.front().t_ns, clock_s);
  const double a1 = TrueTimeS(pr, 0, a.back().t_ns, clock_s);
  const double b0 = TrueTimeS(pr, 1, b.front().t_ns, clock_s);
  const double b1 = TrueTimeS(pr, 1, b.back().t_ns, clock_s);
  return {std::max(a0, b0), std::min(a1, b1), std::max(a1, b1) - std::min(a0, b0)};
}

// Start trajectory: triangulated points at common instants, a least-squares line through them.
// Returns the number of points used (the start is valid when >= kMinStartPoints).
int StartTrajectory(const Problem& pr, const std::array<double, 2>& s_beta_start, int epochs,
                    VecP* x) {
  const double clock_s = pr.fixed_clock_s;
  const Span span = Overlap(pr, clock_s);
  if (!(span.hi_s > span.lo_s)) return 0;
  const Vec3 b = pr.station_w[1] - pr.station_w[0];
  Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
  Eigen::Matrix<double, 2, 3> atp = Eigen::Matrix<double, 2, 3>::Zero();
  int used = 0;
  for (int j = 0; j < epochs; ++j) {
    const double t_s = span.lo_s + (span.hi_s - span.lo_s) * (j + 0.5) / epochs;
    const Vec3 d0 = InterpolatedRayW(pr, 0, t_s, clock_s, s_beta_start[0]);
    const Vec3 d1 = InterpolatedRayW(pr, 1, t_s, clock_s, s_beta_start[1]);
    // Closest approach of s0 + l0 d0 and s1 + l1 d1 (unit d): the 2x2 normal equations.
    const double c = d0.dot(d1);
    const double denom = 1.0 - c * c;
    if (denom < std::pow(std::sin(kMinStartParallaxRad), 2)) continue;
    const double l0 = (b.dot(d0) - c * b.dot(d1)) / denom;
    const double l1 = (c * b.dot(d0) - b.dot(d1)) / denom;
    if (!(l0 > 0.0) || !(l1 > 0.0)) continue;  // the rays meet behind a sensor
    const Vec3 p = 0.5 * (pr.station_w[0] + l0 * d0 + pr.station_w[1] + l1 * d1);
    const double tau = t_s / pr.t_half_s;
    const Eigen::Vector2d a(1.0, tau);
    ata += a * a.transpose();
    atp += a * p.transpose();
    ++used;
  }
  if (used < kMinStartPoints) return used;
  const Eigen::Matrix<double, 2, 3> line = ata.ldlt().solve(atp);
  x->segment<3>(kP0) = line.row(0).transpose();
  x->segment<3>(kW) = line.row(1).transpose();
  if (pr.quadratic) x->segment<3>(kQ).setZero();  // a line is the robust start of a short curve
  return used;
}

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

// Median angle between the two lines of sight at the trajectory over the overlap.
double MedianParallaxRad(const Problem& pr, const VecP& x, int epochs) {
  const double clock_s = ClockOffsetS(pr, x);
  const Span span = Overlap(pr, clock_s);
  const double lo = span.hi_s > span.lo_s ? span.lo_s : -pr.t_half_s;
  const double hi = span.hi_s > span.lo_s ? span.hi_s : pr.t_half_s;
  std::array<double, kMaxStartEpochs> angles{};
  for (int j = 0; j < epochs; ++j) {
    const double t_s = lo + (hi - lo) * (j + 0.5) / epochs;
    const Vec3 p = TrajectoryW(pr, x, t_s / pr.t_half_s);
    const Vec3 a = p - pr.station_w[0], b = p - pr.station_w[1];
    angles[static_cast<std::size_t>(j)] = std::atan2(a.cross(b).norm(), a.dot(b));
  }
  const auto mid = angles.begin() + epochs / 2;
  std::nth_element(angles.begin(), mid, angles.begin() + epochs);
  return *mid;
}

double BaselineTiltRad(const Problem& pr) {
  const Vec3 b = pr.station_w[1];  // sensor 0's ENU: the vertical is z
  return std::atan2(std::hypot(b.x(), b.y()), std::abs(b.z()));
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

int ClampEpochs(int epochs) { return std::clamp(epochs, kMinStartPoints, kMaxStartEpochs); }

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
