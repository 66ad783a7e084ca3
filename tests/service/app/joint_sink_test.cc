// ApplyJointState: what a sensor's SensorBiasEstimates carries from its joint-track state. An ok
// fit gives S_alpha, and S_beta when its sigma beats the pass combination's; a refused latest fit
// is shown (status, reason) but the numbers stay those of the last ok fit, or none.
#include <gtest/gtest.h>

#include "app/estimate_sink.h"

namespace goniobias::service {
namespace {

SensorEstimateRecord Combination() {
  SensorEstimateRecord r;
  r.sensor_id = "A";
  r.status = core::SensorStatus::kOk;
  r.s_beta_rad = 1.0e-4;
  r.sigma_s_beta_rad = 5.0e-6;
  return r;
}

JointState OkFit(double sigma_s_beta_rad) {
  JointState j;
  j.has_fit = j.has_ok = true;
  j.status = core::EstimateStatus::kOk;
  j.partner_sensor_id = "B";
  j.chi2 = 100.0;
  j.chi2_threshold = 150.0;
  j.dof = 98;
  j.s_alpha_rad = 3.0e-4;
  j.sigma_s_alpha_rad = 4.0e-6;
  j.s_beta_rad = 1.1e-4;
  j.sigma_s_beta_rad = sigma_s_beta_rad;
  j.fits = j.fits_ok = 1;
  return j;
}

TEST(ApplyJointState, WithoutAFitNothingChanges) {
  SensorEstimateRecord sut = Combination();
  ApplyJointState(JointState{}, &sut);
  EXPECT_EQ(sut.method, "pass_combination");
  EXPECT_EQ(sut.s_beta_rad, 1.0e-4);
  EXPECT_EQ(sut.s_alpha_rad, 0.0);
  EXPECT_EQ(sut.joint_fits, 0u);
}

TEST(ApplyJointState, AnOkFitGivesAlphaAndTheBetterBeta) {
  SensorEstimateRecord sut = Combination();
  ApplyJointState(OkFit(2.0e-6), &sut);
  EXPECT_EQ(sut.method, "two_sensor");
  EXPECT_EQ(sut.s_beta_rad, 1.1e-4);
  EXPECT_EQ(sut.sigma_s_beta_rad, 2.0e-6);
  EXPECT_EQ(sut.s_alpha_rad, 3.0e-4);
  EXPECT_EQ(sut.joint_partner_sensor_id, "B");
  EXPECT_EQ(sut.joint_fits_ok, 1u);

  // A joint S_beta less precise than the combination's: S_alpha only.
  SensorEstimateRecord worse = Combination();
  ApplyJointState(OkFit(9.0e-6), &worse);
  EXPECT_EQ(worse.method, "pass_combination");
  EXPECT_EQ(worse.s_beta_rad, 1.0e-4);
  EXPECT_EQ(worse.s_alpha_rad, 3.0e-4);
  EXPECT_EQ(worse.joint_s_beta_rad, 1.1e-4);
}

TEST(ApplyJointState, ARefusedFitIsShownButChangesNoNumber) {
  JointState refused;
  refused.has_fit = true;
  refused.status = core::EstimateStatus::kNonPlanar;
  refused.reason = "chi-square rejects the joint trajectory";
  refused.fits = 1;
  SensorEstimateRecord sut = Combination();
  ApplyJointState(refused, &sut);
  EXPECT_EQ(sut.joint_status, core::EstimateStatus::kNonPlanar);
  EXPECT_EQ(sut.joint_reason, refused.reason);
  EXPECT_EQ(sut.method, "pass_combination");
  EXPECT_EQ(sut.s_beta_rad, 1.0e-4);
  EXPECT_EQ(sut.sigma_s_beta_rad, 5.0e-6);
  EXPECT_EQ(sut.s_alpha_rad, 0.0);
  EXPECT_EQ(sut.joint_fits, 1u);
  EXPECT_EQ(sut.joint_fits_ok, 0u);
}

}  // namespace
}  // namespace goniobias::service
