// The station of real scale, live: the small station of tests/service/cli/station_scale_test.cc
// (`goniobias example --station-scale`, 12 sensors x 2 channels x 6 straight legs over 2 days,
// seed 22) replayed as fast as possible into `serve` with the sensor store on, watched by a
// monitor until the shutdown, and set against `goniobias estimate` on the same file: every
// sensor's latest live estimate and every pass the offline numbers bit for bit (one pipeline,
// passes fed to each sensor in the order the service closes them: pipeline/pass_order.h), every
// sample accepted, every pass in the store; and the live answers meet the truth (every sensor
// `ok` within 4 sigma at <= 1.1x its combined CRLB, no `ok` pass or channel beyond 4 sigma, no
// manoeuvre split). The full-size station live is `bench/station_scale.py --live`. Real
// processes on loopback UDP, a test-only domain; waits are on conditions with generous deadlines.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "goniobias/core/synthetic_station.h"
#include "integration/process_util.h"
#include "integration/station_replay.h"
#include "integration/station_util.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;
using testing::kExe;
using testing::ReadJsonLines;

constexpr std::uint64_t kStationLiveSeed = 22;
constexpr int kStationLiveSensors = 12;
constexpr int kStationLiveLegs = 72;

core::StationSpec StationLiveSpec() {
  core::StationSpec spec;
  spec.n_sensors = kStationLiveSensors;
  spec.channels_per_sensor = 2;
  spec.passes_per_sensor = 6;
  spec.days = 2.0;
  return spec;
}

