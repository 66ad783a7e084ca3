// A channel's own status and S_beta in `goniobias estimate` (cli/channel_summary.h): one fit for a
// channel of one pass; for a channel of several passes the combination of its passes, as its
// sensor combines them, or `multi_pass` with no number, and never one fit across the passes.
#include "cli/channel_summary.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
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

using goniobias::testing::AsRead;
using goniobias::testing::RunCommand;
using goniobias::testing::TempPath;
using goniobias::testing::ToCsv;
using io::CsvData;
using io::CsvError;
using io::ReadCsv;
using nlohmann::json;

using test_units::kHourNs;
using test_units::kSecondNs;
constexpr double kTruthArcsec = -75.0;

// A station's passes of one channel: `biases_arcsec.size()` passes of 4-6 minutes at 1 Hz, 8 h
// apart, each on its own plane, 3-5 arcsec noise; pass p has bias biases_arcsec[p]. Times are
// whole milliseconds so that the CSV round trip is exact.
std::vector<core::Sample> Passes(const std::vector<double>& biases_arcsec, std::int64_t t0_ns,
                                 std::mt19937_64& rng) {
  std::uniform_real_distribution<double> incl_deg(25.0, 65.0), node_deg(-90.0, 90.0),
      phase_deg(-20.0, 10.0), minutes(4.0, 6.0), noise_arcsec(3.0, 5.0);
  std::vector<core::Sample> out;
  for (std::size_t p = 0; p < biases_arcsec.size(); ++p) {
    core::TrackSpec spec;
    spec.inclination_rad = incl_deg(rng) * core::kDegToRad;
    spec.node_rad = node_deg(rng) * core::kDegToRad;
    spec.phase_start_rad = phase_deg(rng) * core::kDegToRad;
    const double duration_s = 60.0 * minutes(rng);
    spec.n_samples = static_cast<int>(duration_s) + 1;
    spec.arc_rad = duration_s * 0.25 * core::kDegToRad;  // 0.25 deg/s
    spec.s_beta_rad = biases_arcsec[p] * core::kArcsecToRad;
    spec.sigma_beta_rad = spec.sigma_alpha_rad = noise_arcsec(rng) * core::kArcsecToRad;
    spec.t0_ns = t0_ns + static_cast<std::int64_t>(p) * 8 * kHourNs;
    for (const core::Sample& s : core::MakeTrack(spec, rng)) out.push_back(s);
  }
  return out;
}

// Two sensors: S1 with a channel of five passes and one of a single pass, S2 with a channel of
// three passes whose middle one is 60" off (another target under the same label, say).
std::map<std::string, std::vector<core::Sample>> StationSamples(unsigned seed) {
  std::mt19937_64 rng(seed);
  const double t = kTruthArcsec;
  return {{"S1/TGT-1", Passes({t, t, t, t, t}, 600 * kSecondNs, rng)},
          {"S1/TGT-2", Passes({t}, 7200 * kSecondNs, rng)},
          {"S2/TGT-1", Passes({t, t + 60.0, t}, 1200 * kSecondNs, rng)}};
}

json Estimate(const std::map<std::string, std::vector<core::Sample>>& station) {
  CsvData data;
  CsvError err;
  std::istringstream in(ToCsv(station));
  EXPECT_TRUE(ReadCsv(in, &data, &err)) << err.message;
  return EstimateChannels(data, {});
}

const json& Channel(const json& report, const std::string& id) {
  for (const json& ch : report["channels"]) {
    if (ch["channel_id"] == id) return ch;
  }
  ADD_FAILURE() << "no channel " << id;
  static const json kNone = json::object();
  return kNone;
}

