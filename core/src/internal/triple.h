// Internals of the triple solver (core/include/goniobias/core/triple.h): the coefficients of the
// corrected cubic, the coplanarity residual F(S), the guards of a usable triple, and the paper's
// own closed forms, kept as cross-checks for the tests. Only core's sources and tests use them;
// the math is in triple.h and docs/method.md, the corrected cubic and roots.
#pragma once

#include <optional>

#include "goniobias/core/triple.h"
#include "goniobias/core/types.h"

namespace goniobias::core::internal {

struct CubicCoefficients {
  double a3 = 0.0, a2 = 0.0, a1 = 0.0, a0 = 0.0;  // A3 t^3 + A2 t^2 + A1 t + A0, t = tan(S_beta)
};

// Guards for a usable triple.
// |sin(alpha_i - alpha_j)| below this: the two alphas coincide mod 180 deg and carry no plane
// information (the paper's condition |alpha_i - alpha_j| != pi n). 1e-9 is far below any noise.
inline constexpr double kMinAlphaSeparationSin = 1e-9;
// |beta| within this of 90 deg: tan(beta) overflows the cubic's dynamic range (beta != pi/2 n).
inline constexpr double kMaxAbsBetaRad = kPi / 2.0 - 1e-7;

// Coefficients of the cubic (corrected (8)-(10)). No checks; see SolveTriple for the guards.
// Thread-safe, never allocates.
CubicCoefficients TripleCubic(const Sample& i, const Sample& j, const Sample& k);

// F(S) itself (the coplanarity residual). Thread-safe, never allocates.
double TripleResidual(const Sample& i, const Sample& j, const Sample& k, double s_beta_rad);

namespace paper {
// The paper's closed form (11)-(15) with gamma = arch(...) in case 1 (docs/method.md, roots).
// Returns nothing for D <= 0 (three real roots; the paper calls it unrealisable) or A3 == 0. Kept
// as a cross-check in tests, not used by the estimator.
std::optional<double> ClosedFormSBetaRad(const CubicCoefficients& c);
// The linearised solution (19) with the corrected sign: S_beta = arctan(-A0 / A1).
double LinearisedSBetaRad(const CubicCoefficients& c);
}  // namespace paper

}  // namespace goniobias::core::internal
