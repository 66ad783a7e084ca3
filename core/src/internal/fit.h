// Internals of the likelihood fit (core/include/goniobias/core/fit.h) that only core's sources and
// tests use: the tangent basis of the plane steps, one sample's Sampson residual with its exact
// gradient (tests compare it with central differences), and the Fisher information of a window.
// The model is in fit.h and docs/method.md, the fit and CRLB.
#pragma once

#include <Eigen/Core>
#include <span>

#include "goniobias/core/types.h"

namespace goniobias::core::internal {

// Orthonormal basis (t1, t2) of the tangent plane of the unit vector n: the plane steps of the fit
// are n' = normalise(n + c1 t1 + c2 t2). Deterministic and continuous away from ties.
// Preconditions: t1, t2 not null; n not zero. Thread-safe, never allocates.
void TangentBasis(const Eigen::Vector3d& n, Eigen::Vector3d* t1, Eigen::Vector3d* t2);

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

}  // namespace goniobias::core::internal
