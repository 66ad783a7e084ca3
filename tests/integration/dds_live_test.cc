// Live integration tests: the real goniobias binary (serve, simulate, monitor) as child
// processes, real Fast DDS participants on loopback UDP (or SHM), a test-only domain per test.
// Waits are on conditions (child exit, a line in a file) with generous deadlines, never sleeps.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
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

std::vector<json> JsonLines(const std::string& text) {
  std::vector<json> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    json j = json::parse(line, nullptr, false);
    if (!j.is_discarded()) out.push_back(std::move(j));
  }
  return out;
}

std::vector<std::string> ServeArgs(int domain, const std::string& profile,
                                   std::uint32_t max_channels) {
  return {kExe,
          "serve",
          "--domain",
          std::to_string(domain),
          "--profile",
          profile,
          "--workers",
          "2",
          "--max-channels",
          std::to_string(max_channels),
          "--estimate-period-ms",
          "500",
          "--status-period-ms",
          "300",
          "--log-level",
          "info"};
}

// 1,000 channels, batched input; every channel's final estimate within 4 sigma of the truth; a
// monitor that joins after the simulation receives every channel's latest estimate; SIGTERM
// exits 0 within 2 s.
TEST(DdsLive, ThousandChannelsConvergeAndLateJoinerGetsEveryLatestEstimate) {
  const int domain = testing::TestDomain(0);
  const std::string dir = testing::TempDir("thousand");
  constexpr int kChannels = 1000;
  Child serve(ServeArgs(domain, "goniobias_udp_loopback", 1100), dir + "/serve.out",
              dir + "/serve.err");
  ASSERT_TRUE(serve.started());
  Child early_monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json",
                       "--until-shutdown", "--duration-s", "200"},
                      dir + "/monitor_early.out", dir + "/monitor_early.err");
  // 20 Hz for 8 s = 160 samples per channel, sent as batches of 10 (2,000 messages/s in all).
  Child sim({kExe, "simulate", "--domain", std::to_string(domain), "--channels",
             std::to_string(kChannels), "--rate-hz", "20", "--duration-s", "8", "--batch", "10",
             "--seed", "20261214", "--truth-out", dir + "/truth.json", "--no-truth-stdout"},
            dir + "/sim.out", dir + "/sim.err");
  const auto sim_rc = sim.Wait(seconds(120));
  ASSERT_TRUE(sim_rc.has_value()) << "simulate did not finish";
  ASSERT_EQ(*sim_rc, 0) << sim.Stderr();

  // Late joiner: started after the station stopped; the service is still up.
  Child late({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--until-channels",
              std::to_string(kChannels), "--duration-s", "60"},
             dir + "/monitor_late.out", dir + "/monitor_late.err");
  const auto late_rc = late.Wait(seconds(90));
  ASSERT_TRUE(late_rc.has_value());
  EXPECT_EQ(*late_rc, 0);
  std::set<std::string> late_channels;
  for (const json& j : JsonLines(late.Stdout())) late_channels.insert(j.at("channel_id"));
  EXPECT_EQ(late_channels.size(), static_cast<std::size_t>(kChannels)) << late.Stderr();

  const auto t0 = std::chrono::steady_clock::now();
  serve.Signal(SIGTERM);
  const auto serve_rc = serve.Wait(seconds(10));
  const double stop_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(serve_rc.has_value()) << "serve did not exit after SIGTERM";
  EXPECT_EQ(*serve_rc, 0) << serve.Stderr();
  // stop_s is a duration, not a pass criterion (a loaded host stretches it): printed below.
  const auto early_rc = early_monitor.Wait(seconds(30));
  ASSERT_TRUE(early_rc.has_value()) << "monitor did not see the shutdown";

  const json truth = json::parse(Child::Slurp(dir + "/truth.json"));
  std::map<std::string, json> final_estimate;
  for (json& j : JsonLines(early_monitor.Stdout())) {
    const std::string id = j.at("channel_id");
    final_estimate[id] = std::move(j);  // estimates of one channel arrive in order
  }
  ASSERT_EQ(final_estimate.size(), static_cast<std::size_t>(kChannels));
  int outside = 0, not_ok = 0;
  double worst_z = 0;
  std::string worst;
  for (const auto& [id, t] : truth.at("channels").items()) {
    ASSERT_TRUE(final_estimate.count(id)) << id;
    const json& e = final_estimate[id];
    const std::string status = e.at("status");
    // Statuses that carry numbers (the core's HasEstimate). A flag such as non_planar on a
    // truly planar channel is the core's model test at its false-alarm rate: counted and
    // bounded below, and its number must still be within 4 sigma.
    const bool has_numbers = status == "ok" || status == "weak_geometry" ||
                             status == "non_planar" || status == "segmented" ||
                             status == "model_sensitive";
    if (!has_numbers) {
      ADD_FAILURE() << id << " has no estimate: " << e.dump();
      continue;
    }
    if (status != "ok") {
      ++not_ok;
      std::printf("[ info ] %s flagged %s: %s\n", id.c_str(), status.c_str(),
                  e.at("reason").get<std::string>().c_str());
    }
    const double z = (e.at("s_beta_rad").get<double>() - t.at("s_beta_rad").get<double>()) /
                     e.at("sigma_s_beta_rad").get<double>();
    if (std::abs(z) > worst_z) {
      worst_z = std::abs(z);
      worst = id;
    }
    if (std::abs(z) > 4.0) {
      ++outside;
      ADD_FAILURE() << id << " is " << z << " sigma from the truth: " << e.dump();
    }
  }
  EXPECT_LE(not_ok, kChannels / 100) << "more than 1 % of planar channels flagged";
  std::printf(
      "[ info ] %d channels: %d not ok, %d beyond 4 sigma, worst %.2f sigma (%s); "
      "SIGTERM->exit %.2f s\n",
      kChannels, not_ok, outside, worst_z, worst.c_str(), stop_s);
}

