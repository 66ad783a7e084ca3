// Maximum-likelihood fit of S_beta and the motion plane over every sample of a window, its
// Fisher-information covariance, the Cramer-Rao bound, and a drifting-plane alternative model.
//
// Model (docs/method.md, the fit and CRLB). A sample's measured direction, corrected by S, is
//   u_n(S) = u(beta_hat_n - S, alpha_hat_n),  u(b, a) = (cos b cos a, cos b sin a, sin b),
// and lies on the plane with unit normal n when g_n = n . u_n(S) = 0. Eliminating the sample's
// unknown position along the plane to first order gives the gradient-weighted (Sampson) residual
//   r_n = g_n / w_n,  w_n^2 = sigma_beta^2 (dg_n/dbeta)^2 + sigma_alpha^2 (dg_n/dalpha)^2,
// with dg/dbeta = n . u_beta, dg/dalpha = n . u_alpha. Under the planar model sum_n r_n^2 is
// chi-square with N - 3 degrees of freedom and the Fisher information of (S, plane) is J^T J
// (J = dr/dparams at the truth, where r = 0), so CRLB(S) = [(J^T J)^-1]_SS.
//
// Plane parametrisation (no singularity anywhere): the unit normal n is moved by a small step
// c1 t1 + c2 t2 in its tangent plane and renormalised, n' = (n + c1 t1 + c2 t2) / |...|, with
// (t1, t2) an orthonormal basis of the tangent plane rebuilt at every iterate. (theta, mu) of
// eq. (5) are outputs only: n = (sin theta sin mu, sin theta cos mu, -cos theta) as in
// synthetic.h, oriented along the angular momentum of the track (u_first x u_last direction), so a
// prograde track has theta in [0, 90 deg) and a retrograde one theta in (90, 180] deg.
//
// The drifting-plane model (docs/method.md, validity tests) lets the normal turn linearly in time
// about the planar solution n_p: n(tau) = normalise(n_p + (a1 + b1 tau) t1 + (a2 + b2 tau) t2), tau
// in [-1, 1] over the window: 5 parameters (S, a1, a2, b1, b2). chi2_planar - chi2_drift is
// chi-square(2) under the planar model (likelihood-ratio test).
//
// Derivatives are exact (tested against central differences). Gauss-Newton with Levenberg-
// Marquardt damping on rejection; the normal equations are fixed-size (3x3, 5x5), accumulated per
// sample; per-sample trigonometry is precomputed once per window into a caller-owned workspace
// (the iteration itself evaluates no trig function: u(beta - S) is a rotation of u(beta) by S).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "goniobias/core/types.h"

