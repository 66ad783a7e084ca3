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

using testing::kExe;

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

// A serve process (output in DIR/NAME.out, .err) once its /metrics answer; null if they never do.
std::unique_ptr<Child> StartServe(const std::string& dir, int domain, int port,
                                  const std::string& name) {
  auto c = std::make_unique<Child>(Serve(dir, domain, port), dir + "/" + name + ".out",
                                   dir + "/" + name + ".err");
  if (!testing::WaitUntil([&] { return Metric(port, "goniobias_up") == 1; }, seconds(20))) {
    return nullptr;
  }
  return c;
}

// Waits for the checkpoint file to change twice: the second change was written after whatever
// the first one may have been copying while the last samples arrived.
void WaitForAFreshCheckpoint(const std::string& ckpt, const Child& serve) {
  for (int change = 0; change < 2; ++change) {
    const auto was = std::filesystem::exists(ckpt) ? std::filesystem::last_write_time(ckpt)
                                                   : std::filesystem::file_time_type{};
    ASSERT_TRUE(testing::WaitUntil(
        [&] {
          return std::filesystem::exists(ckpt) && std::filesystem::last_write_time(ckpt) != was;
        },
        seconds(10)))
        << serve.Stderr();
  }
}

using testing::SamplesSent;

// The monitor must have matched the restarted service before it stops: a service that lives
// 0.1 s can end before the monitor's discovery, and then the monitor never sees its shutdown
// status (a fast CI host did so once).
bool WaitForEstimatesOfAll(const Child& monitor, std::size_t channels) {
  return testing::WaitUntil(
      [&] {
        std::set<std::string> ids;
        for (const json& j : testing::ReadJsonLines(monitor.Stdout())) {
          if (j.value("type", "") == "estimate") ids.insert(j.value("channel_id", ""));
        }
        return ids.size() == channels;
      },
      seconds(20));
}

// The monitor's last record of each kind, per channel.
struct MonitorLast {
  std::map<std::string, json> estimate, status;
  json service;
};
MonitorLast ReadMonitor(const Child& monitor) {
  MonitorLast m;
  for (json& j : testing::ReadJsonLines(monitor.Stdout())) {
    const std::string type = j.at("type");
    if (type == "estimate") m.estimate[j.at("channel_id")] = j;
    if (type == "channel_status") m.status[j.at("channel_id")] = j;
    if (type == "service_status") m.service = j;
  }
  return m;
}

// The channel's last estimate: `ok` from a full window, within 4 sigma of the truth.
void ExpectFullWindowWithin4Sigma(const std::string& id, const json& e, const json& truth,
                                  std::uint64_t window) {
  EXPECT_EQ(e.at("n_samples").get<std::uint64_t>(), window) << e.dump();
  ASSERT_EQ(e.at("status"), "ok") << e.dump();
  const double z = (e.at("s_beta_rad").get<double>() - truth.at("s_beta_rad").get<double>()) /
                   e.at("sigma_s_beta_rad").get<double>();
  EXPECT_LT(std::abs(z), 4.0) << id << ": " << e.dump();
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
  auto first = StartServe(dir, domain, port, "serve1");
  ASSERT_TRUE(first) << Child::Slurp(dir + "/serve1.err");
  // 400 samples per channel: every window full.
  Child sim({kExe, "simulate", "--domain", std::to_string(domain), "--channels",
             std::to_string(kChannels), "--rate-hz", "50", "--duration-s", "8", "--seed", "41",
             "--truth-out", dir + "/truth.json", "--no-truth-stdout"},
            dir + "/sim.out", dir + "/sim.err");
  ASSERT_EQ(sim.Wait(seconds(60)).value_or(-1), 0) << sim.Stderr();
  const json truth = json::parse(Child::Slurp(dir + "/truth.json"));
  const std::uint64_t sent = SamplesSent(truth);
  ASSERT_TRUE(testing::WaitUntil(
      [&] { return Metric(port, "goniobias_samples_accepted_total") == static_cast<double>(sent); },
      seconds(20)));
  // A periodic checkpoint written after the last sample was taken: wait for the file to change
  // twice (the first change may have been in flight while the last samples arrived).
  WaitForAFreshCheckpoint(ckpt, *first);
  if (::testing::Test::HasFatalFailure()) return;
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
  ASSERT_TRUE(WaitForEstimatesOfAll(monitor, kChannels)) << monitor.Stderr();
  second.Signal(SIGTERM);
  ASSERT_EQ(second.Wait(seconds(20)).value_or(-1), 0) << second.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value());
  EXPECT_NE(second.Stderr().find("restored " + std::to_string(kChannels) + " channel windows (" +
                                 std::to_string(kChannels * kWindow) + " samples)"),
            std::string::npos)
      << second.Stderr();

  const MonitorLast m = ReadMonitor(monitor);
  const json& service = m.service;
  ASSERT_EQ(m.estimate.size(), static_cast<std::size_t>(kChannels)) << monitor.Stdout();
  for (const auto& [id, t] : truth.at("channels").items()) {
    ASSERT_TRUE(m.estimate.count(id)) << id;
    ExpectFullWindowWithin4Sigma(id, m.estimate.at(id), t, kWindow);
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
  const std::unique_ptr<Child> third = StartServe(dir, domain, port, "serve3");
  ASSERT_TRUE(third) << Child::Slurp(dir + "/serve3.err");
  third->Signal(SIGTERM);
  ASSERT_EQ(third->Wait(seconds(20)).value_or(-1), 0) << third->Stderr();
  EXPECT_NE(third->Stderr().find("window checkpoint refused (" + ckpt + ": checksum mismatch"),
            std::string::npos)
      << third->Stderr();
  EXPECT_TRUE(std::filesystem::exists(ckpt + ".corrupt"));
}

