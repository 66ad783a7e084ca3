// The joint-track stage without DDS: passes of one target from two station sensors whose spans
// overlap are fitted and both sensors' four biases come out within 4 sigma; passes that must
// not pair (one sensor, no overlap, another target, a sensor outside the station, a truncated
// recording) are not fitted; a refused fit is counted and published but never moves a sensor's
// numbers.
#include "pool/joint_track_stage.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "goniobias/core/synthetic_two_sensor.h"

namespace goniobias::service {
namespace {

struct Published {
  JointFit fit;
  std::array<JointState, 2> joint;
};

class JointTrackStageTest : public ::testing::Test {
 protected:
  JointTrackStageTest() {
    scenario_.s_beta_rad = {20.0 * core::kArcsecToRad, -35.0 * core::kArcsecToRad};
    scenario_.s_alpha_rad = {60.0 * core::kArcsecToRad, -45.0 * core::kArcsecToRad};
    options_.station = {{"A", scenario_.sensors[0]}, {"B", scenario_.sensors[1]}};
  }

  JointTrackStage MakeStage() {
    return JointTrackStage(options_, [this](const JointFit& f, const std::array<JointState, 2>& j,
                                            const std::array<SingleSensorState, 2>&) {
      published_.push_back({f, j});
    });
  }

  static ClosedPass PassOf(const std::string& channel, const std::string& sensor,
                           const std::vector<core::Sample>& samples) {
    ClosedPass p;
    p.channel_id = channel;
    p.sensor_id = sensor;
    p.samples = samples;
    p.t_first_ns = samples.front().t_ns;
    p.t_last_ns = samples.back().t_ns;
    return p;
  }

