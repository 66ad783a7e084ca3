// The per-sample kernel of the pointing-model fit (pointing_model.h, docs/method.md §10): the
// Sampson residual of a measured direction corrected by the model, against its pass's plane, with
// its exact derivatives with respect to the model's two offsets and to the plane normal. With
// both offsets zero except the elevation one it is the kernel of the planar fit
// (internal/sampson_kernel.h), term by term: the weight is taken from the elevation-corrected
// geometry in both, the cross-elevation offset x leaves it alone (it moves a direction by x along
// e_alpha, a change of the weight of relative order x). Internal to core; inline, never allocates.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>

#include "goniobias/core/pointing_model.h"
#include "internal/sampson_kernel.h"

namespace goniobias::core::internal {

// How each term enters at measured elevation beta_hat (cos cb, sin sb): its coefficient in the
// elevation offset and in the cross-elevation offset.
struct TermBasis {
  std::array<double, kPointingTermCount> elevation{};
  std::array<double, kPointingTermCount> cross{};
};
inline TermBasis TermBasisAt(double cb, double sb) {
  TermBasis b;
  b.elevation[static_cast<int>(PointingTerm::kSBeta)] = 1.0;
  b.elevation[static_cast<int>(PointingTerm::kRefraction)] = cb / sb;
  b.elevation[static_cast<int>(PointingTerm::kFlexure)] = cb;
  b.cross[static_cast<int>(PointingTerm::kCollimation)] = 1.0;
  b.cross[static_cast<int>(PointingTerm::kAxisSkew)] = sb;
  return b;
}

// Offsets of a set of terms at a sample; a term at exactly zero adds nothing (so that a term not
// modelled cannot turn 0 * cot(beta) into a NaN).
inline PointingOffsets OffsetsOf(const PointingTerms& terms, const TermBasis& b) {
  PointingOffsets o;
  for (int i = 0; i < kPointingTermCount; ++i) {
    if (terms.rad[i] == 0.0) continue;
    o.elevation_rad += terms.rad[i] * b.elevation[i];
    o.cross_elevation_rad += terms.rad[i] * b.cross[i];
  }
  return o;
}

struct PointingResidual {
  double r = 0.0;
  double dr_delev = 0.0;   // with respect to the elevation offset
  double dr_dcross = 0.0;  // with respect to the cross-elevation offset
  double dr_dc[2] = {0.0, 0.0};
};

// r = g / w with g = n . (cos x u(beta_hat - d) - sin x e_alpha), w from the geometry at
// beta_hat - d (as the planar kernel). Derivatives: d u(beta_hat - d)/dd = -u_b,
// d u_b/dd = u, d cos(beta_hat - d)/dd = sin(beta_hat - d); dr = (dg - r dw) / w.
inline PointingResidual EvaluatePointingRow(const Row& w, const PointingOffsets& o,
                                            const Eigen::Vector3d& n, const Eigen::Vector3d& d1,
                                            const Eigen::Vector3d& d2) {
  const Corrected c = Correct(w, std::cos(o.elevation_rad), std::sin(o.elevation_rad));
  const double cx = std::cos(o.cross_elevation_rad), sx = std::sin(o.cross_elevation_rad);
  const double g0 = n.dot(c.u);
  const double gb = n.dot(c.ub);
  const double ne = n[0] * w.ea[0] + n[1] * w.ea[1];
  const double ga = c.cb * ne;
  const double ww = std::sqrt(w.var_b * gb * gb + w.var_a * ga * ga);
  PointingResidual out;
  out.r = (cx * g0 - sx * ne) / ww;
  {
    const double dw = (w.var_b * gb * g0 + w.var_a * ga * c.sb * ne) / ww;
    out.dr_delev = (-cx * gb - out.r * dw) / ww;
  }
  out.dr_dcross = (-sx * g0 - cx * ne) / ww;
  const Eigen::Vector3d* d[2] = {&d1, &d2};
  for (int k = 0; k < 2; ++k) {
    const double de = (*d[k])[0] * w.ea[0] + (*d[k])[1] * w.ea[1];
    const double dg = cx * d[k]->dot(c.u) - sx * de;
    const double dw = (w.var_b * gb * d[k]->dot(c.ub) + w.var_a * ga * c.cb * de) / ww;
    out.dr_dc[k] = (dg - out.r * dw) / ww;
  }
  return out;
}

}  // namespace goniobias::core::internal
