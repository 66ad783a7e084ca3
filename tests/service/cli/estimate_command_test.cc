// The offline estimator's contracts: CSV parsing, per-channel reports, and the real process
// (exit codes, JSON on stdout, FILE:LINE:COL on stderr).
#include "cli/estimate_command.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/csv_reader.h"
#include "service/cli/command_runner.h"

namespace goniobias::cli {
namespace {

using io::CsvData;
using io::CsvError;
using io::ReadCsv;
using nlohmann::json;

using ProcessResult = goniobias::testing::CommandResult;
using goniobias::testing::RunCommand;
using goniobias::testing::TempPath;

std::string Fmt(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// A noise-free point of a planar track (30 deg inclination, node at -20 deg): beta for alpha.
double PlanarBetaDeg(double alpha_deg) {
  return std::atan(std::tan(30 * core::kDegToRad) * std::sin((alpha_deg + 20) * core::kDegToRad)) *
         core::kRadToDeg;
}

bool Parse(const std::string& text, CsvData* data, CsvError* err) {
  std::istringstream in(text);
  return ReadCsv(in, data, err);
}

// Reads `text` (which must parse) and estimates it with the default settings.
json EstimateText(const std::string& text) {
  CsvData data;
  CsvError err;
  if (!Parse(text, &data, &err)) {
    ADD_FAILURE() << "line " << err.line << ": " << err.message;
    return {{"channels", json::array()}};
  }
  return EstimateChannels(data, {});
}

TEST(CsvReader, ReadsDegreesAndRadiansInAnyColumnOrder) {
  CsvData data;
  CsvError err;
  ASSERT_TRUE(
      Parse("# comment\nt_s,alpha_deg,channel_id,beta_deg,sigma_beta_arcsec\n"
            "1.5,90,a,45,3\n\n2,180,b,-30,\n",
            &data, &err))
      << err.message;
  ASSERT_EQ(data.rows.size(), 2u);
  EXPECT_EQ(data.rows[0].channel_id, "a");
  EXPECT_EQ(data.rows[0].line, 3u);
  EXPECT_EQ(data.rows[0].sample.t_ns, 1'500'000'000);
  EXPECT_DOUBLE_EQ(data.rows[0].sample.beta_rad, 45 * core::kDegToRad);
  EXPECT_DOUBLE_EQ(data.rows[0].sample.alpha_rad, 90 * core::kDegToRad);
  EXPECT_DOUBLE_EQ(data.rows[0].sample.sigma_beta_rad, 3 * core::kArcsecToRad);
  EXPECT_EQ(data.rows[1].sample.sigma_beta_rad, 0.0);  // empty: use the default
  ASSERT_TRUE(Parse("channel_id,t_s,beta_rad,alpha_rad,range_m\nx,0,0.1,0.2,1000\n", &data, &err));
  EXPECT_DOUBLE_EQ(data.rows.back().sample.beta_rad, 0.1);
  ASSERT_EQ(data.ignored_columns.size(), 1u);
  EXPECT_EQ(data.ignored_columns[0], "range_m");
}

TEST(CsvReader, RejectsMalformedFilesWithLineAndColumn) {
  CsvData data;
  CsvError err;
  EXPECT_FALSE(Parse("channel_id,t_s,beta_deg\n", &data, &err));
  EXPECT_EQ(err.line, 1u);
  EXPECT_NE(err.message.find("alpha_deg|alpha_rad"), std::string::npos) << err.message;

  EXPECT_FALSE(Parse("channel_id,t_s,beta_deg,alpha_deg\na,0,1,2\na,1,abc,2\n", &data, &err));
  EXPECT_EQ(err.line, 3u);
  EXPECT_EQ(err.column, 3u);
  EXPECT_NE(err.message.find("beta"), std::string::npos) << err.message;

  EXPECT_FALSE(Parse("channel_id,t_s,beta_deg,alpha_deg\na,0,1\n", &data, &err));
  EXPECT_EQ(err.line, 2u);
  EXPECT_NE(err.message.find("expected 4 fields"), std::string::npos) << err.message;

  EXPECT_FALSE(Parse("channel_id,t_s,beta_deg,beta_rad,alpha_deg\n", &data, &err));
  EXPECT_NE(err.message.find("more than one unit"), std::string::npos) << err.message;

  EXPECT_FALSE(Parse("", &data, &err));
  EXPECT_FALSE(Parse("channel_id,t_s,beta_deg,alpha_deg\n,0,1,2\n", &data, &err));
  EXPECT_EQ(err.column, 1u);
}

TEST(EstimateChannels, CountsUnusableRowsPerChannelAndKeepsTheOthers) {
  std::ostringstream csv;
  csv.precision(17);
  csv << "channel_id,t_s,beta_deg,alpha_deg\n";
  // Channel "good": a noise-free planar track; channel "bad" has the same track plus bad rows.
  for (int i = 0; i < 60; ++i) {
    const double alpha = -40.0 + 2.0 * i;
    const double beta = PlanarBetaDeg(alpha);
    csv << "good," << i << ',' << beta + 0.1 << ',' << alpha << "\n";
    csv << "bad," << i << ',' << (i == 7 ? std::string("nan") : Fmt(beta + 0.1)) << ',' << alpha
        << "\n";
  }
  csv << "bad,100,95,10\n";
  csv << "bad,101,10,1e300\n";  // finite but no digits left below a turn: the service's bounds
  const json sut = EstimateText(csv.str());
  ASSERT_EQ(sut["channels"].size(), 2u);
  const json& good = sut["channels"][0];
  EXPECT_EQ(good["channel_id"], "good");
  EXPECT_EQ(good["status"], "ok");
  EXPECT_NEAR(good["s_beta_rad"].get<double>(), 0.1 * core::kDegToRad, 1e-9);
  EXPECT_EQ(good["rejected"]["count"], 0);
  const json& bad = sut["channels"][1];
  EXPECT_EQ(bad["status"], "ok");
  EXPECT_EQ(bad["n_samples"], 59);
  EXPECT_EQ(bad["rejected"]["count"], 3);
  EXPECT_EQ(bad["rejected"]["by_reason"]["alpha_out_of_range"]["lines"][0], 2 + 2 * 60 + 1);
  EXPECT_EQ(bad["rejected"]["by_reason"]["non_finite"]["lines"][0], 2 + 2 * 7 + 1);
  EXPECT_EQ(bad["rejected"]["by_reason"]["beta_out_of_range"]["count"], 1);
}

// A t_s beyond int64 nanoseconds (the CSV fuzzer's -1e300) is a value, not a malformed file: its
// row is refused time_out_of_range with its line, and the rest of the channel is estimated. Before,
// llround made it INT64_MIN, the row was accepted and the next time difference overflowed.
TEST(EstimateChannels, ATimeBeyondInt64NanosecondsIsRefusedOnItsLine) {
  std::ostringstream csv;
  csv.precision(17);
  csv << "channel_id,t_s,beta_deg,alpha_deg\n";
  csv << "c,-1e300,10,20\n";
  for (int i = 0; i < 40; ++i) {
    const double alpha = -40.0 + 2.0 * i;
    const double beta = PlanarBetaDeg(alpha);
    csv << "c," << i << ',' << beta + 0.1 << ',' << alpha << "\n";
  }
  csv << "c,4.7e9,10,20\n";  // representable in int64 ns, but beyond 2^62 ns
  csv << "c,1e300,10,20\n";
  const json sut = EstimateText(csv.str());
  ASSERT_EQ(sut["channels"].size(), 1u);
  const json& c = sut["channels"][0];
  EXPECT_EQ(c["status"], "ok") << c.dump();
  EXPECT_EQ(c["n_samples"], 40);
  EXPECT_NEAR(c["s_beta_rad"].get<double>(), 0.1 * core::kDegToRad, 1e-9);
  const json& r = c["rejected"]["by_reason"]["time_out_of_range"];
  EXPECT_EQ(r["count"], 3) << c.dump();
  EXPECT_EQ(r["lines"], json({2, 43, 44}));
}

TEST(EstimateChannels, AnUnobservableChannelGetsAStatusAReasonAndNoNumbers) {
  CsvData data;
  CsvError err;
  // Every alpha equal: a plane through the pole axis.
  ASSERT_TRUE(
      Parse("channel_id,t_s,beta_deg,alpha_deg\np,0,10,30\np,1,20,30\np,2,30,30\n"
            "p,3,40,30\n",
            &data, &err));
  const json sut = EstimateChannels(data, {});
  const json& ch = sut["channels"][0];
  EXPECT_EQ(ch["status"], "degenerate_geometry");
  EXPECT_FALSE(ch["reason"].get<std::string>().empty());
  EXPECT_TRUE(ch["s_beta_rad"].is_null());
  EXPECT_TRUE(ch["sigma_s_beta_arcsec"].is_null());
}

TEST(GoniobiasEstimate, EstimatesTheExampleFileWithinFourSigmaOfTheTruth) {
  const std::string csv = TempPath("example.csv"), truth = TempPath("truth.json");
  const ProcessResult gen =
      RunCommand(std::string(GONIOBIAS_EXE) + " example --channels 8 --seed 42 -o " + csv +
                 " --truth-out " + truth);
  ASSERT_EQ(gen.exit_code, 0) << gen.err;
  const ProcessResult sut =
      RunCommand(std::string(GONIOBIAS_EXE) + " estimate --input " + csv + " --truth " + truth);
  ASSERT_EQ(sut.exit_code, 0) << sut.err;
  const json out = json::parse(sut.out);
  ASSERT_EQ(out["channels"].size(), 10u);
  int ok = 0;
  for (const json& ch : out["channels"]) {
    if (ch["channel_id"] == "polar-plane") {
      EXPECT_EQ(ch["status"], "degenerate_geometry");
      continue;
    }
    ASSERT_EQ(ch["status"], "ok") << ch.dump();
    EXPECT_LE(std::abs(ch["error_over_sigma"].get<double>()), 4.0) << ch.dump();
    // The fit is the default method; its evidence and the triple cross-check are reported.
    EXPECT_EQ(ch["method"], "ml_fit");
    EXPECT_TRUE(ch["crlb_sigma_s_beta_rad"].is_number()) << ch.dump();
    EXPECT_TRUE(ch["triple"]["s_beta_rad"].is_number()) << ch.dump();
    EXPECT_TRUE(ch["validity"]["chi2_threshold"].is_number()) << ch.dump();
    EXPECT_LT(ch["chi2"].get<double>(), ch["validity"]["chi2_threshold"].get<double>());
    EXPECT_TRUE(ch["plane_inclination_deg"].is_number()) << ch.dump();
    ++ok;
    if (ch["channel_id"] == "bad-rows") {
      EXPECT_EQ(ch["rejected"]["count"], 3);
    }
  }
  EXPECT_EQ(ok, 9);
  std::filesystem::remove(csv);
  std::filesystem::remove(truth);
}

TEST(GoniobiasEstimate, MalformedFileExitsTwoNamingFileLineAndColumnWithNoJson) {
  const std::string csv = TempPath("bad.csv");
  std::ofstream(csv) << "channel_id,t_s,beta_deg,alpha_deg\na,0,1,2\na,1,2,x3\n";
  const ProcessResult sut = RunCommand(std::string(GONIOBIAS_EXE) + " estimate --input " + csv);
  EXPECT_EQ(sut.exit_code, 2);
  EXPECT_TRUE(sut.out.empty()) << sut.out;
  EXPECT_NE(sut.err.find(csv + ":3:4:"), std::string::npos) << sut.err;
  std::filesystem::remove(csv);
  const ProcessResult missing =
      RunCommand(std::string(GONIOBIAS_EXE) + " estimate --input /nonexistent");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_TRUE(missing.out.empty());
}

TEST(GoniobiasEstimate, HelpDocumentsEveryFlag) {
  const ProcessResult sut = RunCommand(std::string(GONIOBIAS_EXE) + " estimate --help");
  EXPECT_EQ(sut.exit_code, 0);
  for (const char* flag :
       {"--input", "--sigma-beta-arcsec", "--sigma-alpha-arcsec", "--sigma-source",
        "--max-bias-deg", "--method", "--table", "--truth", "--format"}) {
    EXPECT_NE(sut.out.find(flag), std::string::npos) << flag;
  }
}

TEST(GoniobiasEstimate, ATdmWithoutSigmasIsEstimatedWithTheNoiseFromTheResiduals) {
  // A TDM carries no per-sample sigma: the default is only a weight, the noise comes from the
  // residuals and the chi-square test is not applied. The CSV it was written from declares its
  // sigmas; so does a --sigma-*-arcsec flag.
  const std::string csv = TempPath("noise.csv"), truth = TempPath("noise_truth.json"),
                    tdm = TempPath("noise.tdm");
  const ProcessResult gen =
      RunCommand(std::string(GONIOBIAS_EXE) + " example --channels 4 --seed 5 -o " + csv +
                 " --truth-out " + truth);
  ASSERT_EQ(gen.exit_code, 0) << gen.err;
  const ProcessResult from_csv =
      RunCommand(std::string(GONIOBIAS_EXE) + " estimate --input " + csv + " --tdm-out " + tdm +
                 " --tdm-t0 2024-01-01T00:00:00");
  ASSERT_EQ(from_csv.exit_code, 0) << from_csv.err;
  const auto sources = [](const ProcessResult& r, int* with_numbers) {
    std::vector<std::string> out;
    *with_numbers = 0;
    const json report = json::parse(r.out);
    for (const json& ch : report["channels"]) {
      out.push_back(ch["sigma_source"].get<std::string>());
      if (ch["status"] != "ok") continue;
      ++*with_numbers;
      const bool residuals = ch["sigma_source"] == "residuals";
      EXPECT_EQ(ch["validity"]["chi2_test_applied"], !residuals) << ch.dump();
      EXPECT_EQ(ch["validity"]["chi2_threshold"].is_null(), residuals) << ch.dump();
      EXPECT_TRUE(ch["noise_scale_beta"].is_number()) << ch.dump();
      EXPECT_TRUE(ch["noise_scale_alpha"].is_number()) << ch.dump();
    }
    return out;
  };
  int ok = 0;
  for (const std::string& s : sources(from_csv, &ok)) EXPECT_EQ(s, "declared");
  EXPECT_GE(ok, 4);
  const ProcessResult from_tdm =
      RunCommand(std::string(GONIOBIAS_EXE) + " estimate --input " + tdm + " --truth " + truth);
  ASSERT_EQ(from_tdm.exit_code, 0) << from_tdm.err;
  for (const std::string& s : sources(from_tdm, &ok)) EXPECT_EQ(s, "residuals");
  EXPECT_GE(ok, 4);
  const json tdm_report = json::parse(from_tdm.out);
  for (const json& ch : tdm_report["channels"]) {
    if (ch["status"] == "ok" && ch["error_over_sigma"].is_number()) {
      EXPECT_LE(std::abs(ch["error_over_sigma"].get<double>()), 4.0) << ch.dump();
    }
  }
  const ProcessResult flagged = RunCommand(std::string(GONIOBIAS_EXE) + " estimate --input " + tdm +
                                           " --sigma-beta-arcsec 10 --sigma-alpha-arcsec 10");
  ASSERT_EQ(flagged.exit_code, 0) << flagged.err;
  for (const std::string& s : sources(flagged, &ok)) EXPECT_EQ(s, "declared");
  const ProcessResult forced = RunCommand(std::string(GONIOBIAS_EXE) + " estimate --input " + csv +
                                          " --sigma-source residuals");
  ASSERT_EQ(forced.exit_code, 0) << forced.err;
  for (const std::string& s : sources(forced, &ok)) EXPECT_EQ(s, "residuals");
}

}  // namespace
}  // namespace goniobias::cli
