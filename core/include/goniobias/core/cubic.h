// Real roots of a real cubic a3 x^3 + a2 x^2 + a1 x + a0 = 0.
//
// Follows W. Kahan, "To Solve a Real Cubic Equation" (1986): the coefficients are scaled by a power
// of two (exact), one real root is found by a safeguarded Newton iteration started at the
// inflection point, the cubic is deflated to a quadratic solved without cancellation, and every
// root is polished by Newton steps on the original cubic. A vanishing leading coefficient
// degrades gracefully to the quadratic (or linear) case: near-equatorial planes make a3 tiny in
// the bias cubic (METHOD.md §3), which is where monic Cardano/Viete forms collapse.
#pragma once

#include <array>

namespace goniobias::core {

struct CubicRoots {
  std::array<double, 3> x{};  // ascending
  int count = 0;              // 0..3 real roots (a double root counted twice)
};

// Relative size of the discriminant of the deflated quadratic below which a pair of roots is
// taken as a real double root rather than a complex pair: rounding makes a true double root look
// slightly complex. 64 ulps of the terms it is the difference of.
inline constexpr double kDoubleRootRelTol = 64.0 * 2.220446049250313e-16;

// All real roots, ascending. Thread-safe, never allocates. When every coefficient is zero the
// equation holds for any x: count = 0 is returned (callers treat that as degenerate).
CubicRoots SolveRealCubic(double a3, double a2, double a1, double a0);

// The same roots, faster when `hint` lies near a root (the bias cubic's linearised solution
// -a0/a1 lies near its small root): Newton from the hint, forward deflation (stable when the root
// removed is the smallest, which the hint's is in that use), the quadratic, and a polish of every
// deflated root. Falls back to SolveRealCubic when Newton does not settle within a few steps.
// Thread-safe, never allocates.
CubicRoots SolveRealCubicNear(double a3, double a2, double a1, double a0, double hint);

}  // namespace goniobias::core
