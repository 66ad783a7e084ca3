// Pass bins at a station's geometry: straight legs that pass close to the zenith, where the
// azimuth turns fast and a mean taken in angle space leaves the great circle; low legs; orbits.
// The binned pass estimate must be unbiased with an honest sigma at the raw samples' bound, at
// bin sizes 1 to 64, and the manoeuvre scan must not split a straight leg at any elevation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/fit.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/synthetic.h"
#include "goniobias/core/synthetic_leg.h"

namespace goniobias::core {
namespace {

constexpr double kHeightM = 3'000.0;
constexpr double kSpeedMps = 200.0;
constexpr double kDurationS = 300.0;  // 3,001 samples at 10 Hz, 30,001 at 100 Hz

// A bin size is what a rate and a buffer make of a 300 s pass: at 10 Hz, 4,096 bins hold every
// sample and 512 (the live service's default) bins of up to 8; at 100 Hz, 2,048 bins of up to
// 16-32 and 512 bins of up to 64.
struct Binning {
  int rate_hz;
  std::size_t max_pass_bins;
};
constexpr Binning kBinnings[] = {{10, 4096}, {10, 512}, {100, 2048}, {100, 512}};

// One geometry of the grid: a straight leg peaking at `peak_deg` (0: an orbit-like great-circle
// arc from synthetic.h instead).
struct Geometry {
  const char* name;
  double peak_deg;
};

struct Truth {
  std::vector<Sample> samples;
  double crlb_rad;  // of the raw samples, at the truth
};

// The CRLB does not depend on the heading (a rotation about the vertical, as S_alpha is), so
// callers that draw many passes of one geometry ask for it once (with_crlb; NaN otherwise).
Truth MakePass(const Geometry& g, double s_beta_rad, bool noise, int rate_hz, std::mt19937_64& rng,
               bool with_crlb = true) {
  const std::int64_t dt_ns = 1'000'000'000LL / rate_hz;
  std::uniform_real_distribution<double> heading(-kPi, kPi);
  Truth out;
  out.crlb_rad = kNaN;
  if (g.peak_deg > 0.0) {
    StraightLegSpec spec =
        PeakingLeg(g.peak_deg * kDegToRad, kHeightM, heading(rng), kSpeedMps, kDurationS);
    spec.s_beta_rad = s_beta_rad;
    spec.s_alpha_rad = 30.0 * kArcsecToRad;
    spec.add_noise = noise;
    spec.dt_ns = dt_ns;
    out.samples = MakeStraightLeg(spec, rng);
    if (with_crlb) {
      StraightLegSpec clean = spec;
      clean.add_noise = false;
      const auto n = StraightLegNormal(spec);
      out.crlb_rad = CrlbSigmaSBetaRad(MakeStraightLeg(clean, rng), s_beta_rad,
                                       Eigen::Vector3d(n[0], n[1], n[2]));
    }
  } else {  // a satellite pass on a 55 deg plane, 100 deg of arc
    TrackSpec spec;
    spec.inclination_rad = 55.0 * kDegToRad;
    spec.node_rad = heading(rng);
    spec.arc_rad = 100.0 * kDegToRad;
    spec.n_samples = static_cast<int>(kDurationS) * rate_hz + 1;
    spec.dt_ns = dt_ns;
    spec.s_beta_rad = s_beta_rad;
    spec.sigma_beta_rad = spec.sigma_alpha_rad = 4.0 * kArcsecToRad;
    spec.add_noise = noise;
    out.samples = MakeTrack(spec, rng);
    if (with_crlb) {
      TrackSpec clean = spec;
      clean.add_noise = false;
      out.crlb_rad = CrlbSigmaSBetaRad(MakeTrack(clean, rng), s_beta_rad,
                                       PlaneNormalFromAngles(spec.inclination_rad, spec.node_rad));
    }
  }
  return out;
}

PassConfig Binned(std::size_t max_pass_bins) {
  PassConfig c;
  c.max_pass_bins = max_pass_bins;
  return c;
}

// The pass estimates of one pass fed to a tracker.
std::vector<PassEstimate> Track(const std::vector<Sample>& samples, const PassConfig& config) {
  PassTracker sut(config);
  std::vector<PassEstimate> out;
  for (const Sample& s : samples) sut.Add(s, &out);
  sut.Close(PassEnd::kOpen, &out);
  return out;
}

// The largest number of raw samples any bin of the pass stood for.
int LargestBin(const PassEstimate& p) { return p.bin_size; }

// Without noise the bins of a leg that passes 0.5-20 deg from the zenith give back the bias at
// every bin size to a tenth of the raw samples' bound (the Monte Carlo's budget for |mean z|): a
// bin's direction stays on the great circle; what is left is the second-order bend of the bias
// shift over a bin's extent (internal/pass_bins.h). (A bin
// averaged in angle space lies off the circle by up to arcminutes near the top.) Legs closer to
// the zenith lie on nearly vertical planes, where S_beta is barely observable (weak_geometry):
// their estimate must still come back, to the same fraction of its far larger bound.
TEST(PassBinning, NoiseFreeNearZenithLegsGiveTheBiasBackAtEveryBinSize) {
  std::mt19937_64 rng(41);
  for (const double s_arcsec : {120.0, -120.0}) {
    for (const double peak_deg : {89.5, 87.0, 85.0, 70.0}) {
      for (const Binning& b : kBinnings) {
        const Truth t = MakePass({"leg", peak_deg}, s_arcsec * kArcsecToRad, false, b.rate_hz, rng);
        const auto passes = Track(t.samples, Binned(b.max_pass_bins));
        const std::string what = "S " + std::to_string(s_arcsec) + " peak " +
                                 std::to_string(peak_deg) + " " + std::to_string(b.rate_hz) +
                                 " Hz, " + std::to_string(b.max_pass_bins) + " bins";
        ASSERT_EQ(passes.size(), 1u) << what;
        const BiasEstimate& e = passes[0].estimate;
        ASSERT_TRUE(HasEstimate(e.status)) << e.reason << " " << what;
        const double err_rad = e.s_beta_rad - s_arcsec * kArcsecToRad;
        EXPECT_LT(std::abs(err_rad), 0.1 * t.crlb_rad)
            << what << ": bin size " << LargestBin(passes[0]) << ", error "
            << err_rad * kRadToArcsec << " arcsec";
      }
    }
  }
}

// The grid of the claim: legs peaking at 70-89.5 deg, a low leg and an orbit, each at bin sizes
// 1 to 64 (kBinnings), at a +120" bias (the bins' remaining error grows with S: one sign, so that
// it cannot average out). Per geometry over its bin sizes: |mean z| <= 0.1, rms z in [0.9, 1.1],
// and every binned sigma within 1.1x the raw CRLB. Legs above 88 deg are weak_geometry (a plane
// within 2 deg of vertical, S barely observable); the rest are ok, but for the validity tests'
// own false alarms (3e-3 per estimate by design; at most 1 % allowed here).
TEST(PassBinning, MonteCarloBinnedPassesAtTheZenithAreUnbiasedWithAnHonestSigma) {
  const Geometry geometries[] = {{"leg 89.5", 89.5}, {"leg 87", 87.0}, {"leg 80", 80.0},
                                 {"leg 70", 70.0},   {"leg 20", 20.0}, {"orbit 55", 0.0}};
  // Per binning: 250 at 10 Hz, 50 at 100 Hz; 600 per geometry, standard error of mean z 0.04.
  const double s_rad = 120.0 * kArcsecToRad;
  std::mt19937_64 rng(2026);
  for (const Geometry& g : geometries) {
    double sum_z = 0.0, sum_z2 = 0.0, worst_sigma_ratio = 0.0;
    int n = 0, largest_bin = 0, other_status = 0;
    for (const Binning& b : kBinnings) {
      const int trials = b.rate_hz == 10 ? 250 : 50;
      double crlb_rad = kNaN;
      for (int trial = 0; trial < trials; ++trial) {
        const Truth t = MakePass(g, s_rad, true, b.rate_hz, rng, trial == 0);
        if (trial == 0) crlb_rad = t.crlb_rad;
        const auto passes = Track(t.samples, Binned(b.max_pass_bins));
        ASSERT_EQ(passes.size(), 1u)
            << g.name << " " << b.max_pass_bins << " bins, trial " << trial;
        const BiasEstimate& e = passes[0].estimate;
        ASSERT_TRUE(HasEstimate(e.status))
            << g.name << " " << b.max_pass_bins << " bins, trial " << trial << ": " << e.reason;
        const bool expected =
            e.status == (g.peak_deg > 88.0 ? EstimateStatus::kWeakGeometry : EstimateStatus::kOk);
        other_status += !expected;
        const double z = (e.s_beta_rad - s_rad) / e.sigma_s_beta_rad;
        sum_z += z;
        sum_z2 += z * z;
        ++n;
        // (A non_planar sigma covers the drift model's S as well: larger by design.)
        if (expected)
          worst_sigma_ratio = std::max(worst_sigma_ratio, e.sigma_s_beta_rad / crlb_rad);
        largest_bin = std::max(largest_bin, LargestBin(passes[0]));
      }
    }
    const double mean_z = sum_z / n, rms_z = std::sqrt(sum_z2 / n);
    std::printf(
        "[ BINS     ] %-9s bins of 1-%d samples: mean z %+.3f, rms z %.3f, "
        "sigma / raw CRLB <= %.3f, %d of %d with another status\n",
        g.name, largest_bin, mean_z, rms_z, worst_sigma_ratio, other_status, n);
    EXPECT_GE(largest_bin, 64) << g.name;
    EXPECT_LE(other_status, n / 100) << g.name;
    EXPECT_LE(std::abs(mean_z), 0.1) << g.name;
    EXPECT_GE(rms_z, 0.9) << g.name;
    EXPECT_LE(rms_z, 1.1) << g.name;
    EXPECT_LE(worst_sigma_ratio, 1.1) << g.name;
  }
}

// Straight legs never split at a manoeuvre, at any elevation and at the live service's and the
// offline defaults' bin counts: over 1,000 legs the scan's false-alarm rate (1e-7 per scan)
// allows none.
TEST(PassBinning, TheManoeuvreScanNeverSplitsAStraightLegAtAnyElevation) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> peak_deg(5.0, 89.99), bias_arcsec(-120.0, 120.0);
  int splits = 0, legs = 0;
  for (int trial = 0; trial < 1'000; ++trial) {
    const Geometry g{"leg", peak_deg(rng)};
    const Truth t = MakePass(g, bias_arcsec(rng) * kArcsecToRad, true, 10, rng, false);
    const auto passes = Track(t.samples, Binned(trial % 2 == 0 ? 512 : 2048));
    ++legs;
    if (passes.size() != 1) {
      ++splits;
      std::printf("[ SPLIT    ] leg peaking at %.3f deg split into %zu\n", g.peak_deg,
                  passes.size());
    }
  }
  EXPECT_EQ(legs, 1'000);
  EXPECT_EQ(splits, 0);
}

}  // namespace
}  // namespace goniobias::core