namespace goniobias::core {

enum class FitLoss : std::uint8_t {
  kSquared,  // maximum likelihood for Gaussian noise
  kHuber,    // Huber loss, by iteratively reweighted least squares (robust to a few outliers)
};

struct FitOptions {
  int max_iterations = 50;
  // Stop when the Gauss-Newton step would lower chi2 by less than this (chi2 is dimensionless,
  // ~N): 1e-9 is far below any statistically meaningful change (a change of 1 is one sigma of S).
  double min_chi2_decrement = 1e-9;
  FitLoss loss = FitLoss::kSquared;
  double huber_k = 1.345;  // Huber threshold in normalised residuals (95 % efficiency)
  // Samples whose normalised residual exceeds this after convergence are dropped and the fit is
  // redone (ordered selection on residuals, like the triples' rejection). 0 = off. At 5, a sample
  // of honest Gaussian noise is dropped with probability 5.7e-7.
  double outlier_threshold = 5.0;
  // Never drop more than this fraction of the window: beyond it the model, not the data, is wrong
  // and the chi-square check must see it.
  double max_outlier_fraction = 0.05;
  double max_abs_bias_rad = 5.0 * kDegToRad;  // a fit leaving the prior bound has diverged
};

// Per-sample precomputation (trig of the measured angles, variances, normalised time, use flag).
// Reuse one per thread to keep the fit free of allocation after the first window.
struct FitWorkspace {
  struct Row {
    double u[3];    // u(beta_hat, alpha_hat)
    double ub[3];   // du/dbeta at beta_hat
    double ea[2];   // (-sin alpha, cos alpha): du/dalpha = cos(beta) * (ea, 0)
    double cb, sb;  // cos, sin of beta_hat
    double var_b, var_a;
    double tau;     // time normalised to [-1, 1] over the window
    double weight;  // 1 = used, 0 = dropped as outlier; IRLS weight for Huber
  };
  std::vector<Row> rows;
  void Prepare(std::span<const Sample> samples);  // fills rows (allocates only to grow)
  // As Prepare(samples), with each row's trigonometry (u, ub, ea, cb, sb) copied from `trig`:
  // rows an earlier Prepare made from samples with the same angles in the same order (the same
  // window with other sigmas, or a longer window this one is a sub-span of). Only tau, the
  // variances and the weight are computed, so refits skip the per-sample sines and cosines; the
  // rows are the same bits as Prepare(samples) gives. Precondition: trig.size() ==
  // samples.size() and trig does not alias rows.
  void Prepare(std::span<const Sample> samples, std::span<const Row> trig);
};

// Unit normal from eq. (5)'s plane angles and back (see the orientation rule above). The output
// pointers must not be null. Thread-safe; neither allocates.
Eigen::Vector3d PlaneNormalFromAngles(double inclination_rad, double node_rad);
void PlaneAnglesFromNormal(const Eigen::Vector3d& normal, double* inclination_rad,
                           double* node_rad);

// The normal of the plane through the origin that best fits the corrected directions
// u(beta_hat - S, alpha_hat) in the algebraic least-squares sense (smallest eigenvector of their
// scatter matrix), oriented along the track's motion. A start for FitPlane when only S is known.
Eigen::Vector3d AlgebraicPlaneNormal(std::span<const Sample> samples, double s_beta_rad);

struct PlaneFit {
  double s_beta_rad = 0.0;
  double sigma_s_beta_rad = 0.0;  // sqrt([(J^T J)^-1]_SS) at the estimate: the CRLB there
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit, oriented along the motion
  double inclination_rad = 0.0, node_rad = 0.0;      // theta, mu of eq. (5)
  double sigma_inclination_rad = 0.0, sigma_node_rad = 0.0;
  double corr_s_inclination = 0.0;  // correlation of S_beta and theta
  double chi2 = 0.0;                // sum of squared normalised residuals of the used samples
  int dof = 0;                      // n_used - 3
  int n_used = 0;
  int n_outliers = 0;  // dropped by the residual rejection
  int iterations = 0;
  double arc_rad = 0.0;  // angle swept along the plane from the first to the last sample
};

// Fits (S, plane) to the samples, started from (s_start_rad, normal_start). Preconditions (checked
// in debug builds): samples valid (CheckSample), in time order, sigmas > 0. Errors: kTooFewSamples
// (fewer than 4 used samples), kDegenerateGeometry (singular information: S unobservable),
// kFitDiverged (no convergence in max_iterations, or S left the prior bound). Thread-safe with
// distinct workspaces; allocates only to grow `ws`.
Result<PlaneFit> FitPlane(std::span<const Sample> samples, double s_start_rad,
                          const Eigen::Vector3d& normal_start, const FitOptions& options,
                          FitWorkspace& ws);

struct DriftFit {
  double s_beta_rad = 0.0;
  double sigma_s_beta_rad = 0.0;                         // from the 5x5 information
  Eigen::Vector3d normal_mid = Eigen::Vector3d::Zero();  // normal at the window's mid time
  double turn_rad = 0.0;                                 // angle the normal turns over the window
  double sigma_turn_rad = 0.0;
  // Sensitivity of the planar fit's S to an unmodelled turn (consider analysis): a true turn with
  // tangent rates b = (b1, b2) (the normal moves by b at the window's end relative to its middle;
  // turn = 2 |b|) shifts the planar S by ds_db . b, from the 5x5 information at the planar
  // solution: ds_db = -[(H_pp^-1 H_pb)]_S.
  Eigen::Vector2d ds_db = Eigen::Vector2d::Zero();
  double chi2 = 0.0;
  int dof = 0;  // n_used - 5
  int iterations = 0;
  bool converged = false;  // kIterate: false = best state after the cap (flat, confounded valley)
                           // kOneStep: always false; chi2 is the quadratic model's prediction
  // Rao score statistic g^T H^-1 g at the planar solution, chi2(2) under the planar model and
  // asymptotically equal to the likelihood ratio; needs no iteration.
  double score_chi2 = 0.0;
  // The Gauss-Newton step from the planar solution that the score statistic measures: its drift
  // rates b (score_chi2 = b^T C^-1 b with C = one_step_b_cov) and the change of S it brings. The
  // estimator needs them apart to add the uncertainty of a noise level estimated from the
  // residuals (estimator.h, decision rule 2).
  Eigen::Vector2d one_step_b = Eigen::Vector2d::Zero();
  Eigen::Matrix2d one_step_b_cov = Eigen::Matrix2d::Zero();
  double one_step_ds_rad = 0.0;
};

// Fits the drifting-plane model to the samples the planar fit used (the weights left in `ws` by
// FitPlane on the same samples), started from `planar`. A fit that has not converged after a few
// iterations returns its best state with converged = false (not an error). Errors:
// kTooFewSamples, kDegenerateGeometry (singular 5x5 information).
enum class DriftFitMode : std::uint8_t {
  kOneStep,  // score statistic + one Gauss-Newton step from the planar solution (one pass)
  kIterate,  // Levenberg-Marquardt, capped at a few iterations (flat valleys creep)
};
Result<DriftFit> FitDriftingPlane(std::span<const Sample> samples, const PlaneFit& planar,
                                  const FitOptions& options, FitWorkspace& ws,
                                  DriftFitMode mode = DriftFitMode::kIterate);

// sqrt(CRLB(S_beta)) = sqrt([(J^T J)^-1]_SS) at the given parameters; +inf when the information
// is singular (S unobservable, e.g. a plane containing the pole axis). Precondition: sigmas > 0
// (they are the noise). Never allocates.
double CrlbSigmaSBetaRad(std::span<const Sample> samples, double s_beta_rad,
                         const Eigen::Vector3d& normal);

// A pass geometry: N samples evenly spaced in phase over the arc of the plane (theta, mu) from
// phase_start (measured from the ascending node, as synthetic.h), with the given noise.
struct PassGeometry {
  double inclination_rad = 30.0 * kDegToRad;
  double node_rad = 0.0;  // the bound does not depend on it (rotation about the pole axis)
  double phase_start_rad = 0.0;
  double arc_rad = 60.0 * kDegToRad;
  int n_samples = 201;
  double sigma_beta_rad = 10.0 * kArcsecToRad;
  double sigma_alpha_rad = 10.0 * kArcsecToRad;
};

// sqrt(CRLB(S_beta)) for a pass geometry (S_beta = 0; the bound varies with S only at second
// order). +inf when unobservable, NaN for an invalid geometry (n < 4, non-positive sigma).
// Never allocates.
double CrlbSigmaSBetaRad(const PassGeometry& geometry);

}  // namespace goniobias::core
