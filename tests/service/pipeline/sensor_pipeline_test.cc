// One sensor's pipeline with a pointing model (core/pointing_model.h): the passes it is handed
// keep their bins only when the model asks for more than s_beta; the model it holds after each
// pass is core's fit over exactly the bins of the passes so far (the live and the offline path
// both run this class); the bins it keeps are bounded by max_model_passes.
#include "pipeline/sensor_pipeline.h"

#include <gtest/gtest.h>

#include <random>
#include <span>
#include <vector>

#include "goniobias/core/synthetic_leg.h"

namespace goniobias::service {
namespace {

constexpr double kAs = core::kArcsecToRad;

std::vector<core::PassEstimate> Passes(int n, bool keep_bins, unsigned seed) {
  std::mt19937_64 rng(seed);
  core::PassConfig config;
  config.max_pass_bins = 512;
  config.keep_bins = keep_bins;
  config.split_manoeuvres = false;
  std::vector<core::PassEstimate> out;
  for (int i = 0; i < n; ++i) {
    core::StraightLegSpec leg = core::RandomStationLeg(rng);
    leg.dt_ns = 500'000'000;
    leg.t0_ns = static_cast<std::int64_t>(i) * 3'600'000'000'000LL;
    leg.pointing[core::PointingTerm::kSBeta] = 40.0 * kAs;
    leg.pointing[core::PointingTerm::kFlexure] = -30.0 * kAs;
    for (core::PassEstimate& p : core::EstimatePasses(core::MakeStraightLeg(leg, rng), config))
      out.push_back(std::move(p));
  }
  return out;
}

TEST(SensorPipeline, WithSBetaAloneNoBinsAreKeptAndNoModelIsFitted) {
  const core::SensorCombinerConfig config;
  ASSERT_FALSE(core::ModelsPointing(config));
  SensorPipeline sensor(config);
  for (const core::PassEstimate& p : Passes(3, false, 1)) {
    EXPECT_TRUE(p.bins.empty());
    (void)sensor.Add(p);
  }
  EXPECT_FALSE(sensor.model().has_value());
  EXPECT_EQ(sensor.model_passes(), 0u);
}

TEST(SensorPipeline, TheModelIsCoresFitOverTheBinsOfTheNewestPasses) {
  core::SensorCombinerConfig config;
  config.pointing.terms = {core::PointingTerm::kSBeta, core::PointingTerm::kFlexure};
  config.max_model_passes = 8;
  ASSERT_TRUE(core::ModelsPointing(config));
  const std::vector<core::PassEstimate> passes = Passes(12, true, 2);
  SensorPipeline sensor(config);
  for (std::size_t i = 0; i < passes.size(); ++i) {
    ASSERT_FALSE(passes[i].bins.empty());
    EXPECT_EQ(passes[i].bins.size(), static_cast<std::size_t>(passes[i].n_bins));
    (void)sensor.Add(passes[i]);
    ASSERT_TRUE(sensor.model().has_value());
    EXPECT_EQ(sensor.model_passes(), std::min<std::size_t>(i + 1, 8));
  }
  std::vector<std::span<const core::Sample>> newest;
  for (std::size_t i = passes.size() - 8; i < passes.size(); ++i)
    newest.emplace_back(passes[i].bins);
  const core::PointingFit direct = core::FitPointingModel(newest, config.pointing);
  const core::PointingFit& held = *sensor.model();
  ASSERT_EQ(held.status, core::PointingFitStatus::kOk) << held.reason;
  EXPECT_EQ(held.terms.rad, direct.terms.rad);
  EXPECT_EQ(held.covariance_rad2, direct.covariance_rad2);
  const core::PointingTermResult& f = held.term[static_cast<int>(core::PointingTerm::kFlexure)];
  EXPECT_NEAR(f.value_rad, -30.0 * kAs, 4.0 * f.sigma_rad);
}

}  // namespace
}  // namespace goniobias::service