TEST(StationLive, ReplayedStationGivesTheOfflineSensorsAndPassesAndMeetsTheTruth) {
  const int domain = testing::TestDomain(2);
  const std::string dir = testing::TempDir("station_live");
  const std::string csv = dir + "/station.csv";
  {
    Child ex({kExe, "example", "--station-scale", "--sensors", std::to_string(kStationLiveSensors),
              "--channels-per-sensor", "2", "--passes-per-sensor", "6", "--days", "2", "--seed",
              std::to_string(kStationLiveSeed), "-o", csv},
             dir + "/example.out", dir + "/example.err");
    ASSERT_EQ(ex.Wait(seconds(60)), 0) << ex.Stderr();
  }
  // The channels S000/T1, S000/T2, ... name their sensor by the default rule (the part before
  // the '/'): the example writes no sensor map, and neither run is given one.
  Child offline({kExe, "estimate", "--input", csv}, dir + "/offline.out", dir + "/offline.err");
  ASSERT_EQ(offline.Wait(seconds(60)), 0) << offline.Stderr();
  const json off = testing::ParseOrEmpty(offline.Stdout());
  ASSERT_EQ(off.value("sensors", json::array()).size(), std::size_t{kStationLiveSensors})
      << offline.Stdout().substr(0, 2000);

  // The offline pass settings: estimate bins a pass at 2048 (the service's default 512 would
  // bin the 1,800-3,000 samples of a leg otherwise), and its gap (60 s) is the config default.
  // The input is best effort: what DDS cannot hand over in time is lost, and counted (seq_gaps).
  // The reader keeps dds.sample_history_depth / 8 batches per channel (8 by default); on a
  // loaded machine the ingest thread falls that far behind one channel and the oldest batches
  // are overwritten (measured: 2,100 of 177,490 samples at a load average of 10). 512 batches
  // per channel (64 channel slots: 34 MB) ride that out.
  const std::string store_dir = dir + "/store";
  {
    std::ofstream o(dir + "/serve.json");
    o << R"({"passes": {"max_pass_bins": 2048}, "pool": {"workers": 2, "max_channels": 64},
             "dds": {"sample_history_depth": 4096}, "status": {"period_ms": 300}})";
  }
  const int http_port = 20000 + static_cast<int>((::getpid() + 6131) % 20000);
  Child serve(
      {kExe, "serve", "--config", dir + "/serve.json", "--domain", std::to_string(domain),
       "--store-dir", store_dir, "--http-port", std::to_string(http_port), "--log-level", "info"},
      dir + "/serve.out", dir + "/serve.err");
  ASSERT_TRUE(serve.started());
  Child monitor(testing::StationMonitorArgs(kExe, domain), dir + "/monitor.out",
                dir + "/monitor.err");
  // Batches of 50: unbatched, the 177,490 datagrams as fast as possible also overrun the 4 MiB
  // receive buffer of the loopback socket on a loaded machine (the kernel's RcvbufErrors); a
  // batch of 50 is one datagram. A sensor's legs are hours apart in sample time and never
  // overlap, so a batch's delay (5 s of sample time) cannot change the order in which its passes
  // close.
  std::vector<std::string> replay_args = testing::UnbatchedReplayArgs(kExe, csv, domain);
  for (std::size_t i = 0; i + 1 < replay_args.size(); ++i) {
    if (replay_args[i] == "--batch") replay_args[i + 1] = "50";
  }
  Child replay(replay_args, dir + "/replay.out", dir + "/replay.err");
  ASSERT_EQ(replay.Wait(seconds(120)), 0) << replay.Stderr();
  const json summary = testing::ParseOrEmpty(replay.Stdout());
  ASSERT_EQ(summary.value("type", ""), "replay_summary") << replay.Stdout();
  const std::uint64_t in_file = summary["samples_in_file"];
  EXPECT_EQ(summary["samples_sent"].get<std::uint64_t>(), in_file);
  EXPECT_GT(in_file, std::uint64_t{kStationLiveLegs} * 1500u);
  ASSERT_TRUE(
      testing::WaitUntil([&] { return testing::AcceptedSamples(monitor) >= in_file; }, seconds(60)))
      << "accepted " << testing::AcceptedSamples(monitor) << " of " << in_file;
  // Every channel's last pass is still open: the drain closes it, as the end of the file does
  // offline.
  serve.Signal(SIGTERM);
  ASSERT_EQ(serve.Wait(seconds(30)), 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(60)).has_value()) << "monitor did not see the shutdown";

  // The accounting: the service's own sums on its stop line, and per channel on ChannelStatus.
  EXPECT_NE(serve.Stderr().find("received " + std::to_string(in_file) + " accepted " +
                                std::to_string(in_file) + " rejected 0"),
            std::string::npos)
      << serve.Stderr();
  std::map<std::string, json> live_sensors, channel_status, live_channels;
  std::map<std::pair<std::string, int>, json> live_passes;
  for (const json& j : ReadJsonLines(monitor.Stdout())) {
    const std::string type = j.value("type", "");
    if (type == "pass_estimate") {
      live_passes[{j["channel_id"], j["pass_index"].get<int>()}] = j;
    } else if (type == "sensor_estimate") {
      json& s = live_sensors[j["sensor_id"]];
      if (s.is_null() || s["estimate_seq"] < j["estimate_seq"]) s = j;
    } else if (type == "channel_status") {
      channel_status[j["channel_id"]] = j;
    } else if (type == "estimate") {
      json& c = live_channels[j["channel_id"]];
      if (c.is_null() || c["estimate_seq"] < j["estimate_seq"]) c = j;
    }
  }
  for (const json& oc : off["channels"]) {
    const std::string id = oc["channel_id"];
    ASSERT_TRUE(channel_status.count(id)) << id;
    EXPECT_EQ(channel_status[id]["samples_accepted"], summary["channels"][id]["samples_sent"])
        << id;
    EXPECT_EQ(channel_status[id]["seq_gaps"], 0) << id;
  }

  // The truth: the generator's biases and each leg's CRLB, from core (not from a file the
  // commands under test wrote). With no manoeuvre split, pass k of a channel is its leg k.
  const core::SyntheticStation station = core::MakeStation(StationLiveSpec(), kStationLiveSeed);
  ASSERT_EQ(station.legs.size(), std::size_t{kStationLiveLegs});
  std::map<std::string, double> truth_rad;
  std::map<std::string, std::vector<double>> leg_crlb_rad;
  for (const core::StationLeg& leg : station.legs) {
    const core::StationSensor& s = station.sensors[static_cast<std::size_t>(leg.sensor)];
    truth_rad[s.sensor_id] = s.s_beta_rad;
    leg_crlb_rad[s.channel_ids[static_cast<std::size_t>(leg.channel)]].push_back(
        core::StationLegCrlbSigmaSBetaRad(leg));
  }

  // Passes: the offline numbers exactly, published live and held by the store.
  std::map<std::string, double> ok_info_per_rad2;
  int manoeuvre_splits = 0, ok_passes = 0, ok_beyond_4_sigma = 0;
  for (const json& oc : off["channels"]) {
    const std::string id = oc["channel_id"];
    const std::string sensor = oc["sensor_id"];
    ASSERT_EQ(oc["passes"].size(), leg_crlb_rad.at(id).size()) << id;
    for (const json& op : oc["passes"]) {
      const int k = op["pass_index"];
      SCOPED_TRACE(id + " pass " + std::to_string(k));
      ASSERT_TRUE(live_passes.count({id, k})) << "not published live";
      const json& lp = live_passes[{id, k}];
      EXPECT_EQ(lp["sensor_id"], sensor);
      EXPECT_EQ(lp["n_raw_samples"], op["n_raw_samples"]);
      EXPECT_EQ(lp["end"], op["end"]);
      EXPECT_EQ(lp["status"], op["status"]);
      EXPECT_EQ(lp["s_beta_rad"].get<double>(), op["s_beta_rad"].get<double>());
      EXPECT_EQ(lp["sigma_s_beta_rad"].get<double>(), op["sigma_s_beta_rad"].get<double>());
      manoeuvre_splits += lp["end"] == "manoeuvre";
      if (lp["status"] != "ok") continue;
      ++ok_passes;
      const double crlb_rad = leg_crlb_rad.at(id).at(static_cast<std::size_t>(k));
      ok_info_per_rad2[sensor] += 1.0 / (crlb_rad * crlb_rad);
      const double z = (lp["s_beta_rad"].get<double>() - truth_rad.at(sensor)) /
                       lp["sigma_s_beta_rad"].get<double>();
      if (std::abs(z) > 4.0) {
        ++ok_beyond_4_sigma;
        ADD_FAILURE() << "ok pass at z " << z << " seed " << kStationLiveSeed;
      }
    }
  }
  EXPECT_EQ(live_passes.size(), std::size_t{kStationLiveLegs}) << "one record per pass";

  // Channels: no `ok` one beyond 4 sigma, offline (the channel's passes combined) nor live (its
  // latest window estimate on BiasEstimates: another estimate, not compared with offline's).
  int ok_channels_offline = 0, ok_channels_live = 0;
  for (const json& oc : off["channels"]) {
    const std::string id = oc["channel_id"];
    const double truth = truth_rad.at(oc["sensor_id"].get<std::string>());
    if (oc["status"] == "ok") {
      ++ok_channels_offline;
      EXPECT_LT(std::abs(oc["s_beta_rad"].get<double>() - truth),
                4.0 * oc["sigma_s_beta_rad"].get<double>())
          << id << " offline, seed " << kStationLiveSeed;
    }
    ASSERT_TRUE(live_channels.count(id)) << id << ": no live channel estimate";
    const json& lc = live_channels[id];
    if (lc["status"] == "ok") {
      ++ok_channels_live;
      EXPECT_LT(std::abs(lc["s_beta_rad"].get<double>() - truth),
                4.0 * lc["sigma_s_beta_rad"].get<double>())
          << id << " live, seed " << kStationLiveSeed;
    }
  }
  EXPECT_GT(ok_channels_offline, 0);
  EXPECT_GT(ok_channels_live, 0);
  EXPECT_EQ(manoeuvre_splits, 0);
  EXPECT_EQ(ok_beyond_4_sigma, 0);
  EXPECT_GE(ok_passes, 60) << "of " << kStationLiveLegs;

  // Sensors: the offline combination exactly, and every one ok within 4 sigma of the truth at
  // <= 1.1x the combined CRLB of its ok legs.
  double worst_z = 0.0, worst_ratio = 0.0;
  for (const json& os : off["sensors"]) {
    const std::string id = os["sensor_id"];
    SCOPED_TRACE(id);
    ASSERT_TRUE(live_sensors.count(id)) << "no live sensor estimate";
    const json& ls = live_sensors[id];
    EXPECT_EQ(ls["status"], os["status"]);
    EXPECT_EQ(ls["passes_seen"], os["passes_seen"]);
    EXPECT_EQ(ls["passes_used"], os["passes_used"]);
    EXPECT_EQ(ls["s_beta_rad"].get<double>(), os["s_beta_rad"].get<double>());
    EXPECT_EQ(ls["sigma_s_beta_rad"].get<double>(), os["sigma_s_beta_rad"].get<double>());
    EXPECT_EQ(ls["consistency_chi2"], os["consistency"]["chi2"]);
    EXPECT_EQ(ls["status"], "ok") << "seed " << kStationLiveSeed;
    const double sigma_rad = ls["sigma_s_beta_rad"].get<double>();
    const double z = (ls["s_beta_rad"].get<double>() - truth_rad.at(id)) / sigma_rad;
    EXPECT_LT(std::abs(z), 4.0) << "seed " << kStationLiveSeed;
    const double ratio = sigma_rad * std::sqrt(ok_info_per_rad2[id]);
    EXPECT_LE(ratio, 1.1) << "sigma / combined CRLB of the ok legs, seed " << kStationLiveSeed;
    worst_z = std::max(worst_z, std::abs(z));
    worst_ratio = std::max(worst_ratio, ratio);

    // The store holds every pass of the sensor with the published numbers, and its latest state.
    std::string history_out = dir + "/history_";
    history_out += id;
    Child history({kExe, "history", "--sensor", id, "--store", store_dir, "--json"},
                  history_out + ".out", history_out + ".err");
    ASSERT_EQ(history.Wait(seconds(30)), 0) << history.Stderr();
    const json h = testing::ParseOrEmpty(history.Stdout());
    ASSERT_TRUE(h.contains("passes")) << history.Stdout();
    EXPECT_EQ(h["passes"].size(), ls["passes_seen"].get<std::size_t>());
    for (const json& sp : h["passes"]) {
      const std::pair<std::string, int> key = {sp["channel_id"], sp["pass_index"].get<int>()};
      ASSERT_TRUE(live_passes.count(key)) << key.first << " pass " << key.second;
      EXPECT_EQ(sp["status"], live_passes[key]["status"]);
      EXPECT_EQ(sp["s_beta_rad"], live_passes[key]["s_beta_rad"]);
    }
    EXPECT_EQ(h["latest"]["s_beta_rad"].get<double>(), os["s_beta_rad"].get<double>());
    EXPECT_EQ(h["latest"]["status"], os["status"]);
  }
  std::printf(
      "station live: %llu samples, %d of %d passes ok, sensors within %.2f sigma of the truth at "
      "<= %.3f x the CRLB of their ok legs, all as offline\n",
      static_cast<unsigned long long>(in_file), ok_passes, kStationLiveLegs, worst_z, worst_ratio);
  std::filesystem::remove(csv);  // 13 MB; the rest of the folder stays for a look after a failure
}

}  // namespace
}  // namespace goniobias::service
