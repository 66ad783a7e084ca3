// The bins of a pass (pass.h): how k consecutive samples become one representative sample that
// keeps the pass's great circle, and how two neighbouring bins merge.
//
// Why vectors and not angles. The estimator's model for a sample is the corrected direction
// u(beta_hat - S, alpha_hat) on the plane n (n . u = 0). Shifting beta by -S is, for every
// sample, exactly u(beta - S, alpha) = cos S u(beta, alpha) - sin S e_b(beta, alpha), with
// e_b = du/dbeta. Summed over a bin: cos S U - sin S E, with U = sum u_i, E = sum e_b,i. The
// representative sample p = U / |U| reproduces the cos S term exactly, for any spread: its
// direction lies on the plane to the noise of the mean. A mean taken in (beta, alpha) does not:
// near the zenith the azimuth turns fast and that mean lies off the circle by arcminutes (a leg
// 26 m beside the zenith at 3 km turns its azimuth 180 deg within a second).
//
// What is left is the sin S term: p's own e_b differs from E / |U| at second order in the bin's
// extent D (the angle its members' frames u and e_b turn through), so a bin misplaces its
// corrected direction by at most about |S| D^2 / 8: 0.17" at the 5 deg prior bound and a
// 0.5 deg extent, 0.002" at a 120" bias. So a bin is also bounded in extent, not only in count
// (PassConfig::max_bin_extent_rad): near the zenith bins stay small, elsewhere they grow.
//
// The noise of p: each sample's direction error lies in its tangent plane, covariance
// C_i = sigma_b^2 e_b e_b^T + sigma_a^2 cos^2(beta) e_a e_a^T (e_a the unit azimuth direction);
// p's is sum C_i / |U|^2, projected on p's own e_b and e_a. Near the zenith cos(beta) of p
// vanishes and an azimuth sigma stops meaning anything: its tangent noise is kept, divided by
// cos(beta) floored at kMinCosBeta.
#pragma once

#include "goniobias/core/pass_bin.h"
#include "goniobias/core/types.h"

namespace goniobias::core::internal {

using BinSums = PassBinSums;
using Frame = PassBinFrame;

// Cosine of the larger of the angles between the u's and the e_b's of two frames: the extent
// metric (near the zenith e_b turns with the azimuth while u barely moves; near the horizon the
// reverse).
double FrameCos(const Frame& a, const Frame& b);
Frame FrameOf(double beta_rad, double alpha_rad);

// Adds one sample (sigmas resolved) whose frame is `f`.
void AddToBin(const Sample& s, const Frame& f, BinSums* sums);
// Adds a representative sample that stands for `count` raw samples (a bin being merged).
void AddBinToBin(const Sample& bin, int count, BinSums* sums);
// The representative sample of a non-empty bin. Never NaN: a bin whose directions cancel (not a
// bin of one track) falls back to its first sample's direction, which the caller passes.
Sample Represent(const BinSums& sums, const Sample& first);

inline constexpr double kMinCosBeta = 1e-6;  // 0.2" from the zenith

}  // namespace goniobias::core::internal