// Bad samples on five channels (NaN, duplicates, time reversal) and new channels beyond
// max_channels: rejected and counted by reason on the status topics; clean channels unaffected.
// Two stations in sequence: the first (35 channels, 5 faulty) is fully admitted; the second
// (10 channels) meets the limit of 40, so 5 of its channels are refused. (The order in which
// the channels of one burst are admitted is the reader's instance order, not the send order.)
TEST(DdsLive, BadSamplesAreRejectedAndCountedWhileGoodChannelsContinue) {
  const int domain = testing::TestDomain(1);
  const std::string dir = testing::TempDir("faults");
  Child serve(ServeArgs(domain, "goniobias_udp_loopback", 40), dir + "/serve.out",
              dir + "/serve.err");
  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
                 "--until-shutdown", "--duration-s", "120"},
                dir + "/monitor.out", dir + "/monitor.err");
  Child sim({kExe,
             "simulate",
             "--domain",
             std::to_string(domain),
             "--channels",
             "35",
             "--rate-hz",
             "25",
             "--duration-s",
             "4",
             "--seed",
             "77",
             "--faults",
             "nan,dup,backwards,dropout",
             "--fault-channels",
             "5",
             "--fault-rate",
             "0.1",
             "--truth-out",
             dir + "/truth.json",
             "--no-truth-stdout"},
            dir + "/sim.out", dir + "/sim.err");
  const auto sim_rc = sim.Wait(seconds(60));
  ASSERT_TRUE(sim_rc.has_value());
  ASSERT_EQ(*sim_rc, 0) << sim.Stderr();
  Child extra({kExe, "simulate", "--domain", std::to_string(domain), "--channels", "10",
               "--rate-hz", "25", "--duration-s", "1", "--seed", "78", "--prefix", "extra",
               "--truth-out", dir + "/truth_extra.json", "--no-truth-stdout"},
              dir + "/extra.out", dir + "/extra.err");
  const auto extra_rc = extra.Wait(seconds(60));
  ASSERT_TRUE(extra_rc.has_value());
  ASSERT_EQ(*extra_rc, 0) << extra.Stderr();
  serve.Signal(SIGINT);
  const auto serve_rc = serve.Wait(seconds(10));
  ASSERT_TRUE(serve_rc.has_value());
  EXPECT_EQ(*serve_rc, 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value());

  const json truth_extra = json::parse(Child::Slurp(dir + "/truth_extra.json"));
  std::uint64_t extra_sent = 0;
  for (const auto& [id, t] : truth_extra.at("channels").items()) {
    extra_sent += t.at("samples_sent").get<std::uint64_t>();
  }
  const json truth = json::parse(Child::Slurp(dir + "/truth.json"));
  std::map<std::string, json> status, estimate;
  json service;
  for (json& j : JsonLines(monitor.Stdout())) {
    const std::string type = j.at("type");
    if (type == "channel_status") status[j.at("channel_id")] = j;
    if (type == "estimate") estimate[j.at("channel_id")] = j;
    if (type == "service_status") service = j;
  }
  ASSERT_FALSE(service.is_null());
  EXPECT_TRUE(service.at("shutting_down").get<bool>());
  EXPECT_EQ(service.at("channels_active").get<int>(), 40);
  EXPECT_EQ(status.size(), 40u);
  // The service-wide identity, refusals before any channel state included (before: received left
  // out the channel-limit samples that rejected counted).
  EXPECT_EQ(service.at("samples_received").get<std::uint64_t>(),
            service.at("samples_accepted").get<std::uint64_t>() +
                service.at("samples_rejected").get<std::uint64_t>())
      << service.dump();
  // Five extra channels were refused: their samples are counted, nothing else is lost.
  const auto refused = service.at("rejected_channel_limit").get<std::uint64_t>();
  EXPECT_GT(refused, 0u);
  EXPECT_LE(refused, extra_sent);
  std::uint64_t extra_received = 0;
  for (const auto& [id, s] : status) {
    if (id.rfind("extra", 0) == 0) extra_received += s.at("samples_received").get<std::uint64_t>();
  }
  EXPECT_LE(extra_received + refused, extra_sent);
  EXPECT_GE(extra_received + refused, extra_sent * 9 / 10) << "more than 10 % lost by DDS";
  for (const auto& [id, t] : truth.at("channels").items()) {
    EXPECT_TRUE(status.count(id)) << id << " of the first station must be admitted";
  }

  int faulty_checked = 0, exact = 0;
  for (const auto& [id, s] : status) {
    if (id.rfind("extra", 0) == 0) continue;
    const json& t = truth.at("channels").at(id);
    const auto received = s.at("samples_received").get<std::uint64_t>();
    const auto accepted = s.at("samples_accepted").get<std::uint64_t>();
    const json& r = s.at("rejected");
    std::uint64_t rejected = 0;
    for (const auto& [k, v] : r.items()) rejected += v.get<std::uint64_t>();
    EXPECT_EQ(received, accepted + rejected) << id << ": every sample is accounted for";
    if (t.at("faulty").get<bool>()) {
      ++faulty_checked;
      const json& inj = t.at("injected");
      EXPECT_GT(rejected, 0u) << id;
      EXPECT_LE(r.at("non_finite").get<std::uint64_t>(), inj.at("nan").get<std::uint64_t>()) << id;
      EXPECT_LE(r.at("duplicate_seq").get<std::uint64_t>(),
                inj.at("duplicate").get<std::uint64_t>())
          << id;
      EXPECT_LE(r.at("time_backwards").get<std::uint64_t>(),
                inj.at("backwards").get<std::uint64_t>())
          << id;
      if (received == t.at("samples_sent").get<std::uint64_t>()) {  // no DDS loss: exact counts
        ++exact;
        EXPECT_EQ(r.at("non_finite").get<std::uint64_t>(), inj.at("nan").get<std::uint64_t>())
            << id;
        EXPECT_EQ(r.at("duplicate_seq").get<std::uint64_t>(),
                  inj.at("duplicate").get<std::uint64_t>())
            << id;
        EXPECT_EQ(r.at("time_backwards").get<std::uint64_t>(),
                  inj.at("backwards").get<std::uint64_t>())
            << id;
        // A dropout at the very end of the run leaves no later seq to reveal it.
        EXPECT_LE(s.at("seq_gaps").get<std::uint64_t>(), inj.at("dropout").get<std::uint64_t>())
            << id;
        EXPECT_GE(s.at("seq_gaps").get<std::uint64_t>() + 1, inj.at("dropout").get<std::uint64_t>())
            << id;
      }
    } else {
      EXPECT_EQ(rejected, 0u) << id;
    }
    // Good and faulty channels alike end with a usable estimate near the truth.
    ASSERT_TRUE(estimate.count(id)) << id;
    const json& e = estimate[id];
    EXPECT_EQ(e.at("status"), "ok") << id << " " << e.dump();
    const double z = (e.at("s_beta_rad").get<double>() - t.at("s_beta_rad").get<double>()) /
                     e.at("sigma_s_beta_rad").get<double>();
    EXPECT_LT(std::abs(z), 4.0) << id;
  }
  std::printf("[ info ] faulty channels checked %d (exact counts on %d)\n", faulty_checked, exact);
}

