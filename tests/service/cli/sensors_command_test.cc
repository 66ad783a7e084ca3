// `goniobias estimate` reports passes per channel and sensors beside the channels: the same
// numbers the core pass tracker and sensor combiner give for the same samples (what the service
// would publish), the --pass-gap-s / --sensor-map / --sensor-process-noise-rad2-per-s flags.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli/estimate_command.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/sensor_estimate.h"
#include "goniobias/core/synthetic.h"
#include "io/csv_reader.h"
#include "service/cli/command_runner.h"
#include "service/cli/samples_csv.h"
#include "test_units.h"

namespace goniobias::cli {
namespace {

using goniobias::testing::RunCommand;
using goniobias::testing::TempPath;
using goniobias::testing::ToCsv;
using io::CsvData;
using io::CsvError;
using io::CsvRow;
using io::ReadCsv;
using nlohmann::json;

using test_units::kHourNs;

// Channel -> samples: two sensors, THEO-1 with two channels, THEO-2 with one; three passes per
// channel a few hours apart, each on its own plane. Times are whole milliseconds so that the CSV
// round trip is exact.
std::map<std::string, std::vector<core::Sample>> StationOfSensors(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> incl_deg(25.0, 65.0), node_deg(-90.0, 90.0);
  const std::map<std::string, double> bias_arcsec = {
      {"THEO-1/SAT-A", -75.0}, {"THEO-1/SAT-B", -75.0}, {"THEO-2/SAT-A", 30.0}};
  std::map<std::string, std::vector<core::Sample>> out;
  int c = 0;
  for (const auto& [id, bias] : bias_arcsec) {
    for (int p = 0; p < 3; ++p) {
      core::TrackSpec spec;
      spec.inclination_rad = incl_deg(rng) * core::kDegToRad;
      spec.node_rad = node_deg(rng) * core::kDegToRad;
      spec.n_samples = 241;
      spec.arc_rad = 60.0 * core::kDegToRad;
      spec.s_beta_rad = bias * core::kArcsecToRad;
      spec.sigma_beta_rad = spec.sigma_alpha_rad = 4.0 * core::kArcsecToRad;
      spec.t0_ns = (4 * p + c) * kHourNs;
      for (const core::Sample& s : core::MakeTrack(spec, rng)) out[id].push_back(s);
    }
    ++c;
  }
  return out;
}

TEST(EstimateSensors, PassesAndSensorsMatchTheCoreForTheSameSamples) {
  const auto station = StationOfSensors(5);
  CsvData data;
  CsvError err;
  std::istringstream in(ToCsv(station));
  ASSERT_TRUE(ReadCsv(in, &data, &err)) << err.message;
  const json sut = EstimateChannels(data, {});
  ASSERT_EQ(sut["channels"].size(), 3u);
  ASSERT_EQ(sut["sensors"].size(), 2u);

  // What the service runs: a pass tracker per channel, a combiner per sensor fed in order of pass
  // end time.
  std::map<std::string, std::vector<core::PassEstimate>> passes;
  for (const auto& [id, samples] : station) {
    std::vector<core::Sample> read;
    for (const CsvRow& r : data.rows)
      if (r.channel_id == id) {
        core::Sample x = r.sample;
        x.alpha_rad = core::NormalizeAlphaRad(x.alpha_rad);
        read.push_back(x);
      }
    passes[id] = core::EstimatePasses(read);
    ASSERT_EQ(passes[id].size(), 3u) << id;
  }
  for (const json& ch : sut["channels"]) {
    const std::string id = ch["channel_id"];
    EXPECT_EQ(ch["sensor_id"], id.substr(0, 6));
    ASSERT_EQ(ch["passes"].size(), 3u) << id;
    for (std::size_t k = 0; k < 3; ++k) {
      const json& p = ch["passes"][k];
      EXPECT_EQ(p["status"], "ok") << p.dump();
      EXPECT_EQ(p["end"], k < 2 ? "gap" : "open");
      EXPECT_EQ(p["s_beta_rad"].get<double>(), passes[id][k].estimate.s_beta_rad);
      EXPECT_EQ(p["n_raw_samples"], 241);
    }
  }
  const std::map<std::string, std::vector<std::string>> members = {
      {"THEO-1", {"THEO-1/SAT-A", "THEO-1/SAT-B"}}, {"THEO-2", {"THEO-2/SAT-A"}}};
  for (const json& s : sut["sensors"]) {
    const std::string sensor = s["sensor_id"];
    ASSERT_TRUE(members.contains(sensor)) << sensor;
    std::vector<const core::PassEstimate*> all;
    for (const std::string& id : members.at(sensor))
      for (const core::PassEstimate& p : passes[id]) all.push_back(&p);
    std::stable_sort(all.begin(), all.end(),
                     [](const auto* a, const auto* b) { return a->t_last_ns < b->t_last_ns; });
    core::SensorCombiner combiner;
    for (std::size_t i = 0; i < all.size(); ++i) combiner.Add(*all[i], static_cast<int>(i));
    const core::SensorEstimate e = combiner.Estimate();
    EXPECT_EQ(s["status"], std::string(core::ToString(e.status)));
    EXPECT_EQ(s["s_beta_rad"].get<double>(), e.s_beta_rad);
    EXPECT_EQ(s["sigma_s_beta_rad"].get<double>(), e.sigma_s_beta_rad);
    EXPECT_EQ(s["passes_seen"], members.at(sensor).size() * 3);
    EXPECT_EQ(s["passes_used"], e.passes_used);
    EXPECT_EQ(s["consistency"]["dof"], e.consistency_dof);
    EXPECT_TRUE(s["consistency"]["threshold"].is_number());
    EXPECT_TRUE(s["disagreeing_passes"].is_array());
    const double truth_arcsec = sensor == "THEO-1" ? -75.0 : 30.0;
    EXPECT_LT(std::abs(s["s_beta_arcsec"].get<double>() - truth_arcsec),
              4.0 * s["sigma_s_beta_arcsec"].get<double>());
  }
}

TEST(GoniobiasEstimate, SensorMapAndPassGapFlags) {
  const std::string csv = TempPath("sensors.csv"), map = TempPath("sensor_map.json"),
                    bad_map = TempPath("bad_map.json");
  std::ofstream(csv) << ToCsv(StationOfSensors(6));
  std::ofstream(map) << R"({"THEO-2/SAT-A": "THEO-1"})";
  std::ofstream(bad_map) << R"({"THEO-2/SAT-A": 3})";
  const std::string exe = std::string(GONIOBIAS_EXE) + " estimate --input " + csv;
  {
    // One sensor now (the map moves THEO-2's channel to THEO-1). A gap above the passes' spacing
    // no longer splits them, but the manoeuvre scan does: each channel still has its three planes.
    const auto r = RunCommand(exe + " --sensor-map " + map + " --pass-gap-s 30000");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json out = json::parse(r.out);
    ASSERT_EQ(out["sensors"].size(), 1u);
    EXPECT_EQ(out["sensors"][0]["sensor_id"], "THEO-1");
    EXPECT_EQ(out["sensors"][0]["channels"].size(), 3u);
    for (const json& ch : out["channels"]) {
      EXPECT_EQ(ch["sensor_id"], "THEO-1");
      ASSERT_EQ(ch["passes"].size(), 3u);
      EXPECT_EQ(ch["passes"][0]["end"], "manoeuvre");
      EXPECT_EQ(ch["passes"][1]["end"], "manoeuvre");
      for (const json& p : ch["passes"]) EXPECT_EQ(p["status"], "ok") << p.dump();
    }
  }
  {
    const auto r = RunCommand(exe + " --sensor-process-noise-rad2-per-s 2.7e-14");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json out = json::parse(r.out);
    ASSERT_EQ(out["sensors"].size(), 2u);
    EXPECT_DOUBLE_EQ(out["sensors"][0]["process_noise_rad2_per_s"].get<double>(), 2.7e-14);
  }
  {
    const auto r = RunCommand(exe + " --sensor-map " + bad_map);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(r.out.empty());
    EXPECT_NE(r.err.find(bad_map + ": channel \"THEO-2/SAT-A\""), std::string::npos) << r.err;
  }
  {
    // The service keeps 512 bins per pass by default (offline 2048): with the same bound the
    // offline passes are the service's. 64 bins hold a 241-sample pass in merged bins of 4.
    const auto r = RunCommand(exe + " --max-pass-bins 64");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json out = json::parse(r.out);
    const auto station = StationOfSensors(6);
    core::PassConfig config;
    config.max_pass_bins = 64;
    for (const json& ch : out["channels"]) {
      const std::string id = ch["channel_id"];
      // As read back from the CSV (whole milliseconds are exact; alpha normalised).
      const std::vector<core::Sample> samples = goniobias::testing::AsRead(id, station.at(id));
      const std::vector<core::PassEstimate> want = core::EstimatePasses(samples, config);
      ASSERT_EQ(ch["passes"].size(), want.size());
      for (std::size_t k = 0; k < want.size(); ++k) {
        EXPECT_EQ(ch["passes"][k]["n_bins"], want[k].n_bins);
        EXPECT_LE(ch["passes"][k]["n_bins"].get<int>(), 64);
        EXPECT_EQ(ch["passes"][k]["s_beta_rad"].get<double>(), want[k].estimate.s_beta_rad);
      }
    }
    for (const char* bad : {"63", "65", "32"}) {
      const auto refused = RunCommand(exe + " --max-pass-bins " + bad);
      EXPECT_EQ(refused.exit_code, 2) << bad;
      EXPECT_NE(refused.err.find("even and >= 64"), std::string::npos) << refused.err;
    }
  }
  const auto help = RunCommand(std::string(GONIOBIAS_EXE) + " estimate --help");
  for (const char* flag :
       {"--pass-gap-s", "--sensor-process-noise-rad2-per-s", "--sensor-map", "--max-pass-bins"}) {
    EXPECT_NE(help.out.find(flag), std::string::npos) << flag;
  }
  std::filesystem::remove(csv);
  std::filesystem::remove(map);
  std::filesystem::remove(bad_map);
}

}  // namespace
}  // namespace goniobias::cli
