// `goniobias history` through the executable: JSON output with every pass and the estimate over
// time, the text table, an unknown sensor and a missing store as clear errors, --config's
// store.dir, and the PNG drawn by gnuplot (a missing gnuplot is an error, not a silent skip).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "service/cli/command_runner.h"
#include "store/sensor_store.h"

namespace goniobias {
namespace {

using nlohmann::json;
using testing::RunGoniobias;
namespace fs = std::filesystem;
constexpr double kArcsec = 1.0 / 206264.80624709636;

core::PassEstimate Pass(int index, std::int64_t t0_s, double s_arcsec, double sigma_arcsec,
                        core::EstimateStatus status = core::EstimateStatus::kOk) {
  core::PassEstimate p;
  p.index = index;
  p.t_first_ns = t0_s * 1'000'000'000;
  p.t_last_ns = p.t_first_ns + 300'000'000'000;
  p.n_raw_samples = 600;
  p.end = core::PassEnd::kGap;
  p.estimate.status = status;
  if (status == core::EstimateStatus::kOk) {
    p.estimate.s_beta_rad = s_arcsec * kArcsec;
    p.estimate.sigma_s_beta_rad = sigma_arcsec * kArcsec;
  }
  return p;
}

// A store with sensor THEO-1: four passes of two channels, one failed, one outlier (gated, named).
std::string MakeStore(const std::string& name) {
  std::string dir = testing::TempPath(name);
  fs::remove_all(dir);
  service::SensorStore::OpenReport r;
  auto store = service::SensorStore::Open(dir, &r);
  const std::vector<std::pair<std::string, core::PassEstimate>> passes = {
      {"THEO-1/F1", Pass(0, 1'800'000'000, 30.0, 3.0)},
      {"THEO-1/F2", Pass(0, 1'800'003'600, 31.0, 3.0)},
      {"THEO-1/F1", Pass(1, 1'800'007'200, 0, 0, core::EstimateStatus::kNoRootInBound)},
      {"THEO-1/F2", Pass(1, 1'800'010'800, 95.0, 3.0)},
      {"THEO-1/F1", Pass(2, 1'800'014'400, 29.0, 3.0)}};
  core::SensorCombiner c;
  std::uint64_t seq = 0;
  for (const auto& [channel, p] : passes) {
    c.Add(p, static_cast<int>(seq));
    ++seq;
    EXPECT_TRUE(store->Record("THEO-1", seq, channel, p, c.Estimate(), 1)) << store->last_error();
  }
  return dir;
}

TEST(HistoryCommand, JsonListsEveryPassAndTheEstimateAfterEach) {
  const std::string dir = MakeStore("history_json");
  const auto r = RunGoniobias("history --sensor THEO-1 --store " + dir + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["type"], "sensor_history");
  EXPECT_EQ(j["sensor_id"], "THEO-1");
  ASSERT_EQ(j["passes"].size(), 5u);
  ASSERT_EQ(j["estimates"].size(), 5u);
  const json& p = j["passes"];
  EXPECT_EQ(p[0]["channel_id"], "THEO-1/F1");
  EXPECT_NEAR(p[0]["s_beta_arcsec"].get<double>(), 30.0, 1e-9);
  EXPECT_NEAR(p[0]["sigma_arcsec"].get<double>(), 3.0, 1e-9);
  EXPECT_NEAR(p[0]["duration_s"].get<double>(), 300.0, 1e-9);
  EXPECT_EQ(p[0]["t_first_utc"], "2027-01-15T08:00:00.000Z");
  // Used in the latest estimate: the ok passes that agree; not the failed one nor the outlier.
  const std::vector<bool> used = {true, true, false, false, true};
  for (std::size_t i = 0; i < used.size(); ++i) EXPECT_EQ(p[i]["used"], used[i]) << i;
  EXPECT_EQ(p[2]["status"], "no_root_in_bound");
  EXPECT_TRUE(p[2]["s_beta_arcsec"].is_null());
  const json& latest = j["latest"];
  EXPECT_EQ(latest["estimate_seq"], 5);
  EXPECT_EQ(latest["passes_seen"], 5);
  EXPECT_EQ(latest["passes_used"], 3);
  EXPECT_EQ(latest["disagreeing_pass_ids"], json::array({3}));
  EXPECT_NEAR(latest["s_beta_arcsec"].get<double>(), 30.0, 1e-6);  // mean of 30, 31, 29
  EXPECT_EQ(j["estimates"][1]["after_pass_id"], 1);
  EXPECT_NEAR(j["estimates"][1]["s_beta_arcsec"].get<double>(), 30.5, 1e-6);
}

TEST(HistoryCommand, TextShowsThePassTableAndTheEstimateOverTime) {
  const std::string dir = MakeStore("history_text");
  const auto r = RunGoniobias("history --sensor THEO-1 --store " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("S_beta_arcsec"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("estimate over time"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("THEO-1/F2"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("passes used 3 of 5"), std::string::npos) << r.out;
}

TEST(HistoryCommand, UnknownSensorIsAClearErrorNamingTheStoredOnes) {
  const std::string dir = MakeStore("history_unknown");
  const auto r = RunGoniobias("history --sensor THEO-9 --store " + dir);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("sensor 'THEO-9' is not in store " + dir), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1 sensors stored: THEO-1"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());
}

TEST(HistoryCommand, MissingStoreIsAClearError) {
  const std::string dir = testing::TempPath("history_nostore");
  fs::remove_all(dir);
  const auto r = RunGoniobias("history --sensor THEO-1 --store " + dir);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(dir + "/goniobias.sqlite3: no such file"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir)) << "history never creates a store";
}

TEST(HistoryCommand, ConfigFileGivesTheStoreDir) {
  const std::string dir = MakeStore("history_config");
  const std::string cfg = testing::TempPath("history_config.json");
  {
    std::ofstream o(cfg);
    o << R"({"store": {"dir": ")" << dir << R"("}})";
  }
  const auto r = RunGoniobias("history --sensor THEO-1 --config " + cfg + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["passes"].size(), 5u);
  {
    std::ofstream o(cfg);
    o << R"({"store": {"dir": ""}})";
  }
  const auto off = RunGoniobias("history --sensor THEO-1 --config " + cfg);
  EXPECT_EQ(off.exit_code, 2);
  EXPECT_NE(off.err.find("store.dir is empty"), std::string::npos) << off.err;
}

TEST(HistoryCommand, PlotIsWrittenByGnuplot) {
  // gnuplot-nox is a build dependency (scripts/install-deps.sh): its absence fails here.
  ASSERT_EQ(testing::RunCommand("command -v gnuplot").exit_code, 0)
      << "gnuplot not installed: scripts/install-deps.sh installs gnuplot-nox";
  const std::string dir = MakeStore("history_plot");
  const std::string png = testing::TempPath("history_plot.png");
  fs::remove(png);
  const auto r = RunGoniobias("history --sensor THEO-1 --store " + dir + " --plot " + png);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::exists(png));
  std::ifstream in(png, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  EXPECT_GT(fs::file_size(png), 1000u);
}

TEST(HistoryCommand, MissingGnuplotIsAClearError) {
  const std::string dir = MakeStore("history_nognuplot");
  const std::string png = testing::TempPath("history_nognuplot.png");
  fs::remove(png);
  const auto r = testing::RunCommand("PATH=/nonexistent " + std::string(GONIOBIAS_EXE) +
                                     " history --sensor THEO-1 --store " + dir + " --plot " + png);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("gnuplot not found on PATH"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(png));
}

}  // namespace
}  // namespace goniobias