TEST(ChannelSummary, ChannelOfSeveralPassesIsTheCombinationOfItsPassesNotOneFitAcrossThem) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const auto station = StationSamples(seed);
    const json sut = Channel(Estimate(station), "S1/TGT-1");
    // What the sensor combiner makes of the same passes (core::EstimatePasses, as the service).
    const auto samples = AsRead("S1/TGT-1", station.at("S1/TGT-1"));
    const std::vector<core::PassEstimate> passes = core::EstimatePasses(samples);
    ASSERT_EQ(passes.size(), 5u);
    core::SensorCombiner combiner;
    for (std::size_t i = 0; i < passes.size(); ++i) combiner.Add(passes[i], static_cast<int>(i));
    const core::SensorEstimate want = combiner.Estimate();
    ASSERT_EQ(want.status, core::SensorStatus::kOk);

    EXPECT_EQ(sut["n_passes"], 5);
    EXPECT_EQ(sut["summary"], "pass_combination");
    EXPECT_EQ(sut["method"], "pass_combination");
    EXPECT_EQ(sut["status"], "ok") << sut.value("reason", "");
    ASSERT_TRUE(sut["s_beta_rad"].is_number()) << sut.dump();
    EXPECT_EQ(sut["s_beta_rad"].get<double>(), want.s_beta_rad);
    EXPECT_EQ(sut["sigma_s_beta_rad"].get<double>(), want.sigma_s_beta_rad);
    EXPECT_LT(std::abs(sut["s_beta_arcsec"].get<double>() - kTruthArcsec),
              4.0 * sut["sigma_s_beta_arcsec"].get<double>());
    EXPECT_EQ(sut["pass_combination"]["status"], "ok");
    EXPECT_EQ(sut["pass_combination"]["passes_used"], 5);
    EXPECT_EQ(sut["n_samples"], samples.size());
    // No number of a fit across the passes is left in the report.
    EXPECT_TRUE(sut["triple"]["s_beta_rad"].is_null());
    EXPECT_TRUE(sut["fit"]["s_beta_rad"].is_null());
  }
}

// The failure of a summary by one fit: three passes of one channel (seed 25 of the station
// generator above). Fitted as one plane, the fit did not converge, the triples agreed with each
// other, and their -12,881" +- 6.8" stood as `ok` against a true -75" (1,891 sigma).
TEST(ChannelSummary, AChannelWhoseOneFitWasAWrongOkIsSummarisedFromItsPasses) {
  std::mt19937_64 rng(25);
  const double t = kTruthArcsec;
  const std::map<std::string, std::vector<core::Sample>> station = {
      {"S3/TGT-1", Passes({t, t, t}, 600 * kSecondNs, rng)}};
  const core::BiasEstimate one_fit = core::EstimateBias(AsRead("S3/TGT-1", station.at("S3/TGT-1")));
  std::printf("[ ONE FIT  ] across the passes: %s %.1f +- %.1f arcsec (%s)\n",
              std::string(core::ToString(one_fit.status)).c_str(),
              one_fit.s_beta_rad * core::kRadToArcsec,
              one_fit.sigma_s_beta_rad * core::kRadToArcsec,
              std::string(core::ToString(one_fit.method)).c_str());
  const json sut = Channel(Estimate(station), "S3/TGT-1");
  EXPECT_EQ(sut["n_passes"], 3);
  EXPECT_EQ(sut["status"], "ok") << sut.dump();
  EXPECT_EQ(sut["method"], "pass_combination");
  ASSERT_TRUE(sut["s_beta_arcsec"].is_number()) << sut.dump();
  EXPECT_LT(std::abs(sut["s_beta_arcsec"].get<double>() - kTruthArcsec),
            4.0 * sut["sigma_s_beta_arcsec"].get<double>())
      << sut["s_beta_arcsec"] << " +- " << sut["sigma_s_beta_arcsec"];
}

