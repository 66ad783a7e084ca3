// Two sensors live: the typical two-sensor case (`goniobias example --station-out`: sensors A and
// B 8 km apart, one 300 s leg of target TGT-1 seen by both at 10 Hz, S_beta 20" and -35", S_alpha
// 60" and -45", fixed seed) is replayed into `serve` with the station in its config. Both
// channels' passes close on the idle timeout, the joint-track stage pairs them, and
// SensorBiasEstimates of both sensors carry the joint S_alpha and S_beta: within 4 sigma of the
// truth. Real processes on loopback UDP, a test-only domain; waits are on conditions.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "integration/process_util.h"
#include "integration/station_util.h"
#include "test_units.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;
using testing::ParseOrEmpty;
using testing::ReadJsonLines;

using test_units::kArcsecPerRad;
using testing::kExe;

TEST(TwoSensorLive, JointBiasesOfBothSensorsArePublishedWithin4Sigma) {
  // Every integration test runs serially (RUN_SERIAL): sharing k with the other live tests is
  // safe.
  const int domain = testing::TestDomain(9);
  const std::string dir = testing::TempDir("two_sensor_live");
  Child example({kExe, "example", "-o", dir + "/two.csv", "--station-out", dir + "/station.json",
                 "--truth-out", dir + "/truth.json", "--seed", "1"},
                dir + "/example.out", dir + "/example.err");
  ASSERT_EQ(example.Wait(seconds(60)), 0) << example.Stderr();
  json station, truth;
  std::ifstream(dir + "/station.json") >> station;
  std::ifstream(dir + "/truth.json") >> truth;
  ASSERT_EQ(station["sensors"].size(), 2u);

  // The station file's sensors as the config's station.sensors; the passes close 3 s after
  // the replay's last sample (idle timeout), so the joint fit runs while the service is up.
  json config = {{"station", {{"sensors", station["sensors"]}}},
                 {"passes", {{"idle_timeout_ms", 3000}}},
                 {"pool", {{"workers", 2}}},
                 {"status", {{"period_ms", 300}}}};
  std::ofstream(dir + "/serve.json") << config.dump(2);
  const int http_port = 20000 + static_cast<int>((::getpid() + 7717) % 20000);
  Child serve({kExe, "serve", "--config", dir + "/serve.json", "--domain", std::to_string(domain),
               "--http-port", std::to_string(http_port), "--log-level", "info"},
              dir + "/serve.out", dir + "/serve.err");
  ASSERT_TRUE(serve.started());
  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
                 "--sensors", "--until-shutdown", "--duration-s", "90"},
                dir + "/monitor.out", dir + "/monitor.err");
  Child replay({kExe, "replay", "--input", dir + "/two.csv", "--domain", std::to_string(domain),
                "--as-fast-as-possible", "--batch", "20", "--wait-match-s", "30"},
               dir + "/replay.out", dir + "/replay.err");
  ASSERT_EQ(replay.Wait(seconds(60)), 0) << replay.Stderr();

  std::string metrics;
  const auto metric = [&](const char* name) { return testing::MetricValue(metrics, name); };
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        metrics = testing::HttpGet(http_port, "/metrics");
        return metric("goniobias_joint_fits_run_total") >= 1;
      },
      seconds(40)))
      << metrics << serve.Stderr();
  EXPECT_EQ(metric("goniobias_joint_passes_received_total"), 2) << metrics;
  EXPECT_EQ(metric("goniobias_joint_fits_run_total"), 1) << metrics;
  EXPECT_EQ(metric("goniobias_joint_fits_ok_total"), 1) << metrics;
  EXPECT_EQ(metric("goniobias_joint_fits_refused_total"), 0) << metrics;
  EXPECT_EQ(metric("goniobias_joint_passes_truncated_total"), 0) << metrics;
  serve.Signal(SIGTERM);
  ASSERT_EQ(serve.Wait(seconds(20)), 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value()) << "monitor did not see the shutdown";

  // The latest record of each sensor with a joint fit.
  std::map<std::string, json> joint;
  for (const json& j : ReadJsonLines(monitor.Stdout())) {
    if (j.value("type", "") != "sensor_estimate" || j.value("joint_fits", 0) < 1) continue;
    joint[j["sensor_id"]] = j;
  }
  ASSERT_EQ(joint.size(), 2u) << monitor.Stdout();
  for (const auto& [id, r] : joint) {
    SCOPED_TRACE(id);
    const json& t = truth["sensors"][id];
    EXPECT_EQ(r["joint_fits_ok"], 1);
    EXPECT_EQ(r["joint_status"], "ok") << r["joint_reason"];
    EXPECT_EQ(r["joint_partner_sensor_id"], id == "A" ? "B" : "A");
    EXPECT_EQ(r["method"], "two_sensor");  // the joint S_beta is better than one pass's
    const double s_alpha = r["s_alpha_rad"], sigma_alpha = r["sigma_s_alpha_rad"];
    const double s_beta = r["s_beta_rad"], sigma_beta = r["sigma_s_beta_rad"];
    const double true_alpha = t["s_alpha_rad"], true_beta = t["s_beta_rad"];
    ASSERT_GT(sigma_alpha, 0.0);
    ASSERT_GT(sigma_beta, 0.0);
    EXPECT_DOUBLE_EQ(s_beta, r["joint_s_beta_rad"].get<double>());
    EXPECT_LT(std::abs(s_alpha - true_alpha), 4.0 * sigma_alpha);
    EXPECT_LT(std::abs(s_beta - true_beta), 4.0 * sigma_beta);
    EXPECT_LT(r["joint_chi2"].get<double>(), r["joint_chi2_threshold"].get<double>());
    std::printf(
        "two sensors live %s: S_alpha %.3f +- %.3f\" (truth %.1f\", %.2f sigma), S_beta %.3f +- "
        "%.3f\" (truth %.1f\", %.2f sigma), chi2 %.0f / %d dof\n",
        id.c_str(), s_alpha * kArcsecPerRad, sigma_alpha * kArcsecPerRad,
        true_alpha * kArcsecPerRad, (s_alpha - true_alpha) / sigma_alpha, s_beta * kArcsecPerRad,
        sigma_beta * kArcsecPerRad, true_beta * kArcsecPerRad, (s_beta - true_beta) / sigma_beta,
        r["joint_chi2"].get<double>(), r["joint_dof"].get<int>());
  }
}

}  // namespace
}  // namespace goniobias::service
