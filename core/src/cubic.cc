// Kahan's real-cubic solver (W. Kahan, "To Solve a Real Cubic Equation", 1986), see cubic.h.
#include "goniobias/core/cubic.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace goniobias::core {
namespace {

// Horner evaluation of the cubic and its derivative at x, plus the deflated quadratic
// a x^2 + b1 x + c2 that remains when x is a root (Kahan's EVAL).
struct CubicEval {
  double q, dq, b1, c2;
};
CubicEval Eval(double x, double a, double b, double c, double d) {
  const double q0 = a * x;
  const double b1 = q0 + b;
  const double c2 = b1 * x + c;
  return {c2 * x + d, (q0 + b1) * x + c2, b1, c2};
}

// Real roots of a x^2 + b x + c = 0 without cancellation (Kahan's QDRTC); a may be zero.
int Quadratic(double a, double b, double c, double* out) {
  if (a == 0.0) {
    if (b == 0.0) return 0;
    out[0] = -c / b;
    return 1;
  }
  const double bh = -b / 2.0;
  double disc = bh * bh - a * c;
  if (disc < 0.0) {
    // A true double root can come out slightly negative from rounding: accept it as real.
    if (disc < -kDoubleRootRelTol * (bh * bh + std::abs(a * c))) return 0;
    disc = 0.0;
  }
  const double r = bh + std::copysign(std::sqrt(disc), bh);
  if (r == 0.0) {  // then b = 0 and c = 0: a double root at zero
    out[0] = 0.0;
    out[1] = 0.0;
  } else {
    out[0] = c / r;
    out[1] = r / a;
  }
  return 2;
}

// Newton polish on the original (scaled) cubic: keeps a step only when it reduces |p(x)|.
double Polish(double x, double a, double b, double c, double d) {
  constexpr int kPolishSteps = 3;
  CubicEval e = Eval(x, a, b, c, d);
  for (int it = 0; it < kPolishSteps && e.q != 0.0 && e.dq != 0.0; ++it) {
    const double x1 = x - e.q / e.dq;
    const CubicEval e1 = Eval(x1, a, b, c, d);
    if (!(std::abs(e1.q) < std::abs(e.q))) break;
    x = x1;
    e = e1;
  }
  return x;
}

}  // namespace

CubicRoots SolveRealCubic(double a, double b, double c, double d) {
  CubicRoots out;
  if (!std::isfinite(a) || !std::isfinite(b) || !std::isfinite(c) || !std::isfinite(d)) {
    return out;
  }
  // Scale by a power of two (exact) so that the largest coefficient is in [0.5, 1): keeps the
  // squares and products below from overflowing or underflowing.
  const double m = std::max({std::abs(a), std::abs(b), std::abs(c), std::abs(d)});
  if (m == 0.0) return out;
  int e = 0;
  std::frexp(m, &e);
  a = std::ldexp(a, -e);
  b = std::ldexp(b, -e);
  c = std::ldexp(c, -e);
  d = std::ldexp(d, -e);

  double roots[3];
  int n = 0;
  if (a == 0.0) {
    n = Quadratic(b, c, d, roots);
  } else if (d == 0.0) {
    roots[0] = 0.0;
    n = 1 + Quadratic(a, b, c, roots + 1);
  } else {
    double x = -(b / a) / 3.0;  // inflection point
    CubicEval ev = Eval(x, a, b, c, d);
    double t = ev.q / a;
    double r = std::cbrt(std::abs(t));
    const double s = std::copysign(1.0, t);
    t = -ev.dq / a;
    // 1.324718 bounds the distance from the inflection point to the outer real root (Kahan).
    if (t > 0.0) r = 1.324718 * std::max(r, std::sqrt(t));
    double x0 = x - s * r;
    if (x0 != x) {
      // Newton from outside the root moves monotonically towards it; the slightly shortened step
      // keeps it on one side, so it stops when it no longer makes progress.
      constexpr int kMaxNewton = 200;
      int it = 0;
      do {
        x = x0;
        ev = Eval(x, a, b, c, d);
        x0 = (ev.dq == 0.0) ? x : x - (ev.q / ev.dq) / 1.000000000000001;
      } while (s * x0 > s * x && ++it < kMaxNewton);
      if (std::abs(a) * x * x > std::abs(d / x)) {
        ev.c2 = -d / x;
        ev.b1 = (ev.c2 - c) / x;
      }
    }
    roots[0] = x;
    n = 1 + Quadratic(a, ev.b1, ev.c2, roots + 1);
  }
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(roots[i])) continue;
    out.x[out.count++] = Polish(roots[i], a, b, c, d);
  }
  // Ascending order by insertion (at most three; std::sort here trips a GCC 12 -Warray-bounds
  // false positive).
  for (int i = 1; i < out.count; ++i) {
    for (int j = i; j > 0 && out.x[j] < out.x[j - 1]; --j) std::swap(out.x[j], out.x[j - 1]);
  }
  return out;
}

}  // namespace goniobias::core
