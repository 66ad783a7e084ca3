// The wire unit: record -> IDL type -> record for every type, enums preserved, the never-NaN
// rule, ids at their bound.
#include "dds/wire.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "test_units.h"

namespace goniobias::service::wire {
namespace {

using test_units::kNaN;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Every status core knows (core/include/goniobias/core/estimator.h, in declaration order).
const std::vector<core::EstimateStatus> kStatuses = {core::EstimateStatus::kOk,
                                                     core::EstimateStatus::kWeakGeometry,
                                                     core::EstimateStatus::kNonPlanar,
                                                     core::EstimateStatus::kTooFewSamples,
                                                     core::EstimateStatus::kDegenerateGeometry,
                                                     core::EstimateStatus::kNoRootInBound,
                                                     core::EstimateStatus::kFitDiverged,
                                                     core::EstimateStatus::kSegmented,
                                                     core::EstimateStatus::kModelSensitive,
                                                     core::EstimateStatus::kMultiPass};

// A record with a distinct value in every wire field.
EstimateRecord DistinctEstimate() {
  EstimateRecord r;
  r.channel_id = "sensor-7";
  r.status = core::EstimateStatus::kSegmented;
  r.method = core::EstimateMethod::kFit;
  r.reason = "plane changed at t=3";
  r.t_ns = 1001;
  r.t_first_ns = 1002;
  r.s_beta_rad = 1.5e-4;
  r.sigma_s_beta_rad = 2.5e-6;
  r.crlb_sigma_s_beta_rad = 2.25e-6;
  r.chi2 = 101.5;
  r.n_samples = 103;
  r.dof = 100;
  r.plane_inclination_rad = 0.75;
  r.plane_node_rad = -1.25;
  r.drift_lr_chi2 = 3.5;
  r.triple_s_beta_rad = 1.75e-4;
  r.triple_sigma_s_beta_rad = 4.5e-6;
  r.n_triples_used = 30;
  r.n_triples_rejected = 4;
  r.estimate_seq = 77;
  r.published_t_ns = 1003;
  r.arc_rad = 0.5;
  r.n_samples_window = 210;
  r.n_outliers = 5;
  r.change_point_t_ns = 1004;
  r.fit_s_beta_rad = 1.625e-4;
  r.fit_sigma_s_beta_rad = 2.375e-6;
  r.sigma_source = "residuals";
  r.noise_scale_beta = 1.875;
  r.noise_scale_alpha = 0.4375;
  r.chi2_test_applied = true;
  r.service_instance_id = 0xfedcba9876543210ULL;
  r.service_start_t_ns = 1005;
  return r;
}

EstimateRecord RoundTrip(const EstimateRecord& r) {
  idl::BiasEstimate w;
  ToWire(r, &w);
  return FromWire(w);
}

void ExpectSameEstimate(const EstimateRecord& a, const EstimateRecord& b) {
  // Compared through JSON: every field of the record, by name, so that a field the wire unit
  // forgets shows up here by name.
  nlohmann::json ja = a, jb = b;
  ja.erase("publisher");  // reader side only
  jb.erase("publisher");
  EXPECT_EQ(ja.dump(), jb.dump());
}

TEST(WireEstimate, RoundTripKeepsEveryField) {
  const EstimateRecord sut = DistinctEstimate();
  ExpectSameEstimate(sut, RoundTrip(sut));
}

TEST(WireEstimate, RoundTripKeepsEveryStatusAndMethod) {
  for (core::EstimateStatus s : kStatuses) {
    for (core::EstimateMethod m : {core::EstimateMethod::kNone, core::EstimateMethod::kTriples,
                                   core::EstimateMethod::kFit}) {
      EstimateRecord r = DistinctEstimate();
      r.status = s;
      r.method = m;
      const EstimateRecord back = RoundTrip(r);
      EXPECT_EQ(back.status, s) << core::ToString(s);
      EXPECT_EQ(back.method, m) << core::ToString(m);
    }
  }
}

TEST(WireEstimate, StatusesWithoutNumbersCarryZeros) {
  for (core::EstimateStatus s : kStatuses) {
    if (core::HasEstimate(s)) continue;
    EstimateRecord r = DistinctEstimate();
    r.status = s;
    const EstimateRecord back = RoundTrip(r);
    EXPECT_EQ(back.s_beta_rad, 0.0) << core::ToString(s);
    EXPECT_EQ(back.sigma_s_beta_rad, 0.0) << core::ToString(s);
    EXPECT_EQ(back.status, s);
  }
}

TEST(WireEstimate, ANaNEstimateWithAnOkStatusGoesOutAsFitDivergedWithZeros) {
  for (double bad : {kNaN, kInf, -kInf}) {
    EstimateRecord r = DistinctEstimate();
    r.status = core::EstimateStatus::kOk;
    r.reason.clear();
    r.sigma_s_beta_rad = bad;
    idl::BiasEstimate w;
    ToWire(r, &w);
    EXPECT_EQ(w.status(), idl::ESTIMATE_FIT_DIVERGED);
    EXPECT_EQ(w.s_beta_rad(), 0.0);
    EXPECT_EQ(w.sigma_s_beta_rad(), 0.0);
    EXPECT_EQ(std::string(View(w.reason())), "estimate not finite");
  }
}

TEST(WireEstimate, AGivenReasonIsKeptWhenTheStatusIsDowngraded) {
  EstimateRecord r = DistinctEstimate();
  r.status = core::EstimateStatus::kWeakGeometry;
  r.s_beta_rad = kNaN;
  r.reason = "short arc";
  const EstimateRecord back = RoundTrip(r);
  EXPECT_EQ(back.status, core::EstimateStatus::kFitDiverged);
  EXPECT_EQ(back.reason, "short arc");
}

TEST(WireEstimate, NoNonFiniteNumberReachesTheWireFromCoresDefaultEstimate) {
  // core's default report: kTooFewSamples, every number NaN.
  const core::BiasEstimate e;
  idl::BiasEstimate w;
  ToWire(ToRecord("c", e, 1, 2), &w);
  EXPECT_EQ(w.status(), idl::ESTIMATE_TOO_FEW_SAMPLES);
  for (double x :
       {w.s_beta_rad(), w.sigma_s_beta_rad(), w.crlb_sigma_s_beta_rad(), w.chi2(),
        w.plane_inclination_rad(), w.plane_node_rad(), w.drift_lr_chi2(), w.triple_s_beta_rad(),
        w.triple_sigma_s_beta_rad(), w.arc_rad(), w.fit_s_beta_rad(), w.fit_sigma_s_beta_rad(),
        w.noise_scale_beta(), w.noise_scale_alpha()}) {
    EXPECT_EQ(x, 0.0);
  }
}

TEST(WireEstimate, CoreEstimateMapsOntoTheRecord) {
  core::BiasEstimate e;
  e.status = core::EstimateStatus::kModelSensitive;
  e.method = core::EstimateMethod::kTriples;
  e.reason = "plane turn";
  e.s_beta_rad = 1e-4;
  e.sigma_s_beta_rad = 2e-6;
  e.n_samples = 12;
  e.dof = -3;  // negative counts become 0
  e.t_first_ns = 5;
  e.t_last_ns = 9;
  const EstimateRecord sut = ToRecord("ch", e, 4, 123);
  EXPECT_EQ(sut.channel_id, "ch");
  EXPECT_EQ(sut.status, core::EstimateStatus::kModelSensitive);
  EXPECT_EQ(sut.method, core::EstimateMethod::kTriples);
  EXPECT_EQ(sut.reason, "plane turn");
  EXPECT_EQ(sut.s_beta_rad, 1e-4);
  EXPECT_EQ(sut.n_samples, 12u);
  EXPECT_EQ(sut.dof, 0u);
  EXPECT_EQ(sut.t_first_ns, 5);
  EXPECT_EQ(sut.t_ns, 9);
  EXPECT_EQ(sut.estimate_seq, 4u);
  EXPECT_EQ(sut.published_t_ns, 123);
  EXPECT_EQ(sut.sigma_source, "declared");
  e.sigma_source = core::SigmaSource::kResiduals;
  e.noise_scale_beta = 2.0;
  EXPECT_EQ(ToRecord("ch", e, 4, 123).sigma_source, "residuals");
  EXPECT_EQ(ToRecord("ch", e, 4, 123).noise_scale_beta, 2.0);
}

TEST(WireEstimate, AnUnknownWireStatusReadsAsFitDiverged) {
  EXPECT_EQ(FromWire(static_cast<idl::EstimateStatus>(200)), core::EstimateStatus::kFitDiverged);
}

TEST(WireChannelStatus, RoundTripKeepsEveryField) {
  ChannelStatusRecord r;
  r.channel_id = "c-3";
  r.published_t_ns = 11;
  r.samples_received = 12;
  r.samples_accepted = 13;
  r.rejected = {14, 15, 16, 17, 18, 19, 25, 26, 27, 28, 41};
  r.estimates_published = 20;
  r.last_sample_t_ns = 21;
  r.last_receive_t_ns = 22;
  r.stale = true;
  r.last_estimate_status = core::EstimateStatus::kNonPlanar;
  r.worker = 23;
  r.seq_gaps = 24;
  r.timeline_resets = 29;
  r.seq_reordered = 42;
  r.estimates_deferred = 43;
  r.error = "std::bad_alloc";
  idl::ChannelStatus w;
  ToWire(r, &w);
  const ChannelStatusRecord back = FromWire(w);
  EXPECT_EQ(nlohmann::json(back).dump(), nlohmann::json(r).dump());
}

TEST(WireChannelStatus, NoEstimateYetRoundTripsAsNone) {
  ChannelStatusRecord r;
  r.channel_id = "c";
  r.estimates_published = 0;
  idl::ChannelStatus w;
  ToWire(r, &w);
  EXPECT_FALSE(FromWire(w).last_estimate_status.has_value());
}

TEST(WireChannelStatus, EveryLastStatusIsPreserved) {
  for (core::EstimateStatus s : kStatuses) {
    ChannelStatusRecord r;
    r.estimates_published = 1;
    r.last_estimate_status = s;
    idl::ChannelStatus w;
    ToWire(r, &w);
    EXPECT_EQ(FromWire(w).last_estimate_status, s) << core::ToString(s);
  }
}

TEST(WireServiceStatus, RoundTripKeepsEveryField) {
  ServiceStatusRecord r;
  r.service_name = "goniobias-1-of-3";
  r.published_t_ns = 31;
  r.channels_active = 32;
  r.max_channels = 33;
  r.samples_received = 34;
  r.samples_accepted = 35;
  r.samples_rejected = 36;
  r.rejected_channel_limit = 37;
  r.rejected_invalid_channel_id = 38;
  r.estimates_published = 39;
  r.shutting_down = true;
  r.rejected_sensor_not_permitted = 40;
  idl::ServiceStatus w;
  ToWire(r, &w);
  EXPECT_EQ(nlohmann::json(FromWire(w)).dump(), nlohmann::json(r).dump());
}

TEST(WireSample, SingleAndBatchedSamplesRoundTrip) {
  InputSample s;
  s.seq = 42;
  s.sample.t_ns = 43;
  s.sample.beta_rad = 0.25;
  s.sample.alpha_rad = -2.5;
  s.sample.sigma_beta_rad = 1e-5;
  s.sample.sigma_alpha_rad = 2e-5;
  idl::AngleSample one;
  ToWire("id", s, &one);
  const InputSample back = SampleFromWire(one);
  EXPECT_EQ(std::string(View(one.channel_id())), "id");
  EXPECT_EQ(back.seq, s.seq);
  EXPECT_EQ(back.sample.t_ns, s.sample.t_ns);
  EXPECT_EQ(back.sample.beta_rad, s.sample.beta_rad);
  EXPECT_EQ(back.sample.alpha_rad, s.sample.alpha_rad);
  EXPECT_EQ(back.sample.sigma_beta_rad, s.sample.sigma_beta_rad);
  EXPECT_EQ(back.sample.sigma_alpha_rad, s.sample.sigma_alpha_rad);

  std::vector<InputSample> many(3, s);
  many[2].seq = 44;
  idl::AngleSampleBatch batch;
  EXPECT_EQ(ToWire("id", many, &batch), 3u);
  ASSERT_EQ(batch.samples().size(), 3u);
  EXPECT_EQ(SampleFromWire(batch.samples()[2]).seq, 44u);
  EXPECT_EQ(SampleFromWire(batch.samples()[0]).sample.alpha_rad, -2.5);
}

TEST(WireSample, ABatchIsCutAtItsBound) {
  const std::vector<InputSample> many(idl::kBatchMaxSamples + 5);
  idl::AngleSampleBatch batch;
  EXPECT_EQ(ToWire("id", many, &batch), std::size_t{idl::kBatchMaxSamples});
  EXPECT_EQ(batch.samples().size(), std::size_t{idl::kBatchMaxSamples});
}

TEST(WireIds, AnIdAtTheBoundRoundTripsAndOneBeyondIsCut) {
  const std::string at_bound(idl::kChannelIdMaxLength, 'x');
  EstimateRecord r = DistinctEstimate();
  r.channel_id = at_bound;
  EXPECT_EQ(RoundTrip(r).channel_id, at_bound);
  r.channel_id = at_bound + "yz";
  EXPECT_EQ(RoundTrip(r).channel_id, at_bound);

  ChannelStatusRecord c;
  c.channel_id = at_bound;
  idl::ChannelStatus cw;
  ToWire(c, &cw);
  EXPECT_EQ(FromWire(cw).channel_id, at_bound);

  idl::AngleSample sw;
  ToWire(at_bound + "z", InputSample{}, &sw);
  EXPECT_EQ(View(sw.channel_id()), at_bound);
}

TEST(WireIds, AReasonBeyondItsBoundIsCut) {
  EstimateRecord r = DistinctEstimate();
  r.reason = std::string(200, 'r');
  EXPECT_EQ(RoundTrip(r).reason, std::string(128, 'r'));
}

// The writers reuse one wire object per topic. Fast DDS 2.9's fixed_string::assign(data, n) does
// not write a terminator, and the generated serializer sends c_str(): a shorter id after a longer
// one went out with the longer one's tail ("polar-plane" after "sensor04-obj01" arrived as
// "polar-planej01"), as its key too. c_str() is what goes on the wire, so that is what is checked.
TEST(WireIds, AReusedWireObjectCarriesAShorterIdExactly) {
  const std::string longer = "sensor04-obj01", shorter = "polar-plane";
  idl::AngleSample sw;
  ToWire(longer, InputSample{}, &sw);
  ToWire(shorter, InputSample{}, &sw);
  EXPECT_STREQ(sw.channel_id().c_str(), shorter.c_str());

  idl::AngleSampleBatch bw;
  const std::vector<InputSample> one(1);
  ToWire(longer, one, &bw);
  ToWire(shorter, one, &bw);
  EXPECT_STREQ(bw.channel_id().c_str(), shorter.c_str());

  EstimateRecord r = DistinctEstimate();
  idl::BiasEstimate ew;
  r.channel_id = longer;
  r.reason = "a longer reason than the next";
  ToWire(r, &ew);
  r.channel_id = shorter;
  r.reason = "short";
  ToWire(r, &ew);
  EXPECT_STREQ(ew.channel_id().c_str(), shorter.c_str());
  EXPECT_STREQ(ew.reason().c_str(), "short");

  ChannelStatusRecord c;
  idl::ChannelStatus cw;
  c.channel_id = longer;
  ToWire(c, &cw);
  c.channel_id = shorter;
  ToWire(c, &cw);
  EXPECT_STREQ(cw.channel_id().c_str(), shorter.c_str());
}

}  // namespace
}  // namespace goniobias::service::wire
