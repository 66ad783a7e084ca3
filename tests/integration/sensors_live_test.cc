// Sensors and passes live: a recorded night of three sensors (two with two channels by the id
// prefix, one named by the config's sensor map), each channel with two passes an hour apart in
// sample time, each pass on its own plane, is replayed into `serve`. The service publishes one
// PassBiasEstimates sample per pass and each sensor's combination on SensorBiasEstimates; the same
// file through `goniobias estimate --sensor-map` gives the same pass and sensor numbers, bit for
// bit: both paths run one pipeline (service/pipeline/), and offline feeds each sensor its passes
// in the order the service closes them (pipeline/pass_order.h). Real
// processes on loopback UDP, a test-only domain; waits are on conditions with generous deadlines.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "integration/process_util.h"
#include "integration/station_replay.h"
#include "integration/station_util.h"
#include "test_units.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;
using testing::ReadJsonLines;

using test_units::kArcsecPerRad;
using testing::kExe;

using Channel = testing::StationChannel;
using testing::ParseOrEmpty;

std::vector<std::string> MonitorArgs(int domain) {
  return testing::StationMonitorArgs(kExe, domain);
}
std::vector<std::string> ReplayArgs(const std::string& csv, int domain) {
  return testing::UnbatchedReplayArgs(kExe, csv, domain);
}
std::uint64_t Accepted(const Child& monitor) { return testing::AcceptedSamples(monitor); }

// Two passes per channel (seed fixed): the station of station_util.h.
std::string WriteNight(const std::string& path, const std::vector<Channel>& channels) {
  return testing::WriteStation(path, channels, 2, 20261215);
}

