// `goniobias replay` against the live service, and the ownership defaults a plain consumer relies
// on. Real processes on loopback UDP, a test-only domain per test; waits are on conditions (child
// exit, text in a log) with generous deadlines.
#include <gtest/gtest.h>

#include <chrono>
#include <climits>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "integration/process_util.h"
#include "integration/station_util.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;
using testing::ReadJsonLines;

using testing::kExe;

using testing::ParseOrEmpty;

// A recorded file (`goniobias example`: 6 good channels, one with unusable rows, one whose plane
// contains the pole axis) is estimated offline, then replayed into `serve` whose window holds the
// whole file: every channel's final live estimate has the offline status and sample count, and
// S_beta within 0.1 offline sigma. ChannelStatus shows every row arrived once, in order.
TEST(Replay, LiveServiceAgreesWithEstimateOnTheSameFile) {
  const int domain = testing::TestDomain(7);
  const std::string dir = testing::TempDir("replay_live");
  const std::string csv = dir + "/night.csv";
  Child example(
      {kExe, "example", "--output", csv, "--channels", "6", "--samples", "300", "--seed", "2027"},
      dir + "/example.out", dir + "/example.err");
  ASSERT_EQ(example.Wait(seconds(30)), 0) << example.Stderr();
  Child offline({kExe, "estimate", "--input", csv}, dir + "/offline.out", dir + "/offline.err");
  ASSERT_EQ(offline.Wait(seconds(60)), 0) << offline.Stderr();
  const json off = ParseOrEmpty(offline.Stdout());
  ASSERT_TRUE(off.contains("channels")) << offline.Stdout();
  ASSERT_EQ(off["channels"].size(), 8u);

  // The offline estimator sees each channel's whole file: the service's window must hold it all
  // (window_samples above 300, no time limit), with the same sigma defaults (10 arcsec both) and
  // bounds as `estimate`'s defaults (the config defaults are those).
  {
    std::ofstream o(dir + "/serve.json");
    o << R"({"estimator": {"window_samples": 1024, "window_ms": 0, "recompute_every_samples": 64,
             "estimate_period_ms": 200}, "pool": {"workers": 1}, "status": {"period_ms": 300}})";
  }
  Child serve({kExe, "serve", "--config", dir + "/serve.json", "--domain", std::to_string(domain),
               "--log-level", "info"},
              dir + "/serve.out", dir + "/serve.err");
  ASSERT_TRUE(serve.started());
  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
                 "--until-shutdown", "--duration-s", "90"},
                dir + "/monitor.out", dir + "/monitor.err");
  Child replay({kExe, "replay", "--input", csv, "--domain", std::to_string(domain),
                "--as-fast-as-possible", "--batch", "25", "--wait-match-s", "30"},
               dir + "/replay.out", dir + "/replay.err");
  ASSERT_EQ(replay.Wait(seconds(60)), 0) << replay.Stderr();
  const json summary = ParseOrEmpty(replay.Stdout());
  ASSERT_EQ(summary.value("type", ""), "replay_summary") << replay.Stdout();
  EXPECT_EQ(summary["write_failures"], 0);
  EXPECT_EQ(summary["samples_sent"], summary["samples_in_file"]);

  // Every sample is in once the service counted them all; then SIGTERM publishes the final
  // estimates (drain) and the monitor stops at the shutdown announcement.
  const std::uint64_t in_file = summary["samples_in_file"];
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        std::uint64_t received = 0;
        std::map<std::string, std::uint64_t> latest;
        for (const json& j : ReadJsonLines(monitor.Stdout())) {
          if (j.value("type", "") == "channel_status") {
            latest[j["channel_id"]] = j["samples_received"];
          }
        }
        for (const auto& [id, n] : latest) received += n;
        return received >= in_file;
      },
      seconds(30)))
      << "the service did not receive every replayed sample";
  serve.Signal(SIGTERM);
  ASSERT_EQ(serve.Wait(seconds(20)), 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value()) << "monitor did not see the shutdown";

  std::map<std::string, json> live, status;
  for (const json& j : ReadJsonLines(monitor.Stdout())) {
    if (j.value("type", "") == "estimate") live[j["channel_id"]] = j;
    if (j.value("type", "") == "channel_status") status[j["channel_id"]] = j;
  }
  double worst_over_sigma = 0.0;
  for (const json& o : off["channels"]) {
    const std::string id = o["channel_id"];
    SCOPED_TRACE(id);
    ASSERT_TRUE(live.count(id)) << "no live estimate";
    const json& l = live[id];
    const std::uint64_t rows = summary["channels"][id]["samples_sent"];
    EXPECT_EQ(summary["channels"][id]["last_seq"], rows);
    EXPECT_EQ(status[id]["samples_received"], rows);
    EXPECT_EQ(status[id]["seq_gaps"], 0);
    EXPECT_EQ(status[id]["rejected"]["time_backwards"], 0);
    EXPECT_EQ(status[id]["rejected"]["duplicate_seq"], 0);
    EXPECT_EQ(l["status"], o["status"]);
    EXPECT_EQ(l["n_samples"], o["n_samples"]);
    if (o["status"] == "ok") {
      const double sigma = o["sigma_s_beta_rad"];
      const double d = std::abs(l["s_beta_rad"].get<double>() - o["s_beta_rad"].get<double>());
      EXPECT_LE(d, 0.1 * sigma) << "live " << l["s_beta_rad"] << " offline " << o["s_beta_rad"];
      worst_over_sigma = std::max(worst_over_sigma, d / sigma);
    }
  }
  std::printf("replay vs estimate: worst |S_live - S_offline| / sigma = %.3g over %zu channels\n",
              worst_over_sigma, off["channels"].size());
}

