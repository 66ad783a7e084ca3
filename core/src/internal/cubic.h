// Internals of the real-cubic solver (core/include/goniobias/core/cubic.h): the tolerance that
// decides a double root, and the hinted variant the triple solver uses. Only core's sources and
// tests use them.
#pragma once

#include "goniobias/core/cubic.h"

namespace goniobias::core::internal {

// Relative size of the discriminant of the deflated quadratic below which a pair of roots is
// taken as a real double root rather than a complex pair: rounding makes a true double root look
// slightly complex. 64 ulps of the terms it is the difference of.
inline constexpr double kDoubleRootRelTol = 64.0 * 2.220446049250313e-16;

// The same roots as SolveRealCubic, faster when `hint` lies near a root (the bias cubic's
// linearised solution -a0/a1 lies near its small root): Newton from the hint, forward deflation
// (stable when the root removed is the smallest, which the hint's is in that use), the quadratic,
// and a polish of every deflated root. Falls back to SolveRealCubic when Newton does not settle
// within a few steps. Thread-safe, never allocates.
CubicRoots SolveRealCubicNear(double a3, double a2, double a1, double a0, double hint);

}  // namespace goniobias::core::internal