  core::TwoSensorScenario scenario_;
  JointTrackOptions options_;
  std::vector<Published> published_;
};

TEST_F(JointTrackStageTest, OverlappingPassesOfTwoSensorsGiveAllFourBiasesWithin4Sigma) {
  constexpr std::uint64_t kSeed = 7;
  std::mt19937_64 rng(kSeed);
  const core::TwoSensorTracks tracks = core::MakeTwoSensorTracks(scenario_, rng);
  JointTrackStage sut = MakeStage();
  ASSERT_TRUE(sut.Submit(PassOf("A/TGT-1", "A", tracks.samples[0])));
  ASSERT_TRUE(sut.Submit(PassOf("B/TGT-1", "B", tracks.samples[1])));
  EXPECT_EQ(sut.ProcessPending(), 2u);

  ASSERT_EQ(published_.size(), 1u);
  const JointFit& fit = published_[0].fit;
  EXPECT_EQ(fit.target_id, "TGT-1");
  EXPECT_EQ(fit.sensor_id[0], "A");
  EXPECT_EQ(fit.sensor_id[1], "B");
  ASSERT_EQ(fit.status, core::EstimateStatus::kOk) << fit.reason << " seed " << kSeed;
  for (std::size_t k = 0; k < 2; ++k) {
    const core::SensorBiases& b = fit.estimate.sensors[k];
    EXPECT_LT(std::abs(b.s_beta_rad - scenario_.s_beta_rad[k]), 4 * b.sigma_s_beta_rad)
        << "sensor " << k << " seed " << kSeed;
    EXPECT_LT(std::abs(b.s_alpha_rad - scenario_.s_alpha_rad[k]), 4 * b.sigma_s_alpha_rad)
        << "sensor " << k << " seed " << kSeed;
    const JointState& j = published_[0].joint[k];
    EXPECT_TRUE(j.has_ok);
    EXPECT_EQ(j.fits, 1u);
    EXPECT_DOUBLE_EQ(j.s_alpha_rad, b.s_alpha_rad);
  }
  EXPECT_EQ(sut.Joint("B").partner_sensor_id, "A");
  EXPECT_EQ(sut.counters().fits_run.load(), 1u);
  EXPECT_EQ(sut.counters().fits_ok.load(), 1u);
  EXPECT_EQ(sut.counters().fits_refused.load(), 0u);
}

TEST_F(JointTrackStageTest, PassesThatMustNotPairAreNotFitted) {
  std::mt19937_64 rng(11);
  const core::TwoSensorTracks tracks = core::MakeTwoSensorTracks(scenario_, rng);
  const std::vector<core::Sample>& a = tracks.samples[0];
  const std::vector<core::Sample>& b = tracks.samples[1];
  const std::vector<core::Sample> a_first(a.begin(), a.begin() + 1000);
  const std::vector<core::Sample> b_last(b.begin() + 2000, b.end());
  options_.station.emplace("C", scenario_.sensors[1]);
  JointTrackStage sut = MakeStage();
  sut.Submit(PassOf("A/TGT-1", "A", a));
  sut.Submit(PassOf("A2/TGT-1", "A", b));       // the same sensor: nothing to triangulate
  sut.Submit(PassOf("B/TGT-2", "B", b));        // another target
  sut.Submit(PassOf("D/TGT-1", "D", b));        // not in the station
  sut.Submit(PassOf("B", "B", b));              // no target in the id
  sut.Submit(PassOf("A/TGT-3", "A", a_first));  // TGT-3: spans that do not overlap
  sut.Submit(PassOf("C/TGT-3", "C", b_last));
  ClosedPass truncated = PassOf("B/TGT-1", "B", b);
  truncated.truncated = true;  // would pair with A/TGT-1, but holds only part of its pass
  sut.Submit(std::move(truncated));
  EXPECT_EQ(sut.ProcessPending(), 8u);
  EXPECT_TRUE(published_.empty());
  EXPECT_EQ(sut.counters().fits_run.load(), 0u);
  EXPECT_EQ(sut.counters().passes_truncated.load(), 1u);
  EXPECT_EQ(sut.counters().passes_received.load(), 8u);
  EXPECT_FALSE(sut.Joint("A").has_fit);
}

TEST_F(JointTrackStageTest, ARefusedFitIsCountedAndPublishedButNeverMovesTheNumbers) {
  std::mt19937_64 rng(13);
  const core::TwoSensorTracks good = core::MakeTwoSensorTracks(scenario_, rng);
  core::TwoSensorScenario wrong = scenario_;
  // Sensor B watches another aircraft under the same id: the rays never meet on one line.
  wrong.leg_sensor1 =
      core::TwoSensorLeg{Eigen::Vector3d(-20000.0, 30000.0, 8000.0),
                         Eigen::Vector3d(150.0, -60.0, 0.0), Eigen::Vector3d::Zero(), 300.0};
  const core::TwoSensorTracks mixed = core::MakeTwoSensorTracks(wrong, rng);
  JointTrackStage sut = MakeStage();
  sut.Submit(PassOf("A/TGT-1", "A", good.samples[0]));
  sut.Submit(PassOf("B/TGT-1", "B", good.samples[1]));
  sut.ProcessPending();
  ASSERT_EQ(published_.size(), 1u);
  ASSERT_EQ(published_[0].fit.status, core::EstimateStatus::kOk) << published_[0].fit.reason;
  const JointState before = sut.Joint("A");

  // The next pass of target TGT-9: A sees one aircraft, B another.
  sut.Submit(PassOf("A/TGT-9", "A", mixed.samples[0]));
  sut.Submit(PassOf("B/TGT-9", "B", mixed.samples[1]));
  sut.ProcessPending();
  ASSERT_EQ(published_.size(), 2u);
  const JointFit& refused = published_[1].fit;
  EXPECT_NE(refused.status, core::EstimateStatus::kOk);
  EXPECT_FALSE(refused.reason.empty());
  const JointState after = sut.Joint("A");
  EXPECT_EQ(after.status, refused.status);  // the latest fit's outcome is shown
  EXPECT_EQ(after.fits, 2u);
  EXPECT_EQ(after.fits_ok, 1u);
  EXPECT_DOUBLE_EQ(after.s_alpha_rad, before.s_alpha_rad);  // the numbers stay the ok fit's
  EXPECT_DOUBLE_EQ(after.s_beta_rad, before.s_beta_rad);
  EXPECT_DOUBLE_EQ(after.sigma_s_beta_rad, before.sigma_s_beta_rad);
  EXPECT_EQ(sut.counters().fits_refused.load(), 1u);
  EXPECT_EQ(sut.counters().fits_ok.load(), 1u);
}

TEST_F(JointTrackStageTest, TheThreadFitsWhatArrivesAndStopProcessesTheRest) {
  std::mt19937_64 rng(17);
  const core::TwoSensorTracks tracks = core::MakeTwoSensorTracks(scenario_, rng);
  JointTrackStage sut = MakeStage();
  sut.Start();
  sut.Submit(PassOf("A/TGT-1", "A", tracks.samples[0]));
  sut.Submit(PassOf("B/TGT-1", "B", tracks.samples[1]));
  sut.Stop();
  EXPECT_EQ(published_.size(), 1u);
  EXPECT_FALSE(sut.Submit(PassOf("A/TGT-1", "A", tracks.samples[0])));  // stopped: refused
  EXPECT_EQ(sut.counters().passes_dropped.load(), 1u);
}

}  // namespace
}  // namespace goniobias::service
