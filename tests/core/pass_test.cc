// Passes of one channel: the measured failures of a channel whose samples span several planes (a
// station's passes over days, an aircraft's legs around a turn), the pass split (gap, manoeuvre)
// and the pass estimate from the whole pass with bounded memory.
#include "goniobias/core/pass.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/fit.h"
#include "goniobias/core/synthetic.h"
#include "goniobias/core/synthetic_nonplanar.h"
#include "test_units.h"

namespace goniobias::core {
namespace {

using test_units::kDayNs;
using test_units::kSecondNs;

// A station's passes: `n` passes of 4-6 minutes at 1 Hz, a few hours apart over days, each on its
// own plane, 3-5 arcsec noise, one bias.
std::vector<Sample> StationPasses(int n, double s_beta_rad, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> incl_deg(25.0, 65.0), node_deg(-90.0, 90.0),
      phase_deg(-20.0, 10.0), minutes(4.0, 6.0), noise_arcsec(3.0, 5.0);
  std::vector<Sample> out;
  for (int p = 0; p < n; ++p) {
    TrackSpec spec;
    spec.inclination_rad = incl_deg(rng) * kDegToRad;
    spec.node_rad = node_deg(rng) * kDegToRad;
    spec.phase_start_rad = phase_deg(rng) * kDegToRad;
    const double duration_s = 60.0 * minutes(rng);
    spec.n_samples = static_cast<int>(duration_s) + 1;
    spec.arc_rad = duration_s * 0.25 * kDegToRad;  // 0.25 deg/s
    spec.s_beta_rad = s_beta_rad;
    spec.sigma_beta_rad = spec.sigma_alpha_rad = noise_arcsec(rng) * kArcsecToRad;
    spec.t0_ns = p * kDayNs / 3 + 600 * kSecondNs;
    spec.dt_ns = kSecondNs;
    for (const Sample& s : MakeTrack(spec, rng)) out.push_back(s);
  }
  return out;
}

// An aircraft's straight 200 s leg, a turn, and a 160 s leg, one stream at 1 Hz: a straight leg
// seen from the sensor is a great circle; the turn changes the plane.
std::vector<Sample> LegTurnLeg(double s_beta_rad, std::mt19937_64& rng) {
  NonPlanarSpec spec;
  spec.base.n_samples = 361;
  spec.base.inclination_rad = 35.0 * kDegToRad;
  spec.base.node_rad = 10.0 * kDegToRad;
  spec.base.arc_rad = 90.0 * kDegToRad;
  spec.base.s_beta_rad = s_beta_rad;
  spec.base.sigma_beta_rad = spec.base.sigma_alpha_rad = 4.0 * kArcsecToRad;
  spec.manoeuvre_fraction = 200.0 / 360.0;
  spec.manoeuvre_turn_rad = 60.0 * kDegToRad;
  return MakeNonPlanarTrack(spec, rng);
}

TEST(PassFailure, SeveralPlanesInOneWindowNeverGiveAWrongOk) {
  const double truth = -75.0 * kArcsecToRad;
  int wrong_ok = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937_64 rng(seed);
    const auto samples = StationPasses(5, truth, rng);
    const BiasEstimate e = EstimateBias(samples);
    const bool wrong = e.status == EstimateStatus::kOk &&
                       std::abs(e.s_beta_rad - truth) > 5.0 * e.sigma_s_beta_rad;
    if (wrong) {
      std::printf("[ PASSES   ] seed %u: %s %.1f +- %.1f arcsec (truth -75) method %s\n", seed,
                  std::string(ToString(e.status)).c_str(), e.s_beta_rad * kRadToArcsec,
                  e.sigma_s_beta_rad * kRadToArcsec, std::string(ToString(e.method)).c_str());
    }
    wrong_ok += wrong;
  }
  EXPECT_EQ(wrong_ok, 0);
}

TEST(PassFailure, LegTurnLegWholeStreamHasNoRootButTheLegsHaveEstimates) {
  // The measured failure: as one stream, no number at all (the triples across the turn have no
  // root, so the window's own change-point search never runs), while the second leg alone is ok.
  std::mt19937_64 rng(3);
  const double truth = 40.0 * kArcsecToRad;
  const auto samples = LegTurnLeg(truth, rng);
  EXPECT_EQ(EstimateBias(samples).status, EstimateStatus::kNoRootInBound);
  EXPECT_EQ(EstimateBias(std::span(samples).subspan(201)).status, EstimateStatus::kOk);
  // Passes without the manoeuvre scan: the same failure; with it, both legs.
  PassConfig no_scan;
  no_scan.split_manoeuvres = false;
  const auto unsplit = EstimatePasses(samples, no_scan);
  ASSERT_EQ(unsplit.size(), 1u);
  EXPECT_FALSE(HasEstimate(unsplit[0].estimate.status));
  const auto split = EstimatePasses(samples);
  ASSERT_EQ(split.size(), 2u);
  EXPECT_EQ(split[1].estimate.status, EstimateStatus::kOk);
}

TEST(PassSplit, StationPassesSplitAtGapsAndEachIsEstimatedOnItsOwnPlane) {
  const double truth = -75.0 * kArcsecToRad;
  int passes = 0, ok = 0, outside = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937_64 rng(seed);
    const auto samples = StationPasses(5, truth, rng);
    const std::vector<PassEstimate> p = EstimatePasses(samples);
    ASSERT_EQ(p.size(), 5u) << "seed " << seed;
    for (const PassEstimate& e : p) {
      ++passes;
      EXPECT_EQ(e.end, &e == &p.back() ? PassEnd::kOpen : PassEnd::kGap);
      EXPECT_EQ(e.bin_size, 1);  // a 4-6 min pass at 1 Hz fits the buffer
      ok += e.estimate.status == EstimateStatus::kOk;
      outside += std::abs(e.estimate.s_beta_rad - truth) > 4.0 * e.estimate.sigma_s_beta_rad;
    }
  }
  EXPECT_GE(ok, passes - 2);
  EXPECT_EQ(outside, 0);
}

