// Sensor sizing (docs/method.md, sizing; the paper's stated purpose): for a pass geometry, the
// achievable sigma of S_beta for a given sensor noise, and the largest sensor noise that meets a
// target.
//
// The Cramer-Rao bound is linear in the noise when sigma_alpha / sigma_beta is fixed (the
// Sampson residuals scale by 1 / sigma): sqrt(CRLB) = k(geometry, ratio) * sigma_beta. So one
// bound evaluation at unit noise answers both questions. The ML fit reaches the bound (accuracy
// grid, docs/accuracy.md); the paper's triples stay ~40-60 % above it.
#pragma once

#include <cstdint>
#include <string_view>

#include "goniobias/core/fit.h"
#include "goniobias/core/types.h"

namespace goniobias::core {

struct PlanGeometry {
  double inclination_rad = 30.0 * kDegToRad;  // plane angle theta (eq. 5)
  double arc_rad = 60.0 * kDegToRad;          // angle swept along the plane
  double phase_start_rad = 0.0;               // from the ascending node (synthetic.h)
  int n_samples = 0;                          // > 0: used as is
  double rate_hz = 0.0;                       // n_samples == 0: n = floor(rate * duration) + 1
  double duration_s = 0.0;
};

struct PlanResult {
  int n_samples = 0;
  double sigma_beta_rad = 0.0, sigma_alpha_rad = 0.0;  // the sensor noise (given or the maximum)
  double crlb_sigma_s_beta_rad = 0.0;                  // achievable sigma of S_beta
  double sensitivity = 0.0;  // k: sigma of S_beta per unit sigma_beta at the given alpha/beta ratio
  std::string_view weak_reason;  // "" or why the geometry is weak (short arc, equatorial, pole)
};

// Number of samples the geometry implies; 0 when neither form is valid.
int PlanSamples(const PlanGeometry& geometry);

// Achievable sigma of S_beta with the given sensor noise. Errors: kTooFewSamples (< 4 samples),
// kInvalidSigma (a sigma not > 0 or not finite), kDegenerateGeometry (S_beta unobservable: a plane
// through the pole axis, an arc of zero length, non-finite angles). Never allocates.
Result<PlanResult> PlanAchievableSigma(const PlanGeometry& geometry, double sigma_beta_rad,
                                       double sigma_alpha_rad);

// Largest sensor noise whose bound meets target_sigma_s_beta_rad, with sigma_alpha =
// alpha_over_beta * sigma_beta. Errors as PlanAchievableSigma (kInvalidSigma also for the target
// and the ratio). Never allocates.
Result<PlanResult> PlanMaxSensorNoise(const PlanGeometry& geometry, double target_sigma_s_beta_rad,
                                      double alpha_over_beta = 1.0);

}  // namespace goniobias::core
