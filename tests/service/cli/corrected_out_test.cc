// `goniobias estimate --corrected-out`: every accepted sample with beta corrected by its sensor's
// estimate (core/compensation.h), over a simulated station whose biases are known: per sensor the
// mean correction error is within its predicted sigma, a channel without any estimate goes out
// uncorrected and says so, and the CSV has its documented columns.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli/corrected_writer.h"
#include "cli/estimate_command.h"
#include "goniobias/core/synthetic.h"
#include "io/csv_reader.h"
#include "service/cli/command_runner.h"
#include "test_units.h"

namespace goniobias::cli {
namespace {

using goniobias::testing::RunGoniobias;
using goniobias::testing::TempPath;
using io::CsvData;
using io::CsvError;
using io::ReadCsv;
using nlohmann::json;

using test_units::kHourNs;
constexpr double kSigmaArcsec = 4.0;

struct Station {
  std::string csv;
  std::map<std::string, double> bias_arcsec_by_sensor;
  // (channel, t_ns) -> true beta (no bias, no noise).
  std::map<std::pair<std::string, std::int64_t>, double> beta_true_rad;
  std::size_t n_samples = 0;
};

// Three sensors (THEO-1 with two channels, THEO-2 and RADAR-3 with one), three passes per
// channel hours apart, each on its own plane; and CAM-9/X with three samples: no estimate at all.
// Times are whole milliseconds so that the CSV round trip is exact.
Station MakeStation(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> incl_deg(25.0, 65.0), node_deg(-90.0, 90.0);
  const std::vector<std::pair<std::string, std::string>> channels = {{"THEO-1/SAT-A", "THEO-1"},
                                                                     {"THEO-1/SAT-B", "THEO-1"},
                                                                     {"THEO-2/SAT-A", "THEO-2"},
                                                                     {"RADAR-3/T-7", "RADAR-3"}};
  Station st;
  st.bias_arcsec_by_sensor = {{"THEO-1", -75.0}, {"THEO-2", 30.0}, {"RADAR-3", 120.0}};
  std::ostringstream csv;
  csv.precision(17);
  csv << "channel_id,t_s,beta_rad,alpha_rad,sigma_beta_rad,sigma_alpha_rad\n";
  auto emit = [&](const std::string& id, const core::TrackSpec& spec) {
    core::TrackSpec truth = spec;
    truth.s_beta_rad = 0.0;
    truth.add_noise = false;
    const std::vector<core::Sample> measured = core::MakeTrack(spec, rng);
    const std::vector<core::Sample> exact = core::MakeTrack(truth, rng);  // draws nothing
    for (std::size_t i = 0; i < measured.size(); ++i) {
      const core::Sample& s = measured[i];
      csv << id << ',' << s.t_ns / 1'000'000 << "e-3," << s.beta_rad << ',' << s.alpha_rad << ','
          << s.sigma_beta_rad << ',' << s.sigma_alpha_rad << "\n";
      st.beta_true_rad[{id, s.t_ns}] = exact[i].beta_rad;
      ++st.n_samples;
    }
  };
  int c = 0;
  for (const auto& [id, sensor] : channels) {
    for (int p = 0; p < 3; ++p) {
      core::TrackSpec spec;
      spec.inclination_rad = incl_deg(rng) * core::kDegToRad;
      spec.node_rad = node_deg(rng) * core::kDegToRad;
      spec.n_samples = 241;
      spec.arc_rad = 60.0 * core::kDegToRad;
      spec.s_beta_rad = st.bias_arcsec_by_sensor[sensor] * core::kArcsecToRad;
      spec.sigma_beta_rad = spec.sigma_alpha_rad = kSigmaArcsec * core::kArcsecToRad;
      spec.t0_ns = (4 * p + c) * kHourNs;
      emit(id, spec);
    }
    ++c;
  }
  core::TrackSpec few;
  few.n_samples = 3;
  few.sigma_beta_rad = few.sigma_alpha_rad = kSigmaArcsec * core::kArcsecToRad;
  emit("CAM-9/X", few);
  st.csv = csv.str();
  return st;
}

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

TEST(CorrectedOut, HasTheDocumentedColumnsAndOneRowPerAcceptedSample) {
  // The public contract, spelled out: a consumer parses these names.
  EXPECT_STREQ(kCorrectedCsvHeader,
               "channel_id,sensor_id,t_s,beta_rad,alpha_rad,sigma_beta_rad,beta_corrected_rad,"
               "sigma_beta_corrected_rad,correction_source,estimate_id,estimate_s_beta_rad,"
               "estimate_sigma_s_beta_rad,estimate_t_s");
  const Station st = MakeStation(11);
  const std::string csv = TempPath("corrected_in.csv"), out = TempPath("corrected_out.csv");
  std::ofstream(csv) << st.csv;
  const auto r = RunGoniobias("estimate --input " + csv + " --corrected-out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(json::parse(r.out)["sensors"].empty());
  std::ifstream in(out);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, kCorrectedCsvHeader);
  const std::size_t columns = Split(line).size();
  std::size_t rows = 0;
  while (std::getline(in, line)) {
    ASSERT_EQ(Split(line).size(), columns) << line;
    ++rows;
  }
  EXPECT_EQ(rows, st.n_samples);
}

TEST(CorrectedOut, AnUnwritableFileExitsTwoWithoutJson) {
  const Station st = MakeStation(12);
  const std::string csv = TempPath("corrected_in2.csv");
  std::ofstream(csv) << st.csv;
  const auto r =
      RunGoniobias("estimate --input " + csv + " --corrected-out /nonexistent-dir/corrected.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find("/nonexistent-dir/corrected.csv: cannot write file"), std::string::npos)
      << r.err;
}

// Per sensor, mean(beta_corrected - beta_true) = (S_true - S_est) + mean(noise). Predicted sigma:
// sigma_S + sigma_beta / sqrt(N), the sum rather than the root-sum-square because the estimate is
// made from the same noise (correlated: the sum bounds either sign of the correlation). Gate: 3
// predicted sigma. The uncorrected mean must be far outside it, or the test could not fail.
TEST(CorrectedOut, MeanCorrectionErrorPerSensorIsWithinItsPredictedSigma) {
  const Station st = MakeStation(13);
  CsvData data;
  CsvError err;
  std::istringstream in(st.csv);
  ASSERT_TRUE(ReadCsv(in, &data, &err)) << err.message;
  std::vector<EstimatedChannel> estimated;
  const EstimateSettings settings;
  const json report = EstimateChannels(data, settings, &estimated);
  std::map<std::string, core::BiasEstimate> channel_estimates;
  for (const EstimatedChannel& e : estimated) channel_estimates.emplace(e.channel_id, e.estimate);
  std::ostringstream out;
  WriteCorrectedCsv(report, channel_estimates, data.rows, settings, out);

  std::map<std::string, double> sensor_sigma_rad;
  for (const json& s : report["sensors"]) {
    if (s["sigma_s_beta_rad"].is_number()) sensor_sigma_rad[s["sensor_id"]] = s["sigma_s_beta_rad"];
  }
  struct Sum {
    double corrected = 0.0, raw = 0.0;
    std::size_t n = 0;
  };
  std::map<std::string, Sum> by_sensor;
  std::istringstream rows(out.str());
  std::string line;
  std::getline(rows, line);
  const std::vector<std::string> header = Split(line);
  auto col = [&](const char* name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  std::size_t uncorrected = 0;
  while (std::getline(rows, line)) {
    const std::vector<std::string> f = Split(line);
    const std::string& channel = f[col("channel_id")];
    const std::string& sensor = f[col("sensor_id")];
    const double beta = std::stod(f[col("beta_rad")]);
    const double corrected = std::stod(f[col("beta_corrected_rad")]);
    const auto t_ns =
        static_cast<std::int64_t>(std::llround(std::stod(f[col("t_s")]) * 1e3)) * 1'000'000;
    const double truth = st.beta_true_rad.at({channel, t_ns});
    if (channel == "CAM-9/X") {
      // No pass and no ok channel estimate: uncorrected, flagged, sigma unchanged.
      EXPECT_EQ(f[col("correction_source")], "none");
      EXPECT_EQ(f[col("estimate_id")], "");
      EXPECT_EQ(corrected, beta);
      EXPECT_EQ(f[col("sigma_beta_corrected_rad")], f[col("sigma_beta_rad")]);
      ++uncorrected;
      continue;
    }
    EXPECT_EQ(f[col("correction_source")], "sensor") << line;
    EXPECT_EQ(f[col("estimate_id")], sensor);
    const double sigma_s = sensor_sigma_rad.at(sensor);
    EXPECT_DOUBLE_EQ(std::stod(f[col("estimate_sigma_s_beta_rad")]), sigma_s);
    EXPECT_NEAR(std::stod(f[col("sigma_beta_corrected_rad")]),
                std::hypot(kSigmaArcsec * core::kArcsecToRad, sigma_s), 1e-15);
    Sum& s = by_sensor[sensor];
    s.corrected += corrected - truth;
    s.raw += beta - truth;
    ++s.n;
  }
  EXPECT_EQ(uncorrected, 3U);
  ASSERT_EQ(by_sensor.size(), 3U);
  for (const auto& [sensor, s] : by_sensor) {
    const double predicted = sensor_sigma_rad.at(sensor) + kSigmaArcsec * core::kArcsecToRad /
                                                               std::sqrt(static_cast<double>(s.n));
    const double mean = s.corrected / static_cast<double>(s.n);
    const double raw_mean = s.raw / static_cast<double>(s.n);
    EXPECT_LE(std::abs(mean), 3.0 * predicted)
        << sensor << ": mean error " << mean * core::kRadToArcsec << " arcsec, predicted sigma "
        << predicted * core::kRadToArcsec << " arcsec";
    EXPECT_GT(std::abs(raw_mean), 5.0 * predicted) << sensor;
    EXPECT_NEAR(raw_mean * core::kRadToArcsec, st.bias_arcsec_by_sensor.at(sensor), 1.0);
  }
}

}  // namespace
}  // namespace goniobias::cli
