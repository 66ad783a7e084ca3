// The pointing model's fit over a sensor's passes (pointing_model.h, docs/method.md §10.3-10.5):
// the block-arrow normal equations, their Schur solution inside the shared Levenberg-Marquardt
// iteration, the observability rule that holds terms the passes cannot separate, and the
// likelihood-ratio selection of candidate terms.
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <vector>

#include "goniobias/core/fit.h"
#include "goniobias/core/pointing_model.h"
#include "internal/fit.h"
#include "internal/levenberg_marquardt.h"
#include "internal/pointing_kernel.h"
#include "internal/validity.h"

namespace goniobias::core {
namespace {

using internal::Row;
using Vec3 = Eigen::Vector3d;
constexpr int kMax = kPointingTermCount;
using VecK = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMax, 1>;
using MatK = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMax, kMax>;
using MatK2 = Eigen::Matrix<double, Eigen::Dynamic, 2, 0, kMax, 2>;

// A term's information left after the planes, relative to its own, below 1 / this: no signature
// of its own (the planar fit's rule, internal/sampson_kernel.h).
constexpr double kMaxPlaneInflation = internal::kMaxVarianceInflation;
// The model's range: terms of a degree are a mount out of adjustment, not a pointing model.
constexpr double kMaxAbsTermRad = kDegToRad;

struct PassRows {
  std::vector<Row> rows;
  std::vector<internal::TermBasis> basis;
};

struct State {
  PointingTerms terms;
  std::vector<Vec3> normals;
};

struct PassBlock {
  MatK2 htc;
  Eigen::Matrix2d hcc;
  Eigen::Vector2d gc;
};
struct Normal {
  MatK htt;
  VecK gt;
  std::vector<PassBlock> pass;
  double cost = 0.0;
};
struct Delta {
  VecK dtheta;
  std::vector<Eigen::Vector2d> dc;
  std::vector<Eigen::Matrix2d> hcc_inverse;  // scratch of the elimination
};

class Problem {
 public:
  Problem(const std::vector<PassRows>& passes, std::vector<int> active)
      : passes_(passes), active_(std::move(active)) {}
  [[nodiscard]] int k() const { return static_cast<int>(active_.size()); }
  [[nodiscard]] const std::vector<int>& active() const { return active_; }

  bool Evaluate(const State& x, Normal* out) const {
    const int k = this->k();
    out->htt = MatK::Zero(k, k);
    out->gt = VecK::Zero(k);
    out->pass.resize(passes_.size());
    out->cost = 0.0;
    VecK jt(k);
    for (std::size_t p = 0; p < passes_.size(); ++p) {
      PassBlock& b = out->pass[p];
      b.htc = MatK2::Zero(k, 2);
      b.hcc.setZero();
      b.gc.setZero();
      const Vec3& n = x.normals[p];
      Vec3 d1, d2;
      internal::TangentBasis(n, &d1, &d2);
      const PassRows& pr = passes_[p];
      for (std::size_t i = 0; i < pr.rows.size(); ++i) {
        const internal::TermBasis& tb = pr.basis[i];
        const internal::PointingResidual res =
            internal::EvaluatePointingRow(pr.rows[i], internal::OffsetsOf(x.terms, tb), n, d1, d2);
        for (int j = 0; j < k; ++j) {
          const int t = active_[j];
          jt[j] = res.dr_delev * tb.elevation[t] + res.dr_dcross * tb.cross[t];
        }
        const Eigen::Vector2d jc(res.dr_dc[0], res.dr_dc[1]);
        out->htt.noalias() += jt * jt.transpose();
        out->gt += jt * res.r;
        b.htc.noalias() += jt * jc.transpose();
        b.hcc.noalias() += jc * jc.transpose();
        b.gc += jc * res.r;
        out->cost += res.r * res.r;
      }
    }
    return std::isfinite(out->cost) && out->htt.allFinite() && out->gt.allFinite();
  }

