// The per-sample kernel of the likelihood fit (core/include/goniobias/core/fit.h), shared by its
// sources: the planar fit (fit.cc), the drifting-plane fit (fit_drift.cc), the geometry helpers
// (fit_geometry.cc), the Fisher information and the bound (fit_information.cc) and the noise level
// (axis_noise.cc). A row holds a sample's trigonometry, computed once per window; the residual is
// the Sampson residual r = g / w of fit.h with its exact derivatives (docs/method.md §5.2-5.3).
// Internal to those sources; every function is inline, none allocates.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

#include "goniobias/core/fit.h"
#include "goniobias/core/types.h"

namespace goniobias::core::internal {

using Row = FitWorkspace::Row;

// Information of S relative to what the plane parameters leave of it: [(J^T J)^-1]_SS (J^T J)_SS
// = 1 / (1 - R^2). Above this S is unobservable (its signature is a combination of the plane's).
inline constexpr double kMaxVarianceInflation = 1e12;
// Information of S below this fraction of the largest diagonal term: S has no signature at all (a
// plane containing the pole axis makes dr/dS vanish identically, ~1e-16 from rounding).
inline constexpr double kMinRelativeInformation = 1e-20;

inline Row MakeRow(const Sample& s, double tau) {
  Row w;
  const double cb = std::cos(s.beta_rad), sb = std::sin(s.beta_rad);
  const double ca = std::cos(s.alpha_rad), sa = std::sin(s.alpha_rad);
  w.u[0] = cb * ca;
  w.u[1] = cb * sa;
  w.u[2] = sb;
  w.ub[0] = -sb * ca;
  w.ub[1] = -sb * sa;
  w.ub[2] = cb;
  w.ea[0] = -sa;
  w.ea[1] = ca;
  w.cb = cb;
  w.sb = sb;
  w.var_b = s.sigma_beta_rad * s.sigma_beta_rad;
  w.var_a = s.sigma_alpha_rad * s.sigma_alpha_rad;
  w.tau = tau;
  w.weight = 1.0;
  return w;
}

// Corrected geometry of one sample at bias S (cs = cos S, ss = sin S): u(b - S) is u(b) rotated
// by -S along the meridian, so no trig is evaluated here.
struct Corrected {
  Eigen::Vector3d u, ub;
  double cb, sb;  // cos, sin of beta_hat - S
};
inline Corrected Correct(const Row& w, double cs, double ss) {
  Corrected c;
  c.u = Eigen::Vector3d(cs * w.u[0] - ss * w.ub[0], cs * w.u[1] - ss * w.ub[1],
                        cs * w.u[2] - ss * w.ub[2]);
  c.ub = Eigen::Vector3d(cs * w.ub[0] + ss * w.u[0], cs * w.ub[1] + ss * w.u[1],
                         cs * w.ub[2] + ss * w.u[2]);
  c.cb = cs * w.cb + ss * w.sb;
  c.sb = w.sb * cs - w.cb * ss;
  return c;
}

// Residual r = g / w and its exact derivatives with respect to S and to the normal moving along
// d1, d2 (dn/dc_k). Derivation: beta = beta_hat - S so d/dS = -d/dbeta; u_bb = -u;
// u_alpha = cos(b) (ea, 0), u_alpha_beta = -sin(b) (ea, 0); dr = (dg - r dw) / w,
// dw = (var_b g_b dg_b + var_a g_a dg_a) / w.
struct Residual {
  double r = 0.0;
  double dr_ds = 0.0;
  double dr_dc[2] = {0.0, 0.0};
};
inline Residual EvaluateRow(const Row& w, const Corrected& c, const Eigen::Vector3d& n,
                            const Eigen::Vector3d& d1, const Eigen::Vector3d& d2) {
  const double g = n.dot(c.u);
  const double gb = n.dot(c.ub);
  const double ne = n[0] * w.ea[0] + n[1] * w.ea[1];
  const double ga = c.cb * ne;
  const double ww = std::sqrt(w.var_b * gb * gb + w.var_a * ga * ga);
  Residual out;
  out.r = g / ww;
  {  // S
    const double dg = -gb, dgb = g, dga = c.sb * ne;
    const double dw = (w.var_b * gb * dgb + w.var_a * ga * dga) / ww;
    out.dr_ds = (dg - out.r * dw) / ww;
  }
  const Eigen::Vector3d* d[2] = {&d1, &d2};
  for (int k = 0; k < 2; ++k) {
    const double dg = d[k]->dot(c.u);
    const double dgb = d[k]->dot(c.ub);
    const double dga = c.cb * ((*d[k])[0] * w.ea[0] + (*d[k])[1] * w.ea[1]);
    const double dw = (w.var_b * gb * dgb + w.var_a * ga * dga) / ww;
    out.dr_dc[k] = (dg - out.r * dw) / ww;
  }
  return out;
}

// The cost of one residual under the fit's loss (r^2, or Huber's) and its IRLS weight.
inline double Loss(double r, const FitOptions& o) {
  if (o.loss == FitLoss::kHuber && std::abs(r) > o.huber_k)
    return o.huber_k * (2.0 * std::abs(r) - o.huber_k);
  return r * r;
}
inline double IrlsWeight(double r, const FitOptions& o) {
  if (o.loss == FitLoss::kHuber && std::abs(r) > o.huber_k) return o.huber_k / std::abs(r);
  return 1.0;
}

// Angle between two unit-ish vectors, accurate at every size.
inline double Angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace goniobias::core::internal
