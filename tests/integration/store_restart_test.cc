// The sensor store live: serve with store.dir takes a night of three sensors' first passes, is
// killed with -9, and a restarted serve on the same store republishes every sensor's estimate
// from the store before any sample arrives (a monitor sees them with no publisher running),
// identical to those published before the kill; the second night's passes then combine from the
// restored state, to the numbers `goniobias estimate` gives for both nights at once. Finally a
// truncated store file gives a clear log line (its path, what SQLite said) and the service still
// starts. Real processes on loopback UDP, a test-only domain; waits are on conditions.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "integration/process_util.h"
#include "integration/station_util.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;
using testing::ReadJsonLines;

using testing::kExe;
// The latest sensor_estimate per sensor in a monitor's output.
std::map<std::string, json> LatestSensors(const std::string& monitor_out) {
  std::map<std::string, json> out;
  for (const json& j : ReadJsonLines(monitor_out)) {
    if (j.value("type", "") != "sensor_estimate") continue;
    json& s = out[j["sensor_id"]];
    if (s.is_null() || s["estimate_seq"] < j["estimate_seq"]) s = j;
  }
  return out;
}

bool AllSeen(const std::map<std::string, json>& sensors,
             const std::map<std::string, int>& passes_expected) {
  for (const auto& [id, n] : passes_expected) {
    const auto it = sensors.find(id);
    if (it == sensors.end() || it->second["passes_seen"].get<int>() < n) return false;
  }
  return true;
}

Child Replay(const std::string& csv, int domain, const std::string& dir, const std::string& tag) {
  return Child({kExe, "replay", "--input", csv, "--domain", std::to_string(domain),
                "--as-fast-as-possible", "--batch", "20", "--wait-match-s", "30"},
               dir + "/replay_" + tag + ".out", dir + "/replay_" + tag + ".err");
}

Child Monitor(int domain, const std::string& dir, const std::string& tag) {
  return Child({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--sensors",
                "--duration-s", "90"},
               dir + "/monitor_" + tag + ".out", dir + "/monitor_" + tag + ".err");
}