TEST(ChannelSummary, PassesThatDisagreeGiveMultiPassWithNoNumber) {
  const json report = Estimate(StationSamples(2));
  const json& sut = Channel(report, "S2/TGT-1");
  EXPECT_EQ(sut["n_passes"], 3);
  EXPECT_EQ(sut["status"], "multi_pass");
  EXPECT_EQ(sut["summary"], "pass_combination");
  EXPECT_TRUE(sut["s_beta_rad"].is_null());
  EXPECT_TRUE(sut["sigma_s_beta_rad"].is_null());
  EXPECT_NE(sut["reason"].get<std::string>().find("disagree"), std::string::npos) << sut["reason"];
  const json& combination = sut["pass_combination"];
  EXPECT_EQ(combination["status"], "inconsistent");
  ASSERT_EQ(combination["disagreeing_passes"].size(), 1u) << combination.dump();
  EXPECT_EQ(combination["disagreeing_passes"][0]["pass_index"], 1);
  EXPECT_EQ(combination["disagreeing_passes"][0]["channel_id"], "S2/TGT-1");
  // Its sensor (the same passes) says the same, with its widened number.
  ASSERT_EQ(report["sensors"].size(), 2u);
  EXPECT_EQ(report["sensors"][1]["sensor_id"], "S2");
  EXPECT_EQ(report["sensors"][1]["status"], "inconsistent");
  EXPECT_EQ(report["sensors"][1]["s_beta_rad"], combination["s_beta_rad"]);
}

TEST(ChannelSummary, ChannelOfOnePassKeepsItsOneFit) {
  const auto station = StationSamples(3);
  const json sut = Channel(Estimate(station), "S1/TGT-2");
  const core::BiasEstimate want = core::EstimateBias(AsRead("S1/TGT-2", station.at("S1/TGT-2")));
  EXPECT_EQ(sut["n_passes"], 1);
  EXPECT_EQ(sut["summary"], "one_fit");
  EXPECT_TRUE(sut["pass_combination"].is_null());
  EXPECT_EQ(sut["status"], std::string(core::ToString(want.status)));
  EXPECT_EQ(sut["method"], "ml_fit");
  EXPECT_EQ(sut["s_beta_rad"].get<double>(), want.s_beta_rad);
}

TEST(GoniobiasEstimate, TableAndTdmOutShowEachChannelsSummary) {
  const std::string csv = TempPath("summary.csv"), tdm = TempPath("summary.tdm");
  std::ofstream(csv) << ToCsv(StationSamples(2));
  const auto r = RunCommand(std::string(GONIOBIAS_EXE) + " estimate --table --input " + csv +
                            " --tdm-out " + tdm + " --tdm-t0 2020-01-01T00:00:00");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::map<std::string, std::string> line_of;
  std::istringstream lines(r.out);
  std::string header, line, previous;
  std::getline(lines, header);
  EXPECT_NE(header.find("passes"), std::string::npos) << header;
  std::string reason_after_s2;
  while (std::getline(lines, line)) {
    if (previous.rfind("S2/TGT-1 ", 0) == 0) reason_after_s2 = line;
    line_of[line.substr(0, line.find(' '))] = line;
    previous = line;
  }
  // The five passes combined, all used; the disagreeing channel without a number and why.
  EXPECT_NE(line_of["S1/TGT-1"].find(" ok "), std::string::npos) << r.out;
  EXPECT_NE(line_of["S1/TGT-1"].find(" 5/5 "), std::string::npos) << r.out;
  EXPECT_NE(line_of["S1/TGT-2"].find(" 1 "), std::string::npos) << r.out;
  EXPECT_NE(line_of["S2/TGT-1"].find("multi_pass"), std::string::npos) << r.out;
  EXPECT_NE(line_of["S2/TGT-1"].find(" 2/3 "), std::string::npos) << r.out;
  EXPECT_NE(reason_after_s2.find("reason: the channel spans several passes"), std::string::npos)
      << r.out;
  // The sensors follow the channels.
  EXPECT_TRUE(line_of.contains("sensor_id")) << r.out;
  EXPECT_NE(line_of["S2"].find("inconsistent"), std::string::npos) << r.out;

  std::ifstream tdm_file(tdm);
  std::stringstream tdm_text;
  tdm_text << tdm_file.rdbuf();
  EXPECT_NE(tdm_text.str().find("status = ok, method = pass_combination"), std::string::npos)
      << tdm_text.str().substr(0, 2000);
  EXPECT_NE(tdm_text.str().find("status = multi_pass"), std::string::npos);
  std::filesystem::remove(csv);
  std::filesystem::remove(tdm);
}

}  // namespace
}  // namespace goniobias::cli
