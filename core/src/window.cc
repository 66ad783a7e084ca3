// Window estimator by triples; the algorithm is described in window.h.
#include "goniobias/core/window.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "goniobias/core/triple.h"
#include "internal/expects.h"
#include "internal/validity.h"

namespace goniobias::core {
namespace {

// Median of a scratch vector (reorders it). Precondition: not empty.
double Median(std::vector<double>& v) {
  GONIOBIAS_EXPECTS(!v.empty());
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  double m = v[mid];
  if (v.size() % 2 == 0) m = (m + *std::max_element(v.begin(), v.begin() + mid)) / 2.0;
  return m;
}

// 1.4826 * MAD is a consistent estimate of a normal sigma.
constexpr double kMadToSigma = 1.4826;

// A plane through the pole axis is the one geometry where S_beta has no signature at all: every
// corrected direction stays on the meridian plane alpha = -mu (mod 180 deg) whatever S is. With
// noise, the triples then see alphas that differ by noise only, their cubics have random roots, and
// when none falls within the bound, "no root in bound" would misname the cause (the accuracy of the
// data is not the problem, the geometry is). ConsistentWithPoleAxisPlane() tells the two apart: the
// best meridian plane's chi2, from the alpha residuals sin(alpha + mu) / sigma_alpha alone (which
// overstates it near the pole, so it errs towards "observable"), is below this upper quantile of
// chi2(N - 1).
constexpr double kPoleAxisConsistencyLevel = 1e-3;

bool ConsistentWithPoleAxisPlane(std::span<const Sample> samples) {
  if (samples.size() < 2) return false;
  // min over mu of sum w sin^2(alpha + mu) = sum w (1 - cos(2 alpha + 2 mu)) / 2: 2 mu is minus
  // the argument of sum w exp(2 i alpha). The sum is then taken directly (no cancellation).
  double c = 0.0, s = 0.0;
  for (const Sample& x : samples) {
    const double w = 1.0 / (x.sigma_alpha_rad * x.sigma_alpha_rad);
    c += w * std::cos(2.0 * x.alpha_rad);
    s += w * std::sin(2.0 * x.alpha_rad);
  }
  const double mu = -0.5 * std::atan2(s, c);
  double chi2 = 0.0;
  for (const Sample& x : samples) {
    const double r = std::sin(x.alpha_rad + mu) / x.sigma_alpha_rad;
    chi2 += r * r;
  }
  const int dof = static_cast<int>(samples.size()) - 1;
  return chi2 <= internal::ChiSquareUpperQuantile(dof, kPoleAxisConsistencyLevel);
}

struct Candidate {
  int first = 0;  // index of the triple's first sample; others at +m, +2m
  TripleRoots roots;
  double s_rad = 0.0;      // chosen root
  double sigma_rad = 0.0;  // delta-method sigma at the consensus value
};

}  // namespace

Result<TripleWindowEstimate> EstimateByTriples(std::span<const Sample> samples,
                                               const WindowOptions& options) {
  GONIOBIAS_EXPECTS(internal::IsTimeOrdered(samples));
  GONIOBIAS_EXPECTS(internal::AreValidWithResolvedSigmas(samples));
  const int n = static_cast<int>(samples.size());
  if (n < 3) return Error{ErrorCode::kTooFewSamples, -1};
  const int m = n / 3;
  const int n_triples = std::min(m, std::max(1, options.max_triples));
  const TripleOptions triple_options{options.max_abs_bias_rad};

  TripleWindowEstimate out;
  out.n_samples = n;
  out.n_triples = n_triples;

  std::vector<Candidate> cands;
  cands.reserve(n_triples);
  bool any_root_failure = false;
  for (int t = 0; t < n_triples; ++t) {
    // Spread the examined triples evenly over the m disjoint ones when capped.
    const int first = static_cast<int>((static_cast<long long>(t) * m) / n_triples);
    auto r =
        SolveTriple(samples[first], samples[first + m], samples[first + 2 * m], triple_options);
    if (!r) {
      ++out.n_triples_degenerate;
      any_root_failure |= r.error().code == ErrorCode::kNoRootInBound;
      continue;
    }
    cands.push_back({first, *r, 0.0, 0.0});
  }
  if (cands.empty()) {
    const bool unobservable = !any_root_failure || ConsistentWithPoleAxisPlane(samples);
    return Error{unobservable ? ErrorCode::kDegenerateGeometry : ErrorCode::kNoRootInBound, -1};
  }

  // Consensus: the true root is common to all triples; spurious ones wander.
  std::vector<double> vals;
  vals.reserve(cands.size() * 3);
  for (const Candidate& c : cands)
    if (c.roots.count == 1) vals.push_back(c.roots.s_beta_rad[0]);
  if (vals.empty()) {
    for (const Candidate& c : cands)
      for (int k = 0; k < c.roots.count; ++k) vals.push_back(c.roots.s_beta_rad[k]);
  }
  const double consensus = Median(vals);

  std::vector<Candidate> kept;
  kept.reserve(cands.size());
  for (Candidate& c : cands) {
    if (c.roots.count > 1) ++out.n_triples_ambiguous;
    double best = c.roots.s_beta_rad[0];
    for (int k = 1; k < c.roots.count; ++k) {
      if (std::abs(c.roots.s_beta_rad[k] - consensus) < std::abs(best - consensus))
        best = c.roots.s_beta_rad[k];
    }
    c.s_rad = best;
    c.sigma_rad =
        TripleSigma(samples[c.first], samples[c.first + m], samples[c.first + 2 * m], consensus)
            .sigma_rad;
    if (!std::isfinite(c.sigma_rad) || !(c.sigma_rad > 0.0)) {
      ++out.n_triples_degenerate;
      continue;
    }
    kept.push_back(c);
  }
  if (kept.empty()) return Error{ErrorCode::kDegenerateGeometry, -1};

  // Ordered selection: standardised deviations from the median, scale from their MAD (never
  // below 1, so honest noise is never over-rejected).
  vals.clear();
  for (const Candidate& c : kept) vals.push_back(c.s_rad);
  const double med = Median(vals);
  vals.clear();
  for (const Candidate& c : kept) vals.push_back(std::abs(c.s_rad - med) / c.sigma_rad);
  const double scale = std::max(1.0, kMadToSigma * Median(vals));
  const double limit = options.outlier_threshold * scale;

  double wsum = 0.0;
  double wsx = 0.0;
  for (Candidate& c : kept) {
    if (std::abs(c.s_rad - med) / c.sigma_rad > limit) {
      c.sigma_rad = 0.0;  // marks it rejected
      ++out.n_triples_rejected;
      continue;
    }
    const double w = 1.0 / (c.sigma_rad * c.sigma_rad);
    wsum += w;
    wsx += w * c.s_rad;
  }
  const double s_hat = wsx / wsum;

  // Delta method over the raw samples for the combination S = sum w_r S_r / sum w_r: the
  // gradient of each triple's root is accumulated per sample, so shared samples add coherently.
  std::vector<double> grad(static_cast<std::size_t>(2 * n), 0.0);
  for (const Candidate& c : kept) {
    if (c.sigma_rad == 0.0) continue;
    const int idx[3] = {c.first, c.first + m, c.first + 2 * m};
    const TripleSensitivity sens =
        TripleSigma(samples[idx[0]], samples[idx[1]], samples[idx[2]], c.s_rad);
    const double w = 1.0 / (c.sigma_rad * c.sigma_rad) / wsum;
    for (int q = 0; q < 3; ++q) {
      grad[2 * idx[q]] += w * sens.ds_dm[2 * q];
      grad[2 * idx[q] + 1] += w * sens.ds_dm[2 * q + 1];
    }
    ++out.n_triples_used;
  }
  double var = 0.0;
  for (int i = 0; i < n; ++i) {
    const double gb = grad[2 * i] * samples[i].sigma_beta_rad;
    const double ga = grad[2 * i + 1] * samples[i].sigma_alpha_rad;
    var += gb * gb + ga * ga;
  }
  // The delta method is first order: when one triple's sigma nears the prior bound (short arcs,
  // large noise) its roots are far from Gaussian and truncated by the bound, and the first-order
  // sigma misstates the spread (the accuracy grid showed NEES 0.23-0.6 there). The triples are
  // disjoint, hence independent, so the scatter of their roots gives a model-free (sandwich)
  // variance of the weighted mean: sum w_r^2 (S_r - S)^2 / (sum w_r)^2 * u / (u - 1). It is noisy
  // for few triples, so it is blended with the delta-method variance, which acts as a prior worth
  // kDeltaPriorDof triples' degrees of freedom.
  if (out.n_triples_used >= 2) {
    constexpr double kDeltaPriorDof = 8.0;
    double sandwich = 0.0;
    for (const Candidate& c : kept) {
      if (c.sigma_rad == 0.0) continue;
      const double w = 1.0 / (c.sigma_rad * c.sigma_rad) / wsum;
      sandwich += w * w * (c.s_rad - s_hat) * (c.s_rad - s_hat);
    }
    const double u = out.n_triples_used;
    sandwich *= u / (u - 1.0);
    var = (kDeltaPriorDof * var + (u - 1.0) * sandwich) / (kDeltaPriorDof + u - 1.0);
  }
  for (const Candidate& c : kept) {
    if (c.sigma_rad == 0.0) continue;
    out.chi2 += (c.s_rad - s_hat) * (c.s_rad - s_hat) / (c.sigma_rad * c.sigma_rad);
  }
  out.chi2_dof = out.n_triples_used - 1;
  out.s_beta_rad = s_hat;
  out.sigma_s_beta_rad = std::sqrt(var);
  // A sigma beyond the prior bound itself means the window says nothing the prior did not: S_beta
  // is unobservable here (with noise, a plane through the pole axis ends up in this branch rather
  // than in the exact-coincidence guards of SolveTriple).
  if (!std::isfinite(out.s_beta_rad) || !std::isfinite(out.sigma_s_beta_rad) ||
      out.sigma_s_beta_rad > options.max_abs_bias_rad) {
    return Error{ErrorCode::kDegenerateGeometry, -1};
  }
  return out;
}

}  // namespace goniobias::core