TEST(PassSplit, LegTurnLegSplitsAtTheTurnAndEstimatesBothLegs) {
  const double truth = 40.0 * kArcsecToRad;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    std::mt19937_64 rng(seed);
    const auto samples = LegTurnLeg(truth, rng);
    const std::vector<PassEstimate> p = EstimatePasses(samples);
    ASSERT_EQ(p.size(), 2u) << "seed " << seed;
    EXPECT_EQ(p[0].end, PassEnd::kManoeuvre);
    EXPECT_NEAR(static_cast<double>(p[1].t_first_ns - samples.front().t_ns) * 1e-9, 200.0, 2.0);
    for (const PassEstimate& e : p) {
      EXPECT_EQ(e.estimate.status, EstimateStatus::kOk) << "seed " << seed << " " << e.index;
      EXPECT_LT(std::abs(e.estimate.s_beta_rad - truth), 4.0 * e.estimate.sigma_s_beta_rad);
    }
  }
}

TEST(PassSplit, PassesWithoutGapsBetweenThemAreSplitAtEachPlaneChange) {
  // The gap rule switched off (a gap longer than the data): the manoeuvre scan alone must find
  // every plane change, also when one side of its first split still holds two planes.
  const double truth = -75.0 * kArcsecToRad;
  PassConfig config;
  config.gap_ns = 30 * kDayNs;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    std::mt19937_64 rng(seed);
    const auto samples = StationPasses(4, truth, rng);
    const std::vector<PassEstimate> p = EstimatePasses(samples, config);
    ASSERT_EQ(p.size(), 4u) << "seed " << seed;
    for (const PassEstimate& e : p) {
      EXPECT_EQ(e.end, &e == &p.back() ? PassEnd::kOpen : PassEnd::kManoeuvre);
      // Each pass starts at its first sample: the split is at the plane change exactly.
      EXPECT_EQ(e.t_first_ns % (kDayNs / 3), 600 * kSecondNs) << "seed " << seed;
      EXPECT_TRUE(HasEstimate(e.estimate.status)) << "seed " << seed;
      EXPECT_LT(std::abs(e.estimate.s_beta_rad - truth), 4.0 * e.estimate.sigma_s_beta_rad);
    }
  }
}