TEST(StoreRestart, KilledServiceRepublishesItsSensorsFromTheStoreAndGoesOn) {
  const int domain = testing::TestDomain(8);
  const std::string dir = testing::TempDir("store_restart");
  // Each night one pass per channel, drawn on from one generator (station_util.h).
  const std::vector<testing::StationChannel> channels = {{"THEO-1/F1", "THEO-1", 30.0},
                                                         {"THEO-1/F2", "THEO-1", 30.0},
                                                         {"THEO-2/F1", "THEO-2", -50.0},
                                                         {"RADAR-3", "RADAR-3", 80.0}};
  const std::map<std::string, int> channels_per_sensor = {
      {"THEO-1", 2}, {"THEO-2", 1}, {"RADAR-3", 1}};
  std::mt19937_64 rng(20261215);
  testing::StationRows night1, night2;
  testing::AddStationPasses(channels, 0, 1, rng, &night1);
  testing::AddStationPasses(channels, 1, 1, rng, &night2);
  testing::WriteStationRows(dir + "/night1.csv", night1);
  testing::WriteStationRows(dir + "/night2.csv", night2);
  testing::StationRows both = night1;
  both.insert(both.end(), night2.begin(), night2.end());
  testing::WriteStationRows(dir + "/both.csv", both);
  // A pass ends 1.5 s (wall clock) after its channel's last sample: the end of a replay finishes
  // every open pass, without waiting for the next night or the drain.
  {
    std::ofstream o(dir + "/serve.json");
    o << R"({"passes": {"gap_s": 600, "idle_timeout_ms": 1500}, "pool": {"workers": 2},
             "status": {"period_ms": 300}, "store": {"dir": ")"
      << dir << R"(/store"}})";
  }
  const int http_port = 20000 + static_cast<int>((::getpid() + 5171) % 20000);
  const std::vector<std::string> serve_args = {kExe,          "serve",
                                               "--config",    dir + "/serve.json",
                                               "--domain",    std::to_string(domain),
                                               "--http-port", std::to_string(http_port)};

  // 1. The first night, then kill -9 once every sensor's estimate is out.
  std::map<std::string, json> before;
  {
    Child serve(serve_args, dir + "/serve1.out", dir + "/serve1.err");
    ASSERT_TRUE(serve.started());
    Child monitor = Monitor(domain, dir, "1");
    Child replay = Replay(dir + "/night1.csv", domain, dir, "1");
    ASSERT_EQ(replay.Wait(seconds(60)), 0) << replay.Stderr();
    ASSERT_TRUE(testing::WaitUntil(
        [&] { return AllSeen(LatestSensors(monitor.Stdout()), channels_per_sensor); }, seconds(30)))
        << "not every sensor's first passes were published\n"
        << serve.Stderr();
    serve.Signal(SIGKILL);
    ASSERT_EQ(serve.Wait(seconds(10)), 128 + SIGKILL);
    monitor.Signal(SIGINT);
    ASSERT_TRUE(monitor.Wait(seconds(20)).has_value());
    before = LatestSensors(monitor.Stdout());
    ASSERT_EQ(before.size(), channels_per_sensor.size());
  }

  // 2. Restart on the same store, no publisher: the estimates come back as they were.
  std::map<std::string, json> after;
  {
    Child serve(serve_args, dir + "/serve2.out", dir + "/serve2.err");
    ASSERT_TRUE(serve.started());
    Child monitor = Monitor(domain, dir, "2");
    ASSERT_TRUE(testing::WaitUntil(
        [&] { return LatestSensors(monitor.Stdout()).size() == before.size(); }, seconds(30)))
        << "the restarted service did not republish every sensor\n"
        << serve.Stderr();
    const std::map<std::string, json> republished = LatestSensors(monitor.Stdout());
    for (const auto& [id, b] : before) {
      SCOPED_TRACE(id);
      const json& r = republished.at(id);
      for (const char* key : {"status", "s_beta_rad", "sigma_s_beta_rad", "filter_sigma_s_beta_rad",
                              "passes_seen", "passes_used", "consistency_chi2", "consistency_dof",
                              "t_first_ns", "t_last_ns", "t_ns", "estimate_seq"}) {
        EXPECT_EQ(r[key], b[key]) << key;  // exactly: the stored doubles are the published ones
      }
    }
    EXPECT_NE(serve.Stderr().find("republished 3 sensor estimates"), std::string::npos)
        << serve.Stderr();
    // No sample reached it yet: the republished estimates came from the store alone. (The
    // HTTP endpoint starts after the republish: wait for it to answer.)
    double accepted = -1;
    ASSERT_TRUE(testing::WaitUntil(
        [&] {
          accepted = testing::MetricValue(testing::HttpGet(http_port, "/metrics"),
                                          "goniobias_samples_accepted_total");
          return accepted >= 0;
        },
        seconds(20)));
    EXPECT_EQ(accepted, 0);

    // 3. The second night: each sensor goes on from its restored state.
    Child replay = Replay(dir + "/night2.csv", domain, dir, "2");
    ASSERT_EQ(replay.Wait(seconds(60)), 0) << replay.Stderr();
    std::map<std::string, int> twice;
    for (const auto& [id, n] : channels_per_sensor) twice[id] = 2 * n;
    ASSERT_TRUE(testing::WaitUntil([&] { return AllSeen(LatestSensors(monitor.Stdout()), twice); },
                                   seconds(30)))
        << serve.Stderr();
    after = LatestSensors(monitor.Stdout());
    // Both nights' passes were recorded by the two runs; this run recorded the second night's.
    const std::string metrics = testing::HttpGet(http_port, "/metrics");
    EXPECT_EQ(testing::MetricValue(metrics, "goniobias_store_writes_total"),
              static_cast<double>(channels.size()))
        << metrics;
    EXPECT_EQ(testing::MetricValue(metrics, "goniobias_store_write_failures_total"), 0);
    serve.Signal(SIGTERM);
    ASSERT_EQ(serve.Wait(seconds(20)), 0) << serve.Stderr();
    monitor.Signal(SIGINT);
    (void)monitor.Wait(seconds(20));
  }
  Child offline({kExe, "estimate", "--input", dir + "/both.csv", "--pass-gap-s", "600"},
                dir + "/offline.out", dir + "/offline.err");
  ASSERT_EQ(offline.Wait(seconds(60)), 0) << offline.Stderr();
  const json off = json::parse(offline.Stdout(), nullptr, false);
  ASSERT_TRUE(off.is_object() && off.contains("sensors")) << offline.Stdout();
  for (const json& os : off["sensors"]) {
    const std::string id = os["sensor_id"];
    SCOPED_TRACE(id);
    ASSERT_TRUE(after.count(id));
    const json& ls = after[id];
    EXPECT_EQ(ls["passes_seen"], os["passes_seen"]);
    EXPECT_EQ(ls["passes_used"], os["passes_used"]);
    EXPECT_EQ(ls["estimate_seq"].get<int>(), 2 * channels_per_sensor.at(id))
        << "the sequence goes on across the restart";
    const double sigma = os["sigma_s_beta_rad"];
    EXPECT_LE(std::abs(ls["s_beta_rad"].get<double>() - os["s_beta_rad"].get<double>()),
              0.1 * sigma)
        << "live " << ls["s_beta_rad"] << " offline " << os["s_beta_rad"];
  }

  // 4. A truncated store: reported with its path and SQLite's words, moved aside, the service
  // starts on a new store.
  const std::string db = dir + "/store/goniobias.sqlite3";
  const auto size = std::filesystem::file_size(db);
  std::filesystem::resize_file(db, size / 2);
  {
    Child serve(serve_args, dir + "/serve3.out", dir + "/serve3.err");
    ASSERT_TRUE(serve.started());
    ASSERT_TRUE(testing::WaitUntil(
        [&] { return testing::HttpGet(http_port, "/healthz").find(" 200 ") != std::string::npos; },
        seconds(30)))
        << serve.Stderr();
    const std::string log = serve.Stderr();
    EXPECT_NE(log.find("store " + db + " was unreadable ("), std::string::npos) << log;
    EXPECT_NE(log.find("moved aside to " + db + ".corrupt-"), std::string::npos) << log;
    EXPECT_NE(log.find("0 sensors with 0 passes loaded"), std::string::npos) << log;
    serve.Signal(SIGTERM);
    EXPECT_EQ(serve.Wait(seconds(20)), 0) << serve.Stderr();
  }
}

}  // namespace
}  // namespace goniobias::service
