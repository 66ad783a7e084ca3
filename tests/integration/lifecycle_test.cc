// Channel lifecycle, live: real serve / simulate / monitor processes on loopback UDP. A flood of
// one-off ids takes every slot; once they expire, new good channels get slots and estimates, and
// /metrics, ServiceStatus and the stop log line each add up: received = accepted + Σ rejected.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

#include "integration/process_util.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;
using testing::Child;

using testing::kExe;

// Polls /metrics until `name` reads `want` (or the deadline); returns the last value read.
double WaitForMetric(int port, const std::string& name, double want, seconds deadline) {
  double v = -1;
  const auto end = std::chrono::steady_clock::now() + deadline;
  while (std::chrono::steady_clock::now() < end) {
    v = testing::MetricValue(testing::HttpGet(port, "/metrics"), name);
    if (v == want) break;
    std::this_thread::sleep_for(milliseconds(50));
  }
  return v;
}

// Σ goniobias_samples_rejected_total over its reasons.
double RejectedSum(const std::string& metrics) {
  std::istringstream in(metrics);
  std::string line;
  double sum = 0;
  const std::string name = "goniobias_samples_rejected_total{";
  while (std::getline(in, line)) {
    if (line.rfind(name, 0) == 0) sum += std::stod(line.substr(line.rfind(' ') + 1));
  }
  return sum;
}

using testing::SamplesSent;