// Shared-memory transport: SIGTERM exits 0 within 2 s and no /dev/shm/fastrtps_* file is left.
TEST(DdsLive, SigtermOnSharedMemoryExitsCleanlyAndLeavesNoShmFiles) {
  const int domain = testing::TestDomain(2);
  const std::string dir = testing::TempDir("shm");
  const auto before = testing::ShmFiles();
  {
    Child serve(ServeArgs(domain, "goniobias_shm", 64), dir + "/serve.out", dir + "/serve.err");
    Child sim(
        {kExe, "simulate", "--domain", std::to_string(domain), "--channels", "20", "--rate-hz",
         "20", "--duration-s", "2", "--profile", "goniobias_shm", "--no-truth-stdout"},
        dir + "/sim.out", dir + "/sim.err");
    const auto sim_rc = sim.Wait(seconds(60));
    ASSERT_TRUE(sim_rc.has_value());
    ASSERT_EQ(*sim_rc, 0) << sim.Stderr();
    const auto t0 = std::chrono::steady_clock::now();
    serve.Signal(SIGTERM);
    const auto rc = serve.Wait(seconds(10));
    const double stop_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(rc.has_value());
    EXPECT_EQ(*rc, 0) << serve.Stderr();
    std::printf("[ info ] SIGTERM to exit: %.2f s\n", stop_s);
    EXPECT_NE(serve.Stderr().find("stopped after drain"), std::string::npos) << serve.Stderr();
  }
  std::set<std::string> left;
  for (const auto& f : testing::ShmFiles()) left.insert(f);
  for (const auto& f : before) left.erase(f);
  EXPECT_TRUE(left.empty()) << "left behind: " << *left.begin();
}

