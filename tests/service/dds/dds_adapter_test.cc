// The Fast DDS adapter in-process: resource limits beyond Fast DDS's default 10 instances,
// TRANSIENT_LOCAL late joining, and the never-NaN mapping of estimates.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <map>
#include <set>
#include <thread>

#include "dds/dds_node.h"
#include "integration/process_util.h"

namespace goniobias::service {
namespace {

DdsNodeOptions Options(int domain, std::uint32_t channels) {
  DdsNodeOptions o;
  o.domain_id = domain;
  o.participant_profile = "goniobias_udp_loopback";
  o.max_channels = channels;
  return o;
}

TEST(DdsRecord, ErrorStatusesCarryZerosNeverNaN) {
  core::BiasEstimate e;  // kTooFewSamples, all NaN
  const EstimateRecord r = ToRecord("c", e, 1, 2);
  EXPECT_EQ(r.status, "too_few_samples");
  for (double x : {r.s_beta_rad, r.sigma_s_beta_rad, r.crlb_sigma_s_beta_rad, r.chi2,
                   r.plane_inclination_rad, r.plane_node_rad, r.drift_lr_chi2,
                   r.triple_s_beta_rad, r.triple_sigma_s_beta_rad}) {
    EXPECT_EQ(x, 0.0);
  }
}

TEST(DdsRecord, AnOkStatusWithANaNNumberIsDowngradedNotPublishedAsNaN) {
  core::BiasEstimate e;
  e.status = core::EstimateStatus::kOk;
  e.s_beta_rad = 1e-4;
  e.sigma_s_beta_rad = core::kNaN;
  const EstimateRecord r = ToRecord("c", e, 1, 2);
  EXPECT_EQ(r.status, "fit_diverged");
  EXPECT_EQ(r.s_beta_rad, 0.0);
  EXPECT_EQ(r.sigma_s_beta_rad, 0.0);
  EXPECT_FALSE(r.reason.empty());
}

TEST(DdsNode, DeliversFiftyChannelsPastTheDefaultTenInstanceLimit) {
  const int domain = testing::TestDomain(5);
  DdsNode service(Options(domain, 50));
  service.EnableServe();
  DdsNode station(Options(domain, 50));
  station.EnableSampleWriters();
  ASSERT_TRUE(station.WaitSampleReadersMatched(1, 20000));
  for (int k = 0; k < 50; ++k) {
    InputSample s;
    s.seq = 1;
    s.sample.t_ns = 5;
    s.sample.beta_rad = 0.1 * k / 50.0;
    ASSERT_TRUE(station.WriteSample("c" + std::to_string(k), s));
  }
  std::vector<InputSample> batch(3);
  for (int i = 0; i < 3; ++i) batch[i].seq = static_cast<std::uint64_t>(i + 2);
  ASSERT_TRUE(station.WriteBatch("c0", batch));
  std::set<std::string> seen;
  std::size_t n = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (n < 53 && std::chrono::steady_clock::now() < end) {
    service.WaitForData(100000);
    n += service.TakeSamples([&](std::string_view id, const InputSample&) {
      seen.insert(std::string(id));
    });
  }
  EXPECT_EQ(seen.size(), 50u);
  EXPECT_EQ(n, 53u);
}

TEST(DdsNode, LateJoiningReaderGetsTheLatestEstimateOfEveryChannel) {
  const int domain = testing::TestDomain(6);
  DdsNode service(Options(domain, 200));
  service.EnableServe();
  core::BiasEstimate e;
  e.status = core::EstimateStatus::kOk;
  e.method = core::EstimateMethod::kTriples;
  e.sigma_s_beta_rad = 1e-5;
  for (std::uint64_t seq = 1; seq <= 2; ++seq) {
    for (int k = 0; k < 200; ++k) {
      e.s_beta_rad = 1e-4 * k + static_cast<double>(seq);
      e.n_samples = static_cast<int>(seq);
      ASSERT_TRUE(service.WriteEstimate("c" + std::to_string(k), e, seq, 1));
    }
  }
  DdsNode late(Options(domain, 200));  // joins after every write
  late.EnableMonitor();
  std::map<std::string, EstimateRecord> got;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (got.size() < 200 && std::chrono::steady_clock::now() < end) {
    late.TakeEstimates([&](const EstimateRecord& r) { got[r.channel_id] = r; });
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(got.size(), 200u);
  for (const auto& [id, r] : got) {
    EXPECT_EQ(r.estimate_seq, 2u) << id << ": KEEP_LAST 1 keeps the latest only";
    EXPECT_EQ(r.status, "ok");
    EXPECT_EQ(r.method, "triples");
  }
}

}  // namespace
}  // namespace goniobias::service
