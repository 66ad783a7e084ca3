// The consumer-side order of estimates (dds/estimate_order.h): within one service instance by
// estimate_seq, across a restart always, between overlapping replicas by t_ns.
#include "dds/estimate_order.h"

#include <gtest/gtest.h>

namespace goniobias::service {
namespace {

constexpr std::int64_t kS = 1'000'000'000;

EstimateRecord Estimate(std::uint64_t instance, std::int64_t start_t_ns, std::uint64_t seq,
                        std::int64_t t_ns, std::int64_t published_t_ns) {
  EstimateRecord r;
  r.channel_id = "c";
  r.service_instance_id = instance;
  r.service_start_t_ns = start_t_ns;
  r.estimate_seq = seq;
  r.t_ns = t_ns;
  r.published_t_ns = published_t_ns;
  return r;
}

TEST(EstimateOrder, ARestartedServicesEstimatesAreDeliveredThoughSeqAndTimeStartOver) {
  EstimateOrder sut;
  EXPECT_TRUE(sut.Accept(Estimate(7, 100 * kS, 41, 900 * kS, 200 * kS)));
  // Restarted at 300 s, after the old instance's last estimate (published at 200 s), on a replay
  // that starts over in sample time: seq 1 and an older t_ns, and every later one too.
  EXPECT_TRUE(sut.Accept(Estimate(9, 300 * kS, 1, 10 * kS, 301 * kS)));
  EXPECT_TRUE(sut.Accept(Estimate(9, 300 * kS, 2, 20 * kS, 302 * kS)));
  // A late copy of the dead instance's estimate is old news now.
  EXPECT_FALSE(sut.Accept(Estimate(7, 100 * kS, 42, 950 * kS, 200 * kS)));
}

TEST(EstimateOrder, WithinOneInstanceSeqDecidesNotSampleTime) {
  EstimateOrder sut;
  EXPECT_TRUE(sut.Accept(Estimate(7, 100 * kS, 1, 50 * kS, 101 * kS)));
  EXPECT_FALSE(sut.Accept(Estimate(7, 100 * kS, 1, 50 * kS, 101 * kS))) << "a DDS duplicate";
  // The channel's window restarted on a new timeline: t_ns went back, seq did not.
  EXPECT_TRUE(sut.Accept(Estimate(7, 100 * kS, 2, 5 * kS, 102 * kS)));
  EXPECT_FALSE(sut.Accept(Estimate(7, 100 * kS, 1, 60 * kS, 101 * kS))) << "seq went back";
}

TEST(EstimateOrder, OverlappingReplicasAreOrderedBySampleTime) {
  EstimateOrder sut;
  // A standby pair: both started before either published; a take-over's first estimate can be
  // older than (or equal to) the old owner's last one, and is dropped.
  EXPECT_TRUE(sut.Accept(Estimate(7, 100 * kS, 30, 500 * kS, 200 * kS)));
  EXPECT_FALSE(sut.Accept(Estimate(8, 150 * kS, 29, 499 * kS, 201 * kS)));
  EXPECT_FALSE(sut.Accept(Estimate(8, 150 * kS, 30, 500 * kS, 201 * kS)));
  EXPECT_TRUE(sut.Accept(Estimate(8, 150 * kS, 31, 501 * kS, 202 * kS)));
  // And back to the first replica, by the same rule.
  EXPECT_FALSE(sut.Accept(Estimate(7, 100 * kS, 31, 501 * kS, 203 * kS)));
  EXPECT_TRUE(sut.Accept(Estimate(7, 100 * kS, 32, 502 * kS, 203 * kS)));
}

TEST(EstimateOrder, EstimatesWithoutAnInstanceFallBackToSampleTime) {
  EstimateOrder sut;
  EXPECT_TRUE(sut.Accept(Estimate(0, 0, 1, 100, 0)));
  EXPECT_FALSE(sut.Accept(Estimate(0, 0, 2, 90, 0)));
  EXPECT_FALSE(sut.Accept(Estimate(0, 0, 3, 100, 0)));
  EXPECT_TRUE(sut.Accept(Estimate(0, 0, 4, 110, 0)));
}

TEST(EstimateOrder, ChannelsAreOrderedIndependently) {
  EstimateOrder sut;
  EstimateRecord a = Estimate(7, 100 * kS, 5, 50 * kS, 101 * kS);
  EstimateRecord b = a;
  b.channel_id = "d";
  b.estimate_seq = 1;
  EXPECT_TRUE(sut.Accept(a));
  EXPECT_TRUE(sut.Accept(b));
}

}  // namespace
}  // namespace goniobias::service