// Pacing and numbering without a subscriber: channels interleaved and out of time order in the
// file come out with seq 1..n each, t_ns from the file, and --speed 4 takes at least a quarter of
// the file's span (the pacing is a lower bound, never a race).
TEST(Replay, NumbersEachChannelInTimeOrderAndPacesBySpeed) {
  const int domain = testing::TestDomain(8);
  const std::string dir = testing::TempDir("replay_pace");
  const std::string csv = dir + "/mixed.csv";
  {
    std::ofstream o(csv);
    o << "channel_id,t_s,beta_deg,alpha_deg\n"
         "b,10.6,20,31\nb,10.2,20,30\na,10.0,10,1\na,10.4,10,2\nb,10.8,20,32\na,10.2,10,3\n"
         "a,11.0,10,4\n"
         // Beyond 2^62 ns: not sent, counted, the first named (before, t_s = -1e300 became
         // INT64_MIN and the pacing's time difference overflowed).
         "a,-1e300,10,5\nb,1e300,20,33\n";
  }
  Child replay({kExe, "replay", "--input", csv, "--domain", std::to_string(domain), "--speed", "4",
                "--wait-match-s", "0", "--settle-ms", "0", "--linger-ms", "0"},
               dir + "/replay.out", dir + "/replay.err");
  ASSERT_EQ(replay.Wait(seconds(30)), 0) << replay.Stderr();
  const json s = ParseOrEmpty(replay.Stdout());
  ASSERT_TRUE(s.contains("channels")) << replay.Stdout();
  EXPECT_EQ(s["input_format"], "csv");
  EXPECT_EQ(s["samples_sent"], 7);
  EXPECT_EQ(s["channels"]["a"]["samples_sent"], 4);
  EXPECT_EQ(s["channels"]["a"]["last_seq"], 4);
  EXPECT_EQ(s["channels"]["a"]["first_t_ns"], 10'000'000'000LL);
  EXPECT_EQ(s["channels"]["a"]["last_t_ns"], 11'000'000'000LL);
  EXPECT_EQ(s["channels"]["b"]["samples_sent"], 3);
  EXPECT_EQ(s["channels"]["b"]["first_t_ns"], 10'200'000'000LL);
  EXPECT_EQ(s["channels"]["b"]["last_t_ns"], 10'800'000'000LL);
  EXPECT_NEAR(s["file_span_s"].get<double>(), 1.0, 1e-9);
  EXPECT_GE(s["elapsed_s"].get<double>(), 0.25);
  EXPECT_EQ(s["samples_in_file"], 9);
  EXPECT_EQ(s["samples_time_out_of_range"], 2);
  EXPECT_NE(replay.Stderr().find("mixed.csv:9: channel a: time beyond 2^62 ns"), std::string::npos)
      << replay.Stderr();
}

// A TDM's epochs (TAI since 1958 in the reader) go out as the wire's POSIX ns of UTC: a TDM
// written with t_s = 0 at 2026-12-14T20:00:00 UTC replays its first sample at that instant.
TEST(Replay, ATdmIsReplayedOnTheWiresUtcScale) {
  const int domain = testing::TestDomain(8);
  const std::string dir = testing::TempDir("replay_tdm");
  Child example({kExe, "example", "--output", dir + "/n.csv", "--channels", "2", "--samples", "50",
                 "--seed", "5"},
                dir + "/example.out", dir + "/example.err");
  ASSERT_EQ(example.Wait(seconds(30)), 0) << example.Stderr();
  Child tdm({kExe, "estimate", "--input", dir + "/n.csv", "--tdm-out", dir + "/n.tdm", "--tdm-t0",
             "2026-12-14T20:00:00"},
            dir + "/tdm.out", dir + "/tdm.err");
  ASSERT_EQ(tdm.Wait(seconds(30)), 0) << tdm.Stderr();
  Child replay(
      {kExe, "replay", "--input", dir + "/n.tdm", "--domain", std::to_string(domain),
       "--as-fast-as-possible", "--wait-match-s", "0", "--settle-ms", "0", "--linger-ms", "0"},
      dir + "/replay.out", dir + "/replay.err");
  ASSERT_EQ(replay.Wait(seconds(30)), 0) << replay.Stderr();
  const json s = ParseOrEmpty(replay.Stdout());
  ASSERT_TRUE(s.contains("channels")) << replay.Stdout();
  EXPECT_EQ(s["input_format"], "tdm");
  constexpr std::int64_t kT0Ns = 1'797'278'400'000'000'000;  // date -d 2026-12-14T20:00:00Z +%s
  std::int64_t first = INT64_MAX;
  for (const auto& [id, c] : s["channels"].items()) {
    first = std::min(first, c["first_t_ns"].get<std::int64_t>());
  }
  EXPECT_EQ(first, kT0Ns);
}

// A malformed file sends nothing: exit 2 and FILE:LINE:COL from the reader, no summary. Flags
// that contradict each other are a usage error (2) too.
TEST(Replay, MalformedFileAndContradictoryFlagsExitTwo) {
  const std::string dir = testing::TempDir("replay_bad");
  const std::string csv = dir + "/bad.csv";
  {
    std::ofstream o(csv);
    o << "channel_id,t_s,beta_deg,alpha_deg\na,1.0,10,1\na,2.0,ten,2\n";
  }
  Child bad({kExe, "replay", "--input", csv, "--domain", "0", "--wait-match-s", "0"},
            dir + "/bad.out", dir + "/bad.err");
  ASSERT_EQ(bad.Wait(seconds(30)), 2) << bad.Stderr();
  EXPECT_NE(bad.Stderr().find(csv + ":3:"), std::string::npos) << bad.Stderr();
  EXPECT_EQ(bad.Stdout(), "");
  Child both(
      {kExe, "replay", "--input", csv, "--domain", "0", "--speed", "2", "--as-fast-as-possible"},
      dir + "/both.out", dir + "/both.err");
  EXPECT_EQ(both.Wait(seconds(30)), 2) << both.Stderr();
}

// An ownership mismatch (here a default, SHARED, service and an EXCLUSIVE consumer) never
// matches; both sides say so at warn level, naming the policy, instead of staying silent.
TEST(Ownership, IncompatibleOwnershipIsLoggedByBothSides) {
  const int domain = testing::TestDomain(9);
  const std::string dir = testing::TempDir("qos_mismatch");
  Child serve({kExe, "serve", "--domain", std::to_string(domain), "--log-level", "warn"},
              dir + "/serve.out", dir + "/serve.err");
  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--exclusive-ownership",
                 "--json", "--duration-s", "60"},
                dir + "/monitor.out", dir + "/monitor.err");
  const std::string kWriterSide =
      "writer on topic BiasEstimates: a remote reader requests an incompatible OWNERSHIP";
  const std::string kReaderSide =
      "reader on topic BiasEstimates: a remote writer offers an incompatible OWNERSHIP";
  EXPECT_TRUE(testing::WaitUntil(
      [&] { return serve.Stderr().find(kWriterSide) != std::string::npos; }, seconds(30)))
      << serve.Stderr();
  EXPECT_TRUE(testing::WaitUntil(
      [&] { return monitor.Stderr().find(kReaderSide) != std::string::npos; }, seconds(30)))
      << monitor.Stderr();
  monitor.Signal(SIGTERM);
  serve.Signal(SIGTERM);
  EXPECT_TRUE(monitor.Wait(seconds(20)).has_value());
  EXPECT_TRUE(serve.Wait(seconds(20)).has_value());
}

}  // namespace
}  // namespace goniobias::service
