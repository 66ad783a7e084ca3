// The Fast DDS adapter's endpoint roles in-process, on loopback with test-only domains:
// resource limits beyond Fast DDS's default 10 instances, ingest on the receive thread and
// by explicit take, TRANSIENT_LOCAL late joining, the never-NaN rule end to end, status topics,
// the monitor's t_ns order, and roles sharing one participant.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "common/clock.h"
#include "dds/estimate_publisher.h"
#include "dds/monitor_reader.h"
#include "dds/participant.h"
#include "dds/sample_ingest.h"
#include "dds/sample_writer.h"
#include "integration/process_util.h"

namespace goniobias::service {
namespace {

using std::chrono::steady_clock;

ParticipantOptions Options(int domain) {
  ParticipantOptions o;
  o.domain_id = domain;
  o.participant_profile = "goniobias_udp_loopback";
  return o;
}

// Polls `take` (which returns how many records it delivered) until `done` or 20 s.
template <typename Take, typename Done>
void PollUntil(Take&& take, Done&& done) {
  const auto end = steady_clock::now() + std::chrono::seconds(20);
  while (!done() && steady_clock::now() < end) {
    take();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

// Discovery is per side, and a best-effort reader drops what a writer it has not matched yet
// sends (0 of 53 samples arrived once in CI when only the writer side had matched): both input
// topics, both sides.
bool BothSidesMatched(SampleWriter& writer, const SampleIngest& ingest) {
  return writer.WaitReadersMatched(1, 20000) &&
         testing::WaitUntil(
             [&] {
               const SampleIngest::Counters c = ingest.counters();
               return c.single_writers_matched >= 1 && c.batch_writers_matched >= 1;
             },
             std::chrono::seconds(20));
}

InputSample Sample(std::uint64_t seq, double beta_rad) {
  InputSample s;
  s.seq = seq;
  s.sample.t_ns = static_cast<std::int64_t>(seq) * 1000;
  s.sample.beta_rad = beta_rad;
  return s;
}

TEST(SampleIngest, TakesFiftyChannelsPastTheDefaultTenInstanceLimit) {
  const int domain = testing::TestDomain(5);
  Participant service(Options(domain));
  SampleIngestOptions io;
  io.max_channels = 50;
  SampleIngest sut(service, io);
  Participant station(Options(domain));
  SampleWriterOptions wo;
  wo.max_channels = 50;
  SampleWriter writer(station, wo);
  ASSERT_TRUE(BothSidesMatched(writer, sut));
  for (int k = 0; k < 50; ++k) {
    ASSERT_TRUE(writer.WriteSample("c" + std::to_string(k), Sample(1, 0.1 * k / 50.0)));
  }
  const std::vector<InputSample> batch = {Sample(2, 0.0), Sample(3, 0.0), Sample(4, 0.0)};
  ASSERT_TRUE(writer.WriteBatch("c0", batch));
  std::set<std::string> seen;
  std::vector<std::uint64_t> c0_seqs;
  std::size_t n = 0;
  const auto end = steady_clock::now() + std::chrono::seconds(20);
  while (n < 53 && steady_clock::now() < end) {
    sut.WaitForData(100000);
    n += sut.TakeSamples([&](std::string_view id, const InputSample& s) {
      seen.insert(std::string(id));
      if (id == "c0") c0_seqs.push_back(s.seq);
    });
  }
  EXPECT_EQ(seen.size(), 50u);
  EXPECT_EQ(n, 53u);
  EXPECT_EQ(c0_seqs, (std::vector<std::uint64_t>{1, 2, 3, 4})) << "per-channel order is kept";
  EXPECT_EQ(writer.counters().write_failures, 0u);
  EXPECT_GE(sut.counters().sample_writers_matched, 1u);
}

// More new ids than the readers' instance limit (2 x max_channels + 256) on both input topics while
// nothing takes: DDS refuses the excess. Every sample is then either delivered or counted by the
// readers (before, the two readers' reports shared one total and overwrote each other).
TEST(SampleIngest, SamplesBeyondTheInstanceLimitOfBothReadersAreAllCounted) {
  const int domain = testing::TestDomain(1);
  Participant service(Options(domain));
  SampleIngestOptions io;
  io.max_channels = 2;  // 260 instances per reader
  SampleIngest sut(service, io);
  Participant station(Options(domain));
  SampleWriterOptions wo;
  wo.max_channels = 1000;
  SampleWriter writer(station, wo);
  ASSERT_TRUE(BothSidesMatched(writer, sut));
  constexpr int kIds = 350;
  for (int k = 0; k < kIds; ++k) {
    ASSERT_TRUE(writer.WriteSample("s" + std::to_string(k), Sample(1, 0.0)));
    const std::vector<InputSample> one = {Sample(1, 0.0)};
    ASSERT_TRUE(writer.WriteBatch("b" + std::to_string(k), one));
  }
  // And a sample of a known channel after the flood.
  ASSERT_TRUE(writer.WriteSample("s0", Sample(2, 0.0)));
  ASSERT_TRUE(writer.WriteBatch("b0", std::vector<InputSample>{Sample(2, 0.0)}));
  constexpr std::size_t kSent = 2 * kIds + 2;
  std::size_t delivered = 0;
  auto accounted = [&] {
    const SampleIngest::Counters c = sut.counters();
    return delivered + c.samples_rejected + c.samples_lost;
  };
  // Not started: the histories fill up to their limits before the first take.
  const auto end = steady_clock::now() + std::chrono::seconds(20);
  while (accounted() < kSent && steady_clock::now() < end) {
    sut.WaitForData(100000);
    delivered += sut.TakeSamples([](std::string_view, const InputSample&) {});
  }
  const SampleIngest::Counters c = sut.counters();
  EXPECT_EQ(accounted(), kSent) << "delivered " << delivered << " rejected " << c.samples_rejected
                                << " lost " << c.samples_lost;
  EXPECT_LT(delivered, kSent) << "the limit was not reached";
  // Fast DDS 2.9.1 does not reclaim the emptied instances of a live writer: new ids stay
  // refused (measured: 0 of 100 delivered). Whatever it does, each is delivered or counted.
  const std::uint64_t lost_before = sut.counters().samples_lost;
  for (int k = 0; k < 100; ++k) {
    ASSERT_TRUE(writer.WriteSample("n" + std::to_string(k), Sample(1, 0.0)));
  }
  ASSERT_TRUE(writer.WriteSample("s1", Sample(2, 0.0)));
  std::size_t later = 0;
  auto later_accounted = [&] { return later + sut.counters().samples_lost - lost_before; };
  const auto end2 = steady_clock::now() + std::chrono::seconds(10);
  while (later_accounted() < 101 && steady_clock::now() < end2) {
    sut.WaitForData(100000);
    later += sut.TakeSamples([](std::string_view, const InputSample&) {});
  }
  EXPECT_EQ(later_accounted(), 101u) << "delivered " << later;
}

TEST(SampleIngest, StartedItDeliversOnTheReceiveThreadsAndStopEndsDelivery) {
  const int domain = testing::TestDomain(7);
  Participant service(Options(domain));
  SampleIngest sut(service, SampleIngestOptions{});
  Participant station(Options(domain));
  SampleWriter writer(station, SampleWriterOptions{});
  ASSERT_TRUE(BothSidesMatched(writer, sut));
  std::atomic<std::size_t> delivered{0};
  std::atomic<int> concurrent{0}, max_concurrent{0};
  sut.Start([&](std::string_view, const InputSample&) {
    const int now = concurrent.fetch_add(1) + 1;
    int seen = max_concurrent.load();
    while (now > seen && !max_concurrent.compare_exchange_weak(seen, now)) {
    }
    delivered.fetch_add(1);
    concurrent.fetch_sub(1);
  });
  for (std::uint64_t i = 1; i <= 200; ++i) {
    ASSERT_TRUE(writer.WriteSample("c" + std::to_string(i % 20), Sample(i, 0.0)));
  }
  const auto end = steady_clock::now() + std::chrono::seconds(20);
  while (delivered.load() < 200 && steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  sut.Stop();
  const std::size_t at_stop = delivered.load();
  EXPECT_EQ(at_stop, 200u);
  EXPECT_EQ(max_concurrent.load(), 1) << "the callback is never called concurrently";
  ASSERT_TRUE(writer.WriteSample("late", Sample(1000, 0.0)));
  // The late sample reaches the reader and waits there: an explicit take gets it, which proves it
  // arrived after Stop() without a callback (instead of sleeping and hoping it had arrived).
  std::size_t taken = 0;
  const auto end_late = steady_clock::now() + std::chrono::seconds(20);
  while (taken == 0 && steady_clock::now() < end_late) {
    sut.WaitForData(100'000);
    taken += sut.TakeSamples([](std::string_view, const InputSample&) {});
  }
  EXPECT_EQ(taken, 1u) << "the late sample reached the stopped reader";
  EXPECT_EQ(delivered.load(), at_stop) << "no callback after Stop()";
  sut.Stop();  // idempotent
}

TEST(EstimatePublisher, LateJoiningMonitorGetsTheLatestEstimateOfEveryChannel) {
  const int domain = testing::TestDomain(6);
  Participant service(Options(domain));
  EstimatePublisherOptions po;
  po.max_channels = 200;
  EstimatePublisher sut(service, po);
  core::BiasEstimate e;
  e.status = core::EstimateStatus::kOk;
  e.method = core::EstimateMethod::kTriples;
  e.sigma_s_beta_rad = 1e-5;
  for (std::uint64_t seq = 1; seq <= 2; ++seq) {
    for (int k = 0; k < 200; ++k) {
      e.s_beta_rad = 1e-4 * k + static_cast<double>(seq);
      e.n_samples = static_cast<int>(seq);
      e.t_last_ns = static_cast<std::int64_t>(seq);
      ASSERT_TRUE(sut.WriteEstimate("c" + std::to_string(k), e, seq, 1));
    }
  }
  EXPECT_EQ(sut.counters().estimates_written, 400u);
  Participant late(Options(domain));  // joins after every write
  MonitorReaderOptions mo;
  mo.max_channels = 200;
  MonitorReader monitor(late, mo);
  std::map<std::string, EstimateRecord> got;
  PollUntil([&] { monitor.TakeEstimates([&](const EstimateRecord& r) { got[r.channel_id] = r; }); },
            [&] { return got.size() >= 200; });
  ASSERT_EQ(got.size(), 200u);
  for (const auto& [id, r] : got) {
    EXPECT_EQ(r.estimate_seq, 2u) << id << ": KEEP_LAST 1 keeps the latest only";
    EXPECT_EQ(r.status, core::EstimateStatus::kOk);
    EXPECT_EQ(r.method, core::EstimateMethod::kTriples);
    EXPECT_EQ(r.publisher.size(), 24u) << "GUID prefix, hex";
  }
  EXPECT_GE(monitor.counters().estimate_writers_matched, 1u);
}

TEST(EstimatePublisher, ANaNEstimateArrivesAsFitDivergedWithZeros) {
  const int domain = testing::TestDomain(8);
  Participant service(Options(domain));
  EstimatePublisher sut(service, EstimatePublisherOptions{});
  Participant consumer(Options(domain));
  MonitorReader monitor(consumer, MonitorReaderOptions{});
  ASSERT_TRUE(monitor.WaitEstimateWritersMatched(1, 20000));
  core::BiasEstimate e;
  e.status = core::EstimateStatus::kOk;
  e.s_beta_rad = 1e-4;
  e.sigma_s_beta_rad = core::kNaN;
  e.t_last_ns = 10;
  ASSERT_TRUE(sut.WriteEstimate("nan", e, 1, 2));
  std::vector<EstimateRecord> got;
  PollUntil([&] { monitor.TakeEstimates([&](const EstimateRecord& r) { got.push_back(r); }); },
            [&] { return !got.empty(); });
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].status, core::EstimateStatus::kFitDiverged);
  EXPECT_EQ(got[0].s_beta_rad, 0.0);
  EXPECT_EQ(got[0].sigma_s_beta_rad, 0.0);
  EXPECT_FALSE(got[0].reason.empty());
}

TEST(EstimatePublisher, StatusRecordsArriveAtTheMonitor) {
  const int domain = testing::TestDomain(9);
  Participant service(Options(domain));
  EstimatePublisher sut(service, EstimatePublisherOptions{});
  Participant consumer(Options(domain));
  MonitorReader monitor(consumer, MonitorReaderOptions{});
  ASSERT_TRUE(monitor.WaitEstimateWritersMatched(1, 20000));
  ChannelStatusRecord c;
  c.channel_id = "c";
  c.samples_received = 5;
  c.rejected.duplicate_seq = 2;
  c.estimates_published = 1;
  c.last_estimate_status = core::EstimateStatus::kNonPlanar;
  ServiceStatusRecord s;
  s.service_name = "svc";
  s.shutting_down = true;
  // The status readers may match a moment after the estimate reader: write until seen.
  std::vector<ChannelStatusRecord> channels;
  std::vector<ServiceStatusRecord> services;
  PollUntil(
      [&] {
        if (channels.empty()) sut.WriteChannelStatus(c);
        if (services.empty()) sut.WriteServiceStatus(s);
        monitor.TakeChannelStatus([&](const ChannelStatusRecord& r) { channels.push_back(r); });
        monitor.TakeServiceStatus([&](const ServiceStatusRecord& r) { services.push_back(r); });
      },
      [&] { return !channels.empty() && !services.empty(); });
  ASSERT_FALSE(channels.empty());
  ASSERT_FALSE(services.empty());
  EXPECT_EQ(channels[0].samples_received, 5u);
  EXPECT_EQ(channels[0].rejected.duplicate_seq, 2u);
  EXPECT_EQ(channels[0].last_estimate_status, core::EstimateStatus::kNonPlanar);
  EXPECT_EQ(services[0].service_name, "svc");
  EXPECT_TRUE(services[0].shutting_down);
  EXPECT_EQ(services[0].publisher, channels[0].publisher) << "one participant, one prefix";
}

TEST(MonitorReader, DropsAndCountsAnEstimateNotNewerThanTheChannelsLast) {
  const int domain = testing::TestDomain(4);
  Participant service(Options(domain));
  EstimatePublisher sut(service, EstimatePublisherOptions{});
  Participant consumer(Options(domain));
  MonitorReader monitor(consumer, MonitorReaderOptions{});
  ASSERT_TRUE(monitor.WaitEstimateWritersMatched(1, 20000));
  core::BiasEstimate e;
  std::vector<std::int64_t> t_ns;
  auto write_and_take = [&](std::int64_t t, std::uint64_t seq) {
    e.t_last_ns = t;
    ASSERT_TRUE(sut.WriteEstimate("c", e, seq, WallNs()));
    std::size_t before = t_ns.size();
    const std::uint64_t dropped = monitor.counters().estimates_out_of_order;
    PollUntil(
        [&] { monitor.TakeEstimates([&](const EstimateRecord& r) { t_ns.push_back(r.t_ns); }); },
        [&] {
          return t_ns.size() > before || monitor.counters().estimates_out_of_order > dropped;
        });
  };
  // One service instance: its estimate_seq orders its estimates, whatever their sample time.
  write_and_take(100, 1);
  write_and_take(110, 1);  // the same seq again: a duplicate, dropped
  write_and_take(90, 2);   // a window restarted on a new timeline: delivered
  write_and_take(120, 2);  // seq not newer: dropped
  write_and_take(130, 3);
  EXPECT_EQ(t_ns, (std::vector<std::int64_t>{100, 90, 130}));
  EXPECT_EQ(monitor.counters().estimates_out_of_order, 2u);
}

// A running monitor and a service that restarts on a replay from the start: the new instance's
// estimates are older in sample time and start over in seq, and must be delivered all the same.
TEST(MonitorReader, DeliversARestartedServicesEstimatesThoughTheirSampleTimeStartsOver) {
  const int domain = testing::TestDomain(1);
  Participant consumer(Options(domain));
  MonitorReader monitor(consumer, MonitorReaderOptions{});
  std::vector<EstimateRecord> got;
  core::BiasEstimate e;
  auto write_and_take = [&](EstimatePublisher& pub, std::int64_t t, std::uint64_t seq) {
    e.t_last_ns = t;
    ASSERT_TRUE(pub.WriteEstimate("c", e, seq, WallNs()));
    std::size_t before = got.size();
    const std::uint64_t dropped = monitor.counters().estimates_out_of_order;
    PollUntil(
        [&] { monitor.TakeEstimates([&](const EstimateRecord& r) { got.push_back(r); }); },
        [&] { return got.size() > before || monitor.counters().estimates_out_of_order > dropped; });
  };
  {
    Participant service(Options(domain));
    EstimatePublisher first(service, EstimatePublisherOptions{});
    ASSERT_TRUE(monitor.WaitEstimateWritersMatched(1, 20000));
    write_and_take(first, 5000, 1);
    write_and_take(first, 6000, 2);
  }
  Participant service(Options(domain));
  EstimatePublisher second(service, EstimatePublisherOptions{});
  ASSERT_TRUE(monitor.WaitEstimateWritersMatched(1, 20000));
  write_and_take(second, 100, 1);
  write_and_take(second, 200, 2);
  ASSERT_EQ(got.size(), 4u) << "dropped: " << monitor.counters().estimates_out_of_order;
  EXPECT_EQ(got[2].t_ns, 100);
  EXPECT_EQ(got[3].t_ns, 200);
  EXPECT_NE(got[0].service_instance_id, got[2].service_instance_id);
  EXPECT_LT(got[0].service_start_t_ns, got[2].service_start_t_ns);
  EXPECT_EQ(monitor.counters().estimates_out_of_order, 0u);
}

TEST(Participant, RolesShareOneParticipantAndOneTopicPerName) {
  const int domain = testing::TestDomain(3);
  Participant sut(Options(domain));
  SampleIngest ingest(sut, SampleIngestOptions{});
  SampleWriter writer(sut, SampleWriterOptions{});  // same topics, same participant
  EstimatePublisher publisher(sut, EstimatePublisherOptions{});
  MonitorReader monitor(sut, MonitorReaderOptions{});
  ASSERT_TRUE(writer.WaitReadersMatched(1, 20000));
  ASSERT_TRUE(writer.WriteSample("self", Sample(1, 0.0)));
  std::size_t n = 0;
  const auto end = steady_clock::now() + std::chrono::seconds(20);
  while (n == 0 && steady_clock::now() < end) {
    ingest.WaitForData(100000);
    n += ingest.TakeSamples([](std::string_view, const InputSample&) {});
  }
  EXPECT_EQ(n, 1u);
}

TEST(Participant, AnUnknownProfileThrowsNamingIt) {
  ParticipantOptions o = Options(testing::TestDomain(2));
  o.participant_profile = "no_such_profile";
  try {
    Participant sut(o);
    FAIL() << "constructed";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_profile"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace goniobias::service
