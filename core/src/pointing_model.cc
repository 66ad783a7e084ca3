// The pointing model's map between measured and true directions (pointing_model.h).
#include "goniobias/core/pointing_model.h"

#include <cmath>

#include "internal/expects.h"
#include "internal/pointing_kernel.h"

namespace goniobias::core {

PointingOffsets PointingOffsetsAt(const PointingTerms& terms, double beta_hat_rad) {
  GONIOBIAS_EXPECTS(beta_hat_rad > 0.0 && beta_hat_rad <= kPi / 2.0);
  return internal::OffsetsOf(terms,
                             internal::TermBasisAt(std::cos(beta_hat_rad), std::sin(beta_hat_rad)));
}

PointingDirection CorrectPointing(const PointingTerms& terms, double beta_hat_rad,
                                  double alpha_hat_rad) {
  const PointingOffsets o = PointingOffsetsAt(terms, beta_hat_rad);
  const double bm = beta_hat_rad - o.elevation_rad;
  const double cb = std::cos(bm), sb = std::sin(bm);
  const double ca = std::cos(alpha_hat_rad), sa = std::sin(alpha_hat_rad);
  const double cx = std::cos(o.cross_elevation_rad), sx = std::sin(o.cross_elevation_rad);
  // cos x u(beta_m, alpha_hat) - sin x e_alpha(alpha_hat): a unit vector.
  const double ux = cx * cb * ca + sx * sa;
  const double uy = cx * cb * sa - sx * ca;
  const double uz = cx * sb;
  PointingDirection d;
  d.beta_rad = std::atan2(uz, std::hypot(ux, uy));
  d.alpha_rad = NormalizeAlphaRad(std::atan2(uy, ux));
  return d;
}

// Newton's method in elevation, a fixed point in azimuth: the measured angles move by what their
// correction misses, the elevation's step divided by d(beta)/d(beta_hat) = 1 + R csc^2 + F sin
// (the derivative of the elevation offset). Without that division the step diverges near the
// horizon, where R csc^2(beta_hat) passes 1 (below 0.56 deg for R = 20"); the map itself is
// monotone there and has one solution. The azimuth's Jacobian is 1 to first order in the terms
// (relative to cos beta). 60 steps bound a pathological case near the zenith.
PointingDirection ApplyPointing(const PointingTerms& terms, double beta_rad, double alpha_rad) {
  GONIOBIAS_EXPECTS(beta_rad > 0.0 && beta_rad < kPi / 2.0);
  PointingDirection hat{beta_rad, alpha_rad};
  const double r = terms[PointingTerm::kRefraction], f = terms[PointingTerm::kFlexure];
  for (int it = 0; it < 60; ++it) {
    const PointingDirection c = CorrectPointing(terms, hat.beta_rad, hat.alpha_rad);
    const double sb = std::sin(hat.beta_rad);
    const double slope = 1.0 + r / (sb * sb) + f * sb;
    const double db = (beta_rad - c.beta_rad) / slope;
    const double da = NormalizeAlphaRad(alpha_rad - c.alpha_rad);
    // Stay above the horizon, where the model is defined: halve the way there at most.
    hat.beta_rad = std::fmin(std::fmax(hat.beta_rad + db, 0.5 * hat.beta_rad), kPi / 2.0);
    hat.alpha_rad += da;
    if (std::abs(db) < 1e-15 && std::abs(da) * std::cos(beta_rad) < 1e-15) break;
  }
  hat.alpha_rad = NormalizeAlphaRad(hat.alpha_rad);
  return hat;
}

}  // namespace goniobias::core
