#include "goniobias/core/channel_estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "goniobias/core/synthetic.h"
#include "test_units.h"

namespace goniobias::core {
namespace {

TEST(ChannelEstimator, RefusesBadSamplesWithTheirReasonAndKeepsTheWindow) {
  ChannelEstimator sut(ChannelConfig{});
  ASSERT_TRUE(sut.Add({100, 0.1, 0.2, 0, 0}).ok());
  EXPECT_EQ(sut.Add({101, NAN, 0.2, 0, 0}).error().code, ErrorCode::kNonFinite);
  EXPECT_EQ(sut.Add({102, 2.0, 0.2, 0, 0}).error().code, ErrorCode::kBetaOutOfRange);
  EXPECT_EQ(sut.Add({103, 0.1, 0.2, -1, 0}).error().code, ErrorCode::kInvalidSigma);
  EXPECT_EQ(sut.Add({99, 0.1, 0.2, 0, 0}).error().code, ErrorCode::kTimeBackwards);
  EXPECT_EQ(sut.size(), 1u);
  EXPECT_EQ(sut.accepted(), 1u);
}

// Stamps beyond 2^62 ns are refused, so that no time difference core takes can overflow: a
// sample at INT64_MIN followed by one at 0 was accepted, and the pass tracker's gap test then
// computed 0 - INT64_MIN (undefined behaviour, found by the CSV fuzzer).
TEST(ChannelEstimator, RefusesTimesWhoseDifferencesWouldOverflow) {
  constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  constexpr std::int64_t kLast = kMaxAbsTimeNs - 1;  // the extreme stamps still accepted
  EXPECT_TRUE(CheckTime(kLast).ok());
  EXPECT_TRUE(CheckTime(-kLast).ok());
  EXPECT_EQ(CheckTime(kMaxAbsTimeNs).error().code, ErrorCode::kTimeOutOfRange);
  EXPECT_EQ(CheckTime(-kMaxAbsTimeNs).error().code, ErrorCode::kTimeOutOfRange);
  EXPECT_EQ(ToString(ErrorCode::kTimeOutOfRange), "time_out_of_range");

  ChannelEstimator sut(ChannelConfig{});
  EXPECT_EQ(sut.Add({kMin, 0.1, 0.2, 0, 0}).error().code, ErrorCode::kTimeOutOfRange);
  ASSERT_TRUE(sut.Add({-kLast, 0.1, 0.2, 0, 0}).ok());
  ASSERT_TRUE(sut.Add({0, 0.1, 0.2, 0, 0}).ok());
  ASSERT_TRUE(sut.Add({kLast, 0.1, 0.2, 0, 0}).ok());
  EXPECT_EQ(sut.Add({kMaxAbsTimeNs, 0.1, 0.2, 0, 0}).error().code, ErrorCode::kTimeOutOfRange);
  EXPECT_EQ(sut.Add({kMax, 0.1, 0.2, 0, 0}).error().code, ErrorCode::kTimeOutOfRange);
  EXPECT_EQ(sut.accepted(), 3u);
  EXPECT_EQ(sut.last_t_ns(), kLast);

  ChannelConfig too_long;
  too_long.window_ns = kMaxAbsTimeNs + 1;
  EXPECT_FALSE(Validate(too_long).ok());
}

TEST(ChannelEstimator, SlidesByCountAndByTime) {
  ChannelConfig cfg;
  cfg.window_samples = 10;
  cfg.min_samples = 3;
  cfg.window_ns = 5;
  ChannelEstimator sut(cfg);
  for (int t = 0; t < 4; ++t) ASSERT_TRUE(sut.Add({t, 0.1, 0.1 * t, 0, 0}).ok());
  EXPECT_EQ(sut.size(), 4u);
  ASSERT_TRUE(sut.Add({20, 0.1, 1.0, 0, 0}).ok());  // all older ones leave the window
  EXPECT_EQ(sut.size(), 1u);
  cfg.window_ns = 0;
  ChannelEstimator by_count(cfg);
  for (int t = 0; t < 25; ++t) ASSERT_TRUE(by_count.Add({t, 0.1, 0.01 * t, 0, 0}).ok());
  EXPECT_EQ(by_count.size(), 10u);
  EXPECT_EQ(by_count.heap_bytes(), 10 * (sizeof(Sample) + 1));  // + the sigma-defaulted flags
}

TEST(ChannelEstimator, EstimatesOnTheCadenceAndConvergesToTheTruth) {
  ChannelConfig cfg;
  cfg.window_samples = 256;
  cfg.recompute_every_samples = 50;
  ChannelEstimator sut(cfg);
  TrackSpec spec;
  spec.n_samples = 300;
  spec.s_beta_rad = -0.25 * kDegToRad;
  spec.s_alpha_rad = 3.0 * kDegToRad;
  std::mt19937_64 rng(21);
  const auto track = MakeTrack(spec, rng);
  std::vector<Sample> scratch;
  int estimates = 0;
  BiasEstimate last;
  for (Sample s : track) {
    s.sigma_beta_rad = s.sigma_alpha_rad = 0.0;  // 0 = the channel's default (10 arcsec)
    ASSERT_TRUE(sut.Add(s).ok());
    if (sut.EstimateDue()) {
      last = sut.Estimate(scratch);
      ++estimates;
      EXPECT_FALSE(sut.EstimateDue());
    }
  }
  EXPECT_EQ(estimates, 6);
  ASSERT_TRUE(HasEstimate(last.status));
  EXPECT_EQ(last.n_samples, 256);
  EXPECT_LT(std::abs(last.s_beta_rad - spec.s_beta_rad), 4.0 * last.sigma_s_beta_rad);
}

// One finite but absurd sample in a window of good ones: a sigma of 1e300 rad (every fit of the
// window then failed) or 1e-300 rad (an `ok` estimate 3.7 sigma off, measured), an alpha of 1e300
// rad. Each is refused with its reason; the window keeps estimating the truth.
TEST(ChannelEstimator, RefusesImplausibleSamplesThatWouldPoisonTheWindow) {
  ChannelConfig cfg;
  cfg.window_samples = 256;
  ChannelEstimator sut(cfg);
  TrackSpec spec;
  spec.n_samples = 200;
  spec.s_beta_rad = -0.1 * kDegToRad;
  std::mt19937_64 rng(7);
  const auto track = MakeTrack(spec, rng);
  for (std::size_t i = 0; i < track.size(); ++i) {
    Sample s = track[i];
    if (i == 100) {
      Sample tiny = s, huge = s, spin = s;
      tiny.sigma_beta_rad = 1e-300;
      huge.sigma_alpha_rad = 1e300;
      spin.alpha_rad = 1e300;
      EXPECT_EQ(sut.Add(tiny).error().code, ErrorCode::kSigmaOutOfBounds);
      EXPECT_EQ(sut.Add(huge).error().code, ErrorCode::kSigmaOutOfBounds);
      EXPECT_EQ(sut.Add(spin).error().code, ErrorCode::kAlphaOutOfRange);
    }
    ASSERT_TRUE(sut.Add(s).ok()) << i;
  }
  std::vector<Sample> scratch;
  const BiasEstimate e = sut.Estimate(scratch);
  ASSERT_EQ(e.status, EstimateStatus::kOk) << e.reason;
  EXPECT_EQ(e.n_samples, 200);
  EXPECT_LT(std::abs(e.s_beta_rad - spec.s_beta_rad), 4.0 * e.sigma_s_beta_rad);
  // Four turns of unwrapped azimuth are plausible; bounds are configurable.
  Sample wound = track.back();
  wound.t_ns += 1;
  wound.alpha_rad += 6.0 * kPi;
  EXPECT_TRUE(sut.Add(wound).ok());
  ChannelConfig bad = cfg;
  bad.bounds.min_sigma_rad = 1e-3;  // above the default sigmas (10 arcsec)
  EXPECT_FALSE(Validate(bad).ok());
}

// A publisher whose clock was reset: after Restart() the window takes the new timeline.
TEST(ChannelEstimator, RestartEmptiesTheWindowForANewTimeline) {
  ChannelEstimator sut(ChannelConfig{});
  for (int t = 1000; t < 1010; ++t) ASSERT_TRUE(sut.Add({t, 0.1, 0.01 * t, 0, 0}).ok());
  EXPECT_EQ(sut.Add({5, 0.1, 0.2, 0, 0}).error().code, ErrorCode::kTimeBackwards);
  sut.Restart();
  EXPECT_EQ(sut.size(), 0u);
  // The new timeline's samples carry their sigmas: the emptied window's defaulted samples must
  // not make its estimate take the noise from the residuals.
  for (int t = 5; t < 30; ++t) {
    ASSERT_TRUE(sut.Add({t, 0.1 + 0.001 * t, 0.01 * t, 1e-5, 1e-5}).ok());
  }
  std::vector<Sample> scratch;
  EXPECT_EQ(sut.Estimate(scratch).sigma_source, SigmaSource::kDeclared);
  sut.Restart();
  EXPECT_TRUE(sut.Add({5, 0.1, 0.2, 0, 0}).ok());
  EXPECT_EQ(sut.size(), 1u);
  EXPECT_EQ(sut.accepted(), 36u);
}

// Three passes of a station channel, 8 h apart, each 4-6 minutes at 1 Hz on its own plane (random
// inclination 25-65 deg and node), 4" noise, a bias of -75".
std::vector<Sample> ThreeStationPasses(unsigned seed) {
  using test_units::kSecondNs;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Sample> out;
  for (std::int64_t p = 0; p < 3; ++p) {
    TrackSpec spec;
    spec.inclination_rad = (25.0 + 40.0 * u(rng)) * kDegToRad;
    spec.node_rad = (180.0 * u(rng) - 90.0) * kDegToRad;
    spec.n_samples = 240 + static_cast<int>(120.0 * u(rng));
    spec.arc_rad = 0.25 * kDegToRad * spec.n_samples;  // 0.25 deg/s
    spec.s_beta_rad = -75.0 * kArcsecToRad;
    spec.sigma_beta_rad = spec.sigma_alpha_rad = 4.0 * kArcsecToRad;
    spec.t0_ns = (8 * 3600 * p + 600) * kSecondNs;
    const std::vector<Sample> pass = MakeTrack(spec, rng);
    out.insert(out.end(), pass.begin(), pass.end());
  }
  return out;
}

// Counts, over seeds 1..10, the estimates whose window reached back across a pass gap (its first
// sample before the pass its newest sample belongs to) and how many of those were `ok`.
struct AcrossGaps {
  int estimates = 0, across = 0, across_ok = 0, first_of_pass = 0;
};
AcrossGaps EstimateThroughPasses(std::int64_t pass_gap_ns) {
  constexpr std::int64_t kGapNs = 60'000'000'000LL;  // the passes' gap (PassConfig's default)
  AcrossGaps out;
  std::vector<Sample> scratch;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    const std::vector<Sample> samples = ThreeStationPasses(seed);
    ChannelConfig cfg;
    cfg.pass_gap_ns = pass_gap_ns;
    ChannelEstimator sut(cfg);
    std::int64_t pass_first_ns = samples.front().t_ns;
    std::size_t in_pass = 0;
    bool estimated_in_pass = false;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      if (i > 0 && samples[i].t_ns - samples[i - 1].t_ns > kGapNs) {
        pass_first_ns = samples[i].t_ns;
        in_pass = 0;
        estimated_in_pass = false;
      }
      ++in_pass;
      EXPECT_TRUE(sut.Add(samples[i]).ok());
      if (!sut.EstimateDue()) continue;
      const BiasEstimate e = sut.Estimate(scratch);
      ++out.estimates;
      if (e.t_first_ns < pass_first_ns) {
        ++out.across;
        out.across_ok += e.status == EstimateStatus::kOk;
      }
      // With the rule, a new pass is estimated once its own samples reach min_samples and the
      // cadence is due.
      if (pass_gap_ns > 0 && !estimated_in_pass && pass_first_ns != samples.front().t_ns) {
        EXPECT_GE(in_pass, cfg.min_samples);
        EXPECT_LE(in_pass, cfg.min_samples + cfg.recompute_every_samples);
        ++out.first_of_pass;
      }
      estimated_in_pass = true;
    }
  }
  return out;
}

// A live window that spans a pass gap fits one plane to samples of two planes. Without the gap
// rule (pass_gap_ns 0, as before it existed) 159 of the 278 estimates of these channels reached
// back across a gap, 89 of them with status `ok`; with it (the service sets it from
// passes.gap_s) the window empties at the gap and no estimate reaches across.
TEST(ChannelEstimator, AWindowNeverSpansAPassGap) {
  const AcrossGaps without = EstimateThroughPasses(0);
  EXPECT_GT(without.across_ok, 0);  // what the rule is for
  const AcrossGaps sut = EstimateThroughPasses(60'000'000'000LL);
  std::printf("[ PASSGAP  ] without the rule %d of %d estimates across a gap (%d ok); with it %d\n",
              without.across, without.estimates, without.across_ok, sut.across);
  EXPECT_GT(sut.estimates, 0);
  EXPECT_EQ(sut.across, 0);
  EXPECT_EQ(sut.first_of_pass, 20);  // passes 2 and 3 of each of the ten channels
  ChannelConfig bad;
  bad.pass_gap_ns = -1;
  const auto refused = Validate(bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error()[0].field, "pass_gap_ns");
}

std::vector<std::string_view> Fields(const ConfigProblems& problems) {
  std::vector<std::string_view> out;
  for (const ConfigProblem& p : problems) {
    EXPECT_FALSE(p.message.empty()) << p.field;
    out.push_back(p.field);
  }
  return out;
}

TEST(ChannelEstimator, ConfigValidationNamesTheBadField) {
  ChannelConfig cfg;
  EXPECT_TRUE(Validate(cfg).ok());
  cfg.min_samples = 1000;
  const auto sut = Validate(cfg);
  ASSERT_FALSE(sut.ok());
  EXPECT_EQ(Fields(sut.error()), std::vector<std::string_view>{"min_samples"});
}

TEST(ChannelEstimator, ConfigValidationReportsEveryBadFieldAtOnce) {
  ChannelConfig cfg;
  cfg.window_samples = 2;  // and so min_samples (12) > window_samples
  cfg.recompute_every_samples = 0;
  cfg.recompute_every_ns = 0;
  cfg.default_sigma_alpha_rad = std::numeric_limits<double>::quiet_NaN();
  cfg.estimator.drift_false_alarm = 0.5;
  cfg.estimator.fit.huber_k = 0.0;
  const auto sut = Validate(cfg);
  ASSERT_FALSE(sut.ok());
  EXPECT_EQ(Fields(sut.error()),
            (std::vector<std::string_view>{"window_samples", "min_samples", "recompute_every",
                                           "default_sigma_alpha_rad", "drift_false_alarm",
                                           "fit.huber_k"}));
}

TEST(ChannelEstimator, AddReturnsTheSampleAsResolvedForEveryCaller) {
  // The pool's passes and corrections take the sample Add stored, so that no caller resolves a
  // sample by a rule of its own: alpha normalised, a zero sigma given the channel's default.
  ChannelConfig config;
  config.default_sigma_beta_rad = 3e-5;
  config.default_sigma_alpha_rad = 4e-5;
  ChannelEstimator sut(config);
  const Result<Sample> ok = sut.Add({1, 0.1, 0.2 + 4.0 * kPi, 0.0, 7e-6});
  ASSERT_TRUE(ok.ok());
  EXPECT_DOUBLE_EQ(ok->alpha_rad, NormalizeAlphaRad(0.2 + 4.0 * kPi));
  EXPECT_EQ(ok->sigma_beta_rad, 3e-5);
  EXPECT_EQ(ok->sigma_alpha_rad, 7e-6);
  const Result<Sample> resolved = ResolveSample({1, 0.1, 0.2 + 4.0 * kPi, 0.0, 7e-6}, config);
  ASSERT_TRUE(resolved.ok());
  EXPECT_EQ(resolved->alpha_rad, ok->alpha_rad);
  EXPECT_EQ(resolved->sigma_beta_rad, ok->sigma_beta_rad);
  const Result<Sample> refused = sut.Add({0, 0.1, 0.2, 0, 0});
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error(), (Error{ErrorCode::kTimeBackwards, -1}));
  config.bounds.max_sigma_rad = 1e-3;
  EXPECT_EQ(ResolveSample({2, 0.1, 0.2, 2e-3, 0}, config).error().code,
            ErrorCode::kSigmaOutOfBounds);
}

}  // namespace
}  // namespace goniobias::core

