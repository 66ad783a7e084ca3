// The wire unit for compensated angles: corrected samples -> CorrectedAngleSampleBatch -> records
// keeps every field, names the applied estimate by its source, keeps the batch bound, and the
// records' JSON (the monitor's "corrected_sample" lines).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "dds/wire.h"

namespace goniobias::service::wire {
namespace {

CorrectedSample Distinct(std::uint64_t k, core::CorrectionSource source) {
  CorrectedSample s;
  s.seq = 100 + k;
  s.sample.t_ns = 1'000'000 + static_cast<std::int64_t>(k);
  s.sample.beta_rad = 0.25 + 1e-3 * static_cast<double>(k);
  s.sample.alpha_rad = -1.5;
  s.sample.sigma_beta_rad = 2e-5;
  s.sample.sigma_alpha_rad = 3e-5;
  s.applied.source = source;
  if (source != core::CorrectionSource::kNone) {
    s.applied.estimate = {true, 1.5e-4, 4e-6, 999, 7 + k};
  }
  s.corrected = core::ApplyCorrection(s.sample.beta_rad, s.sample.sigma_beta_rad, s.applied);
  return s;
}

TEST(WireCorrected, EveryFieldSurvivesTheRoundTripAndTheEstimateIsNamedBySource) {
  const std::vector<CorrectedSample> in = {Distinct(0, core::CorrectionSource::kNone),
                                           Distinct(1, core::CorrectionSource::kChannel),
                                           Distinct(2, core::CorrectionSource::kSensor)};
  idl::CorrectedAngleSampleBatch w;
  ASSERT_EQ(ToWire("THEO-1/F2", "THEO-1", in, &w), 3U);
  std::vector<CorrectedSampleRecord> out;
  FromWire(w, &out);
  ASSERT_EQ(out.size(), 3U);
  const char* names[] = {"none", "channel", "sensor"};
  const char* ids[] = {"", "THEO-1/F2", "THEO-1"};
  for (std::size_t i = 0; i < 3; ++i) {
    SCOPED_TRACE(i);
    const CorrectedSample& s = in[i];
    const CorrectedSampleRecord& r = out[i];
    EXPECT_EQ(r.channel_id, "THEO-1/F2");
    EXPECT_EQ(r.sensor_id, "THEO-1");
    EXPECT_EQ(r.seq, s.seq);
    EXPECT_EQ(r.t_ns, s.sample.t_ns);
    EXPECT_EQ(r.beta_rad, s.sample.beta_rad);
    EXPECT_EQ(r.alpha_rad, s.sample.alpha_rad);
    EXPECT_EQ(r.sigma_beta_rad, s.sample.sigma_beta_rad);
    EXPECT_EQ(r.sigma_alpha_rad, s.sample.sigma_alpha_rad);
    EXPECT_EQ(r.beta_corrected_rad, s.corrected.beta_corrected_rad);
    EXPECT_EQ(r.sigma_beta_corrected_rad, s.corrected.sigma_beta_corrected_rad);
    EXPECT_EQ(r.source, names[i]);
    EXPECT_EQ(r.estimate_id, ids[i]);
    EXPECT_EQ(r.estimate_seq, s.applied.estimate.seq);
    EXPECT_EQ(r.estimate_t_ns, s.applied.estimate.t_ns);
    EXPECT_EQ(r.estimate_s_beta_rad, s.applied.estimate.s_beta_rad);
    EXPECT_EQ(r.estimate_sigma_s_beta_rad, s.applied.estimate.sigma_s_beta_rad);
  }
  EXPECT_EQ(out[0].beta_corrected_rad, out[0].beta_rad);  // none: unchanged
  const nlohmann::json j = out[2];
  EXPECT_EQ(j["source"], "sensor");
  EXPECT_EQ(j["estimate_id"], "THEO-1");
  EXPECT_EQ(j["beta_corrected_rad"].get<double>(), out[2].beta_corrected_rad);
}

TEST(WireCorrected, AtMostTheBatchBoundIsWritten) {
  const std::vector<CorrectedSample> in(idl::kBatchMaxSamples + 5,
                                        Distinct(0, core::CorrectionSource::kSensor));
  idl::CorrectedAngleSampleBatch w;
  EXPECT_EQ(ToWire("C", "S", in, &w), idl::kBatchMaxSamples);
  EXPECT_EQ(w.samples().size(), idl::kBatchMaxSamples);
  static_assert(kMaxCorrectedBatch <= idl::kBatchMaxSamples, "the pool's batches fit the IDL");
}

}  // namespace
}  // namespace goniobias::service::wire
