// Compensated angles: which estimate corrects a sample (sensor first, then the channel's ok
// estimate, else none and flagged) and how the corrected sigma grows (root-sum-square).
#include "goniobias/core/compensation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace goniobias::core {
namespace {

CorrectionEstimate Est(double s_beta_rad, double sigma_rad, std::uint64_t seq) {
  return {true, s_beta_rad, sigma_rad, 1'000 * static_cast<std::int64_t>(seq), seq};
}

TEST(Compensation, TheSensorEstimateIsPreferredOverTheChannels) {
  const AppliedCorrection c = ChooseCorrection(Est(2e-4, 1e-6, 7), Est(3e-4, 4e-6, 9));
  EXPECT_EQ(c.source, CorrectionSource::kSensor);
  EXPECT_EQ(c.estimate.s_beta_rad, 2e-4);
  EXPECT_EQ(c.estimate.sigma_s_beta_rad, 1e-6);
  EXPECT_EQ(c.estimate.seq, 7U);
  EXPECT_EQ(c.estimate.t_ns, 7'000);
}

TEST(Compensation, TheChannelEstimateIsUsedWhileTheSensorHasNone) {
  const AppliedCorrection c = ChooseCorrection(CorrectionEstimate{}, Est(3e-4, 4e-6, 9));
  EXPECT_EQ(c.source, CorrectionSource::kChannel);
  EXPECT_EQ(c.estimate.s_beta_rad, 3e-4);
  EXPECT_EQ(c.estimate.seq, 9U);
}

TEST(Compensation, ASensorEstimateWithoutANumberFallsBackToTheChannel) {
  CorrectionEstimate nan_sensor = Est(std::numeric_limits<double>::quiet_NaN(), 1e-6, 3);
  EXPECT_EQ(ChooseCorrection(nan_sensor, Est(3e-4, 4e-6, 9)).source, CorrectionSource::kChannel);
  CorrectionEstimate bad_sigma = Est(2e-4, -1.0, 3);
  EXPECT_EQ(ChooseCorrection(bad_sigma, Est(3e-4, 4e-6, 9)).source, CorrectionSource::kChannel);
  CorrectionEstimate inf_sigma = Est(2e-4, std::numeric_limits<double>::infinity(), 3);
  EXPECT_EQ(ChooseCorrection(inf_sigma, Est(3e-4, 4e-6, 9)).source, CorrectionSource::kChannel);
}

TEST(Compensation, WithoutAnyEstimateTheSampleIsUncorrectedAndFlagged) {
  const AppliedCorrection c = ChooseCorrection(CorrectionEstimate{}, CorrectionEstimate{});
  EXPECT_EQ(c.source, CorrectionSource::kNone);
  EXPECT_EQ(ToString(c.source), "none");
  EXPECT_EQ(c.estimate.s_beta_rad, 0.0);
  EXPECT_EQ(c.estimate.sigma_s_beta_rad, 0.0);
  const CorrectedBeta b = ApplyCorrection(0.3, 5e-5, c);
  EXPECT_EQ(b.beta_corrected_rad, 0.3);
  EXPECT_EQ(b.sigma_beta_corrected_rad, 5e-5);
}

TEST(Compensation, CorrectedBetaSubtractsTheBiasAndTheSigmasAddInQuadrature) {
  const AppliedCorrection c = ChooseCorrection(Est(2e-4, 3e-5, 1), CorrectionEstimate{});
  const CorrectedBeta b = ApplyCorrection(0.3, 4e-5, c);
  // S_beta = measured - true: the corrected angle is below the measured one for a positive bias.
  EXPECT_DOUBLE_EQ(b.beta_corrected_rad, 0.3 - 2e-4);
  EXPECT_DOUBLE_EQ(b.sigma_beta_corrected_rad, 5e-5);  // sqrt(3^2 + 4^2) = 5
  EXPECT_GT(b.sigma_beta_corrected_rad, 4e-5);
}

TEST(Compensation, SourceNamesAreStable) {
  EXPECT_EQ(ToString(CorrectionSource::kSensor), "sensor");
  EXPECT_EQ(ToString(CorrectionSource::kChannel), "channel");
}

}  // namespace
}  // namespace goniobias::core
