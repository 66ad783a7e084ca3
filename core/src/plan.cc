// Sensor sizing from the Cramer-Rao bound; see plan.h.
#include "goniobias/core/plan.h"

#include <cmath>

namespace goniobias::core {
namespace {

// Limits for the weak-geometry hint: the estimator's defaults (EstimatorOptions).
constexpr double kShortArcRad = 5.0 * kDegToRad;
constexpr double kEquatorialRad = 2.0 * kDegToRad;
constexpr double kPoleAxisMarginRad = 2.0 * kDegToRad;
// A bound this many times the noise means S_beta is not worth estimating from this pass.
constexpr double kUselessSensitivity = 1e4;

std::string_view WeakReason(const PlanGeometry& g, double k) {
  if (std::abs(g.arc_rad) < kShortArcRad) return "short arc (below 5 deg)";
  const double theta = std::abs(std::remainder(g.inclination_rad, kPi));
  if (theta < kEquatorialRad) return "near-equatorial plane (inclination below 2 deg)";
  if (std::abs(theta - kPi / 2.0) < kPoleAxisMarginRad)
    return "plane near the pole axis (inclination within 2 deg of 90 deg)";
  if (k > kUselessSensitivity) return "S_beta barely observable (bound above 1e4 x the noise)";
  return {};
}

Result<double> Sensitivity(const PlanGeometry& g, int n, double alpha_over_beta) {
  if (!std::isfinite(g.inclination_rad) || !std::isfinite(g.arc_rad) ||
      !std::isfinite(g.phase_start_rad) || g.arc_rad == 0.0) {
    return Error{ErrorCode::kDegenerateGeometry, -1};
  }
  if (n < 4) return Error{ErrorCode::kTooFewSamples, -1};
  PassGeometry pass;
  pass.inclination_rad = g.inclination_rad;
  pass.phase_start_rad = g.phase_start_rad;
  pass.arc_rad = g.arc_rad;
  pass.n_samples = n;
  pass.sigma_beta_rad = 1.0 * kArcsecToRad;
  pass.sigma_alpha_rad = alpha_over_beta * kArcsecToRad;
  const double bound = CrlbSigmaSBetaRad(pass);
  if (!std::isfinite(bound)) return Error{ErrorCode::kDegenerateGeometry, -1};
  return bound / pass.sigma_beta_rad;
}

bool ValidSigma(double s) { return std::isfinite(s) && s > 0.0; }

}  // namespace

int PlanSamples(const PlanGeometry& g) {
  if (g.n_samples > 0) return g.n_samples;
  if (!(g.rate_hz > 0.0) || !(g.duration_s > 0.0) || !std::isfinite(g.rate_hz * g.duration_s))
    return 0;
  const double n = std::floor(g.rate_hz * g.duration_s) + 1.0;
  return n > 1e9 ? 0 : static_cast<int>(n);
}

Result<PlanResult> PlanAchievableSigma(const PlanGeometry& geometry, double sigma_beta_rad,
                                       double sigma_alpha_rad) {
  if (!ValidSigma(sigma_beta_rad) || !ValidSigma(sigma_alpha_rad))
    return Error{ErrorCode::kInvalidSigma, -1};
  const int n = PlanSamples(geometry);
  auto k = Sensitivity(geometry, n, sigma_alpha_rad / sigma_beta_rad);
  if (!k) return k.error();
  PlanResult out;
  out.n_samples = n;
  out.sigma_beta_rad = sigma_beta_rad;
  out.sigma_alpha_rad = sigma_alpha_rad;
  out.sensitivity = *k;
  out.crlb_sigma_s_beta_rad = *k * sigma_beta_rad;
  out.weak_reason = WeakReason(geometry, *k);
  return out;
}

Result<PlanResult> PlanMaxSensorNoise(const PlanGeometry& geometry, double target_sigma_s_beta_rad,
                                      double alpha_over_beta) {
  if (!ValidSigma(target_sigma_s_beta_rad) || !ValidSigma(alpha_over_beta))
    return Error{ErrorCode::kInvalidSigma, -1};
  const int n = PlanSamples(geometry);
  auto k = Sensitivity(geometry, n, alpha_over_beta);
  if (!k) return k.error();
  PlanResult out;
  out.n_samples = n;
  out.sensitivity = *k;
  out.sigma_beta_rad = target_sigma_s_beta_rad / *k;
  out.sigma_alpha_rad = alpha_over_beta * out.sigma_beta_rad;
  out.crlb_sigma_s_beta_rad = target_sigma_s_beta_rad;
  out.weak_reason = WeakReason(geometry, *k);
  return out;
}

}  // namespace goniobias::core