  // (H + lambda diag(H)) delta = -g with each pass's 2x2 block eliminated first.
  bool Solve(const Normal& h, double lambda, Delta* d) const {
    const int k = this->k();
    MatK a = h.htt;
    a.diagonal() *= 1.0 + lambda;
    VecK b = h.gt;
    d->hcc_inverse.resize(h.pass.size());
    d->dc.resize(h.pass.size());
    for (std::size_t p = 0; p < h.pass.size(); ++p) {
      const PassBlock& pb = h.pass[p];
      Eigen::Matrix2d m = pb.hcc;
      m.diagonal() *= 1.0 + lambda;
      const double det = m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0);
      if (!(det > 0.0) || !std::isfinite(det)) return false;
      Eigen::Matrix2d inv;
      inv << m(1, 1), -m(0, 1), -m(1, 0), m(0, 0);
      inv /= det;
      d->hcc_inverse[p] = inv;
      a.noalias() -= pb.htc * inv * pb.htc.transpose();
      b.noalias() -= pb.htc * (inv * pb.gc);
    }
    const Eigen::LDLT<MatK> ldlt(a);
    if (ldlt.info() != Eigen::Success) return false;
    d->dtheta = -ldlt.solve(b);
    if (!d->dtheta.allFinite() || d->dtheta.size() != k) return false;
    for (std::size_t p = 0; p < h.pass.size(); ++p) {
      const PassBlock& pb = h.pass[p];
      d->dc[p] = -d->hcc_inverse[p] * (pb.gc + pb.htc.transpose() * d->dtheta);
      if (!d->dc[p].allFinite()) return false;
    }
    return true;
  }

  static double Predicted(const Normal& h, const Delta& d) {
    double s = -h.gt.dot(d.dtheta);
    for (std::size_t p = 0; p < h.pass.size(); ++p) s -= h.pass[p].gc.dot(d.dc[p]);
    return s;
  }

  [[nodiscard]] State Step(const State& x, const Delta& d) const {
    State y = x;
    for (int j = 0; j < k(); ++j) y.terms.rad[active_[j]] += d.dtheta[j];
    for (std::size_t p = 0; p < y.normals.size(); ++p) {
      Vec3 d1, d2;
      internal::TangentBasis(x.normals[p], &d1, &d2);
      y.normals[p] = (x.normals[p] + d.dc[p][0] * d1 + d.dc[p][1] * d2).normalized();
    }
    return y;
  }

  static bool Admissible(const State& x) {
    return std::all_of(x.terms.rad.begin(), x.terms.rad.end(),
                       [](double v) { return std::abs(v) <= kMaxAbsTermRad; });
  }

  // The information of the active terms with every plane marginalised (the Schur complement).
  static MatK Reduced(const Normal& h) {
    MatK a = h.htt;
    for (const PassBlock& pb : h.pass) {
      const Eigen::Matrix2d inv = pb.hcc.inverse();
      a.noalias() -= pb.htc * inv * pb.htc.transpose();
    }
    return a;
  }

