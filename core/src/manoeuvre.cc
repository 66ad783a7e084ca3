// The manoeuvre scan of a closed pass (pass.h, SplitAtManoeuvres): binary segmentation of the
// algebraic plane misfit, relocated at the sides' common S, decided by the likelihood ratio of
// one plane against two, and the stretches one plane explains merged again.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "goniobias/core/fit.h"
#include "goniobias/core/pass.h"
#include "internal/expects.h"
#include "internal/validity.h"

namespace goniobias::core {
namespace {

// Relocation passes of the manoeuvre scan: locate at S, fit both sides, locate again at their
// common S (the one-plane S is biased by the manoeuvre, and at a wrong S a planar track is not
// planar).
constexpr int kRelocations = 4;

FitWorkspace& ThreadWorkspace() {
  thread_local FitWorkspace ws;
  return ws;
}

Eigen::Vector3d Direction(double beta_rad, double alpha_rad) {
  const double cb = std::cos(beta_rad);
  return {cb * std::cos(alpha_rad), cb * std::sin(alpha_rad), std::sin(beta_rad)};
}

// Weighted scatter u u^T / w^2 of the corrected directions, as running sums (6 entries), so that
// the misfit of the best plane through the origin of any [0, k) and [k, n) is a 3x3 eigenvalue.
using Scatter = std::array<double, 6>;

double SmallestEigenvalue(const Scatter& s) {
  Eigen::Matrix3d m;
  m << s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5];
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(m, Eigen::EigenvaluesOnly);
  return std::max(0.0, eig.eigenvalues()(0));
}

struct Scan {
  int split = -1;
  double drop = 0.0;  // misfit of one plane minus that of the two sides (chi-square like)
};

// The best single split of `seg` at S (every index with both sides >= min_side), with Sampson
// weights at the one-plane normal.
Scan ScanPlaneChange(std::span<const Sample> seg, double s_rad, int min_side,
                     std::vector<Scatter>& prefix) {
  const int n = static_cast<int>(seg.size());
  const Eigen::Vector3d normal = AlgebraicPlaneNormal(seg, s_rad);
  prefix.assign(static_cast<std::size_t>(n) + 1, Scatter{});
  for (int i = 0; i < n; ++i) {
    const Sample& x = seg[static_cast<std::size_t>(i)];
    const double b = x.beta_rad - s_rad;
    const double a = x.alpha_rad;
    const Eigen::Vector3d u = Direction(b, a);
    const Eigen::Vector3d ub(-std::sin(b) * std::cos(a), -std::sin(b) * std::sin(a), std::cos(b));
    const Eigen::Vector3d ea(-std::sin(a), std::cos(a), 0.0);
    const double vb = x.sigma_beta_rad * x.sigma_beta_rad;
    const double va = x.sigma_alpha_rad * x.sigma_alpha_rad * std::cos(b) * std::cos(b);
    const double gb = normal.dot(ub), ga = normal.dot(ea);
    // Floor: where the one-plane normal is far from this sample's plane, the gradient weight
    // loses meaning; never weight a sample above 1000x its isotropic weight.
    const double w2 = std::max(vb * gb * gb + va * ga * ga, 1e-3 * (vb + va));
    const Scatter add = {u(0) * u(0) / w2, u(0) * u(1) / w2, u(0) * u(2) / w2,
                         u(1) * u(1) / w2, u(1) * u(2) / w2, u(2) * u(2) / w2};
    for (int k = 0; k < 6; ++k) prefix[i + 1][k] = prefix[i][k] + add[k];
  }
  Scan best;
  if (min_side < 3 || n < 2 * min_side) return best;
  const double whole = SmallestEigenvalue(prefix[n]);
  double best_sum = 0.0;
  for (int k = min_side; k <= n - min_side; ++k) {
    Scatter right;
    for (int q = 0; q < 6; ++q) right[q] = prefix[n][q] - prefix[k][q];
    const double sum = SmallestEigenvalue(prefix[k]) + SmallestEigenvalue(right);
    if (best.split < 0 || sum < best_sum) {
      best.split = k;
      best_sum = sum;
    }
  }
  best.drop = whole - best_sum;
  return best;
}

void SplitRange(std::span<const Sample> all, int first, int last, const PassConfig& config,
                int* budget, std::vector<Scatter>& prefix, std::vector<SampleRange>* out) {
  const int n = last - first;
  if (*budget <= 0 || n < 2 * config.min_segment_samples) {
    out->push_back({first, last});
    return;
  }
  const std::span<const Sample> seg =
      all.subspan(static_cast<std::size_t>(first), static_cast<std::size_t>(n));
  FitOptions fit_options = config.estimator.fit;
  fit_options.max_abs_bias_rad = config.estimator.window.max_abs_bias_rad;
  FitWorkspace& ws = ThreadWorkspace();
  double s_rad = 0.0;
  Scan scan;
  for (int pass = 0; pass < kRelocations; ++pass) {
    const Scan next = ScanPlaneChange(seg, s_rad, config.min_segment_samples, prefix);
    const bool same = next.split == scan.split;
    scan = next;
    if (scan.split < 0 || same) break;
    const auto left = seg.first(static_cast<std::size_t>(scan.split));
    const auto right = seg.subspan(static_cast<std::size_t>(scan.split));
    auto fl = FitPlane(left, s_rad, AlgebraicPlaneNormal(left, s_rad), fit_options, ws);
    auto fr = FitPlane(right, s_rad, AlgebraicPlaneNormal(right, s_rad), fit_options, ws);
    if (!fl || !fr) break;
    const double wl = 1.0 / (fl->sigma_s_beta_rad * fl->sigma_s_beta_rad);
    const double wr = 1.0 / (fr->sigma_s_beta_rad * fr->sigma_s_beta_rad);
    const double s_next = (wl * fl->s_beta_rad + wr * fr->s_beta_rad) / (wl + wr);
    if (!std::isfinite(s_next)) break;
    s_rad = s_next;
  }
  // The decision is the likelihood ratio of the located split, not the scan's misfit drop: the
  // drop is taken at one common S, and at an S off the whole pass's own (the sides' combination is
  // far less precise) one plane misfits by more than two free planes do, on planar data too. So
  // fit the one plane and the two sides each at its own best S, every sample kept (no outlier
  // rejection: the chi-squares must count the same samples), as the window's split does.
  bool split = false;
  if (scan.split > 0) {
    fit_options.outlier_threshold = 0.0;
    const auto left = seg.first(static_cast<std::size_t>(scan.split));
    const auto right = seg.subspan(static_cast<std::size_t>(scan.split));
    auto fl = FitPlane(left, s_rad, AlgebraicPlaneNormal(left, s_rad), fit_options, ws);
    auto fr = FitPlane(right, s_rad, AlgebraicPlaneNormal(right, s_rad), fit_options, ws);
    const double threshold = internal::ChiSquareUpperQuantile(3, config.split_false_alarm);
    auto whole = FitPlane(seg, s_rad, AlgebraicPlaneNormal(seg, s_rad), fit_options, ws);
    if (fl && fr) {
      // A single plane that does not even converge across the split is beaten by two that do.
      const double chi2_one = whole ? whole->chi2 : std::numeric_limits<double>::infinity();
      split = chi2_one - (fl->chi2 + fr->chi2) > threshold;
    } else if (!whole) {
      // No plane fits the whole and a side fails too (it holds another change: three planes or
      // more): only the scan's own evidence is left, and the recursion splits that side again.
      split = scan.drop > threshold;
    }
  }
  if (!split) {
    out->push_back({first, last});
    return;
  }
  --*budget;
  SplitRange(all, first, first + scan.split, config, budget, prefix, out);
  SplitRange(all, first + scan.split, last, config, budget, prefix, out);
}

// Binary segmentation can cut inside a plane: the best single split of three or more planes is
// not always at one of their boundaries, and the recursion then finds the true boundaries on both
// sides of the cut. So neighbouring stretches that one plane explains as well as two (the same
// likelihood ratio as the split) are merged again.
void MergeCoplanar(std::span<const Sample> all, const PassConfig& config,
                   std::vector<SampleRange>* ranges) {
  FitOptions fit_options = config.estimator.fit;
  fit_options.max_abs_bias_rad = config.estimator.window.max_abs_bias_rad;
  fit_options.outlier_threshold = 0.0;
  FitWorkspace& ws = ThreadWorkspace();
  const double threshold = internal::ChiSquareUpperQuantile(3, config.split_false_alarm);
  const auto fit = [&](const SampleRange& r, double s_rad) {
    const auto seg =
        all.subspan(static_cast<std::size_t>(r.first), static_cast<std::size_t>(r.last - r.first));
    return FitPlane(seg, s_rad, AlgebraicPlaneNormal(seg, s_rad), fit_options, ws);
  };
  std::size_t i = 0;
  while (i + 1 < ranges->size()) {
    const SampleRange a = (*ranges)[i], b = (*ranges)[i + 1];
    auto fa = fit(a, 0.0);
    auto fb = fa ? fit(b, fa->s_beta_rad) : fa;
    bool merge = false;
    if (fa && fb) {
      const double wa = 1.0 / (fa->sigma_s_beta_rad * fa->sigma_s_beta_rad);
      const double wb = 1.0 / (fb->sigma_s_beta_rad * fb->sigma_s_beta_rad);
      const double s_rad = (wa * fa->s_beta_rad + wb * fb->s_beta_rad) / (wa + wb);
      auto fu = fit({a.first, b.last}, s_rad);
      merge = fu && fu->chi2 - (fa->chi2 + fb->chi2) <= threshold;
    }
    if (merge) {
      (*ranges)[i] = {a.first, b.last};
      ranges->erase(ranges->begin() + static_cast<std::ptrdiff_t>(i) + 1);
      if (i > 0) --i;  // the merged stretch may now join its left neighbour
    } else {
      ++i;
    }
  }
}

}  // namespace

std::vector<SampleRange> SplitAtManoeuvres(std::span<const Sample> samples,
                                           const PassConfig& config) {
  GONIOBIAS_EXPECTS(internal::IsTimeOrdered(samples));
  GONIOBIAS_EXPECTS(internal::AreValidWithResolvedSigmas(samples));
  std::vector<SampleRange> out;
  const int n = static_cast<int>(samples.size());
  if (n == 0) return out;
  int budget = config.split_manoeuvres ? config.max_manoeuvres_per_pass : 0;
  std::vector<Scatter> prefix;
  SplitRange(samples, 0, n, config, &budget, prefix, &out);
  if (out.size() > 1) MergeCoplanar(samples, config, &out);
  return out;
}

}  // namespace goniobias::core