// Before channel expiry the registry was insert-only: the eight flood ids (one NaN sample each)
// held every slot until restart and every good channel was refused channel_limit.
TEST(ChannelLifecycleLive, FloodedSlotsExpireAndNewGoodChannelsGetThemWithEstimatesWithin4Sigma) {
  constexpr int kMaxChannels = 8, kFlood = 40, kGood = 8;
  const int domain = testing::TestDomain(9);
  const int port = 20000 + static_cast<int>((::getpid() + 7) % 20000);
  const std::string dir = testing::TempDir("lifecycle");
  {
    // Expiry 2 s: beyond stale_after + a status period (1.3 s), so the stale status of every
    // flood channel is out before its slot is freed (the config refuses less).
    std::ofstream cfg(dir + "/config.json");
    cfg << R"({"pool": {"channel_expiry_s": 2},
               "status": {"period_ms": 300, "stale_after_ms": 1000}})";
  }
  Child serve({kExe, "serve", "--config", dir + "/config.json", "--domain", std::to_string(domain),
               "--profile", "goniobias_udp_loopback", "--workers", "2", "--max-channels",
               std::to_string(kMaxChannels), "--estimate-period-ms", "500", "--http-port",
               std::to_string(port), "--log-level", "info"},
              dir + "/serve.out", dir + "/serve.err");
  ASSERT_EQ(WaitForMetric(port, "goniobias_up", 1, seconds(20)), 1) << serve.Stderr();
  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
                 "--until-shutdown", "--duration-s", "120"},
                dir + "/monitor.out", dir + "/monitor.err");

  // The flood: 40 ids, one NaN sample each; 8 take the slots, 32 are refused channel_limit.
  Child flood({kExe,
               "simulate",
               "--domain",
               std::to_string(domain),
               "--channels",
               std::to_string(kFlood),
               "--prefix",
               "flood",
               "--rate-hz",
               "25",
               "--duration-s",
               "0.04",
               "--faults",
               "nan",
               "--fault-channels",
               std::to_string(kFlood),
               "--fault-rate",
               "1",
               "--seed",
               "31",
               "--truth-out",
               dir + "/flood.json",
               "--no-truth-stdout"},
              dir + "/flood.out", dir + "/flood.err");
  ASSERT_EQ(flood.Wait(seconds(60)).value_or(-1), 0) << flood.Stderr();
  const std::uint64_t flood_sent = SamplesSent(json::parse(Child::Slurp(dir + "/flood.json")));
  EXPECT_EQ(flood_sent, static_cast<std::uint64_t>(kFlood));

  // No sample arrives now: the slots are freed by expiry alone.
  EXPECT_EQ(WaitForMetric(port, "goniobias_channels_expired_total", kMaxChannels, seconds(30)),
            kMaxChannels)
      << serve.Stderr();
  EXPECT_EQ(WaitForMetric(port, "goniobias_channels_active", 0, seconds(5)), 0);

  Child good({kExe, "simulate", "--domain", std::to_string(domain), "--channels",
              std::to_string(kGood), "--prefix", "good", "--rate-hz", "25", "--duration-s", "4",
              "--seed", "32", "--truth-out", dir + "/good.json", "--no-truth-stdout"},
             dir + "/good.out", dir + "/good.err");
  ASSERT_EQ(good.Wait(seconds(60)).value_or(-1), 0) << good.Stderr();
  const json truth = json::parse(Child::Slurp(dir + "/good.json"));
  const std::uint64_t good_sent = SamplesSent(truth);
  // Every sample counted before the stop (the estimates follow at the drain), the 32 refused
  // channel_limit included: /metrics holds the identity too.
  EXPECT_EQ(WaitForMetric(port, "goniobias_samples_received_total",
                          static_cast<double>(flood_sent + good_sent), seconds(20)),
            static_cast<double>(flood_sent + good_sent));
  const std::string metrics = testing::HttpGet(port, "/metrics");
  EXPECT_EQ(
      testing::MetricValue(metrics, "goniobias_samples_received_total"),
      testing::MetricValue(metrics, "goniobias_samples_accepted_total") + RejectedSum(metrics))
      << metrics;
  serve.Signal(SIGINT);
  ASSERT_EQ(serve.Wait(seconds(10)).value_or(-1), 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value());

  std::map<std::string, json> status, estimate;
  json service;
  for (json& j : testing::ReadJsonLines(monitor.Stdout())) {
    const std::string type = j.at("type");
    if (type == "channel_status") status[j.at("channel_id")] = j;
    if (type == "estimate") estimate[j.at("channel_id")] = j;
    if (type == "service_status") service = j;
  }
  ASSERT_FALSE(service.is_null()) << monitor.Stderr();
  const auto u64 = [&](const char* k) { return service.at(k).get<std::uint64_t>(); };
  // The accounting identity, service-wide, after the releases: the freed channels' samples stay
  // counted, and nothing was dropped anywhere without a count (DDS included).
  EXPECT_EQ(u64("samples_received"), u64("samples_accepted") + u64("samples_rejected"))
      << service.dump();
  EXPECT_EQ(u64("samples_received"), flood_sent + good_sent) << service.dump();
  EXPECT_EQ(u64("rejected_channel_limit"), static_cast<std::uint64_t>(kFlood - kMaxChannels));
  EXPECT_EQ(u64("samples_accepted"), good_sent);
  EXPECT_EQ(u64("dds_samples_lost"), 0u);
  EXPECT_EQ(u64("dds_samples_rejected"), 0u);
  EXPECT_GE(u64("channels_expired"), static_cast<std::uint64_t>(kMaxChannels));
  // A good channel may itself expire between the end of its station and the stop: then it is
  // counted expired instead of active.
  EXPECT_EQ(u64("channels_active") + u64("channels_expired"),
            static_cast<std::uint64_t>(kGood + kMaxChannels))
      << service.dump();

  // The flood channels that held a slot: their last status stays published (stale, one NaN).
  int flood_statuses = 0;
  for (const auto& [id, s] : status) {
    if (id.rfind("flood", 0) != 0) continue;
    ++flood_statuses;
    EXPECT_EQ(s.at("samples_received").get<int>(), 1) << s.dump();
    EXPECT_EQ(s.at("rejected").at("non_finite").get<int>(), 1) << s.dump();
    EXPECT_TRUE(s.at("stale").get<bool>()) << s.dump();
  }
  EXPECT_EQ(flood_statuses, kMaxChannels);

  // Good channels: every one admitted, per-channel identity, estimate within 4 sigma.
  for (const auto& [id, t] : truth.at("channels").items()) {
    ASSERT_TRUE(status.count(id)) << id << " got no slot";
    const json& s = status[id];
    EXPECT_EQ(s.at("samples_received").get<std::uint64_t>(),
              t.at("samples_sent").get<std::uint64_t>())
        << s.dump();
    EXPECT_EQ(s.at("samples_accepted").get<std::uint64_t>(),
              s.at("samples_received").get<std::uint64_t>())
        << s.dump();
    ASSERT_TRUE(estimate.count(id)) << id << " has no estimate";
    const json& e = estimate[id];
    const double z = (e.at("s_beta_rad").get<double>() - t.at("s_beta_rad").get<double>()) /
                     e.at("sigma_s_beta_rad").get<double>();
    EXPECT_LT(std::abs(z), 4.0) << id << ": " << e.dump();
  }
  EXPECT_NE(serve.Stderr().find("channel(s) expired"), std::string::npos) << serve.Stderr();
  // The stop log line: the same identity, the same received.
  std::smatch stop;
  const std::string log = serve.Stderr();
  ASSERT_TRUE(std::regex_search(
      log, stop,
      std::regex("stopped after drain.* received ([0-9]+) accepted ([0-9]+) rejected "
                 "([0-9]+)")))
      << log;
  EXPECT_EQ(std::stoull(stop[1]), flood_sent + good_sent) << stop[0];
  EXPECT_EQ(std::stoull(stop[1]), std::stoull(stop[2]) + std::stoull(stop[3])) << stop[0];
}

}  // namespace
}  // namespace goniobias::service
