// The manoeuvre scan of a closed pass (pass.h, SplitAtManoeuvres): binary segmentation of the
// algebraic plane misfit, relocated at the sides' common S, decided by the likelihood ratio of
// one plane against two, and the stretches one plane explains merged again.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>

#include "goniobias/core/fit.h"
#include "goniobias/core/pass.h"
#include "internal/expects.h"
#include "internal/fit.h"
#include "internal/sampson_kernel.h"
#include "internal/validity.h"

namespace goniobias::core {
namespace {

// Relocation passes of the manoeuvre scan: locate at S, fit both sides, locate again at their
// common S (the one-plane S is biased by the manoeuvre, and at a wrong S a planar track is not
// planar).
constexpr int kRelocations = 4;

using internal::Row;

FitWorkspace& ThreadWorkspace() {
  thread_local FitWorkspace ws;
  return ws;
}

// A stretch of the closed pass: its samples and their rows' trigonometry, computed once for the
// whole pass (FitWorkspace::Prepare) and shared by every scan and fit of the scan's recursion.
struct Stretch {
  std::span<const Sample> samples;
  std::span<const Row> trig;
  Stretch Sub(int first, int n) const {
    const auto f = static_cast<std::size_t>(first), k = static_cast<std::size_t>(n);
    return {samples.subspan(f, k), trig.subspan(f, k)};
  }
  int size() const { return static_cast<int>(samples.size()); }
};

Result<PlaneFit> FitStretch(const Stretch& st, double s_rad, const FitOptions& options,
                            FitWorkspace& ws) {
  return internal::FitPlaneWithTrig(st.samples, st.trig, s_rad,
                                    internal::AlgebraicPlaneNormalOfRows(st.trig, s_rad), options,
                                    ws);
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
Scan ScanPlaneChange(const Stretch& seg, double s_rad, int min_side, std::vector<Scatter>& prefix) {
  const int n = seg.size();
  const Eigen::Vector3d normal = internal::AlgebraicPlaneNormalOfRows(seg.trig, s_rad);
  const double cs = std::cos(s_rad), ss = std::sin(s_rad);
  prefix.assign(static_cast<std::size_t>(n) + 1, Scatter{});
  for (int i = 0; i < n; ++i) {
    const Row& row = seg.trig[static_cast<std::size_t>(i)];
    const internal::Corrected c = internal::Correct(row, cs, ss);  // at beta - S
    const Eigen::Vector3d& u = c.u;
    const Eigen::Vector3d ea(row.ea[0], row.ea[1], 0.0);
    const double vb = row.var_b;
    const double va = row.var_a * c.cb * c.cb;
    const double gb = normal.dot(c.ub), ga = normal.dot(ea);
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

void SplitRange(const Stretch& all, int first, int last, const PassConfig& config, int* budget,
                std::vector<Scatter>& prefix, std::vector<SampleRange>* out) {
  const int n = last - first;
  if (*budget <= 0 || n < 2 * config.min_segment_samples) {
    out->push_back({first, last});
    return;
  }
  const Stretch seg = all.Sub(first, n);
  FitOptions fit_options = config.estimator.fit;
  fit_options.max_abs_bias_rad = config.estimator.window.max_abs_bias_rad;
  FitWorkspace& ws = ThreadWorkspace();
  double s_rad = 0.0;
  Scan scan;
  // The last relocation's side fits at scan.split, kept when neither dropped a sample: a fit that
  // rejected nothing is the plain least-squares minimum of its side, which is what the decision
  // below fits again (from another start, to the same minimum within the fit's tolerance).
  std::optional<PlaneFit> kept_left, kept_right;
  for (int pass = 0; pass < kRelocations; ++pass) {
    const Scan next = ScanPlaneChange(seg, s_rad, config.min_segment_samples, prefix);
    const bool same = next.split == scan.split;
    scan = next;
    if (scan.split < 0 || same) break;
    kept_left.reset();
    kept_right.reset();
    auto fl = FitStretch(seg.Sub(0, scan.split), s_rad, fit_options, ws);
    auto fr = FitStretch(seg.Sub(scan.split, n - scan.split), s_rad, fit_options, ws);
    if (!fl || !fr) break;
    if (fl->n_outliers == 0 && fr->n_outliers == 0) {
      kept_left = *fl;
      kept_right = *fr;
    }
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
    const Result<PlaneFit> fl =
        kept_left ? *kept_left : FitStretch(seg.Sub(0, scan.split), s_rad, fit_options, ws);
    const Result<PlaneFit> fr =
        kept_right ? *kept_right
                   : FitStretch(seg.Sub(scan.split, n - scan.split), s_rad, fit_options, ws);
    const double threshold = internal::ChiSquareUpperQuantile(3, config.split_false_alarm);
    auto whole = FitStretch(seg, s_rad, fit_options, ws);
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
void MergeCoplanar(const Stretch& all, const PassConfig& config, std::vector<SampleRange>* ranges) {
  FitOptions fit_options = config.estimator.fit;
  fit_options.max_abs_bias_rad = config.estimator.window.max_abs_bias_rad;
  fit_options.outlier_threshold = 0.0;
  FitWorkspace& ws = ThreadWorkspace();
  const double threshold = internal::ChiSquareUpperQuantile(3, config.split_false_alarm);
  const auto fit = [&](const SampleRange& r, double s_rad) {
    return FitStretch(all.Sub(r.first, r.last - r.first), s_rad, fit_options, ws);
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
  if (budget <= 0 || n < 2 * config.min_segment_samples) {
    out.push_back({0, n});
    return out;
  }
  thread_local FitWorkspace trig;
  trig.Prepare(samples);
  const Stretch all{samples, trig.rows};
  std::vector<Scatter> prefix;
  SplitRange(all, 0, n, config, &budget, prefix, &out);
  if (out.size() > 1) MergeCoplanar(all, config, &out);
  return out;
}

}  // namespace goniobias::core