TEST(SensorsLive, PassesAndSensorsArePublishedWithTheOfflineNumbers) {
  const int domain = testing::TestDomain(9);
  const std::string dir = testing::TempDir("sensors_live");
  const std::vector<Channel> channels = {{"THEO-1/F1", "THEO-1", 30.0},
                                         {"THEO-1/F2", "THEO-1", 30.0},
                                         {"THEO-2/F1", "THEO-2", -50.0},
                                         {"THEO-2/F7", "THEO-2", -50.0},
                                         {"TRK-9", "RADAR-3", 80.0}};
  const std::string csv = WriteNight(dir + "/night.csv", channels);
  {
    std::ofstream o(dir + "/map.json");
    o << R"({"TRK-9": "RADAR-3"})";
  }
  // Gap 600 s: the hour between passes splits them, the 0.5 s steps within a pass do not.
  Child offline(
      {kExe, "estimate", "--input", csv, "--pass-gap-s", "600", "--sensor-map", dir + "/map.json"},
      dir + "/offline.out", dir + "/offline.err");
  ASSERT_EQ(offline.Wait(seconds(60)), 0) << offline.Stderr();
  const json off = ParseOrEmpty(offline.Stdout());
  ASSERT_TRUE(off.contains("sensors")) << offline.Stdout();
  ASSERT_EQ(off["sensors"].size(), 3u);

  // The same map as a config key (sensors.map), the same gap as a config key (passes.gap_s);
  // two workers, so that the sensors really are placed (and all of a sensor's channels together).
  {
    std::ofstream o(dir + "/serve.json");
    o << R"({"passes": {"gap_s": 600}, "sensors": {"map": {"TRK-9": "RADAR-3"}},
             "pool": {"workers": 2}, "status": {"period_ms": 300}})";
  }
  const int http_port = 20000 + static_cast<int>((::getpid() + 4241) % 20000);
  Child serve({kExe, "serve", "--config", dir + "/serve.json", "--domain", std::to_string(domain),
               "--http-port", std::to_string(http_port), "--log-level", "info"},
              dir + "/serve.out", dir + "/serve.err");
  ASSERT_TRUE(serve.started());
  Child monitor(MonitorArgs(domain), dir + "/monitor.out", dir + "/monitor.err");
  Child replay(ReplayArgs(csv, domain), dir + "/replay.out", dir + "/replay.err");
  ASSERT_EQ(replay.Wait(seconds(60)), 0) << replay.Stderr();
  const json summary = ParseOrEmpty(replay.Stdout());
  ASSERT_EQ(summary.value("type", ""), "replay_summary") << replay.Stdout();
  const std::uint64_t in_file = summary["samples_in_file"];
  ASSERT_TRUE(testing::WaitUntil([&] { return Accepted(monitor) >= in_file; }, seconds(30)))
      << "the service did not accept every replayed sample";
  // Each channel's first pass ended at its gap (5 passes), the second is still open: /metrics
  // counts what was finished, estimated and published, and each updated its sensor.
  std::string metrics;
  const auto metric = [&](const char* name) { return testing::MetricValue(metrics, name); };
  EXPECT_TRUE(testing::WaitUntil(
      [&] {
        metrics = testing::HttpGet(http_port, "/metrics");
        return metric("goniobias_pass_estimates_published_total") >= 5 &&
               metric("goniobias_sensor_estimates_published_total") >= 5;
      },
      seconds(30)))
      << metrics;
  EXPECT_EQ(metric("goniobias_passes_total"), 5) << metrics;
  EXPECT_EQ(metric("goniobias_pass_estimates_published_total"), 5) << metrics;
  EXPECT_EQ(metric("goniobias_sensor_updates_total"), 5) << metrics;
  EXPECT_EQ(metric("goniobias_sensor_estimates_published_total"), 5) << metrics;
  // The last pass of each channel is still open (no next sample, idle timeout = the gap, 600 s):
  // the drain closes it, as the end of the file closes it offline.
  serve.Signal(SIGTERM);
  ASSERT_EQ(serve.Wait(seconds(20)), 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value()) << "monitor did not see the shutdown";

  std::map<std::pair<std::string, int>, json> live_passes;
  std::map<std::string, json> live_sensors;
  int pass_records = 0;
  for (const json& j : ReadJsonLines(monitor.Stdout())) {
    const std::string type = j.value("type", "");
    if (type == "pass_estimate") {
      ++pass_records;
      live_passes[{j["channel_id"], j["pass_index"].get<int>()}] = j;
    } else if (type == "sensor_estimate") {
      json& s = live_sensors[j["sensor_id"]];
      if (s.is_null() || s["estimate_seq"] < j["estimate_seq"]) s = j;
    }
  }
  EXPECT_EQ(pass_records, 10) << "one record per finished pass";
  ASSERT_EQ(live_passes.size(), 10u);

  // Passes: the offline numbers exactly (the same samples, the same bins, the same estimator).
  // Unbatched (--batch 1), the rows arrive in the file's time order, the order the offline
  // sensors take their passes in; a batched replay sends a channel's rows a batch at a time, so
  // passes of two channels may close in another order (docs/sensors.md).
  double worst_pass = 0.0;
  for (const json& oc : off["channels"]) {
    const std::string id = oc["channel_id"];
    ASSERT_EQ(oc["passes"].size(), 2u) << id;
    for (const json& op : oc["passes"]) {
      const int k = op["pass_index"];
      SCOPED_TRACE(id + " pass " + std::to_string(k));
      ASSERT_TRUE(live_passes.count({id, k}));
      const json& lp = live_passes[{id, k}];
      EXPECT_EQ(lp["sensor_id"], oc["sensor_id"]);
      EXPECT_EQ(lp["n_raw_samples"], op["n_raw_samples"]);
      EXPECT_EQ(lp["status"], op["status"]);
      EXPECT_NEAR(lp["t_first_ns"].get<double>() * 1e-9, op["pass_t_first_s"].get<double>(), 1e-6);
      const double sigma = op["sigma_s_beta_rad"];
      const double d = std::abs(lp["s_beta_rad"].get<double>() - op["s_beta_rad"].get<double>());
      EXPECT_EQ(lp["s_beta_rad"].get<double>(), op["s_beta_rad"].get<double>());
      EXPECT_EQ(lp["sigma_s_beta_rad"].get<double>(), op["sigma_s_beta_rad"].get<double>());
      worst_pass = std::max(worst_pass, d / sigma);
    }
  }
  // Sensors: offline's combination, and within 4 sigma of the truth.
  double worst_sensor = 0.0;
  for (const json& os : off["sensors"]) {
    const std::string id = os["sensor_id"];
    SCOPED_TRACE(id);
    ASSERT_TRUE(live_sensors.count(id)) << "no live sensor estimate";
    const json& ls = live_sensors[id];
    double truth = 0.0;
    int n_channels = 0;
    for (const Channel& c : channels) {
      if (c.sensor == id) {
        truth = c.truth_arcsec / kArcsecPerRad;
        ++n_channels;
      }
    }
    ASSERT_GT(n_channels, 0);
    EXPECT_EQ(ls["passes_seen"], 2 * n_channels);
    EXPECT_EQ(ls["passes_seen"], os["passes_seen"]);
    EXPECT_EQ(ls["passes_used"], os["passes_used"]);
    EXPECT_EQ(ls["status"], os["status"]);
    const double sigma = os["sigma_s_beta_rad"];
    const double d = std::abs(ls["s_beta_rad"].get<double>() - os["s_beta_rad"].get<double>());
    EXPECT_EQ(ls["s_beta_rad"].get<double>(), os["s_beta_rad"].get<double>());
    EXPECT_EQ(ls["sigma_s_beta_rad"].get<double>(), os["sigma_s_beta_rad"].get<double>());
    EXPECT_EQ(ls["consistency_chi2"], os["consistency"]["chi2"]);
    worst_sensor = std::max(worst_sensor, d / sigma);
    EXPECT_LT(std::abs(ls["s_beta_rad"].get<double>() - truth),
              4.0 * ls["sigma_s_beta_rad"].get<double>());
  }
  std::printf("sensors live vs estimate: worst |d|/sigma pass %.3g, sensor %.3g\n", worst_pass,
              worst_sensor);
}

