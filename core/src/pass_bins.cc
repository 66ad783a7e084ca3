// Pass bins as vector means (internal/pass_bins.h).
#include "internal/pass_bins.h"

#include <algorithm>
#include <cmath>

namespace goniobias::core::internal {
namespace {

using Vec = std::array<double, 3>;

double Dot(const Vec& a, const Vec& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// a^T C a for the packed symmetric C (xx, xy, xz, yy, yz, zz).
double Quadratic(const std::array<double, 6>& c, const Vec& a) {
  return c[0] * a[0] * a[0] + c[3] * a[1] * a[1] + c[5] * a[2] * a[2] +
         2.0 * (c[1] * a[0] * a[1] + c[2] * a[0] * a[2] + c[4] * a[1] * a[2]);
}

// Adds var_b e_b e_b^T + var_t e_a e_a^T (var_t the tangent variance along the azimuth).
void AddCovariance(const Vec& eb, const Vec& ea, double var_b, double var_t,
                   std::array<double, 6>* c) {
  (*c)[0] += var_b * eb[0] * eb[0] + var_t * ea[0] * ea[0];
  (*c)[1] += var_b * eb[0] * eb[1] + var_t * ea[0] * ea[1];
  (*c)[2] += var_b * eb[0] * eb[2];
  (*c)[3] += var_b * eb[1] * eb[1] + var_t * ea[1] * ea[1];
  (*c)[4] += var_b * eb[1] * eb[2];
  (*c)[5] += var_b * eb[2] * eb[2];
}

}  // namespace

Frame FrameOf(double beta_rad, double alpha_rad) {
  const double cb = std::cos(beta_rad), sb = std::sin(beta_rad);
  const double ca = std::cos(alpha_rad), sa = std::sin(alpha_rad);
  return {{cb * ca, cb * sa, sb}, {-sb * ca, -sb * sa, cb}, {-sa, ca}};
}

double FrameCos(const Frame& a, const Frame& b) { return std::min(Dot(a.u, b.u), Dot(a.eb, b.eb)); }

void AddToBin(const Sample& s, const Frame& f, BinSums* sums) {
  if (sums->count == 0) sums->t0_ns = s.t_ns;
  sums->dt_sum_ns += static_cast<double>(s.t_ns - sums->t0_ns);
  for (int k = 0; k < 3; ++k) sums->u[k] += f.u[k];
  const double cb = f.eb[2];  // e_b's up component is cos(beta)
  AddCovariance(f.eb, {f.ea[0], f.ea[1], 0.0}, s.sigma_beta_rad * s.sigma_beta_rad,
                s.sigma_alpha_rad * s.sigma_alpha_rad * cb * cb, &sums->cov);
  ++sums->count;
}

void AddBinToBin(const Sample& bin, int count, BinSums* sums) {
  const double n = count;
  if (sums->count == 0) sums->t0_ns = bin.t_ns;
  sums->dt_sum_ns += n * static_cast<double>(bin.t_ns - sums->t0_ns);
  const Frame f = FrameOf(bin.beta_rad, bin.alpha_rad);
  for (int k = 0; k < 3; ++k) sums->u[k] += n * f.u[k];
  // The bin's sigmas are those of its mean direction: its sum's covariance is n^2 times theirs.
  const double cb = f.eb[2];
  AddCovariance(f.eb, {f.ea[0], f.ea[1], 0.0}, n * n * bin.sigma_beta_rad * bin.sigma_beta_rad,
                n * n * bin.sigma_alpha_rad * bin.sigma_alpha_rad * cb * cb, &sums->cov);
  sums->count += count;
}

Sample Represent(const BinSums& sums, const Sample& first) {
  // A bin of one sample is that sample: its sum is its own unit vector and its covariance its
  // own, so the general path below would give back its angles and sigmas to rounding, at the cost
  // of five trigonometric calls; until the first compaction every sample of a pass is such a bin.
  // Not within kMinCosBeta of the zenith, where the general path floors cos(beta).
  // Its azimuth is wrapped as atan2 would give it, so that every bin reads alike.
  if (sums.count == 1 && std::hypot(sums.u[0], sums.u[1]) >= kMinCosBeta) {
    Sample out = first;
    out.alpha_rad = std::remainder(first.alpha_rad, 2.0 * kPi);
    return out;
  }
  Sample out;
  out.t_ns = sums.t0_ns + static_cast<std::int64_t>(sums.dt_sum_ns / sums.count);
  const double norm = std::sqrt(Dot(sums.u, sums.u));
  // Directions of one bin lie within a small extent of each other: |U| is close to the count.
  // A sum that cancels is no bin of a track; keep the first sample's direction.
  if (!(norm > 1e-3 * sums.count)) {
    out.beta_rad = first.beta_rad;
    out.alpha_rad = first.alpha_rad;
  } else {
    out.beta_rad = std::atan2(sums.u[2], std::hypot(sums.u[0], sums.u[1]));
    out.alpha_rad = std::atan2(sums.u[1], sums.u[0]);  // 0 at the exact zenith: undefined there
  }
  const double scale = norm > 1e-3 * sums.count ? norm : static_cast<double>(sums.count);
  const Frame f = FrameOf(out.beta_rad, out.alpha_rad);
  const double var_b = std::max(Quadratic(sums.cov, f.eb), 0.0);
  const double var_t = std::max(Quadratic(sums.cov, {f.ea[0], f.ea[1], 0.0}), 0.0);
  const double cb = std::max(std::cos(out.beta_rad), kMinCosBeta);
  out.sigma_beta_rad = std::sqrt(var_b) / scale;
  out.sigma_alpha_rad = std::sqrt(var_t) / scale / cb;
  // A tangent variance that rounds to zero (every member at the zenith with an azimuth along
  // its own frame) still needs a positive sigma: the members' own scale.
  if (!(out.sigma_alpha_rad > 0.0)) out.sigma_alpha_rad = first.sigma_alpha_rad;
  if (!(out.sigma_beta_rad > 0.0)) out.sigma_beta_rad = first.sigma_beta_rad;
  return out;
}

}  // namespace goniobias::core::internal
