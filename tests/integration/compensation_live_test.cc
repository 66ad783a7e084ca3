// Compensated angles live: a recorded station of three sensors (THEO-1 with two channels, THEO-2
// and RADAR-3 with one), three passes per channel an hour apart in sample time, biases known, is
// replayed into `serve --compensation true`. A reader of CorrectedAngleSamples (`monitor
// --corrected`) receives every accepted sample once, corrected by the estimate the service had
// when the sample arrived: none before any estimate, the channel's while its sensor has none,
// the sensor's from its first finished pass on. Per sensor the mean correction error is within
// its predicted sigma. Real processes on loopback UDP, a test-only domain; waits are on
// conditions with generous deadlines.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "integration/process_util.h"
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
using Truth = testing::StationTruth;
using testing::ParseOrEmpty;
constexpr double kSigmaArcsec = testing::kStationSigmaArcsec;

TEST(CompensationLive, EveryAcceptedSampleIsPublishedCorrectedWithinItsPredictedSigma) {
  const int domain = testing::TestDomain(8);
  const std::string dir = testing::TempDir("compensation_live");
  const std::vector<Channel> channels = {{"THEO-1/F1", "THEO-1", 30.0},
                                         {"THEO-1/F2", "THEO-1", 30.0},
                                         {"THEO-2/F1", "THEO-2", -50.0},
                                         {"RADAR-3/T9", "RADAR-3", 80.0}};
  Truth truth;
  // Three passes per channel: two finish at the next pass's first sample, the last at the drain.
  const std::string csv =
      testing::WriteStation(dir + "/station.csv", channels, 3, 20261216, &truth);
  {
    std::ofstream o(dir + "/serve.json");
    o << R"({"passes": {"gap_s": 600}, "compensation": {"enabled": true},
             "pool": {"workers": 2}, "status": {"period_ms": 300}})";
  }
  const int http_port = 20000 + static_cast<int>((::getpid() + 5413) % 20000);
  Child serve({kExe, "serve", "--config", dir + "/serve.json", "--domain", std::to_string(domain),
               "--http-port", std::to_string(http_port), "--log-level", "info"},
              dir + "/serve.out", dir + "/serve.err");
  ASSERT_TRUE(serve.started());
  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
                 "--sensors", "--corrected", "--until-shutdown", "--duration-s", "120"},
                dir + "/monitor.out", dir + "/monitor.err");
  // The stream is VOLATILE: samples published before the reader matched are not delivered.
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        for (const json& j : ReadJsonLines(monitor.Stdout())) {
          if (j.value("type", "") == "corrected_writers_matched" && j["writers"] >= 1) return true;
        }
        return false;
      },
      seconds(30)))
      << "the monitor's CorrectedAngleSamples reader did not match the service";
  Child replay({kExe, "replay", "--input", csv, "--domain", std::to_string(domain),
                "--as-fast-as-possible", "--batch", "20", "--wait-match-s", "30"},
               dir + "/replay.out", dir + "/replay.err");
  ASSERT_EQ(replay.Wait(seconds(60)), 0) << replay.Stderr();
  const json summary = ParseOrEmpty(replay.Stdout());
  ASSERT_EQ(summary.value("type", ""), "replay_summary") << replay.Stdout();
  const std::uint64_t in_file = summary["samples_in_file"];
  ASSERT_EQ(in_file, truth.size());
  std::string metrics;
  const auto metric = [&](const char* name) { return testing::MetricValue(metrics, name); };
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        metrics = testing::HttpGet(http_port, "/metrics");
        return metric("goniobias_corrected_samples_published_total") >=
               static_cast<double>(in_file);
      },
      seconds(30)))
      << metrics;
  serve.Signal(SIGTERM);
  ASSERT_EQ(serve.Wait(seconds(20)), 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value()) << "monitor did not see the shutdown";
  EXPECT_EQ(metric("goniobias_corrected_samples_total"), static_cast<double>(in_file));
  EXPECT_EQ(metric("goniobias_corrected_samples_failed_total"), 0) << metrics;

  std::uint64_t accepted = 0;
  std::map<std::pair<std::string, std::uint64_t>, json> sensor_estimates;  // (sensor, seq)
  std::vector<json> corrected;
  for (const json& j : ReadJsonLines(monitor.Stdout())) {
    const std::string type = j.value("type", "");
    if (type == "service_status" && j["shutting_down"] == true) accepted = j["samples_accepted"];
    if (type == "sensor_estimate") sensor_estimates[{j["sensor_id"], j["estimate_seq"]}] = j;
    if (type == "corrected_sample") corrected.push_back(j);
  }
  ASSERT_EQ(accepted, in_file) << "every replayed sample is accepted";
  // Every accepted sample once, none lost on the way (loopback, a few hundred messages).
  ASSERT_EQ(corrected.size(), accepted);

  struct Sum {
    double error = 0.0, raw = 0.0, estimate_sigma = 0.0;
    std::size_t n = 0;
  };
  std::map<std::string, Sum> by_sensor;
  std::map<std::string, std::string> last_source;  // per channel
  std::map<std::string, int> by_source;
  std::map<std::pair<std::string, std::int64_t>, int> seen;
  std::map<std::string, int> matched_to_published;  // per sensor
  for (const json& j : corrected) {
    const std::string id = j["channel_id"], source = j["source"];
    const std::int64_t t_ms = std::llround(j["t_ns"].get<double>() * 1e-6);
    SCOPED_TRACE(id + " t_ms " + std::to_string(t_ms));
    ASSERT_TRUE(truth.count({id, t_ms}));
    ++seen[{id, t_ms}];
    ++by_source[source];
    const double beta = j["beta_rad"], beta_c = j["beta_corrected_rad"];
    const double sigma = j["sigma_beta_rad"], sigma_c = j["sigma_beta_corrected_rad"];
    const double s = j["estimate_s_beta_rad"], sigma_s = j["estimate_sigma_s_beta_rad"];
    EXPECT_DOUBLE_EQ(beta_c, beta - s);
    EXPECT_NEAR(sigma_c, std::hypot(sigma, sigma_s), 1e-18);
    EXPECT_NEAR(sigma * kArcsecPerRad, kSigmaArcsec, 1e-9);
    // Once corrected, a channel stays corrected; once by its sensor, it stays by its sensor.
    const std::string before = last_source[id];
    if (before == "channel") {
      EXPECT_NE(source, "none");
    }
    if (before == "sensor") {
      EXPECT_EQ(source, "sensor");
    }
    last_source[id] = source;
    if (source == "none") {
      EXPECT_EQ(j["estimate_id"], "");
      EXPECT_EQ(beta_c, beta);
      EXPECT_EQ(sigma_c, sigma);
      continue;
    }
    EXPECT_EQ(j["estimate_id"], source == "sensor" ? j["sensor_id"] : j["channel_id"]);
    if (source != "sensor") continue;
    // The applied estimate is the one the service published on SensorBiasEstimates under that
    // estimate_seq (KEEP_LAST 1 per sensor: the monitor may have missed superseded ones).
    const auto pub = sensor_estimates.find({j["sensor_id"], j["estimate_seq"]});
    if (pub != sensor_estimates.end()) {
      EXPECT_DOUBLE_EQ(pub->second["s_beta_rad"].get<double>(), s);
      ++matched_to_published[j["sensor_id"]];
    }
    Sum& sum = by_sensor[j["sensor_id"]];
    const double beta_true = truth.at({id, t_ms});
    sum.error += beta_c - beta_true;
    sum.raw += beta - beta_true;
    sum.estimate_sigma += sigma_s;
    ++sum.n;
  }
  EXPECT_EQ(seen.size(), corrected.size()) << "a sample published twice";
  // Each source occurs: the first samples of a channel before any estimate, the channel's
  // window estimate during its first pass, the sensor's from the first finished pass on.
  EXPECT_GT(by_source["none"], 0);
  EXPECT_GT(by_source["channel"], 0);
  EXPECT_GT(by_source["sensor"], 0);
  ASSERT_EQ(by_sensor.size(), 3u);
  EXPECT_EQ(matched_to_published.size(), 3u) << "no applied estimate found among the published";
  // Predicted sigma of the mean error over a sensor's N corrected samples: the mean sigma of the
  // estimates applied (their errors are positively correlated, successive estimates sharing
  // passes: the mean of the sigmas bounds the sigma of the mean) plus sigma_beta / sqrt(N) for
  // the samples' own noise (summed, not root-summed, since the estimates were made from these
  // samples). Gate: 3 predicted sigma; the uncorrected mean must be far outside it.
  std::map<std::string, double> bias_arcsec;
  for (const Channel& c : channels) bias_arcsec[c.sensor] = c.truth_arcsec;
  for (const auto& [sensor, s] : by_sensor) {
    const double n = static_cast<double>(s.n);
    const double predicted = s.estimate_sigma / n + kSigmaArcsec / kArcsecPerRad / std::sqrt(n);
    const double mean = s.error / n;
    EXPECT_LE(std::abs(mean), 3.0 * predicted)
        << sensor << ": mean correction error " << mean * kArcsecPerRad
        << " arcsec, predicted sigma " << predicted * kArcsecPerRad << " arcsec";
    EXPECT_GT(std::abs(s.raw / n), 5.0 * predicted) << sensor;
    EXPECT_NEAR(s.raw / n * kArcsecPerRad, bias_arcsec[sensor], 1.0) << sensor;
  }
}

}  // namespace
}  // namespace goniobias::service