// Passes that close in another order than they end: channel B's first pass ends after A's but
// its next pass starts first, so live B's first pass reaches the sensor first; at the drain A's
// open pass goes first (its channel's first sample came first) though B's ends first. With
// process noise the combination depends on that order: offline must take the service's order
// (pipeline/pass_order.h), not the passes' end times, to give the same sensor numbers.
TEST(SensorsLive, PassesReachTheSensorInTheOrderTheServiceClosesThem) {
  const int domain = testing::TestDomain(8);
  const std::string dir = testing::TempDir("sensors_order");
  std::mt19937_64 rng(20261225);
  testing::StationRows rows;
  // (channel, index in the station, first pass start, its samples, second pass start)
  const std::vector<std::tuple<std::string, int, double, int, double>> plan = {
      {"T/A", 0, 1000.0, 240, 5000.0}, {"T/B", 1, 1010.0, 260, 4000.0}};
  for (const auto& [id, c, t1, n1, t2] : plan) {
    std::vector<testing::StationChannel> one = {{id, "T", 20.0}};
    testing::StationRows own;
    testing::AddStationPasses(one, 0, 2, rng, &own);
    // Re-time the generated passes: the first at t1 with n1 samples, the second at t2.
    int k = 0;
    for (auto& [t, line] : own) {
      const bool second = k >= 240;
      const int i = second ? k - 240 : k;
      ++k;
      if (!second && i >= n1) continue;
      const double when = (second ? t2 : t1) + 0.5 * i;
      const std::size_t comma = line.find(',', line.find(',') + 1);
      char stamp[32];
      std::snprintf(stamp, sizeof stamp, "%.3f", when);
      rows.emplace_back(when, id + "," + stamp + line.substr(comma));
    }
    (void)c;
  }
  const std::string csv = testing::WriteStationRows(dir + "/night.csv", rows);
  Child offline({kExe, "estimate", "--input", csv, "--pass-gap-s", "600",
                 "--sensor-process-noise-rad2-per-s", "1e-13"},
                dir + "/offline.out", dir + "/offline.err");
  ASSERT_EQ(offline.Wait(seconds(60)), 0) << offline.Stderr();
  const json off = ParseOrEmpty(offline.Stdout());
  ASSERT_EQ(off.value("sensors", json::array()).size(), 1u) << offline.Stdout();
  {
    std::ofstream o(dir + "/serve.json");
    o << R"({"passes": {"gap_s": 600}, "sensors": {"process_noise_rad2_per_s": 1e-13},
             "status": {"period_ms": 300}})";
  }
  Child serve({kExe, "serve", "--config", dir + "/serve.json", "--domain", std::to_string(domain),
               "--log-level", "info"},
              dir + "/serve.out", dir + "/serve.err");
  ASSERT_TRUE(serve.started());
  Child monitor(MonitorArgs(domain), dir + "/monitor.out", dir + "/monitor.err");
  Child replay(ReplayArgs(csv, domain), dir + "/replay.out", dir + "/replay.err");
  ASSERT_EQ(replay.Wait(seconds(60)), 0) << replay.Stderr();
  const std::uint64_t in_file = ParseOrEmpty(replay.Stdout()).value("samples_in_file", 0);
  ASSERT_GT(in_file, 0u) << replay.Stdout();
  ASSERT_TRUE(testing::WaitUntil([&] { return Accepted(monitor) >= in_file; }, seconds(30)))
      << "the service did not accept every replayed sample";
  serve.Signal(SIGTERM);
  ASSERT_EQ(serve.Wait(seconds(20)), 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value()) << "monitor did not see the shutdown";
  const json live = testing::LatestSensorEstimate(monitor);
  ASSERT_FALSE(live.is_null()) << "no live sensor estimate";
  const json& os = off["sensors"][0];
  EXPECT_EQ(live["passes_seen"], 4);
  EXPECT_EQ(live["passes_seen"], os["passes_seen"]);
  EXPECT_EQ(live["status"], os["status"]);
  EXPECT_EQ(live["s_beta_rad"].get<double>(), os["s_beta_rad"].get<double>());
  EXPECT_EQ(live["sigma_s_beta_rad"].get<double>(), os["sigma_s_beta_rad"].get<double>());
  EXPECT_EQ(live["consistency_chi2"], os["consistency"]["chi2"]);
}

}  // namespace
}  // namespace goniobias::service