 private:
  const std::vector<PassRows>& passes_;
  std::vector<int> active_;
};

// Per active term (in active order): its variance, its inflation by the other terms, and whether
// the passes separate it.
struct Observability {
  MatK covariance;
  std::vector<double> inflation;
  std::vector<bool> separable;
  bool all_separable = true;
};
Observability Analyse(const Normal& h, const PointingFitConfig& config) {
  const MatK a = Problem::Reduced(h);
  const int k = static_cast<int>(a.rows());
  Observability o;
  o.covariance = a.ldlt().solve(MatK::Identity(k, k));
  o.inflation.assign(k, kNaN);
  o.separable.assign(k, false);
  for (int j = 0; j < k; ++j) {
    const double var = o.covariance(j, j);
    const bool signature = a(j, j) > h.htt(j, j) / kMaxPlaneInflation && a(j, j) > 0.0;
    o.inflation[j] = var * a(j, j);
    o.separable[j] = signature && std::isfinite(var) && var > 0.0 &&
                     o.inflation[j] <= config.max_variance_inflation &&
                     std::sqrt(var) <= config.max_sigma_rad;
    o.all_separable = o.all_separable && o.separable[j];
  }
  return o;
}

std::vector<int> ActiveList(PointingTermSet set) {
  std::vector<int> out;
  for (int t = 0; t < kPointingTermCount; ++t)
    if (set.Has(static_cast<PointingTerm>(t))) out.push_back(t);
  return out;
}

struct FitRun {
  bool converged = false;
  State state;
  Normal normal;
  Observability obs;
  int iterations = 0;
};

// Fits `set` from `start` (held terms zeroed), holding unobservable terms (the last in term
// order first) until the rest separate. Returns the run and the terms it had to hold.
FitRun FitHolding(const std::vector<PassRows>& passes, PointingTermSet* set, const State& start,
                  const PointingFitConfig& config, PointingTermSet* held) {
  FitRun run;
  run.state = start;
  internal::LmOptions lm;
  lm.max_iterations = config.max_iterations;
  for (;;) {
    for (int t = 0; t < kPointingTermCount; ++t)
      if (!set->Has(static_cast<PointingTerm>(t))) run.state.terms.rad[t] = 0.0;
    const std::vector<int> active = ActiveList(*set);
    if (active.empty()) return run;
    const Problem problem(passes, active);
    // Hold what the start already shows inseparable, so the iteration never solves a singular
    // system; then fit, and check again at the solution.
    if (problem.Evaluate(run.state, &run.normal)) run.obs = Analyse(run.normal, config);
    if (run.obs.all_separable) {
      Delta gn, damped;
      run.converged =
          internal::MinimiseLevenbergMarquardtWith(
              lm,
              [&](const Normal& h, double lambda, Delta* d) { return problem.Solve(h, lambda, d); },
              &Problem::Predicted,
              [&](const State& s, Normal* h) { return problem.Evaluate(s, h); },
              [&](const State& s, const Delta& d) { return problem.Step(s, d); },
              &Problem::Admissible, &run.state, &run.normal, &gn, &damped,
              &run.iterations) == internal::LmOutcome::kConverged;
      if (!run.converged) return run;
      run.obs = Analyse(run.normal, config);
      if (run.obs.all_separable) return run;
    }
    int hold = -1;
    for (std::size_t j = 0; j < active.size(); ++j)
      if (!run.obs.separable[j]) hold = active[j];
    if (hold < 0) hold = active.back();  // the analysis failed as a whole
    set->Remove(static_cast<PointingTerm>(hold));
    held->Add(static_cast<PointingTerm>(hold));
    run.converged = false;
  }
}

std::vector<PassRows> PrepareRows(std::span<const std::span<const Sample>> passes,
                                  const PointingFitConfig& config, PointingFit* fit,
                                  std::vector<std::span<const Sample>>* used) {
  std::vector<PassRows> out;
  fit->pass_used.assign(passes.size(), false);
  // s_beta alone is any sensor's model (a declination may be negative); every other term is an
  // alt-az mount's, defined above the horizon.
  PointingTermSet modelled = config.terms;
  for (int t = 0; t < kPointingTermCount; ++t)
    if (config.candidates.Has(static_cast<PointingTerm>(t)))
      modelled.Add(static_cast<PointingTerm>(t));
  const bool alt_az = modelled.Count() > (modelled.Has(PointingTerm::kSBeta) ? 1 : 0);
  const double floor_rad = modelled.Has(PointingTerm::kRefraction)
                               ? config.min_refraction_elevation_rad
                               : (alt_az ? 0.0 : -kPi / 2.0);
  for (std::size_t p = 0; p < passes.size(); ++p) {
    PassRows pr;
    pr.rows.reserve(passes[p].size());
    pr.basis.reserve(passes[p].size());
    for (const Sample& s : passes[p]) {
      if (!(s.beta_rad > floor_rad && s.beta_rad < kPi / 2.0)) {
        ++fit->samples_left_out;
        continue;
      }
      pr.rows.push_back(internal::MakeRow(s, 0.0));
      pr.basis.push_back(internal::TermBasisAt(pr.rows.back().cb, pr.rows.back().sb));
    }
    if (static_cast<int>(pr.rows.size()) < config.min_samples_per_pass) {
      fit->samples_left_out += static_cast<std::int64_t>(pr.rows.size());
      continue;
    }
    fit->pass_used[p] = true;
    fit->samples_used += static_cast<std::int64_t>(pr.rows.size());
    used->push_back(passes[p]);
    out.push_back(std::move(pr));
  }
  fit->passes_used = static_cast<int>(out.size());
  return out;
}

void Report(const FitRun& run, PointingTermSet set, const PointingFitConfig& config,
            PointingFit* fit) {
  const std::vector<int> active = ActiveList(set);
  const int k = static_cast<int>(active.size());
  fit->terms = run.state.terms;
  const double z_crit = internal::NormalUpperQuantile(config.significance_false_alarm / 2.0);
  MatK corr(k, k);
  for (int i = 0; i < k; ++i) {
    for (int j = 0; j < k; ++j)
      corr(i, j) =
          run.obs.covariance(i, j) / std::sqrt(run.obs.covariance(i, i) * run.obs.covariance(j, j));
  }
  for (int j = 0; j < k; ++j) {
    PointingTermResult& r = fit->term[active[j]];
    r.state = TermState::kEstimated;
    r.value_rad = run.state.terms.rad[active[j]];
    r.sigma_rad = std::sqrt(run.obs.covariance(j, j));
    r.z = r.value_rad / r.sigma_rad;
    r.significant = std::abs(r.z) > z_crit;
    r.variance_inflation = run.obs.inflation[j];
    fit->estimated_order.push_back(static_cast<PointingTerm>(active[j]));
    for (int i = 0; i < k; ++i) {
      fit->covariance_rad2.push_back(run.obs.covariance(j, i));
      fit->correlation.push_back(corr(j, i));
    }
  }
  // Dynamic-size: GCC 12 warns spuriously on the fixed-capacity solver's members.
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Eigen::MatrixXd(corr),
                                                           Eigen::EigenvaluesOnly);
  const double largest = eig.eigenvalues().maxCoeff();
  for (int j = 0; j < k; ++j) fit->relative_eigenvalues.push_back(eig.eigenvalues()[j] / largest);
  for (const Vec3& n : run.state.normals) fit->normals.push_back({n[0], n[1], n[2]});
  fit->chi2 = run.normal.cost;
  fit->dof = fit->samples_used - k - 2 * static_cast<std::int64_t>(fit->passes_used);
}

}  // namespace

