// The wire unit for sensors and passes: record -> IDL type -> record keeps every field, the
// never-NaN rule, and the records' JSON (the monitor's "sensor_estimate" / "pass_estimate" lines).
#include <gtest/gtest.h>

#include <limits>
#include <string>

#include "dds/wire.h"
#include "test_units.h"

namespace goniobias::service::wire {
namespace {

using test_units::kNaN;

SensorEstimateRecord DistinctSensor() {
  SensorEstimateRecord r;
  r.sensor_id = "THEO-2";
  r.status = core::SensorStatus::kStepDetected;
  r.reason = "bias changed";
  r.s_beta_rad = 1.5e-4;
  r.sigma_s_beta_rad = 2.5e-6;
  r.filter_sigma_s_beta_rad = 2.25e-6;
  r.passes_seen = 9;
  r.passes_used = 4;
  r.consistency_chi2 = 3.5;
  r.consistency_dof = 3;
  r.consistency_threshold = 16.25;
  r.n_disagreeing_passes = 1;
  r.steps_detected = 2;
  r.step_t_ns = 1001;
  r.t_first_ns = 1002;
  r.t_last_ns = 1003;
  r.t_ns = 1004;
  r.estimate_seq = 77;
  r.published_t_ns = 1005;
  r.s_alpha_rad = -2.5e-4;
  r.sigma_s_alpha_rad = 4.5e-6;
  r.method = "two_sensor";
  r.joint_status = core::EstimateStatus::kWeakGeometry;
  r.joint_reason = "small parallax";
  r.joint_partner_sensor_id = "THEO-7";
  r.joint_chi2 = 12001.5;
  r.joint_dof = 11990;
  r.joint_chi2_threshold = 12500.25;
  r.joint_s_beta_rad = 1.25e-4;
  r.joint_sigma_s_beta_rad = 1.75e-6;
  r.joint_fits = 3;
  r.joint_fits_ok = 2;
  return r;
}

PassEstimateRecord DistinctPass() {
  PassEstimateRecord r;
  r.channel_id = "THEO-2/F7";
  r.pass_index = 5;
  r.sensor_id = "THEO-2";
  r.t_first_ns = 2001;
  r.t_last_ns = 2002;
  r.n_raw_samples = 4097;
  r.n_bins = 1025;
  r.bin_size = 4;
  r.end = core::PassEnd::kManoeuvre;
  r.status = core::EstimateStatus::kWeakGeometry;
  r.method = core::EstimateMethod::kFit;
  r.s_beta_rad = -3.5e-5;
  r.sigma_s_beta_rad = 1.25e-6;
  r.crlb_sigma_s_beta_rad = 1.125e-6;
  r.chi2 = 1020.5;
  r.dof = 1022;
  r.arc_rad = 0.75;
  r.reason = "short arc";
  r.published_t_ns = 2003;
  return r;
}

template <typename Record>
void ExpectSame(const Record& a, const Record& b) {
  // Through JSON: every field by name, so that a field the wire unit forgets shows by name.
  nlohmann::json ja = a, jb = b;
  ja.erase("publisher");  // reader side only
  jb.erase("publisher");
  EXPECT_EQ(ja.dump(), jb.dump());
}

TEST(WireSensor, RoundTripKeepsEveryFieldAndStatus) {
  for (core::SensorStatus s : {core::SensorStatus::kOk, core::SensorStatus::kInconsistent,
                               core::SensorStatus::kStepDetected}) {
    SensorEstimateRecord r = DistinctSensor();
    r.status = s;
    idl::SensorBiasEstimate w;
    ToWire(r, &w);
    ExpectSame(r, FromWire(w));
  }
}

TEST(WireSensor, NoNumberGoesOutAsNoPassesWithZeros) {
  SensorEstimateRecord r = DistinctSensor();
  r.status = core::SensorStatus::kOk;
  r.s_beta_rad = kNaN;
  r.reason.clear();
  idl::SensorBiasEstimate w;
  ToWire(r, &w);
  const SensorEstimateRecord back = FromWire(w);
  EXPECT_EQ(back.status, core::SensorStatus::kNoPasses);
  EXPECT_EQ(back.s_beta_rad, 0.0);
  EXPECT_EQ(back.sigma_s_beta_rad, 0.0);
  EXPECT_EQ(back.reason, "estimate not finite");
  // core's estimate of a sensor without passes: no NaN reaches the wire.
  ToWire(ToRecord("S", core::SensorCombiner().Estimate(), 1, 2), &w);
  EXPECT_EQ(FromWire(w).status, core::SensorStatus::kNoPasses);
  EXPECT_EQ(w.consistency_chi2(), 0.0);
  EXPECT_EQ(w.consistency_threshold(), 0.0);
}

TEST(WireSensor, NoJointOkFitSendsNoAlphaAndNaNChi2AsZero) {
  SensorEstimateRecord r = DistinctSensor();
  r.joint_fits_ok = 0;  // no ok fit: one sensor cannot observe S_alpha
  r.joint_chi2 = kNaN;  // the fit could not run
  idl::SensorBiasEstimate w;
  ToWire(r, &w);
  EXPECT_EQ(w.s_alpha_rad(), 0.0);
  EXPECT_EQ(w.sigma_s_alpha_rad(), 0.0);
  EXPECT_EQ(w.joint_s_beta_rad(), 0.0);
  EXPECT_EQ(w.joint_chi2(), 0.0);
  EXPECT_EQ(FromWire(w).joint_status, core::EstimateStatus::kWeakGeometry);
  EXPECT_EQ(FromWire(w).joint_partner_sensor_id, "THEO-7");
}

TEST(WirePass, RoundTripKeepsEveryFieldAndEnd) {
  for (core::PassEnd e : {core::PassEnd::kGap, core::PassEnd::kManoeuvre, core::PassEnd::kOpen}) {
    PassEstimateRecord r = DistinctPass();
    r.end = e;
    idl::PassBiasEstimate w;
    ToWire(r, &w);
    ExpectSame(r, FromWire(w));
  }
}

TEST(WirePass, CorePassMapsOntoTheRecord) {
  core::PassEstimate p;
  p.index = 3;
  p.t_first_ns = 10;
  p.t_last_ns = 20;
  p.n_raw_samples = 300;
  p.n_bins = 150;
  p.bin_size = 2;
  p.end = core::PassEnd::kGap;
  p.estimate.status = core::EstimateStatus::kOk;
  p.estimate.s_beta_rad = 1e-4;
  p.estimate.sigma_s_beta_rad = 1e-6;
  const PassEstimateRecord r = ToRecord("A/1", "A", p, 99);
  EXPECT_EQ(r.channel_id, "A/1");
  EXPECT_EQ(r.sensor_id, "A");
  EXPECT_EQ(r.pass_index, 3u);
  EXPECT_EQ(r.n_raw_samples, 300u);
  EXPECT_EQ(r.n_bins, 150u);
  EXPECT_EQ(r.bin_size, 2u);
  EXPECT_EQ(r.end, core::PassEnd::kGap);
  EXPECT_EQ(r.s_beta_rad, 1e-4);
  EXPECT_EQ(r.published_t_ns, 99);
}

TEST(RecordJsonSensor, EnumsAreNamesAndReadBack) {
  const nlohmann::json s = DistinctSensor();
  EXPECT_EQ(s["status"], "step_detected");
  EXPECT_EQ(s["sensor_id"], "THEO-2");
  EXPECT_EQ(s["passes_used"], 4);
  EXPECT_EQ(s.get<SensorEstimateRecord>().status, core::SensorStatus::kStepDetected);
  const nlohmann::json p = DistinctPass();
  EXPECT_EQ(p["end"], "manoeuvre");
  EXPECT_EQ(p["status"], "weak_geometry");
  EXPECT_EQ(p.get<PassEstimateRecord>().end, core::PassEnd::kManoeuvre);
  nlohmann::json bad = p;
  bad["end"] = "no_such_end";
  EXPECT_THROW(bad.get<PassEstimateRecord>(), nlohmann::json::exception);
}

}  // namespace
}  // namespace goniobias::service::wire
