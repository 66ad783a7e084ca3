// A sensor's pointing model live: `serve --pointing-terms` fed a station file by `replay` (one row
// per sample, in time order) publishes on SensorBiasEstimates the model `estimate
// --pointing-terms` reports for the same file, number for number: the live and the offline path
// run one sensor pipeline. The sensor's legs carry S_beta and flexure; both come back within 4
// sigma. Real processes over loopback.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "goniobias/core/pointing_model.h"
#include "goniobias/core/synthetic_leg.h"
#include "integration/process_util.h"
#include "integration/station_replay.h"
#include "integration/station_util.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;
using testing::ParseOrEmpty;

using testing::kExe;
constexpr double kAs = core::kArcsecToRad;

// Ten station legs of one sensor, alternating between its two channels an hour apart, at 2 Hz;
// rows in time order, times in whole milliseconds (the CSV round trip is exact).
std::string WriteLegs(const std::string& path, const core::PointingTerms& terms) {
  std::mt19937_64 rng(20261225);
  std::vector<std::pair<std::int64_t, std::string>> rows;
  char line[256];
  for (int leg = 0; leg < 10; ++leg) {
    core::StraightLegSpec spec = core::RandomStationLeg(rng);
    spec.dt_ns = 500'000'000;
    spec.t0_ns = static_cast<std::int64_t>(leg) * 3'600'000'000'000LL;
    spec.pointing = terms;
    const char* channel = leg % 2 == 0 ? "MOUNT/T1" : "MOUNT/T2";
    for (const core::Sample& s : core::MakeStraightLeg(spec, rng)) {
      std::snprintf(line, sizeof line, "%s,%lld.%03lld,%.17g,%.17g,%.17g,%.17g", channel,
                    static_cast<long long>(s.t_ns / 1'000'000'000),
                    static_cast<long long>(s.t_ns / 1'000'000 % 1000), s.beta_rad, s.alpha_rad,
                    s.sigma_beta_rad, s.sigma_alpha_rad);
      rows.emplace_back(s.t_ns, line);
    }
  }
  std::stable_sort(rows.begin(), rows.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::ofstream out(path);
  out << "channel_id,t_s,beta_rad,alpha_rad,sigma_beta_rad,sigma_alpha_rad\n";
  for (const auto& [t, text] : rows) out << text << "\n";
  return path;
}

TEST(PointingLive, TheServicePublishesTheModelEstimateReportsForTheSameFile) {
  const int domain = testing::TestDomain(9);
  const std::string dir = testing::TempDir("pointing_live");
  core::PointingTerms truth;
  truth[core::PointingTerm::kSBeta] = 40.0 * kAs;
  truth[core::PointingTerm::kFlexure] = -35.0 * kAs;
  const std::string csv = WriteLegs(dir + "/legs.csv", truth);

  Child offline({kExe, "estimate", "--input", csv, "--max-pass-bins", "512", "--pointing-terms",
                 "s_beta,flexure"},
                dir + "/offline.out", dir + "/offline.err");
  ASSERT_EQ(offline.Wait(seconds(60)), 0) << offline.Stderr();
  const json off = ParseOrEmpty(offline.Stdout());
  ASSERT_EQ(off.value("sensors", json::array()).size(), 1u) << offline.Stdout();
  const json& om = off["sensors"][0]["pointing_model"];
  ASSERT_EQ(om["status"], "ok") << om.dump(1);

  {
    std::ofstream o(dir + "/serve.json");
    o << R"({"sensors": {"pointing_terms": "s_beta,flexure"}, "status": {"period_ms": 300}})";
  }
  Child serve({kExe, "serve", "--config", dir + "/serve.json", "--domain", std::to_string(domain),
               "--log-level", "info"},
              dir + "/serve.out", dir + "/serve.err");
  ASSERT_TRUE(serve.started());
  Child monitor(testing::StationMonitorArgs(kExe, domain), dir + "/monitor.out",
                dir + "/monitor.err");
  Child replay(testing::UnbatchedReplayArgs(kExe, csv, domain), dir + "/replay.out",
               dir + "/replay.err");
  ASSERT_EQ(replay.Wait(seconds(60)), 0) << replay.Stderr() << "\nserve: " << serve.Stderr();
  const std::uint64_t in_file = ParseOrEmpty(replay.Stdout()).value("samples_in_file", 0);
  ASSERT_GT(in_file, 0u) << replay.Stdout();
  ASSERT_TRUE(
      testing::WaitUntil([&] { return testing::AcceptedSamples(monitor) >= in_file; }, seconds(30)))
      << "the service did not accept every replayed sample";
  serve.Signal(SIGTERM);
  ASSERT_EQ(serve.Wait(seconds(20)), 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value()) << "monitor did not see the shutdown";
  const json live = testing::LatestSensorEstimate(monitor);
  ASSERT_FALSE(live.is_null()) << "no live sensor estimate";
  EXPECT_EQ(live["pointing_status"], "ok");
  EXPECT_EQ(live["pointing_passes_used"], om["passes_used"]);
  EXPECT_EQ(live["pointing_estimated_mask"], 0b101);  // s_beta, flexure
  for (const auto& [i, name] : {std::pair{0, "s_beta"}, std::pair{2, "flexure"}}) {
    const json& t = om["terms"][name];
    EXPECT_EQ(live["pointing_terms_rad"][i].get<double>(), t["value_rad"].get<double>()) << name;
    EXPECT_EQ(live["pointing_sigmas_rad"][i].get<double>(), t["sigma_rad"].get<double>()) << name;
    EXPECT_NEAR(t["value_rad"].get<double>(), truth.rad[static_cast<std::size_t>(i)],
                4.0 * t["sigma_rad"].get<double>())
        << name;
  }
  EXPECT_EQ(live["pointing_terms_rad"][1], 0.0);
  EXPECT_EQ(live["pointing_chi2"].get<double>(), om["chi2"].get<double>());
}

}  // namespace
}  // namespace goniobias::service