// kill -9 while a publisher that keeps its history (simulate --writer-history) goes on sending; the
// service restarts with dds.refill_history_depth and takes that history again: what it had before
// the checkpoint counts duplicate_seq, the outage (and whatever came after the last checkpoint)
// fills its windows. No seq is missing at the end, no timeline restarted, every channel `ok`
// within 4 sigma from a full window. With refill_history_depth 0 the restarted reader (best
// effort, volatile) never gets the outage: measured seq_gaps 107 per channel, received 326 of 800.
TEST(CheckpointRestart, APublishersHistoryRefillsTheOutageOfAKilledService) {
  constexpr int kChannels = 6;
  constexpr std::uint64_t kWindow = 256;
  const int domain = testing::TestDomain(7);
  const int port = 20000 + static_cast<int>((::getpid() + 113) % 20000);
  const std::string dir = testing::TempDir("refill_restart");
  const std::string ckpt = dir + "/windows.ckpt";
  {
    std::ofstream cfg(dir + "/config.json");
    cfg << R"({"checkpoint": {"dir": ")" << dir << R"(", "interval_s": 1},)"
        << R"( "dds": {"refill_history_depth": 2000}})";
  }
  auto first = StartServe(dir, domain, port, "serve1");
  ASSERT_TRUE(first) << Child::Slurp(dir + "/serve1.err");
  // 16 s at 50 Hz: 800 samples per channel, all kept in the writer's history.
  Child sim({kExe, "simulate", "--domain", std::to_string(domain), "--channels",
             std::to_string(kChannels), "--rate-hz", "50", "--duration-s", "16", "--seed", "43",
             "--writer-history", "2000", "--truth-out", dir + "/truth.json", "--no-truth-stdout"},
            dir + "/sim.out", dir + "/sim.err");
  // Full windows, then a checkpoint written after that.
  ASSERT_TRUE(testing::WaitUntil(
      [&] { return Metric(port, "goniobias_samples_accepted_total") >= kChannels * 300.0; },
      seconds(30)))
      << first->Stderr();
  WaitForAFreshCheckpoint(ckpt, *first);
  if (::testing::Test::HasFatalFailure()) return;
  ::kill(first->pid(), SIGKILL);
  ASSERT_TRUE(first->Wait(seconds(10)).has_value());
  first.reset();
  std::this_thread::sleep_for(seconds(2));  // the outage: the publisher goes on meanwhile

  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
                 "--until-shutdown", "--duration-s", "90"},
                dir + "/monitor.out", dir + "/monitor.err");
  Child second(Serve(dir, domain, port), dir + "/serve2.out", dir + "/serve2.err");
  ASSERT_EQ(sim.Wait(seconds(60)).value_or(-1), 0) << sim.Stderr();
  const json truth = json::parse(Child::Slurp(dir + "/truth.json"));
  const std::uint64_t sent = SamplesSent(truth);
  // The writer's whole history reached the restarted service.
  ASSERT_TRUE(testing::WaitUntil(
      [&] { return Metric(port, "goniobias_samples_received_total") == static_cast<double>(sent); },
      seconds(30)))
      << "received " << Metric(port, "goniobias_samples_received_total") << " of " << sent << "\n"
      << second.Stderr();
  ASSERT_TRUE(WaitForEstimatesOfAll(monitor, kChannels)) << monitor.Stderr();
  second.Signal(SIGTERM);
  ASSERT_EQ(second.Wait(seconds(20)).value_or(-1), 0) << second.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value());
  EXPECT_NE(second.Stderr().find("restored " + std::to_string(kChannels) + " channel windows"),
            std::string::npos)
      << second.Stderr();

  const MonitorLast m = ReadMonitor(monitor);
  const json& service = m.service;
  const auto u64 = [](const json& j, const char* key) { return j.at(key).get<std::uint64_t>(); };
  for (const auto& [id, t] : truth.at("channels").items()) {
    ASSERT_TRUE(m.status.count(id) && m.estimate.count(id)) << id << "\n" << monitor.Stdout();
    const json& s = m.status.at(id);
    const json& r = s.at("rejected");
    EXPECT_EQ(u64(s, "samples_received"), u64(t, "samples_sent")) << id << ": " << s.dump();
    EXPECT_EQ(u64(s, "samples_received"), u64(s, "samples_accepted") + u64(r, "duplicate_seq"))
        << id << ": " << s.dump();
    EXPECT_GT(u64(s, "samples_accepted"), 0u) << id << ": " << s.dump();  // the outage
    EXPECT_EQ(u64(s, "seq_gaps"), 0u) << id << ": " << s.dump();
    EXPECT_EQ(u64(s, "timeline_resets"), 0u) << id << ": " << s.dump();
    ExpectFullWindowWithin4Sigma(id, m.estimate.at(id), t, kWindow);
  }
  ASSERT_FALSE(service.is_null()) << monitor.Stderr();
  EXPECT_EQ(u64(service, "samples_received"), sent) << service.dump();
  EXPECT_EQ(u64(service, "samples_received"),
            u64(service, "samples_accepted") + u64(service, "samples_rejected"))
      << service.dump();
}

}  // namespace
}  // namespace goniobias::service