namespace goniobias::core {
namespace {

TEST(ChannelEstimator, StaggeredCadenceDelaysTheFirstEstimateBeyondMinSamples) {
  ChannelConfig cfg;
  cfg.min_samples = 3;
  cfg.recompute_every_samples = 10;
  ChannelEstimator sut(cfg);
  sut.StaggerCadence(23);  // 23 mod 10 = 3: the first estimate after 3 + 3 samples, then every 10
  std::vector<Sample> scratch;
  std::vector<int> due_at;
  for (int t = 0; t < 30; ++t) {
    ASSERT_TRUE(sut.Add({t, 0.1, 0.05 * t, 0, 0}).ok());
    if (sut.EstimateDue()) {
      due_at.push_back(t + 1);
      sut.Estimate(scratch);
    }
  }
  EXPECT_EQ(due_at, (std::vector<int>{6, 16, 26}));
  // Without the stagger the first estimate comes once min_samples and the count cadence agree.
  ChannelEstimator plain(cfg);
  due_at.clear();
  for (int t = 0; t < 30; ++t) {
    ASSERT_TRUE(plain.Add({t, 0.1, 0.05 * t, 0, 0}).ok());
    if (plain.EstimateDue()) {
      due_at.push_back(t + 1);
      plain.Estimate(scratch);
    }
  }
  EXPECT_EQ(due_at, (std::vector<int>{10, 20, 30}));
}

// A checkpoint refills a new estimator (a restarted service) with the window as it was: the
// estimate from the refilled window is the one the old estimator gives, defaulted sigmas included
// (some samples here carry no sigma of their own, so the window's sigma source is mixed), and the
// refilled window is due at once instead of after another recompute_every samples.
TEST(ChannelEstimator, ARefilledWindowEstimatesAsTheOriginalAndIsDueAtOnce) {
  ChannelConfig cfg;
  cfg.window_samples = 200;
  cfg.recompute_every_samples = 50;
  ChannelEstimator original(cfg);
  TrackSpec spec;
  spec.n_samples = 260;
  spec.s_beta_rad = 0.1 * kDegToRad;
  std::mt19937_64 rng(77);
  auto track = MakeTrack(spec, rng);
  for (std::size_t i = 0; i < track.size(); ++i) {
    if (i % 3 == 0) track[i].sigma_beta_rad = track[i].sigma_alpha_rad = 0.0;
    track[i].alpha_rad += 2.0 * kPi;  // stored normalised: refilling must not turn it again
    ASSERT_TRUE(original.Add(track[i]).ok());
  }
  std::vector<Sample> window;
  std::vector<std::uint8_t> defaulted;
  original.CopyWindow(&window, &defaulted);
  ASSERT_EQ(window.size(), 200u);
  ASSERT_EQ(defaulted.size(), 200u);
  int n_defaulted = 0;
  for (std::uint8_t d : defaulted) n_defaulted += d;
  EXPECT_GT(n_defaulted, 50);
  EXPECT_LT(n_defaulted, 150);

  ChannelEstimator refilled(cfg);
  EXPECT_FALSE(refilled.EstimateDue());
  for (std::size_t i = 0; i < window.size(); ++i) {
    ASSERT_TRUE(refilled.Readd(window[i], defaulted[i] != 0).ok());
  }
  EXPECT_TRUE(refilled.EstimateDue());
  EXPECT_EQ(refilled.last_t_ns(), original.last_t_ns());
  std::vector<Sample> scratch;
  const BiasEstimate a = original.Estimate(scratch);
  const BiasEstimate b = refilled.Estimate(scratch);
  ASSERT_TRUE(HasEstimate(a.status));
  EXPECT_EQ(b.status, a.status);
  EXPECT_EQ(b.n_samples, a.n_samples);
  EXPECT_EQ(b.s_beta_rad, a.s_beta_rad);
  EXPECT_EQ(b.sigma_s_beta_rad, a.sigma_s_beta_rad);
  EXPECT_EQ(b.sigma_source, a.sigma_source);
  // A refilled sample is checked as any: time order still holds.
  EXPECT_EQ(refilled.Readd(window.front(), false).error().code, ErrorCode::kTimeBackwards);
}

}  // namespace
}  // namespace goniobias::core