TEST(PassSplit, PlanarPassesAreNotSplit) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> incl_deg(10.0, 80.0), arc_deg(10.0, 120.0),
      bias_arcsec(-600.0, 600.0);
  int splits = 0;
  for (int t = 0; t < 200; ++t) {
    TrackSpec spec;
    spec.inclination_rad = incl_deg(rng) * kDegToRad;
    spec.arc_rad = arc_deg(rng) * kDegToRad;
    spec.s_beta_rad = bias_arcsec(rng) * kArcsecToRad;
    spec.n_samples = 300;
    spec.sigma_beta_rad = spec.sigma_alpha_rad = 5.0 * kArcsecToRad;
    splits += SplitAtManoeuvres(MakeTrack(spec, rng), PassConfig{}).size() != 1;
  }
  EXPECT_EQ(splits, 0);
}

// A 10 min pass at 50 Hz (30,000 samples) held in 2048 bins: the estimate from the bins is at the
// CRLB of all the raw samples, on planar cells of the accuracy grid's kind.
// The extreme stamps CheckTime accepts, 2^63 - 2 ns apart: the gap test takes their difference
// without overflow (undefined behaviour under UBSan if it did) and closes the first pass.
TEST(PassTracker, TheExtremeAcceptedStampsCloseAPassWithoutOverflow) {
  constexpr std::int64_t kLast = kMaxAbsTimeNs - 1;
  PassTracker sut(PassConfig{});
  std::vector<PassEstimate> finished;
  EXPECT_FALSE(sut.Add({-kLast, 0.1, 0.2, 1e-5, 1e-5}, &finished));
  EXPECT_TRUE(sut.Add({kLast, 0.1, 0.3, 1e-5, 1e-5}, &finished));
  ASSERT_EQ(finished.size(), 1u);
  EXPECT_EQ(finished[0].t_first_ns, -kLast);
  EXPECT_EQ(finished[0].end, PassEnd::kGap);
}

TEST(PassBinning, WholePassEstimateFromBoundedBinsIsWithinTheRawCrlb) {
  struct Cell {
    double inclination_deg, arc_deg;
  };
  const Cell cells[] = {{30.0, 60.0}, {60.0, 30.0}, {45.0, 120.0}, {15.0, 90.0}};
  constexpr int kTrials = 60;
  std::mt19937_64 rng(17);
  for (const Cell& cell : cells) {
    TrackSpec spec;
    spec.inclination_rad = cell.inclination_deg * kDegToRad;
    spec.arc_rad = cell.arc_deg * kDegToRad;
    spec.n_samples = 30'000;
    spec.dt_ns = 20'000'000;  // 50 Hz
    spec.s_beta_rad = -75.0 * kArcsecToRad;
    spec.sigma_beta_rad = spec.sigma_alpha_rad = 4.0 * kArcsecToRad;
    double sum_sq = 0.0, crlb = 0.0, nees = 0.0;
    for (int t = 0; t < kTrials; ++t) {
      const auto samples = MakeTrack(spec, rng);
      if (t == 0) {
        crlb = CrlbSigmaSBetaRad(samples, spec.s_beta_rad,
                                 PlaneNormalFromAngles(spec.inclination_rad, spec.node_rad));
      }
      PassTracker tracker{PassConfig{}};
      const std::size_t heap = tracker.heap_bytes();
      std::vector<PassEstimate> out;
      for (const Sample& s : samples) ASSERT_FALSE(tracker.Add(s, &out));
      EXPECT_EQ(tracker.heap_bytes(), heap);  // bounded: nothing grew
      tracker.Close(PassEnd::kOpen, &out);
      ASSERT_EQ(out.size(), 1u);
      const BiasEstimate& e = out[0].estimate;
      ASSERT_EQ(e.status, EstimateStatus::kOk) << e.reason;
      EXPECT_EQ(out[0].n_raw_samples, spec.n_samples);
      EXPECT_LE(out[0].n_bins, 2048);
      const double err = e.s_beta_rad - spec.s_beta_rad;
      sum_sq += err * err;
      nees += err * err / (e.sigma_s_beta_rad * e.sigma_s_beta_rad);
    }
    const double ratio = std::sqrt(sum_sq / kTrials) / crlb;
    std::printf(
        "[ BINS     ] incl %.0f arc %.0f: RMSE / raw CRLB = %.3f, NEES %.2f, CRLB %.3f "
        "arcsec\n",
        cell.inclination_deg, cell.arc_deg, ratio, nees / kTrials, crlb * kRadToArcsec);
    EXPECT_LE(ratio, 1.2);
  }
}

}  // namespace
}  // namespace goniobias::core
