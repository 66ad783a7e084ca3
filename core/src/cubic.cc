// Kahan's real-cubic solver (W. Kahan, "To Solve a Real Cubic Equation", 1986), see cubic.h.
#include "goniobias/core/cubic.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <utility>

#include "internal/cubic.h"

namespace goniobias::core {

using internal::kDoubleRootRelTol;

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

// 2^-e for the binary exponent e of a finite, normal v > 0, from the bits (glibc's frexp/ldexp cost
// ~100 instructions each here). Subnormal or huge inputs fall back to the library.
double InversePowerOfTwo(double v) {
  const auto bits = std::bit_cast<std::uint64_t>(v);
  const int biased = static_cast<int>((bits >> 52) & 0x7ff);  // v = 1.f * 2^(biased - 1023)
  if (biased == 0 || biased >= 2045) {  // subnormal, or 2^-e would not be a normal number
    int e = 0;
    std::frexp(v, &e);
    return std::ldexp(1.0, -e);
  }
  // frexp's e is biased - 1022, so 2^-e has the biased exponent 1023 - (biased - 1022).
  return std::bit_cast<double>(static_cast<std::uint64_t>(2045 - biased) << 52);
}

// An upper bound on cbrt(v), v >= 0, accurate to a few ulps: a bit-level first guess and Newton
// steps, which approach the root from above after the first (y^3 is convex for y > 0). Only the
// starting point of the outer Newton iteration needs it, and that must lie outside the root, so
// an over-estimate is exactly what is wanted. glibc's cbrt costs ~60 ns here; this ~10 ns.
double CbrtUpper(double v) {
  if (v == 0.0 || !std::isfinite(v)) return v;
  // v = m * 2^(3k) with m in [1, 8): then cbrt(v) = cbrt(m) * 2^k. Exponents by bits.
  const auto bits = std::bit_cast<std::uint64_t>(v);
  const int biased = static_cast<int>((bits >> 52) & 0x7ff);
  if (biased == 0 || biased > 2000 || biased < 48) return std::cbrt(v) * (1.0 + 1e-15);
  const int e = biased - 1023;             // v = 1.f * 2^e
  const int k = (e >= 0 ? e : e - 2) / 3;  // floor(e / 3)
  const double m = v * std::bit_cast<double>(static_cast<std::uint64_t>(1023 - 3 * k) << 52);
  const double two_k = std::bit_cast<double>(static_cast<std::uint64_t>(1023 + k) << 52);
  double y = 0.7 + 0.2 * m;            // within a factor 1.6 of cbrt(m) on [1, 8)
  constexpr int kCbrtNewtonSteps = 5;  // quadratic convergence from that start: ~1e-16
  for (int i = 0; i < kCbrtNewtonSteps; ++i) y -= (y * y * y - m) / (3.0 * y * y);
  return y * (1.0 + 4.0 * 2.220446049250313e-16) * two_k;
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
  const double scale = InversePowerOfTwo(m);  // a power of two: the products below are exact
  a *= scale;
  b *= scale;
  c *= scale;
  d *= scale;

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
    double r = CbrtUpper(std::abs(t));
    const double s = std::copysign(1.0, t);
    t = -ev.dq / a;
    // 1.324718 bounds the distance from the inflection point to the outer real root (Kahan).
    if (t > 0.0) r = 1.324718 * std::max(r, std::sqrt(t));
    double x0 = x - s * r;
    if (x0 != x) {
      // Newton from outside the root moves monotonically towards it; the slightly shortened step
      // keeps it on one side, so it stops when it no longer makes progress.
      constexpr int kMaxNewton = 200;
      constexpr double kShortStep =
          1.0 / 1.000000000000001;  // Kahan divides; one multiply is cheaper
      int it = 0;
      do {
        x = x0;
        ev = Eval(x, a, b, c, d);
        x0 = (ev.dq == 0.0) ? x : x - (ev.q / ev.dq) * kShortStep;
      } while (s * x0 > s * x && ++it < kMaxNewton);
      if (std::abs(a) * x * x > std::abs(d / x)) {
        ev.c2 = -d / x;
        ev.b1 = (ev.c2 - c) / x;
      }
    }
    roots[0] = x;
    n = 1 + Quadratic(a, ev.b1, ev.c2, roots + 1);
  }
  // roots[0] comes out of Newton's iteration already converged (or is exactly 0 or from the
  // quadratic when a == 0); the deflated ones carry the deflation's rounding: polish those.
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(roots[i])) continue;
    out.x[out.count++] = (i == 0 || a == 0.0) ? roots[i] : Polish(roots[i], a, b, c, d);
  }
  // Ascending order by insertion (at most three; std::sort here trips a GCC 12 -Warray-bounds
  // false positive).
  for (int i = 1; i < out.count; ++i) {
    for (int j = i; j > 0 && out.x[j] < out.x[j - 1]; --j) std::swap(out.x[j], out.x[j - 1]);
  }
  return out;
}

CubicRoots internal::SolveRealCubicNear(double a, double b, double c, double d, double hint) {
  if (!std::isfinite(hint) || a == 0.0 || !std::isfinite(a) || !std::isfinite(b) ||
      !std::isfinite(c) || !std::isfinite(d)) {
    return SolveRealCubic(a, b, c, d);
  }
  const double m = std::max({std::abs(a), std::abs(b), std::abs(c), std::abs(d)});
  const double scale = InversePowerOfTwo(m);
  a *= scale;
  b *= scale;
  c *= scale;
  d *= scale;
  // Newton from the hint; settled when the step is at rounding level. Few steps from a good hint.
  constexpr int kHintNewtonSteps = 6;
  constexpr double kSettledRelStep = 4.0 * 2.220446049250313e-16;
  double x = hint;
  CubicEval ev = Eval(x, a, b, c, d);
  bool settled = false;
  for (int it = 0; it < kHintNewtonSteps && ev.dq != 0.0; ++it) {
    const double step = ev.q / ev.dq;
    x -= step;
    ev = Eval(x, a, b, c, d);
    if (std::abs(step) <= kSettledRelStep * std::abs(x) || ev.q == 0.0) {
      settled = true;
      break;
    }
  }
  if (!settled || !std::isfinite(x)) return SolveRealCubic(a, b, c, d);
  double roots[3] = {x, 0.0, 0.0};
  const int n = 1 + Quadratic(a, ev.b1, ev.c2, roots + 1);
  CubicRoots out;
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(roots[i])) continue;
    out.x[out.count++] = i == 0 ? roots[i] : Polish(roots[i], a, b, c, d);
  }
  for (int i = 1; i < out.count; ++i) {
    for (int j = i; j > 0 && out.x[j] < out.x[j - 1]; --j) std::swap(out.x[j], out.x[j - 1]);
  }
  return out;
}

}  // namespace goniobias::core