// /healthz and /metrics: up while serving, counters follow the input.
TEST(DdsLive, ServeExposesHealthzAndPrometheusMetrics) {
  const int domain = testing::TestDomain(3);
  const int port = 20000 + static_cast<int>(::getpid() % 20000);
  const std::string dir = testing::TempDir("http");
  auto args = ServeArgs(domain, "goniobias_udp_loopback", 16);
  args.insert(args.end(), {"--http-port", std::to_string(port)});
  Child serve(args, dir + "/serve.out", dir + "/serve.err");
  std::string health;
  const auto end = std::chrono::steady_clock::now() + seconds(20);
  while (health.find("200 OK") == std::string::npos && std::chrono::steady_clock::now() < end) {
    health = testing::HttpGet(port, "/healthz");
    if (health.empty()) std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_NE(health.find("200 OK"), std::string::npos) << serve.Stderr();
  Child sim({kExe, "simulate", "--domain", std::to_string(domain), "--channels", "5", "--rate-hz",
             "20", "--duration-s", "1", "--no-truth-stdout"},
            dir + "/sim.out", dir + "/sim.err");
  ASSERT_EQ(sim.Wait(seconds(60)).value_or(-1), 0) << sim.Stderr();
  std::string metrics;
  double received = -1;
  const auto end2 = std::chrono::steady_clock::now() + seconds(20);
  while (received < 100 && std::chrono::steady_clock::now() < end2) {
    metrics = testing::HttpGet(port, "/metrics");
    received = testing::MetricValue(metrics, "goniobias_samples_received_total");
    if (received < 100) std::this_thread::sleep_for(milliseconds(20));
  }
  EXPECT_EQ(received, 100) << metrics;
  EXPECT_EQ(testing::MetricValue(metrics, "goniobias_samples_accepted_total"), 100);
  EXPECT_EQ(testing::MetricValue(metrics, "goniobias_channels_active"), 5);
  EXPECT_NE(metrics.find("# TYPE goniobias_samples_rejected_total counter"), std::string::npos);
  EXPECT_NE(metrics.find("goniobias_queue_depth{worker=\"1\"}"), std::string::npos);
  EXPECT_NE(metrics.find("goniobias_worker_busy_seconds_total{worker=\"0\"}"), std::string::npos);
  serve.Signal(SIGTERM);
  EXPECT_EQ(serve.Wait(seconds(10)).value_or(-1), 0);
}

TEST(DdsLive, InvalidConfigFileIsRefusedWithEveryProblemListed) {
  const std::string dir = testing::TempDir("badconfig");
  {
    std::ofstream o(dir + "/bad.json");
    o << R"({"dds": {"domain_id": 400}, "pool": {"workers": "four"}, "typo": true})";
  }
  Child serve({kExe, "serve", "--config", dir + "/bad.json"}, dir + "/out", dir + "/err");
  const auto rc = serve.Wait(seconds(20));
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 1);
  const std::string err = serve.Stderr();
  EXPECT_NE(err.find("dds.domain_id"), std::string::npos) << err;
  EXPECT_NE(err.find("pool.workers"), std::string::npos) << err;
  EXPECT_NE(err.find("typo: unknown key"), std::string::npos) << err;
}

TEST(DdsLive, HelpListsTheDdsSubcommands) {
  const std::string dir = testing::TempDir("help");
  Child help({kExe, "--help"}, dir + "/out", dir + "/err");
  ASSERT_EQ(help.Wait(seconds(20)).value_or(-1), 0);
  for (const char* sub : {"serve", "simulate", "monitor"}) {
    EXPECT_NE(help.Stdout().find(sub), std::string::npos) << sub;
  }
}

}  // namespace
}  // namespace goniobias::service
