// `goniobias estimate` at scale: a CSV file streams (memory with the channels, not the rows), the
// report is the same bytes whatever the thread count and whatever the row order, a one-pass
// channel longer than its pass buffer is its pass's fit, and --corrected-out keeps the file's
// row order. The full-size run is bench/offline_estimate.sh.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli/estimate_command.h"
#include "command_runner.h"
#include "goniobias/core/synthetic_leg.h"
#include "io/csv_reader.h"

extern char** environ;

namespace goniobias::cli {
namespace {

using io::CsvData;
using io::CsvError;
using io::CsvRowReader;
using io::ReadCsv;
using nlohmann::json;
using testing::RunGoniobias;
using testing::TempPath;

struct Row {
  std::string channel;
  core::Sample sample;
};

// `channels` channels, each `passes` straight legs of `samples` samples 2 min apart, with a
// constant bias per channel; rows in global time order (the channels interleave).
std::vector<Row> StationRows(int channels, int passes, int samples, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Row> rows;
  for (int c = 0; c < channels; ++c) {
    const std::string id = "S" + std::to_string(c / 2) + "/T" + std::to_string(c % 2 + 1);
    for (int p = 0; p < passes; ++p) {
      core::StraightLegSpec spec =
          core::PeakingLeg((20.0 + 5.0 * (p % 8)) * core::kDegToRad, 3'000.0, 0.3 * c + 0.7 * p,
                           200.0, 0.1 * samples);
      spec.s_beta_rad = (10.0 + c) * core::kArcsecToRad;
      spec.t0_ns = 1'000'000'000'000LL * (p + 1) + 1'000'000'000LL * c;
      for (const core::Sample& s : core::MakeStraightLeg(spec, rng)) rows.push_back({id, s});
    }
  }
  std::stable_sort(rows.begin(), rows.end(),
                   [](const Row& a, const Row& b) { return a.sample.t_ns < b.sample.t_ns; });
  return rows;
}

std::string WriteCsv(const std::string& name, const std::vector<Row>& rows, bool sigmas = true) {
  const std::string path = TempPath(name);
  std::ofstream out(path);
  out << (sigmas ? "channel_id,t_s,beta_rad,alpha_rad,sigma_beta_rad,sigma_alpha_rad\n"
                 : "channel_id,t_s,beta_rad,alpha_rad\n");
  char buf[160];
  for (const Row& r : rows) {
    const core::Sample& s = r.sample;
    if (sigmas) {
      std::snprintf(buf, sizeof buf, ",%.3f,%.17g,%.17g,%.17g,%.17g\n",
                    static_cast<double>(s.t_ns) * 1e-9, s.beta_rad, s.alpha_rad, s.sigma_beta_rad,
                    s.sigma_alpha_rad);
    } else {
      std::snprintf(buf, sizeof buf, ",%.3f,%.17g,%.17g\n", static_cast<double>(s.t_ns) * 1e-9,
                    s.beta_rad, s.alpha_rad);
    }
    out << r.channel << buf;
  }
  return path;
}

// Peak resident set of one run of the executable (its own, from wait4), in kB; -1 on failure.
long PeakRssKb(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  std::string exe = GONIOBIAS_EXE;
  argv.push_back(exe.data());
  std::vector<std::string> copy = args;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  int status = 0;
  rusage usage{};
  if (wait4(pid, &status, 0, &usage) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return -1;
  }
  return usage.ru_maxrss;
}

TEST(EstimateStream, ReportIsTheSameBytesWithOneTwoAndFourThreads) {
  const std::string csv = WriteCsv("threads.csv", StationRows(12, 3, 600, 5));
  const auto one = RunGoniobias("estimate --threads 1 --input " + csv);
  ASSERT_EQ(one.exit_code, 0) << one.err;
  ASSERT_EQ(json::parse(one.out)["channels"].size(), 12u);
  for (const char* n : {"2", "4"}) {
    const auto many = RunGoniobias(std::string("estimate --threads ") + n + " --input " + csv);
    ASSERT_EQ(many.exit_code, 0) << many.err;
    EXPECT_EQ(many.out, one.out) << n << " threads";
  }
}

TEST(EstimateStream, RowsOutOfTimeOrderGiveTheOrderedFilesReportAndANote) {
  std::vector<Row> rows = StationRows(6, 2, 400, 8);
  const auto ordered = RunGoniobias("estimate --input " + WriteCsv("ordered.csv", rows));
  ASSERT_EQ(ordered.exit_code, 0) << ordered.err;
  EXPECT_EQ(ordered.err.find("not in time order"), std::string::npos) << ordered.err;
  // The same rows grouped by channel, the last channel's rows backwards in time.
  std::stable_sort(rows.begin(), rows.end(),
                   [](const Row& a, const Row& b) { return a.channel < b.channel; });
  const std::string last = rows.back().channel;
  const auto first_of_last =
      std::find_if(rows.begin(), rows.end(), [&](const Row& r) { return r.channel == last; });
  std::reverse(first_of_last, rows.end());
  const auto unordered = RunGoniobias("estimate --input " + WriteCsv("unordered.csv", rows));
  ASSERT_EQ(unordered.exit_code, 0) << unordered.err;
  EXPECT_NE(unordered.err.find("not in time order"), std::string::npos) << unordered.err;
  // Channels appear in a different order (first appearance), each with the same numbers.
  json a = json::parse(ordered.out), b = json::parse(unordered.out);
  auto by_id = [](json& report) {
    std::map<std::string, json> m;
    for (json& c : report["channels"]) m[c["channel_id"]] = c;
    return m;
  };
  EXPECT_EQ(by_id(a), by_id(b));
}

TEST(EstimateStream, PeakMemoryGrowsWithChannelsNotRows) {
  // 20 channels either way; 10x the rows. Held whole, the large file costs ~300 bytes a row more
  // (120 MB); streamed, the rows pass through a fixed buffer.
  const std::string small = WriteCsv("rss_small.csv", StationRows(20, 2, 1000, 3));
  const std::string large = WriteCsv("rss_large.csv", StationRows(20, 20, 1000, 3));
  const long small_kb = PeakRssKb({"estimate", "--input", small});
  const long large_kb = PeakRssKb({"estimate", "--input", large});
  ASSERT_GT(small_kb, 0);
  ASSERT_GT(large_kb, 0);
  EXPECT_LT(large_kb - small_kb, 16 * 1024)
      << "small " << small_kb << " kB, large " << large_kb << " kB for 40,000 and 400,000 rows";
  std::filesystem::remove(small);
  std::filesystem::remove(large);
}

TEST(EstimateStream, CorrectedOutKeepsTheInputRowOrder) {
  const std::vector<Row> rows = StationRows(4, 2, 300, 21);
  const std::string csv = WriteCsv("corrected_order.csv", rows);
  const std::string out = TempPath("corrected_order_out.csv");
  const auto r = RunGoniobias("estimate --input " + csv + " --corrected-out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(out);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  std::size_t i = 0;
  while (std::getline(in, line)) {
    ASSERT_LT(i, rows.size());
    EXPECT_EQ(line.substr(0, line.find(',')), rows[i].channel) << "row " << i;
    if (line.substr(0, line.find(',')) != rows[i].channel) break;
    ++i;
  }
  EXPECT_EQ(i, rows.size());
}

// One channel of one straight pass of `samples` samples through EstimateChannels.
json OnePassReport(int samples, bool sigmas, std::size_t max_pass_bins) {
  std::mt19937_64 rng(17);
  core::StraightLegSpec spec =
      core::PeakingLeg(40.0 * core::kDegToRad, 3'000.0, 0.4, 200.0, 0.1 * samples);
  spec.s_beta_rad = 30.0 * core::kArcsecToRad;
  std::vector<Row> rows;
  for (const core::Sample& s : core::MakeStraightLeg(spec, rng)) rows.push_back({"S1/T1", s});
  std::ifstream in(WriteCsv("one_pass.csv", rows, sigmas));
  CsvData data;
  CsvError err;
  EXPECT_TRUE(ReadCsv(in, &data, &err)) << err.message;
  EstimateSettings settings;
  settings.passes.max_pass_bins = max_pass_bins;
  return EstimateChannels(data, settings);
}

TEST(ChannelStream, OnePassBeyondItsBufferIsItsPassFitCountedInRawSamples) {
  const json report = OnePassReport(3000, true, 64);
  const json& ch = report["channels"][0];
  ASSERT_EQ(ch["passes"].size(), 1u);
  const json& pass = ch["passes"][0];
  ASSERT_GT(pass["bin_size"].get<int>(), 1);
  EXPECT_EQ(ch["status"], "ok");
  EXPECT_EQ(ch["summary"], "one_fit");
  EXPECT_DOUBLE_EQ(ch["s_beta_rad"].get<double>(), pass["s_beta_rad"].get<double>());
  EXPECT_DOUBLE_EQ(ch["sigma_s_beta_rad"].get<double>(), pass["sigma_s_beta_rad"].get<double>());
  EXPECT_EQ(ch["n_samples"], pass["n_raw_samples"]);
  EXPECT_GT(ch["n_samples"].get<int>(), pass["n_bins"].get<int>());  // raw samples, not bins
}

TEST(ChannelStream, OnePassBeyondItsBufferWithoutSigmasKeepsTheResidualSource) {
  const json report = OnePassReport(3000, false, 64);
  const json& ch = report["channels"][0];
  ASSERT_EQ(ch["passes"].size(), 1u);
  EXPECT_EQ(ch["sigma_source"], "residuals");
  EXPECT_EQ(ch["passes"][0]["sigma_source"], "declared");
  EXPECT_EQ(ch["status"], "ok");
  // Within its sigma of the truth (30"), as the residual-scaled fit claims.
  EXPECT_LT(std::abs(ch["s_beta_rad"].get<double>() - 30.0 * core::kArcsecToRad),
            4.0 * ch["sigma_s_beta_rad"].get<double>());
}

TEST(ChannelStream, OnePassWithinItsBufferIsStillOneFitOverTheRawSamples) {
  // 600 samples, buffer 2048: the pass is unbinned and the channel's fit is over the raw samples.
  const json report = OnePassReport(600, true, 2048);
  const json& ch = report["channels"][0];
  ASSERT_EQ(ch["passes"].size(), 1u);
  EXPECT_EQ(ch["passes"][0]["bin_size"], 1);
  EXPECT_EQ(ch["n_samples"], ch["passes"][0]["n_raw_samples"]);
  EXPECT_EQ(ch["n_samples"], ch["passes"][0]["n_bins"]);
  EXPECT_EQ(ch["summary"], "one_fit");
}

TEST(CsvRowReader, RecordsAcrossTheReadBlockKeepTheirFieldsAndLines) {
  // A quoted note spanning two lines sits where the first read block ends.
  std::ostringstream csv;
  csv << "channel_id,t_s,beta_deg,alpha_deg,note\n";
  std::size_t line = 1, rows = 0;
  while (csv.tellp() < static_cast<std::streamoff>(CsvRowReader::kBlockBytes - 40)) {
    csv << "C1," << rows << ",10,20,plain\n";
    ++rows;
    ++line;
  }
  csv << "C1," << rows << ",10,20,\"two\nlines, quoted " << std::string(100, 'x') << "\"\n";
  const std::size_t quoted_line = ++line;
  ++line;
  ++rows;
  csv << "C1," << rows << ",11,21,after\n";
  ++rows;
  std::istringstream in(csv.str());
  CsvData data;
  CsvError err;
  ASSERT_TRUE(ReadCsv(in, &data, &err)) << err.line << ": " << err.message;
  ASSERT_EQ(data.rows.size(), rows);
  EXPECT_EQ(data.rows[rows - 2].line, quoted_line);
  EXPECT_EQ(data.rows[rows - 1].line, quoted_line + 2);
  EXPECT_DOUBLE_EQ(data.rows[rows - 1].sample.beta_rad, 11.0 * core::kDegToRad);
  EXPECT_EQ(data.ignored_columns, std::vector<std::string>{"note"});
}

}  // namespace
}  // namespace goniobias::cli
