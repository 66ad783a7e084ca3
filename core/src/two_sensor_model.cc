// The two-sensor model (internal/two_sensor_model.h): problem set-up, residuals and exact normal
// equations of both sensors' angles, the triangulated start and the geometric diagnostics.
#include "internal/two_sensor_model.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace goniobias::core::internal::two_sensor {
namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr int kMinSamplesPerSensor = 3;
// Ray pairs closer to parallel than this are not triangulated for the start: the closest-approach
// point then moves by (angle error / parallax) x range, metres per arcsecond at 0.05 deg.
constexpr double kMinStartParallaxRad = 0.05 * kDegToRad;
// Horizontal part of a line of sight below this fraction of its length: the target is at the
// zenith, where azimuth is undefined; that sample's azimuth carries no information.
constexpr double kMinHorizontalFraction = 1e-9;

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

}  // namespace

double ClockOffsetS(const Problem& pr, const VecP& x) {
  return pr.clock_index >= 0 ? x[pr.clock_index] : pr.fixed_clock_s;
}

double TrueTimeS(const Problem& pr, int sensor, std::int64_t t_ns, double clock_s) {
  const double t_s = static_cast<double>(t_ns - pr.t_ref_ns) * 1e-9;
  return sensor == 1 ? t_s - clock_s : t_s;
}

Vec3 TrajectoryW(const Problem& pr, const VecP& x, double tau) {
  Vec3 p = x.segment<3>(kP0) + tau * x.segment<3>(kW);
  if (pr.quadratic) p += tau * tau * x.segment<3>(kQ);
  return p;
}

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

Span Overlap(const Problem& pr, double clock_s) {
  const auto& a = pr.samples[0];
  const auto& b = pr.samples[1];
  const double a0 = TrueTimeS(pr, 0, a.front().t_ns, clock_s);
  const double a1 = TrueTimeS(pr, 0, a.back().t_ns, clock_s);
  const double b0 = TrueTimeS(pr, 1, b.front().t_ns, clock_s);
  const double b1 = TrueTimeS(pr, 1, b.back().t_ns, clock_s);
  return {std::max(a0, b0), std::min(a1, b1), std::max(a1, b1) - std::min(a0, b0)};
}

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

}  // namespace goniobias::core::internal::two_sensor
