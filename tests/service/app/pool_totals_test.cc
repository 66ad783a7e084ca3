// The service-wide accounting identity received = accepted + Σ rejected, from the one function
// that sums the pool's counters (app/pool_totals.h): over a randomized schedule of every fault
// the pool counts, and as the three surfaces render it (/metrics, ServiceStatus, the stop log
// line). No DDS entity is created here.
#include "app/pool_totals.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "../pool/pool_test_util.h"
#include "app/metrics.h"
#include "app/status_publisher.h"
#include "pool/worker_pool.h"

namespace goniobias::service {
namespace {

constexpr std::int64_t kReceiveNs = 2'000'000'000'000'000'000;  // the synthetic receive clock

using testing::WaitFor;

std::uint64_t RejectedOf(const PoolTotals& t, RejectReason r) {
  return t.rejected[static_cast<std::size_t>(r)];
}

// A channel's stream: good planar samples, numbered, in time order.
struct Stream {
  std::uint64_t seq = 0;
  std::int64_t t_ns = 1'000'000'000;
  InputSample Next(std::mt19937_64& rng) {
    std::normal_distribution<double> n(0.0, 1.0);
    InputSample s;
    s.seq = ++seq;
    t_ns += 50'000'000;
    const double alpha = 0.01 * static_cast<double>(seq);
    s.sample.t_ns = t_ns;
    s.sample.alpha_rad = alpha + 1e-5 * n(rng);
    s.sample.beta_rad = std::atan(std::tan(0.8) * std::sin(alpha + 0.3)) + 1e-5 * n(rng);
    s.sample.sigma_beta_rad = s.sample.sigma_alpha_rad = 1e-5;
    return s;
  }
};

// What the test's fault hook does to the workers: stall them (their queues fill: overflow) or
// stop one (an exception at its thread entry: worker_stopped).
struct WorkerControl {
  std::atomic<bool> stall{false};
  std::atomic<bool> stop_worker_1{false};
};

PoolOptions ScheduleOptions(WorkerControl* control) {
  PoolOptions o;
  o.workers = 2;
  o.queue_capacity = 64;
  o.max_channels = 12;
  o.max_channels_per_sensor = 4;
  o.channel.window_samples = 64;
  o.channel.min_samples = 12;
  o.channel.recompute_every_samples = 32;
  o.estimate_period_ms = 0;
  o.idle_wait_us = 500;
  o.max_future_skew_ns = 3'600'000'000'000;
  o.channel_expiry_ns = 30'000'000;  // idle channels go often: slots are freed and reused
  o.fault_hook = [control](std::uint32_t worker, std::uint64_t) {
    if (worker == 1 && control->stop_worker_1.load()) throw std::runtime_error("injected");
    while (control->stall.load()) std::this_thread::sleep_for(std::chrono::microseconds(100));
  };
  return o;
}

// Every sample the pool was given is in `received`, and once nothing is in flight every one of
// them is accepted or refused for one reason: channel limit, sensor quota, invalid ids, queue
// overflow, expiry (freed slots), a stopped worker and the core's refusals, in a random order.
TEST(PoolTotalsProperty, ReceivedIsAcceptedPlusRejectedOverARandomFaultSchedule) {
  WorkerControl control;
  WorkerPool pool(ScheduleOptions(&control), nullptr);
  pool.Start();
  std::mt19937_64 rng(26);
  // Three sensors of many channels each (quota 4 of 12 slots) and a pool of ids beyond the limit.
  std::vector<std::string> ids;
  for (const char* sensor : {"sA", "sB", "sC"}) {
    for (int c = 0; c < 7; ++c) ids.push_back(std::string(sensor) + "/ch" + std::to_string(c));
  }
  std::map<std::string, Stream> streams;
  std::uint64_t submitted = 0;
  auto submit = [&](const std::string& id, const InputSample& s) {
    pool.Submit(id, s, kReceiveNs);
    ++submitted;
  };
  auto totals = [&] { return SumPoolCounters(pool, 0); };
  auto settled = [&] {
    pool.Reclaim();
    const PoolTotals t = totals();
    return t.received == t.accepted + t.rejected_all;
  };
  std::uniform_int_distribution<int> action(0, 9);
  std::uniform_int_distribution<std::size_t> pick(0, ids.size() - 1);
  for (int step = 0; step < 400; ++step) {
    const std::string& id = ids[pick(rng)];
    Stream& st = streams[id];
    switch (action(rng)) {
      case 0:
      case 1:
      case 2:  // good samples
        for (int i = 0; i < 20; ++i) submit(id, st.Next(rng));
        break;
      case 3: {  // the core's and the worker's refusals
        InputSample s = st.Next(rng);
        InputSample bad = s;
        bad.sample.beta_rad = std::numeric_limits<double>::quiet_NaN();
        submit(id, bad);
        submit(id, s);
        submit(id, s);  // duplicate seq
        InputSample back = st.Next(rng);
        back.sample.t_ns -= 10'000'000'000;
        submit(id, back);  // time backwards
        break;
      }
      case 4: {  // from the future (ingest) and with an invalid id (before any channel state)
        InputSample s = st.Next(rng);
        s.sample.t_ns = kReceiveNs + 7'200'000'000'000;
        submit(id, s);
        submit("", st.Next(rng));
        submit(std::string(kMaxChannelIdLength + 1, 'x'), st.Next(rng));
        break;
      }
      case 5: {  // a stall: the queues overflow
        control.stall = true;
        for (int i = 0; i < 600; ++i) submit(ids[pick(rng)], streams[ids[pick(rng)]].Next(rng));
        control.stall = false;
        break;
      }
      case 6: {  // a quiet spell: idle channels expire and their slots are freed
        // Bounded, not asserted: a channel whose every sample the ingest refused (future, overflow)
        // was never seen by a worker and does not expire; the end checks that expiry happened.
        const std::uint64_t before = totals().channels_expired;
        (void)WaitFor(
            [&] {
              pool.Reclaim();
              return totals().channels_expired > before;
            },
            std::chrono::milliseconds(500));
        break;
      }
      default: {  // new channels of one sensor beyond the limits
        const std::string fresh =
            std::string(step % 2 == 0 ? "sA" : "sD") + "/new" + std::to_string(step);
        for (int i = 0; i < 3; ++i) submit(fresh, streams[fresh].Next(rng));
        break;
      }
    }
    if (step == 300) control.stop_worker_1 = true;  // from here its samples are worker_stopped
    // Nothing is lost while the pool works through its queues: the identity returns.
    ASSERT_TRUE(WaitFor(settled)) << "step " << step << ": received " << totals().received
                                  << " accepted " << totals().accepted << " rejected "
                                  << totals().rejected_all;
  }
  pool.StopAndDrain();
  const PoolTotals t = totals();
  EXPECT_EQ(t.received, submitted);
  EXPECT_EQ(t.received, t.accepted + t.rejected_all)
      << "received " << t.received << " accepted " << t.accepted << " rejected " << t.rejected_all;
  // Every kind of fault took place, so the identity was tested against each.
  EXPECT_GT(t.rejected_channel_limit, 0u);
  EXPECT_GT(t.rejected_sensor_quota, 0u);
  EXPECT_GT(t.rejected_invalid_channel_id, 0u);
  EXPECT_GT(t.channels_expired, 0u);
  EXPECT_GT(RejectedOf(t, RejectReason::kQueueOverflow), 0u);
  EXPECT_GT(RejectedOf(t, RejectReason::kWorkerStopped), 0u);
  EXPECT_GT(RejectedOf(t, RejectReason::kTimeInFuture), 0u);
  EXPECT_GT(RejectedOf(t, RejectReason::kNonFinite), 0u);
  EXPECT_GT(RejectedOf(t, RejectReason::kDuplicateSeq), 0u);
  EXPECT_GT(RejectedOf(t, RejectReason::kTimeBackwards), 0u);
  EXPECT_GT(t.accepted, 0u);
}

// The value of an exposition line `name` (labels included), summed over every line that starts
// with `name` when `prefix_sum` is set.
std::uint64_t MetricValue(const std::string& text, const std::string& name, bool prefix_sum) {
  std::istringstream in(text);
  std::string line;
  std::uint64_t sum = 0;
  bool found = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const std::size_t space = line.rfind(' ');
    const std::string key = line.substr(0, space);
    if (key == name || (prefix_sum && key.rfind(name + "{", 0) == 0)) {
      sum += std::stoull(line.substr(space + 1));
      found = true;
    }
  }
  EXPECT_TRUE(found) << name << " not in\n" << text;
  return sum;
}

// One pool with every refusal before channel state (channel limit, invalid id, sensor quota;
// the DDS ingest's sensor_not_permitted given as a number) and in it (core, future, overflow):
// /metrics, ServiceStatus and the stop line show the same received, and it adds up on each.
TEST(PoolTotalsSurfaces, MetricsStatusAndStopLineShowOneIdentity) {
  PoolOptions o;
  o.workers = 1;
  o.queue_capacity = 64;
  o.max_channels = 3;
  o.max_channels_per_sensor = 2;
  o.max_future_skew_ns = 1'000'000'000;
  WorkerPool pool(o, nullptr);
  std::mt19937_64 rng(7);
  std::map<std::string, Stream> streams;
  std::uint64_t submitted = 0;
  // Before Start: the queue fills and refuses (overflow) once it holds about 64.
  for (int i = 0; i < 40; ++i) {
    for (const char* id : {"s1/a", "s1/b", "s1/c", "s2/a", "s3/a", ""}) {
      InputSample s = streams[id].Next(rng);
      if (i == 5) s.sample.beta_rad = 2.0;                     // beta_out_of_range
      if (i == 6) s.sample.t_ns = kReceiveNs + 5'000'000'000;  // time_in_future
      pool.Submit(id, s, kReceiveNs);
      ++submitted;
    }
  }
  pool.Start();
  pool.StopAndDrain();
  constexpr std::uint64_t kNotPermitted = 5;
  const PoolTotals t = SumPoolCounters(pool, kNotPermitted);
  ASSERT_GT(t.rejected_channel_limit, 0u);
  ASSERT_GT(t.rejected_sensor_quota, 0u);
  ASSERT_GT(t.rejected_invalid_channel_id, 0u);
  ASSERT_GT(RejectedOf(t, RejectReason::kQueueOverflow), 0u);

  std::ostringstream os;
  AppendSampleAccounting(t, os);
  const std::string text = os.str();
  const std::uint64_t m_received = MetricValue(text, "goniobias_samples_received_total", false);
  const std::uint64_t m_accepted = MetricValue(text, "goniobias_samples_accepted_total", false);
  const std::uint64_t m_rejected = MetricValue(text, "goniobias_samples_rejected_total", true);
  EXPECT_EQ(m_received, submitted + kNotPermitted);
  EXPECT_EQ(m_received, m_accepted + m_rejected) << text;

  ServiceStatusRecord r;
  SetServiceTotals(t, &r);
  EXPECT_EQ(r.samples_received, submitted + kNotPermitted);
  EXPECT_EQ(r.samples_received, r.samples_accepted + r.samples_rejected);
  EXPECT_EQ(r.rejected_sensor_not_permitted, kNotPermitted);

  unsigned long long received = 0, accepted = 0, rejected = 0;  // NOLINT(runtime/int): sscanf
  const std::string line = AccountingSummary(t);
  ASSERT_EQ(std::sscanf(line.c_str(), "received %llu accepted %llu rejected %llu", &received,
                        &accepted, &rejected),
            3)
      << line;
  EXPECT_EQ(received, submitted + kNotPermitted) << line;
  EXPECT_EQ(received, accepted + rejected) << line;
}

}  // namespace
}  // namespace goniobias::service
