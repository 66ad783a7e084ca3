// A two-sensor fit that could not run reports one status and one reason whichever path ran it
// (the live joint-track stage, `goniobias estimate --station`): the vocabulary of estimates.
#include "pipeline/joint_fit_outcome.h"

#include <gtest/gtest.h>

namespace goniobias::service {
namespace {

TEST(JointFitOutcome, EveryRefusalIsAnEstimateStatusWithoutANumber) {
  // Before, offline wrote the error's own name ("invalid_sigma") where live wrote
  // degenerate_geometry for the same tracks.
  EXPECT_EQ(JointFitStatusOf(core::ErrorCode::kTooFewSamples),
            core::EstimateStatus::kTooFewSamples);
  EXPECT_EQ(JointFitStatusOf(core::ErrorCode::kFitDiverged), core::EstimateStatus::kFitDiverged);
  for (const core::ErrorCode code :
       {core::ErrorCode::kInvalidSigma, core::ErrorCode::kNonFinite,
        core::ErrorCode::kDegenerateGeometry, core::ErrorCode::kBetaOutOfRange}) {
    EXPECT_EQ(JointFitStatusOf(code), core::EstimateStatus::kDegenerateGeometry)
        << core::ToString(code);
    EXPECT_FALSE(core::HasEstimate(JointFitStatusOf(code)));
  }
}

TEST(JointFitOutcome, TheReasonNamesTheInputAndTheSample) {
  EXPECT_EQ(JointFitReason({core::ErrorCode::kInvalidSigma, 12}, 10),
            "invalid_sigma (sample 2 of the second channel)");
  EXPECT_EQ(JointFitReason({core::ErrorCode::kNonFinite, 3}, 10),
            "non_finite (sample 3 of the first channel)");
}

}  // namespace
}  // namespace goniobias::service