PointingFit FitPointingModel(std::span<const std::span<const Sample>> passes,
                             const PointingFitConfig& config) {
  PointingFit fit;
  std::vector<std::span<const Sample>> used;
  const std::vector<PassRows> rows = PrepareRows(passes, config, &fit, &used);
  if (rows.empty()) {
    fit.reason = "no pass has enough samples above the horizon";
    return fit;
  }
  State start;
  for (const std::span<const Sample> p : used)
    start.normals.push_back(AlgebraicPlaneNormal(p, 0.0));

  PointingTermSet set = config.terms, held;
  FitRun run = FitHolding(rows, &set, start, config, &held);
  int iterations = run.iterations;
  if (set.Count() > 0 && run.converged) {
    // Forward selection: the candidate whose addition drops chi2 most, while that drop passes the
    // likelihood-ratio test.
    const double q = internal::ChiSquareUpperQuantile(1, config.selection_false_alarm);
    PointingTermSet open = config.candidates;
    for (int t = 0; t < kPointingTermCount; ++t) {
      const auto term = static_cast<PointingTerm>(t);
      if (set.Has(term) || held.Has(term)) open.Remove(term);
    }
    for (;;) {
      int best = -1;
      FitRun best_run;
      PointingTermSet best_set;
      for (int t = 0; t < kPointingTermCount; ++t) {
        const auto term = static_cast<PointingTerm>(t);
        if (!open.Has(term)) continue;
        PointingTermSet trial_set = set, trial_held;
        trial_set.Add(term);
        FitRun trial = FitHolding(rows, &trial_set, run.state, config, &trial_held);
        iterations += trial.iterations;
        if (!trial.converged || trial_held.bits() != 0) {
          fit.term[t].state = TermState::kHeldUnobservable;
          continue;
        }
        const double drop = run.normal.cost - trial.normal.cost;
        fit.term[t].selection_chi2_drop = drop;
        fit.term[t].state = TermState::kHeldNotSignificant;
        if (drop > q && (best < 0 || drop > fit.term[best].selection_chi2_drop)) {
          best = t;
          best_run = std::move(trial);
          best_set = trial_set;
        }
      }
      if (best < 0) break;
      run = std::move(best_run);
      set = best_set;
      open.Remove(static_cast<PointingTerm>(best));
    }
  }
  for (int t = 0; t < kPointingTermCount; ++t)
    if (held.Has(static_cast<PointingTerm>(t))) fit.term[t].state = TermState::kHeldUnobservable;

  if (set.Count() == 0) {
    fit.status = PointingFitStatus::kUnobservable;
    fit.reason = "the passes separate none of the configured terms from their planes";
    return fit;
  }
  if (!run.converged) {
    fit.status = PointingFitStatus::kFitDiverged;
    fit.reason = "the pointing-model fit did not converge";
    return fit;
  }
  Report(run, set, config, &fit);
  fit.iterations = iterations;
  fit.chi2_threshold = fit.dof > 0
                           ? internal::ChiSquareUpperQuantile(
                                 static_cast<int>(std::min<std::int64_t>(fit.dof, 2'000'000'000)),
                                 config.misfit_false_alarm)
                           : kNaN;
  if (fit.dof > 0 && fit.chi2 > fit.chi2_threshold) {
    fit.status = PointingFitStatus::kMisfit;
    fit.reason = "the residuals exceed the noise: a term the model lacks, or a pass not planar";
  } else {
    fit.status = PointingFitStatus::kOk;
  }
  return fit;
}

}  // namespace goniobias::core
