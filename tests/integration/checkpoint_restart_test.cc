// kill -9 and restart with a window checkpoint: real serve / simulate / monitor processes on
// loopback UDP. The restarted service publishes estimates from the restored full windows before
// any new sample arrives (before the checkpoint it waited for window_samples new samples per
// channel), within 4 sigma of the truth, with nothing counted as received; a damaged checkpoint
// is refused with a log line, moved aside, and the service starts with empty windows.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>

#include "integration/process_util.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;
using testing::Child;

const std::string kExe = GONIOBIAS_EXE;

double Metric(int port, const std::string& name) {
  return testing::MetricValue(testing::HttpGet(port, "/metrics"), name);
}

std::vector<std::string> Serve(const std::string& dir, int domain, int port) {
  return {kExe,          "serve",
          "--config",    dir + "/config.json",
          "--domain",    std::to_string(domain),
          "--profile",   "goniobias_udp_loopback",
          "--workers",   "2",
          "--http-port", std::to_string(port),
          "--log-level", "info"};
}

TEST(CheckpointRestart, AKilledServiceRestartsFromFullWindowsBeforeAnyNewSample) {
  constexpr int kChannels = 6;
  constexpr std::uint64_t kWindow = 256;  // the default window
  const int domain = testing::TestDomain(7);
  const int port = 20000 + static_cast<int>((::getpid() + 101) % 20000);
  const std::string dir = testing::TempDir("checkpoint_restart");
  const std::string ckpt = dir + "/windows.ckpt";
  {
    std::ofstream cfg(dir + "/config.json");
    cfg << R"({"checkpoint": {"dir": ")" << dir << R"(", "interval_s": 1}})";
  }
  auto first =
      std::make_unique<Child>(Serve(dir, domain, port), dir + "/serve1.out", dir + "/serve1.err");
  ASSERT_TRUE(testing::WaitUntil([&] { return Metric(port, "goniobias_up") == 1; }, seconds(20)))
      << first->Stderr();
  // 400 samples per channel: every window full.
  Child sim({kExe, "simulate", "--domain", std::to_string(domain), "--channels",
             std::to_string(kChannels), "--rate-hz", "50", "--duration-s", "8", "--seed", "41",
             "--truth-out", dir + "/truth.json", "--no-truth-stdout"},
            dir + "/sim.out", dir + "/sim.err");
  ASSERT_EQ(sim.Wait(seconds(60)).value_or(-1), 0) << sim.Stderr();
  const json truth = json::parse(Child::Slurp(dir + "/truth.json"));
  std::uint64_t sent = 0;
  for (const auto& [id, t] : truth.at("channels").items()) {
    sent += t.at("samples_sent").get<std::uint64_t>();
  }
  ASSERT_TRUE(testing::WaitUntil(
      [&] { return Metric(port, "goniobias_samples_accepted_total") == static_cast<double>(sent); },
      seconds(20)));
  // A periodic checkpoint written after the last sample was taken: wait for the file to change
  // twice (the first change may have been in flight while the last samples arrived).
  for (int change = 0; change < 2; ++change) {
    const auto was = std::filesystem::exists(ckpt) ? std::filesystem::last_write_time(ckpt)
                                                   : std::filesystem::file_time_type{};
    ASSERT_TRUE(testing::WaitUntil(
        [&] {
          return std::filesystem::exists(ckpt) && std::filesystem::last_write_time(ckpt) != was;
        },
        seconds(10)))
        << first->Stderr();
  }
  ::kill(first->pid(), SIGKILL);
  ASSERT_TRUE(first->Wait(seconds(10)).has_value());
  first.reset();

  // No publisher now: whatever the restarted service estimates comes from the checkpoint.
  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
                 "--until-shutdown", "--duration-s", "60"},
                dir + "/monitor.out", dir + "/monitor.err");
  const auto t0 = std::chrono::steady_clock::now();
  Child second(Serve(dir, domain, port), dir + "/serve2.out", dir + "/serve2.err");
  ASSERT_TRUE(testing::WaitUntil(
      [&] { return Metric(port, "goniobias_estimates_total") >= kChannels; }, seconds(20)))
      << second.Stderr();
  std::printf("[ info ] %d estimates %.2f s after the restarted process started\n", kChannels,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  EXPECT_EQ(Metric(port, "goniobias_samples_received_total"), 0);
  // The monitor must have matched the restarted service before it stops: a service that lives
  // 0.1 s can end before the monitor's discovery, and then the monitor never sees its shutdown
  // status (a fast CI host did so once).
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        std::set<std::string> ids;
        for (const json& j : testing::ReadJsonLines(monitor.Stdout())) {
          if (j.value("type", "") == "estimate") ids.insert(j.value("channel_id", ""));
        }
        return ids.size() == static_cast<std::size_t>(kChannels);
      },
      seconds(20)))
      << monitor.Stderr();
  second.Signal(SIGTERM);
  ASSERT_EQ(second.Wait(seconds(20)).value_or(-1), 0) << second.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value());
  EXPECT_NE(second.Stderr().find("restored " + std::to_string(kChannels) + " channel windows (" +
                                 std::to_string(kChannels * kWindow) + " samples)"),
            std::string::npos)
      << second.Stderr();

  std::map<std::string, json> estimate;
  json service;
  for (json& j : testing::ReadJsonLines(monitor.Stdout())) {
    const std::string type = j.at("type");
    if (type == "estimate") estimate[j.at("channel_id")] = j;
    if (type == "service_status") service = j;
  }
  ASSERT_EQ(estimate.size(), static_cast<std::size_t>(kChannels)) << monitor.Stdout();
  for (const auto& [id, t] : truth.at("channels").items()) {
    ASSERT_TRUE(estimate.count(id)) << id;
    const json& e = estimate.at(id);
    EXPECT_EQ(e.at("n_samples").get<std::uint64_t>(), kWindow) << e.dump();
    ASSERT_EQ(e.at("status"), "ok") << e.dump();
    const double z = (e.at("s_beta_rad").get<double>() - t.at("s_beta_rad").get<double>()) /
                     e.at("sigma_s_beta_rad").get<double>();
    EXPECT_LT(std::abs(z), 4.0) << id << ": " << e.dump();
  }
  ASSERT_FALSE(service.is_null()) << monitor.Stderr();
  // The accounting identity of the restarted instance: it received nothing, refused nothing.
  EXPECT_EQ(service.at("samples_received").get<std::uint64_t>(), 0u) << service.dump();
  EXPECT_EQ(service.at("samples_received").get<std::uint64_t>(),
            service.at("samples_accepted").get<std::uint64_t>() +
                service.at("samples_rejected").get<std::uint64_t>());

  // A damaged checkpoint (cut in half, as a full disk would leave it): refused, moved aside,
  // logged with the file and the defect; the service starts and serves with empty windows.
  ASSERT_TRUE(std::filesystem::exists(ckpt));
  std::filesystem::resize_file(ckpt, std::filesystem::file_size(ckpt) / 2);
  Child third(Serve(dir, domain, port), dir + "/serve3.out", dir + "/serve3.err");
  ASSERT_TRUE(testing::WaitUntil([&] { return Metric(port, "goniobias_up") == 1; }, seconds(20)))
      << third.Stderr();
  third.Signal(SIGTERM);
  ASSERT_EQ(third.Wait(seconds(20)).value_or(-1), 0) << third.Stderr();
  EXPECT_NE(third.Stderr().find("window checkpoint refused (" + ckpt + ": checksum mismatch"),
            std::string::npos)
      << third.Stderr();
  EXPECT_TRUE(std::filesystem::exists(ckpt + ".corrupt"));
}

}  // namespace
}  // namespace goniobias::service
