// Internals of the likelihood fit (core/include/goniobias/core/fit.h) that only core's sources and
// tests use: the tangent basis of the plane steps, one sample's Sampson residual with its exact
// gradient (tests compare it with central differences), and the Fisher information of a window.
// The model is in fit.h and docs/method.md, the fit and CRLB.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "goniobias/core/fit.h"
#include "goniobias/core/types.h"

namespace goniobias::core::internal {

// Orthonormal basis (t1, t2) of the tangent plane of the unit vector n: the plane steps of the fit
// are n' = normalise(n + c1 t1 + c2 t2). Deterministic and continuous away from ties.
// Preconditions: t1, t2 not null; n not zero. Thread-safe, never allocates.
void TangentBasis(const Eigen::Vector3d& n, Eigen::Vector3d* t1, Eigen::Vector3d* t2);

// FitPlane (fit.h) with the rows' trigonometry taken from `trig` (FitWorkspace::Prepare's
// overload): for refits of the same angles. Same preconditions and results as FitPlane.
Result<PlaneFit> FitPlaneWithTrig(std::span<const Sample> samples,
                                  std::span<const FitWorkspace::Row> trig, double s_start_rad,
                                  const Eigen::Vector3d& normal_start, const FitOptions& options,
                                  FitWorkspace& ws);

// AlgebraicPlaneNormal (fit.h) of the samples whose rows these are, at bias S.
Eigen::Vector3d AlgebraicPlaneNormalOfRows(std::span<const FitWorkspace::Row> rows,
                                           double s_beta_rad);

// One sample's Sampson residual r at (S, n) and its exact gradient with respect to (S, c1, c2) in
// the basis TangentBasis(n). Precondition: the sample's sigmas > 0. Never allocates.
struct SampsonResidual {
  double r = 0.0;
  Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
};
SampsonResidual EvaluateSampsonResidual(const Sample& sample, double s_beta_rad,
                                        const Eigen::Vector3d& normal);

// Fisher information J^T J of (S, c1, c2) at the given parameters over the given samples (their
// sigmas are the noise). Evaluated on noise-free samples at the true parameters it is the exact
// Fisher information of the Sampson model. Precondition: sigmas > 0. Never allocates.
Eigen::Matrix3d PlaneFisherInformation(std::span<const Sample> samples, double s_beta_rad,
                                       const Eigen::Vector3d& normal);

// Per-axis noise level of a window from the residuals of its planar fit at (S, normal): the a
// posteriori variance of unit weight split by axis. Each residual's variance is
// k_beta^2 f_beta + k_alpha^2 f_alpha, where f_beta = var_b g_b^2 / w^2 and f_alpha = 1 - f_beta
// are the shares of the declared beta and alpha noise in its weight w^2
// (internal/sampson_kernel.h); the scales k (real sigma / declared sigma) are the weighted
// least-squares regression of r^2 on (f_beta, f_alpha), Var(r^2) = 2 E[r^2]^2, after dropping
// residuals beyond 5 robust sigmas. The axes are separable only where f_beta varies enough along
// the track: when either variance has a standard error above kMaxAxisNoiseRelativeError of the
// common level, or fewer than kMinAxisNoiseSamples residuals remain, both get the common scale sum
// r^2 / (n - 3) (per_axis false). A per-axis variance below kAxisNoiseFloor of the common one (an
// axis with no visible noise) is raised to it, so that no weight becomes infinite. Precondition:
// sigmas > 0. `scratch` (3 doubles per sample) only allocates when it grows.
struct AxisNoise {
  double scale_beta = 1.0;   // estimated sigma / declared sigma of beta
  double scale_alpha = 1.0;  // estimated sigma / declared sigma of alpha
  bool per_axis = false;     // false: one common scale (the axes are not separable here)
  int n_used = 0;            // residuals used (after the 5-sigma cut)
  // Covariance of the relative errors of the two variances (beta, alpha), from the regression;
  // zero with the common scale.
  Eigen::Matrix2d relative_variance_cov = Eigen::Matrix2d::Zero();
  // With the common scale: the regression's two variances relative to the common level (what the
  // split would have been), the centre of relative_variance_cov; (1, 1) when not computed.
  Eigen::Vector2d relative_variances = Eigen::Vector2d::Ones();
};
inline constexpr double kMaxAxisNoiseRelativeError = 0.2;
inline constexpr int kMinAxisNoiseSamples = 30;
inline constexpr double kAxisNoiseFloor = 1e-2;
AxisNoise EstimateAxisNoise(std::span<const Sample> samples, double s_beta_rad,
                            const Eigen::Vector3d& normal, std::vector<double>& scratch);

}  // namespace goniobias::core::internal
