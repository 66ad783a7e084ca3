// The sensor store live on a disk that fills: `serve` with store.dir on a 1 MB tmpfs of the
// test's own. A second serve on the same store.dir refuses to start, naming the first one's pid.
// With the disk full, a night of passes is still estimated and published (a monitor sees every
// sensor's estimate), the log says "not stored" once, /readyz says "store degraded"; when space
// returns, the next night's passes are stored, /readyz is no longer degraded and the log says
// "written again" once; a restart then republishes every sensor from an intact store. Real
// processes on loopback UDP, a test-only domain; waits are on conditions.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "integration/process_util.h"
#include "integration/station_util.h"
#include "service/store/tmpfs_mount.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;

using testing::kExe;

int Count(const std::string& text, const std::string& needle) {
  int n = 0;
  for (std::size_t at = text.find(needle); at != std::string::npos;
       at = text.find(needle, at + needle.size())) {
    ++n;
  }
  return n;
}

// Sensors whose estimate with at least `passes` passes seen a monitor printed.
std::size_t SensorsSeen(const std::string& monitor_out, int passes) {
  std::map<std::string, int> seen;
  for (const json& j : testing::ReadJsonLines(monitor_out)) {
    if (j.value("type", "") != "sensor_estimate") continue;
    int& s = seen[j["sensor_id"]];
    s = std::max(s, j["passes_seen"].get<int>());
  }
  std::size_t n = 0;
  for (const auto& [id, p] : seen) n += p >= passes ? 1 : 0;
  return n;
}

TEST(StoreDiskLive, AFullStoreDiskKeepsPublishingSaysDegradedAndRecoversWhenSpaceReturns) {
  test_util::TmpfsMount disk("store_live");
  if (!disk.mounted()) GTEST_SKIP() << disk.why_not();
  const int domain = testing::TestDomain(9);
  const std::string dir = testing::TempDir("store_disk_live");
  const std::string store_dir = (disk.dir() / "store").string();
  const std::vector<testing::StationChannel> channels = {
      {"THEO-1/F1", "THEO-1", 30.0}, {"THEO-2/F1", "THEO-2", -50.0}, {"RADAR-3", "RADAR-3", 80.0}};
  std::mt19937_64 rng(20261222);
  testing::StationRows night1, night2;
  testing::AddStationPasses(channels, 0, 1, rng, &night1);
  testing::AddStationPasses(channels, 1, 1, rng, &night2);
  testing::WriteStationRows(dir + "/night1.csv", night1);
  testing::WriteStationRows(dir + "/night2.csv", night2);
  {
    std::ofstream o(dir + "/serve.json");
    o << R"({"passes": {"gap_s": 600, "idle_timeout_ms": 1500}, "pool": {"workers": 2},
             "status": {"period_ms": 300}, "store": {"dir": ")"
      << store_dir << R"("}})";
  }
  const int http_port = 20000 + static_cast<int>((::getpid() + 7919) % 20000);
  const auto serve_args = [&](int port) {
    return std::vector<std::string>{kExe,          "serve",
                                    "--config",    dir + "/serve.json",
                                    "--domain",    std::to_string(domain),
                                    "--http-port", std::to_string(port)};
  };
  const auto replay = [&](const std::string& night) {
    Child r(
        {kExe, "replay", "--input", dir + "/" + night + ".csv", "--domain", std::to_string(domain),
         "--as-fast-as-possible", "--batch", "20", "--wait-match-s", "30"},
        dir + "/replay_" + night + ".out", dir + "/replay_" + night + ".err");
    return r.Wait(seconds(60));
  };
  const auto readyz = [&] { return testing::HttpGet(http_port, "/readyz"); };

  {
    Child serve(serve_args(http_port), dir + "/serve1.out", dir + "/serve1.err");
    ASSERT_TRUE(serve.started());
    ASSERT_TRUE(testing::WaitUntil(
        [&] { return serve.Stderr().find("store") != std::string::npos && !readyz().empty(); },
        seconds(15)))
        << serve.Stderr();

    // A second instance on the same store directory refuses to start, saying who holds it.
    Child second(serve_args(http_port + 1), dir + "/serve_second.out", dir + "/serve_second.err");
    EXPECT_EQ(second.Wait(seconds(15)), 1) << second.Stderr();
    EXPECT_NE(
        second.Stderr().find("is in use by another process (pid " + std::to_string(serve.pid())),
        std::string::npos)
        << second.Stderr();

    ASSERT_GT(disk.Fill(), 0u);
    Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--sensors",
                   "--duration-s", "60"},
                  dir + "/monitor.out", dir + "/monitor.err");
    ASSERT_EQ(replay("night1"), 0);
    ASSERT_TRUE(
        testing::WaitUntil([&] { return SensorsSeen(monitor.Stdout(), 1) == 3; }, seconds(20)))
        << "the full disk stopped publishing\n"
        << serve.Stderr();
    ASSERT_TRUE(testing::WaitUntil(
        [&] { return readyz().find("store degraded") != std::string::npos; }, seconds(5)))
        << readyz();
    EXPECT_EQ(Count(serve.Stderr(), "not stored ("), 1) << serve.Stderr();

    disk.Free();
    ASSERT_EQ(replay("night2"), 0);
    ASSERT_TRUE(
        testing::WaitUntil([&] { return SensorsSeen(monitor.Stdout(), 2) == 3; }, seconds(20)))
        << serve.Stderr();
    EXPECT_TRUE(testing::WaitUntil(
        [&] { return readyz().find("store degraded") == std::string::npos; }, seconds(5)))
        << readyz();
    EXPECT_EQ(Count(serve.Stderr(), "written again after 'disk full'"), 1) << serve.Stderr();
    EXPECT_EQ(Count(serve.Stderr(), "not stored ("), 1) << serve.Stderr();
    serve.Signal(SIGTERM);
    EXPECT_EQ(serve.Wait(seconds(15)), 0) << serve.Stderr();
    monitor.Signal(SIGINT);
    monitor.Wait(seconds(10));
  }

  // The store after the fault: intact (not moved aside), the second night's passes in it.
  Child restarted(serve_args(http_port), dir + "/serve2.out", dir + "/serve2.err");
  ASSERT_TRUE(testing::WaitUntil(
      [&] { return restarted.Stderr().find("republished") != std::string::npos; }, seconds(15)))
      << restarted.Stderr();
  EXPECT_EQ(restarted.Stderr().find("unreadable"), std::string::npos) << restarted.Stderr();
  EXPECT_NE(restarted.Stderr().find("republished 3 sensor estimates"), std::string::npos)
      << restarted.Stderr();
  restarted.Signal(SIGTERM);
  EXPECT_EQ(restarted.Wait(seconds(15)), 0) << restarted.Stderr();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace goniobias::service
