// Accuracy of the estimators, measured by Monte Carlo over a grid of geometries and noises
// and the detection rates of the model-validity checks over amplitudes of
// non-planar motion. A program, not a test: it writes JSON and a Markdown table.
//
//   accuracy_grid OUT_DIR [--quick] [--trials N] [--seed S] [--leg-trials N] [--legs-only]
//
// Per cell: sqrt(CRLB) (fit.h), the ML fit's RMSE / sqrt(CRLB) and NEES (mean of (error / reported
// sigma)^2 with the pipeline's reported sigma), and the same for the paper's triple method
// (window.h). Cells whose sqrt(CRLB) exceeds a tenth of the prior bound are marked "weak" and
// excluded from the pass/fail summary (the bound is then no guide: the prior truncates).
// Then the pass cells (accuracy_grid_legs.h): straight legs near the zenith and low, and an orbit,
// estimated as passes unbinned and binned; --legs-only runs only those (accuracy_grid_legs.json
// and .md in OUT_DIR).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "accuracy_grid_legs.h"
#include "goniobias/core/estimator.h"
#include "goniobias/core/fit.h"
#include "goniobias/core/synthetic.h"
#include "goniobias/core/synthetic_nonplanar.h"

namespace {

using namespace goniobias::core;  // NOLINT(google-build-using-namespace): a program, not a header

// Acceptance bounds of the fit against the Cramer-Rao bound.
constexpr double kMaxRmseRatio = 1.10;
constexpr double kMinNees = 0.8;
constexpr double kMaxNees = 1.25;
constexpr double kEligibleCrlbFractionOfPrior = 0.1;

struct Cell {
  double inclination_deg, arc_deg;
  int n;
  double sigma_beta_arcsec, sigma_alpha_arcsec;
  // results
  double crlb_arcsec = 0;
  double fit_rmse_arcsec = 0, fit_ratio = 0, fit_nees = 0;
  double triple_rmse_arcsec = 0, triple_ratio = 0, triple_nees = 0;
  int trials = 0, failures = 0, flagged = 0;
  bool eligible = false;
};

void RunCell(Cell& c, int trials, unsigned seed) {
  TrackSpec spec;
  spec.inclination_rad = c.inclination_deg * kDegToRad;
  spec.node_rad = 20.0 * kDegToRad;
  spec.arc_rad = c.arc_deg * kDegToRad;
  spec.n_samples = c.n;
  spec.s_beta_rad = 0.3 * kDegToRad;
  spec.s_alpha_rad = 1.0 * kDegToRad;
  spec.sigma_beta_rad = c.sigma_beta_arcsec * kArcsecToRad;
  spec.sigma_alpha_rad = c.sigma_alpha_arcsec * kArcsecToRad;
  PassGeometry g{spec.inclination_rad, spec.node_rad,       spec.phase_start_rad, spec.arc_rad,
                 spec.n_samples,       spec.sigma_beta_rad, spec.sigma_alpha_rad};
  const double crlb = CrlbSigmaSBetaRad(g);
  c.crlb_arcsec = crlb * kRadToArcsec;
  const EstimatorOptions options;
  c.eligible = crlb < kEligibleCrlbFractionOfPrior * options.window.max_abs_bias_rad;
  std::mt19937_64 rng(seed);
  double fe2 = 0, fn = 0, te2 = 0, tn = 0;
  int ok = 0;
  for (int t = 0; t < trials; ++t) {
    const auto samples = MakeTrack(spec, rng);
    const BiasEstimate e = EstimateBias(samples, options);
    if (!HasEstimate(e.status) || e.method != EstimateMethod::kFit) {
      ++c.failures;
      continue;
    }
    ++ok;
    c.flagged += e.status == EstimateStatus::kNonPlanar || e.status == EstimateStatus::kSegmented ||
                 e.status == EstimateStatus::kModelSensitive;
    const double fe = e.s_beta_rad - spec.s_beta_rad;
    const double te = e.triple_s_beta_rad - spec.s_beta_rad;
    fe2 += fe * fe;
    fn += (fe / e.sigma_s_beta_rad) * (fe / e.sigma_s_beta_rad);
    te2 += te * te;
    tn += (te / e.triple_sigma_s_beta_rad) * (te / e.triple_sigma_s_beta_rad);
  }
  c.trials = ok;
  const double n = std::max(1, ok);
  c.fit_rmse_arcsec = std::sqrt(fe2 / n) * kRadToArcsec;
  c.fit_ratio = c.fit_rmse_arcsec / c.crlb_arcsec;
  c.fit_nees = fn / n;
  c.triple_rmse_arcsec = std::sqrt(te2 / n) * kRadToArcsec;
  c.triple_ratio = c.triple_rmse_arcsec / c.crlb_arcsec;
  c.triple_nees = tn / n;
}

bool Pass(const Cell& c) {
  return c.failures == 0 && c.fit_ratio <= kMaxRmseRatio && c.fit_nees >= kMinNees &&
         c.fit_nees <= kMaxNees;
}

// --- validity sweep ---
struct ValidityRow {
  std::string scenario;
  double amplitude_arcsec;
  int trials = 0, confidently_wrong = 0, flagged = 0, segmented = 0, covered = 0, violations = 0;
};

ValidityRow RunValidity(const std::string& name, NonPlanarSpec spec, double amplitude_arcsec,
                        int trials, unsigned seed, const EstimatorOptions& options) {
  ValidityRow row{name, amplitude_arcsec};
  std::mt19937_64 rng(seed);
  FitWorkspace ws;
  for (int t = 0; t < trials; ++t) {
    const auto samples = MakeNonPlanarTrack(spec, rng);
    const BiasEstimate e = EstimateBias(samples, options);
    if (!HasEstimate(e.status)) continue;
    ++row.trials;
    auto whole = FitPlane(samples, e.triple_s_beta_rad,
                          AlgebraicPlaneNormal(samples, e.triple_s_beta_rad), FitOptions{}, ws);
    if (whole && std::abs(whole->s_beta_rad - spec.base.s_beta_rad) > 4 * whole->sigma_s_beta_rad)
      ++row.confidently_wrong;
    const bool flagged = e.status == EstimateStatus::kNonPlanar ||
                         e.status == EstimateStatus::kSegmented ||
                         e.status == EstimateStatus::kModelSensitive;
    const bool covered = std::abs(e.s_beta_rad - spec.base.s_beta_rad) <= 4.0 * e.sigma_s_beta_rad;
    row.flagged += flagged;
    row.segmented += e.status == EstimateStatus::kSegmented;
    row.covered += covered;
    row.violations += !flagged && !covered;
  }
  return row;
}

TrackSpec ValidityBase(double theta_deg, double arc_deg, int n) {
  TrackSpec b;
  b.inclination_rad = theta_deg * kDegToRad;
  b.node_rad = 20.0 * kDegToRad;
  b.arc_rad = arc_deg * kDegToRad;
  b.n_samples = n;
  b.s_beta_rad = 0.2 * kDegToRad;
  b.s_alpha_rad = -0.5 * kDegToRad;
  b.sigma_beta_rad = b.sigma_alpha_rad = 10.0 * kArcsecToRad;
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: %s OUT_DIR [--quick] [--trials N] [--seed S] [--leg-trials N] "
                 "[--legs-only]\n",
                 argv[0]);
    return 2;
  }
  const std::string out_dir = argv[1];
  bool quick = false;
  int trials = 2000;
  int leg_trials = 300;
  bool legs_only = false;
  unsigned seed = 20261214;
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0)
      quick = true;
    else if (std::strcmp(argv[i], "--trials") == 0 && i + 1 < argc)
      trials = std::atoi(argv[++i]);
    else if (std::strcmp(argv[i], "--leg-trials") == 0 && i + 1 < argc)
      leg_trials = std::atoi(argv[++i]);
    else if (std::strcmp(argv[i], "--legs-only") == 0)
      legs_only = true;
    else if (std::strcmp(argv[i], "--seed") == 0 && i + 1 < argc)
      seed = static_cast<unsigned>(std::strtoul(argv[++i], nullptr, 10));
    else {
      std::fprintf(stderr, "unknown argument %s\n", argv[i]);
      return 2;
    }
  }
  if (quick && trials == 2000) trials = 60;
  if (quick && leg_trials == 300) leg_trials = 4;
  if (legs_only) {
    const std::vector<goniobias::bench::LegCell> legs =
        goniobias::bench::RunLegCells(leg_trials, seed);
    for (const char* ext : {"json", "md"}) {
      const std::string path = out_dir + "/accuracy_grid_legs." + ext;
      FILE* f = std::fopen(path.c_str(), "w");
      if (f == nullptr) {
        std::fprintf(stderr, "cannot write %s\n", path.c_str());
        return 1;
      }
      if (ext[0] == 'j') {
        std::fprintf(f, "{\n  \"legs\": ");
        goniobias::bench::WriteLegCellsJson(f, legs);
        std::fprintf(f, "\n}\n");
      } else {
        goniobias::bench::WriteLegCellsMarkdown(f, legs, leg_trials, seed);
      }
      std::fclose(f);
    }
    std::printf("legs: %zu cells x %d trials; wrote %s/accuracy_grid_legs.{json,md}\n", legs.size(),
                leg_trials, out_dir.c_str());
    return 0;
  }

  std::vector<double> incl = {10, 30, 50, 70}, arcs = {20, 60, 120}, sigmas = {1, 10, 60},
                      alpha_over_beta = {1.0 / 3.0, 1.0, 3.0};
  std::vector<int> ns = {50, 200, 500};
  if (quick) {
    incl = {10, 50};
    arcs = {20, 120};
    ns = {200};
    sigmas = {10};
    alpha_over_beta = {1.0, 3.0};
  }
  std::vector<Cell> cells;
  for (double th : incl)
    for (double arc : arcs)
      for (int n : ns)
        for (double s : sigmas)
          for (double r : alpha_over_beta) cells.push_back(Cell{th, arc, n, s, s * r});

  const auto t0 = std::chrono::steady_clock::now();
  unsigned cell_seed = seed;
  for (Cell& c : cells) RunCell(c, trials, cell_seed++);
  const double grid_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::vector<goniobias::bench::LegCell> legs =
      goniobias::bench::RunLegCells(leg_trials, seed);

  // Validity sweep: amplitudes from undetectable to obvious.
  const int vtrials = quick ? 40 : 400;
  std::vector<ValidityRow> vrows;
  const EstimatorOptions defaults;
  for (double a : quick ? std::vector<double>{60, 300} : std::vector<double>{30, 60, 120, 300}) {
    NonPlanarSpec s;
    s.base = ValidityBase(40, 120, 300);
    s.node_turn_rad = a * kArcsecToRad;
    vrows.push_back(
        RunValidity("node turn (40 deg, 120 deg arc, N 300)", s, a, vtrials, seed + 1, defaults));
  }
  for (double a : quick ? std::vector<double>{60} : std::vector<double>{15, 60, 180}) {
    NonPlanarSpec s;
    s.base = ValidityBase(30, 60, 200);
    s.inclination_turn_rad = a * kArcsecToRad;
    vrows.push_back(
        RunValidity("theta turn (30 deg, 60 deg arc, N 200)", s, a, vtrials, seed + 2, defaults));
    EstimatorOptions prior;
    prior.plane_turn_prior_rad = a * kArcsecToRad;
    vrows.push_back(
        RunValidity("theta turn, plane_turn_prior = turn", s, a, vtrials, seed + 2, prior));
  }
  for (double a : quick ? std::vector<double>{40} : std::vector<double>{10, 20, 40}) {
    NonPlanarSpec s;
    s.base = ValidityBase(35, 90, 250);
    s.wobble_amplitude_rad = a * kArcsecToRad;
    s.wobble_cycles = 0.75;
    vrows.push_back(RunValidity("wobble 0.75 cycle (35 deg, 90 deg arc, N 250)", s, a, vtrials,
                                seed + 3, defaults));
  }
  for (double a : quick ? std::vector<double>{1080} : std::vector<double>{120, 360, 1080}) {
    NonPlanarSpec s;
    s.base = ValidityBase(45, 80, 240);
    s.manoeuvre_fraction = 0.5;
    s.manoeuvre_turn_rad = a * kArcsecToRad;
    vrows.push_back(RunValidity("manoeuvre at 50 % (45 deg, 80 deg arc, N 240)", s, a, vtrials,
                                seed + 4, defaults));
  }
  {  // planar control: the false-alarm rate
    NonPlanarSpec s;
    s.base = ValidityBase(40, 90, 250);
    vrows.push_back(
        RunValidity("planar control (false alarms)", s, 0, quick ? 200 : 4000, seed + 5, defaults));
  }

  // --- summaries ---
  double worst_ratio = 0, min_nees = 1e9, max_nees = 0, worst_triple_ratio = 0;
  const Cell* worst = nullptr;
  int eligible = 0, passed = 0;
  for (const Cell& c : cells) {
    if (!c.eligible) continue;
    ++eligible;
    passed += Pass(c);
    if (c.fit_ratio > worst_ratio) {
      worst_ratio = c.fit_ratio;
      worst = &c;
    }
    min_nees = std::min(min_nees, c.fit_nees);
    max_nees = std::max(max_nees, c.fit_nees);
    worst_triple_ratio = std::max(worst_triple_ratio, c.triple_ratio);
  }

  // JSON
  const std::string json_path = out_dir + "/accuracy_grid.json";
  FILE* jf = std::fopen(json_path.c_str(), "w");
  if (jf == nullptr) {
    std::fprintf(stderr, "cannot write %s\n", json_path.c_str());
    return 1;
  }
  std::fprintf(jf, "{\n  \"trials_per_cell\": %d,\n  \"seed\": %u,\n  \"quick\": %s,\n", trials,
               seed, quick ? "true" : "false");
  std::fprintf(
      jf,
      "  \"summary\": {\"eligible_cells\": %d, \"passed_cells\": %d, "
      "\"worst_fit_rmse_over_crlb\": %.4f, \"fit_nees_min\": %.4f, \"fit_nees_max\": %.4f, "
      "\"worst_triple_rmse_over_crlb\": %.4f, \"grid_seconds\": %.1f},\n",
      eligible, passed, worst_ratio, min_nees, max_nees, worst_triple_ratio, grid_s);
  std::fprintf(jf, "  \"cells\": [\n");
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const Cell& c = cells[i];
    std::fprintf(
        jf,
        "    {\"inclination_deg\": %g, \"arc_deg\": %g, \"n_samples\": %d, "
        "\"sigma_beta_arcsec\": %g, \"sigma_alpha_arcsec\": %.4g, \"crlb_sigma_arcsec\": %.6g, "
        "\"eligible\": %s, \"trials\": %d, \"failures\": %d, \"flagged\": %d, "
        "\"fit_rmse_arcsec\": %.6g, \"fit_rmse_over_crlb\": %.4f, \"fit_nees\": %.4f, "
        "\"triple_rmse_arcsec\": %.6g, \"triple_rmse_over_crlb\": %.4f, \"triple_nees\": %.4f}%s\n",
        c.inclination_deg, c.arc_deg, c.n, c.sigma_beta_arcsec, c.sigma_alpha_arcsec, c.crlb_arcsec,
        c.eligible ? "true" : "false", c.trials, c.failures, c.flagged, c.fit_rmse_arcsec,
        c.fit_ratio, c.fit_nees, c.triple_rmse_arcsec, c.triple_ratio, c.triple_nees,
        i + 1 < cells.size() ? "," : "");
  }
  std::fprintf(jf, "  ],\n  \"legs\": ");
  goniobias::bench::WriteLegCellsJson(jf, legs);
  std::fprintf(jf, ",\n  \"validity\": [\n");
  for (std::size_t i = 0; i < vrows.size(); ++i) {
    const ValidityRow& v = vrows[i];
    std::fprintf(jf,
                 "    {\"scenario\": \"%s\", \"amplitude_arcsec\": %g, \"trials\": %d, "
                 "\"planar_confidently_wrong\": %d, \"flagged\": %d, \"segmented\": %d, "
                 "\"covered_4sigma\": %d, \"violations\": %d}%s\n",
                 v.scenario.c_str(), v.amplitude_arcsec, v.trials, v.confidently_wrong, v.flagged,
                 v.segmented, v.covered, v.violations, i + 1 < vrows.size() ? "," : "");
  }
  std::fprintf(jf, "  ]\n}\n");
  std::fclose(jf);

  // Markdown
  const std::string md_path = out_dir + "/accuracy_grid.md";
  FILE* mf = std::fopen(md_path.c_str(), "w");
  if (mf == nullptr) {
    std::fprintf(stderr, "cannot write %s\n", md_path.c_str());
    return 1;
  }
  std::fprintf(
      mf,
      "Trials per cell: %d, seed %u%s. Eligible cells (sqrt(CRLB) < %.0f\" = a tenth "
      "of the prior bound): %d, passing (fit RMSE/sqrt(CRLB) <= %.2f, %.2f <= NEES <= %.2f, "
      "no failure): %d.\n\n",
      trials, seed, quick ? " (--quick)" : "",
      kEligibleCrlbFractionOfPrior * EstimatorOptions{}.window.max_abs_bias_rad * kRadToArcsec,
      eligible, kMaxRmseRatio, kMinNees, kMaxNees, passed);
  if (worst != nullptr) {
    std::fprintf(mf,
                 "Worst eligible cell: fit RMSE/sqrt(CRLB) = %.3f (theta %g deg, arc %g deg, N %d, "
                 "sigma_beta %g\", sigma_alpha %.3g\"); fit NEES range %.3f-%.3f; worst triple "
                 "RMSE/sqrt(CRLB) = %.3f.\n\n",
                 worst_ratio, worst->inclination_deg, worst->arc_deg, worst->n,
                 worst->sigma_beta_arcsec, worst->sigma_alpha_arcsec, min_nees, max_nees,
                 worst_triple_ratio);
  }
  std::fprintf(mf,
               "| theta deg | arc deg | N | sigma_beta \" | sigma_alpha \" | sqrt(CRLB) \" | "
               "fit RMSE \" | fit RMSE/CRLB | fit NEES | triple RMSE \" | triple RMSE/CRLB | "
               "triple NEES | flagged | ok |\n");
  std::fprintf(mf, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Cell& c : cells) {
    std::fprintf(
        mf,
        "| %g | %g | %d | %g | %.3g | %.4g | %.4g | %.3f | %.3f | %.4g | %.3f | %.3f | %d | %s |\n",
        c.inclination_deg, c.arc_deg, c.n, c.sigma_beta_arcsec, c.sigma_alpha_arcsec, c.crlb_arcsec,
        c.fit_rmse_arcsec, c.fit_ratio, c.fit_nees, c.triple_rmse_arcsec, c.triple_ratio,
        c.triple_nees, c.flagged, !c.eligible ? "weak" : (Pass(c) ? "yes" : "**NO**"));
  }
  std::fprintf(mf, "\n### Validity checks on non-planar motion (sigma 10\", default options)\n\n");
  std::fprintf(
      mf,
      "\"Confidently wrong\": the one-plane fit of the whole window is off by more than 4 of "
      "its sigmas. \"Violation\": not flagged and |error| > 4 reported sigma.\n\n");
  std::fprintf(
      mf,
      "| scenario | amplitude \" | trials | planar fit confidently wrong | flagged | "
      "segmented | \\|err\\| <= 4 sigma | violations |\n|---|---|---|---|---|---|---|---|\n");
  for (const ValidityRow& v : vrows) {
    const double t = std::max(1, v.trials);
    std::fprintf(mf, "| %s | %g | %d | %.1f %% | %.1f %% | %.1f %% | %.1f %% | %d (%.1f %%) |\n",
                 v.scenario.c_str(), v.amplitude_arcsec, v.trials, 100 * v.confidently_wrong / t,
                 100 * v.flagged / t, 100 * v.segmented / t, 100 * v.covered / t, v.violations,
                 100 * v.violations / t);
  }
  goniobias::bench::WriteLegCellsMarkdown(mf, legs, leg_trials, seed);
  std::fclose(mf);
  std::printf(
      "grid: %zu cells x %d trials in %.1f s; eligible %d, passed %d; worst fit RMSE/CRLB "
      "%.3f; fit NEES %.3f-%.3f; worst triple RMSE/CRLB %.3f\nwrote %s and %s\n",
      cells.size(), trials, grid_s, eligible, passed, worst_ratio, min_nees, max_nees,
      worst_triple_ratio, json_path.c_str(), md_path.c_str());
  // --quick has too few trials to judge the bounds (NEES sampling error ~20 %): smoke only.
  return quick || passed == eligible ? 0 : 1;
}
