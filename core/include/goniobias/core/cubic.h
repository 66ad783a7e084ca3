// Real roots of a real cubic a3 x^3 + a2 x^2 + a1 x + a0 = 0.
//
// Follows W. Kahan, "To Solve a Real Cubic Equation" (1986): the coefficients are scaled by a power
// of two (exact), one real root is found by a safeguarded Newton iteration started at the
// inflection point, the cubic is deflated to a quadratic solved without cancellation, and every
// root is polished by Newton steps on the original cubic. A vanishing leading coefficient
// degrades gracefully to the quadratic (or linear) case: near-equatorial planes make a3 tiny in
// the bias cubic (docs/method.md, roots), which is where monic Cardano/Viete forms collapse.
#pragma once

#include <array>

namespace goniobias::core {

struct CubicRoots {
  std::array<double, 3> x{};  // ascending
  int count = 0;              // 0..3 real roots (a double root counted twice)
};

// All real roots, ascending. Thread-safe, never allocates. When every coefficient is zero the
// equation holds for any x: count = 0 is returned (callers treat that as degenerate).
CubicRoots SolveRealCubic(double a3, double a2, double a1, double a0);

}  // namespace goniobias::core
