// Chi-square quantiles and the change-point search; see internal/validity.h.
#include "internal/validity.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "internal/expects.h"

namespace goniobias::core::internal {

double NormalUpperQuantile(double p) {
  GONIOBIAS_EXPECTS(p > 0.0 && p < 1.0);
  // Start from the tail asymptote, then Newton on Q(z) = erfc(z / sqrt 2) / 2 = p.
  const bool upper = p < 0.5;
  const double q = upper ? p : 1.0 - p;
  double z = std::sqrt(-2.0 * std::log(q));
  z -= (2.515517 + 0.802853 * z + 0.010328 * z * z) /
       (1.0 + 1.432788 * z + 0.189269 * z * z + 0.001308 * z * z * z);  // Abramowitz-Stegun 26.2.23
  for (int i = 0; i < 4; ++i) {
    const double f = 0.5 * std::erfc(z / std::sqrt(2.0)) - q;
    const double pdf = std::exp(-0.5 * z * z) / std::sqrt(2.0 * kPi);
    z += f / pdf;
  }
  return upper ? z : -z;
}

namespace {

// ln Gamma(x) without touching global state: glibc's lgamma writes the global `signgam`, a data
// race when two workers estimate at once (TSan saw it in the pool tests); lgamma_r returns the
// sign through its argument instead. x > 0 here, so the sign is not needed.
double LogGamma(double x) {
  int sign = 0;
  return ::lgamma_r(x, &sign);
}

// Upper regularised incomplete gamma Q(a, x) = Gamma(a, x) / Gamma(a): series below a + 1,
// Lentz continued fraction above (Numerical Recipes 6.2), to ~1e-14 relative.
double UpperRegularizedGamma(double a, double x) {
  if (x <= 0.0) return 1.0;
  const double log_prefix = -x + a * std::log(x) - LogGamma(a);
  constexpr double kEps = 1e-15;
  constexpr double kTiny = 1e-300;
  if (x < a + 1.0) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 1000 && std::abs(term) > kEps * std::abs(sum); ++n) {
      term *= x / (a + n);
      sum += term;
    }
    return 1.0 - sum * std::exp(log_prefix);
  }
  double b = x + 1.0 - a, c = 1.0 / kTiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::abs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < kEps) break;
  }
  return std::exp(log_prefix) * h;
}

}  // namespace

double ChiSquareUpperQuantile(int dof, double p) {
  GONIOBIAS_EXPECTS(dof >= 1 && p > 0.0 && p < 1.0);
  if (dof == 2) return -2.0 * std::log(p);
  if (dof == 1) {
    const double z = NormalUpperQuantile(0.5 * p);
    return z * z;
  }
  // Wilson-Hilferty start, then Newton on log Q(k/2, x/2) = log p (Q is log-concave enough in
  // the tail for a handful of steps to reach ~1e-12).
  const double k = static_cast<double>(dof);
  const double c = 2.0 / (9.0 * k);
  const double t = 1.0 - c + NormalUpperQuantile(p) * std::sqrt(c);
  double x = std::max(k * t * t * t, 1e-3);
  for (int i = 0; i < 20; ++i) {
    const double q = UpperRegularizedGamma(0.5 * k, 0.5 * x);
    // density of chi2(k) at x
    const double log_pdf = (0.5 * k - 1.0) * std::log(x) - 0.5 * x - 0.5 * k * std::log(2.0) -
                           LogGamma(0.5 * k);
    const double step = (std::log(q) - std::log(p)) * q / std::exp(log_pdf);
    x = std::max(0.5 * x, x + step);
    if (std::abs(step) < 1e-12 * x) break;
  }
  return x;
}

ChangePoint FindPlaneChangePoint(std::span<const Sample> samples, double s_beta_rad,
                                 const Eigen::Vector3d& normal, int min_segment) {
  GONIOBIAS_EXPECTS(AreValidWithResolvedSigmas(samples));
  GONIOBIAS_EXPECTS(normal.squaredNorm() > 0.0);
  ChangePoint out;
  const int n = static_cast<int>(samples.size());
  if (min_segment < 3 || n < 2 * min_segment) return out;
  const Eigen::Vector3d nn = normal.normalized();
  const auto weighted = [&](const Sample& s) {
    const double b = s.beta_rad - s_beta_rad;
    const double cb = std::cos(b), sb = std::sin(b), ca = std::cos(s.alpha_rad),
                 sa = std::sin(s.alpha_rad);
    const Eigen::Vector3d u(cb * ca, cb * sa, sb);
    const double gb = nn.dot(Eigen::Vector3d(-sb * ca, -sb * sa, cb));
    const double ga = cb * (nn[1] * ca - nn[0] * sa);
    const double w2 = s.sigma_beta_rad * s.sigma_beta_rad * gb * gb +
                      s.sigma_alpha_rad * s.sigma_alpha_rad * ga * ga;
    return Eigen::Matrix3d(u * u.transpose() / w2);
  };
  const auto lambda_min = [](const Eigen::Matrix3d& m) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(m, Eigen::EigenvaluesOnly);
    return std::max(0.0, eig.eigenvalues()[0]);
  };
  Eigen::Matrix3d total = Eigen::Matrix3d::Zero();
  for (const Sample& s : samples) total += weighted(s);
  const int step = std::max(1, n / 128);
  Eigen::Matrix3d left = Eigen::Matrix3d::Zero();
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < n - min_segment; ++k) {
    left += weighted(samples[k]);
    const int split = k + 1;
    if (split < min_segment || (split - min_segment) % step != 0) continue;
    const double misfit = lambda_min(left) + lambda_min(total - left);
    if (misfit < best) {
      best = misfit;
      out.split = split;
    }
  }
  if (out.split >= 0) out.misfit_drop = lambda_min(total) - best;
  return out;
}

}  // namespace goniobias::core::internal
