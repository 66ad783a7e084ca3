// The accuracy grid's pass cells (accuracy_grid_legs.h).
#include "accuracy_grid_legs.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "goniobias/core/fit.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/synthetic.h"
#include "goniobias/core/synthetic_leg.h"

namespace goniobias::bench {

namespace {

using namespace goniobias::core;  // NOLINT(google-build-using-namespace): a program's helper

constexpr double kHeightM = 3'000.0;
constexpr double kSpeedMps = 200.0;
constexpr double kDurationS = 300.0;
constexpr double kSigmaRad = 4.0 * kArcsecToRad;
constexpr double kSBetaRad = 120.0 * kArcsecToRad;
constexpr double kSAlphaRad = 30.0 * kArcsecToRad;

// One trial's samples, and (with_crlb) the raw samples' CRLB at the truth.
std::vector<Sample> MakeCellPass(const LegCell& c, std::mt19937_64& rng, double* crlb_rad) {
  const std::int64_t dt_ns = 1'000'000'000LL / c.rate_hz;
  const double heading_rad = std::uniform_real_distribution<double>(-kPi, kPi)(rng);
  if (c.peak_elevation_deg > 0.0) {
    StraightLegSpec spec =
        PeakingLeg(c.peak_elevation_deg * kDegToRad, kHeightM, heading_rad, kSpeedMps, kDurationS);
    spec.s_beta_rad = kSBetaRad;
    spec.s_alpha_rad = kSAlphaRad;
    spec.sigma_beta_rad = spec.sigma_alpha_rad = kSigmaRad;
    spec.dt_ns = dt_ns;
    if (crlb_rad != nullptr) {
      StraightLegSpec clean = spec;
      clean.add_noise = false;
      const std::array<double, 3> n = StraightLegNormal(spec);
      *crlb_rad = CrlbSigmaSBetaRad(MakeStraightLeg(clean, rng), kSBetaRad,
                                    Eigen::Vector3d(n[0], n[1], n[2]));
    }
    return MakeStraightLeg(spec, rng);
  }
  TrackSpec spec;
  spec.inclination_rad = 55.0 * kDegToRad;
  spec.node_rad = heading_rad;
  spec.arc_rad = 100.0 * kDegToRad;
  spec.n_samples = static_cast<int>(kDurationS) * c.rate_hz + 1;
  spec.dt_ns = dt_ns;
  spec.s_beta_rad = kSBetaRad;
  spec.s_alpha_rad = kSAlphaRad;
  spec.sigma_beta_rad = spec.sigma_alpha_rad = kSigmaRad;
  if (crlb_rad != nullptr) {
    TrackSpec clean = spec;
    clean.add_noise = false;
    *crlb_rad = CrlbSigmaSBetaRad(MakeTrack(clean, rng), kSBetaRad,
                                  PlaneNormalFromAngles(spec.inclination_rad, spec.node_rad));
  }
  return MakeTrack(spec, rng);
}

void RunLegCell(LegCell& c, int trials, unsigned seed) {
  std::mt19937_64 rng(seed);
  double crlb_rad = kNaN;
  MakeCellPass(c, rng, &crlb_rad);  // the bound does not depend on the heading
  c.crlb_arcsec = crlb_rad * kRadToArcsec;
  PassConfig config;
  config.max_pass_bins = c.max_pass_bins;
  double sum_z = 0.0, sum_z2 = 0.0;
  for (int t = 0; t < trials; ++t) {
    const std::vector<Sample> samples = MakeCellPass(c, rng, nullptr);
    for (const PassEstimate& p : EstimatePasses(samples, config)) {
      ++c.trials;
      c.max_bin_size = std::max(c.max_bin_size, p.bin_size);
      const BiasEstimate& e = p.estimate;
      if (!std::isfinite(e.s_beta_rad) || !(e.sigma_s_beta_rad > 0.0)) continue;
      ++c.finite;
      c.ok += e.status == EstimateStatus::kOk;
      const double z = (e.s_beta_rad - kSBetaRad) / e.sigma_s_beta_rad;
      sum_z += z;
      sum_z2 += z * z;
      // A pass that is not ok carries a widened sigma on purpose (a non_planar false alarm).
      if (e.status == EstimateStatus::kOk) {
        c.max_sigma_over_crlb = std::max(c.max_sigma_over_crlb, e.sigma_s_beta_rad / crlb_rad);
      }
    }
  }
  if (c.finite > 0) {
    c.mean_z = sum_z / c.finite;
    c.rms_z = std::sqrt(sum_z2 / c.finite);
  }
}

}  // namespace

std::vector<LegCell> RunLegCells(int trials, unsigned seed) {
  std::vector<LegCell> cells;
  for (double peak : {89.5, 87.0, 80.0, 70.0, 20.0, 0.0}) {
    for (const auto& [rate, bins] :
         {std::pair{10, std::size_t{8192}}, std::pair{10, std::size_t{512}},
          std::pair{100, std::size_t{512}}}) {
      LegCell c;
      c.peak_elevation_deg = peak;
      c.rate_hz = rate;
      c.max_pass_bins = bins;
      cells.push_back(c);
    }
  }
  unsigned cell_seed = seed;
  for (LegCell& c : cells) RunLegCell(c, trials, cell_seed++);
  return cells;
}

void WriteLegCellsJson(std::FILE* f, const std::vector<LegCell>& cells) {
  const char* separator = "[";
  for (const LegCell& c : cells) {
    std::fprintf(f,
                 "%s\n    {\"peak_elevation_deg\": %g, \"rate_hz\": %d, \"max_pass_bins\": %zu, "
                 "\"passes\": %d, \"finite\": %d, \"ok\": %d, \"max_bin_size\": %d, "
                 "\"crlb_sigma_arcsec\": %.6g, \"mean_z\": %.4f, \"rms_z\": %.4f, "
                 "\"max_sigma_over_crlb\": %.4f}",
                 separator, c.peak_elevation_deg, c.rate_hz, c.max_pass_bins, c.trials, c.finite,
                 c.ok, c.max_bin_size, c.crlb_arcsec, c.mean_z, c.rms_z, c.max_sigma_over_crlb);
    separator = ",";
  }
  std::fprintf(f, "\n  ]");
}

void WriteLegCellsMarkdown(std::FILE* f, const std::vector<LegCell>& cells, int trials,
                           unsigned seed) {
  std::fprintf(f,
               "\n### Passes near the zenith, binned (%d trials per cell, seed %u)\n\n"
               "Straight legs at 3 km height and 200 m/s peaking at the given elevation, and an "
               "orbit-like arc (55 deg plane, 100 deg), 300 s, 4\" noise, S_beta +120\", random "
               "heading; each estimated as one pass (`EstimatePasses`). z over every finite "
               "estimate (any status); sigma / CRLB against the raw samples' bound.\n\n",
               trials, seed);
  std::fprintf(f,
               "| geometry | rate Hz | max_pass_bins | largest bin | sqrt(CRLB) \" | ok | mean z "
               "| rms z | max sigma/CRLB of ok passes |\n|---|---|---|---|---|---|---|---|---|\n");
  for (const LegCell& c : cells) {
    char geometry[48];
    if (c.peak_elevation_deg > 0.0) {
      std::snprintf(geometry, sizeof geometry, "leg peaking at %g deg", c.peak_elevation_deg);
    } else {
      std::snprintf(geometry, sizeof geometry, "orbit, 55 deg plane");
    }
    char ratio[16] = "-";  // no ok pass (weak_geometry: the plane is within 2 deg of vertical)
    if (c.ok > 0) std::snprintf(ratio, sizeof ratio, "%.3f", c.max_sigma_over_crlb);
    std::fprintf(f, "| %s | %d | %zu | %d | %.3f | %d / %d | %+.3f | %.3f | %s |\n", geometry,
                 c.rate_hz, c.max_pass_bins, c.max_bin_size, c.crlb_arcsec, c.ok, c.trials,
                 c.mean_z, c.rms_z, ratio);
  }
}

}  // namespace goniobias::bench
