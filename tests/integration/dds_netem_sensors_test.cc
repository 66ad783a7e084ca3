// The RELIABLE sensor and pass topics across a lossy, reordering, duplicating network with jitter
// (integration/netns_lab.h, integration/udp_impairer.h, as DdsNetem): a station of six sensors
// with six channels each and two passes per channel (`goniobias example --station-scale`) is
// replayed as fast as possible into `serve` inside the service's namespace; one monitor beside the
// service receives SensorBiasEstimates and PassBiasEstimates over its own host, another in a
// namespace of its own receives them over a link impaired both ways (5 % loss, 25 +- 50 ms,
// 1 % duplicated, 10 % sent at once ahead of the delayed ones, out of either host).
//
// What must arrive, and why it can be known exactly: a sensor's estimate_seq counts from 1 with
// one sample per finished pass (a fresh service, no store), a channel's pass_index from 0, and the
// station's design fixes the passes (every leg is a pass: the 600 s gap splits two legs of a
// channel, nothing within one). So each sensor publishes estimate_seq 1..kNetemSensorsPasses and
// each channel pass_index 0..kNetemSensorsPassesPerChannel-1, and both monitors must receive each
// exactly once; every sample the far monitor receives equals the near one's of the same key (the
// same published sample), so its last estimate of each sensor is the near side's.
//
// The bursts are what a RELIABLE writer must keep for repair: at the drain every channel's open
// pass closes at once, so each sensor publishes six estimates within a millisecond, while the
// link needs 50 ms heartbeats and 25 +- 50 ms each way to repair a lost datagram.
//
// Needs root; skipped with the reason where the lab, or both netem and NFQUEUE, are missing.
// Fixed seeds (station, impairer draws); which datagrams are lost still depends on timing, so the
// assertions are identities that hold for any loss.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "integration/netns_lab.h"
#include "integration/process_util.h"
#include "integration/udp_impairer.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;
using testing::ImpairedLink;
using testing::LinkCounts;
using testing::LinkImpairment;
using testing::NetnsLab;

using testing::kDiscoveryServer;
using testing::kExe;

constexpr int kNetemSensors = 6;
constexpr int kNetemSensorsChannels = 6;  // per sensor
constexpr int kNetemSensorsPassesPerChannel = 2;
constexpr int kNetemSensorsPasses = kNetemSensorsChannels * kNetemSensorsPassesPerChannel;

// What one monitor printed: each record by its key, with how often it came.
struct NetemSensorsSeen {
  std::map<std::pair<std::string, std::uint64_t>, json> sensors;  // (sensor_id, estimate_seq)
  std::map<std::pair<std::string, std::uint64_t>, json> passes;   // (channel_id, pass_index)
  std::map<std::pair<std::string, std::uint64_t>, int> sensor_count, pass_count;  // how often
};

NetemSensorsSeen NetemSensorsRead(const Child& monitor) {
  NetemSensorsSeen s;
  for (json& j : testing::ReadJsonLines(monitor.Stdout())) {
    const std::string type = j.value("type", "");
    if (type == "sensor_estimate") {
      const auto key = std::make_pair(j.at("sensor_id").get<std::string>(),
                                      j.at("estimate_seq").get<std::uint64_t>());
      ++s.sensor_count[key];
      s.sensors[key] = std::move(j);
    } else if (type == "pass_estimate") {
      const auto key = std::make_pair(j.at("channel_id").get<std::string>(),
                                      j.at("pass_index").get<std::uint64_t>());
      ++s.pass_count[key];
      s.passes[key] = std::move(j);
    }
  }
  return s;
}

using NetemSensorsCounts = std::map<std::pair<std::string, std::uint64_t>, int>;

// 1 when `key` came exactly once, else 0 after a failure naming it.
int NetemSensorsWrongUnlessOnce(const NetemSensorsCounts& counts,
                                const std::pair<std::string, std::uint64_t>& key,
                                const std::string& side, const char* what) {
  const auto it = counts.find(key);
  const int n = it == counts.end() ? 0 : it->second;
  if (n == 1) return 0;
  ADD_FAILURE() << side << ": " << key.first << " " << what << " " << key.second << " received "
                << n << " times";
  return 1;
}

// Every sensor's estimate_seq 1..kNetemSensorsPasses and every channel's passes, each once;
// returns how many were missing or came twice.
int NetemSensorsCheckComplete(const NetemSensorsSeen& s, const std::string& side) {
  int wrong = 0;
  for (int k = 0; k < kNetemSensors; ++k) {
    char sensor[8];
    std::snprintf(sensor, sizeof sensor, "S%03d", k);
    for (std::uint64_t seq = 1; seq <= kNetemSensorsPasses; ++seq) {
      wrong += NetemSensorsWrongUnlessOnce(s.sensor_count, {sensor, seq}, side, "estimate_seq");
    }
    for (int c = 1; c <= kNetemSensorsChannels; ++c) {
      const std::string channel = std::string(sensor) + "/T" + std::to_string(c);
      for (std::uint64_t p = 0; p < kNetemSensorsPassesPerChannel; ++p) {
        wrong += NetemSensorsWrongUnlessOnce(s.pass_count, {channel, p}, side, "pass_index");
      }
    }
  }
  // Nothing beyond the design (a leg split in two, a sensor or channel not in the station).
  EXPECT_EQ(s.sensor_count.size(), static_cast<std::size_t>(kNetemSensors * kNetemSensorsPasses))
      << side;
  EXPECT_EQ(s.pass_count.size(), static_cast<std::size_t>(kNetemSensors * kNetemSensorsPasses))
      << side;
  return wrong;
}

TEST(DdsNetemSensors, EverySensorAndPassEstimateCrossesTheLossyLinkOnceWithTheNearSidesNumbers) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root for ip netns and tc (CAP_NET_ADMIN)";
  if (!std::filesystem::exists(testing::kIp)) GTEST_SKIP() << testing::kIp << " not found";
  if (!std::filesystem::exists(kDiscoveryServer)) {
    GTEST_SKIP() << kDiscoveryServer << " not found (fastdds-tools)";
  }
  const std::string dir = testing::TempDir("netem_sensors");
  const int domain = testing::TestDomain(7);
  const NetnsLab lab({"ds", "svc", "mon"}, dir);
  if (!lab.ok()) GTEST_SKIP() << "network namespaces not available here: " << lab.error();
  // Both directions: data and heartbeats out of the service, acknowledgments out of the monitor.
  const ImpairedLink out_of_service(lab, "svc", "mon", 0, LinkImpairment{.seed = 20261227});
  if (!out_of_service.ok()) {
    GTEST_SKIP() << "no way to impair a link here: " << out_of_service.error();
  }
  const ImpairedLink out_of_monitor(lab, "mon", "svc", 1, LinkImpairment{.seed = 20261228});
  ASSERT_TRUE(out_of_monitor.ok()) << out_of_monitor.error();

  // Legs of 3-5 min at 10 Hz, one per slot of 0.5 day / 12 (an hour): the 600 s gap splits them.
  Child example({kExe, "example", "-o", dir + "/station.csv", "--station-scale", "--sensors",
                 std::to_string(kNetemSensors), "--channels-per-sensor",
                 std::to_string(kNetemSensorsChannels), "--passes-per-sensor",
                 std::to_string(kNetemSensorsPasses), "--days", "0.5", "--seed", "7"},
                dir + "/example.out", dir + "/example.err");
  ASSERT_EQ(example.Wait(seconds(60)).value_or(-1), 0) << example.Stderr();
  {
    std::ofstream cfg(dir + "/config.json");
    cfg << R"({"passes": {"enabled": true, "gap_s": 600}, "pool": {"workers": 2}})";
  }

  const std::vector<std::string> env = {"ROS_DISCOVERY_SERVER=" + lab.addr("ds") + ":11811"};
  Child discovery(
      lab.Exec("ds", {}, {kDiscoveryServer, "-i", "0", "-l", lab.addr("ds"), "-p", "11811"}),
      dir + "/ds.out", dir + "/ds.err");
  ASSERT_TRUE(discovery.started());
  Child serve(
      lab.Exec("svc", env,
               {kExe, "serve", "--config", dir + "/config.json", "--domain", std::to_string(domain),
                "--profile", "goniobias_udp", "--status-period-ms", "300", "--log-level", "info"}),
      dir + "/serve.out", dir + "/serve.err");
  const auto monitor_args = [&](const std::string& host) {
    return lab.Exec(
        host, env,
        {kExe, "monitor", "--domain", std::to_string(domain), "--profile", "goniobias_udp",
         "--json", "--status", "--sensors", "--until-shutdown", "--duration-s", "90"});
  };
  Child near(monitor_args("svc"), dir + "/near.out", dir + "/near.err");
  Child far(monitor_args("mon"), dir + "/far.out", dir + "/far.err");
  // Both monitors matched before the first pass closes: the replay waits for the service only.
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        return far.Stdout().find("\"service_status\"") != std::string::npos &&
               near.Stdout().find("\"service_status\"") != std::string::npos;
      },
      seconds(30)))
      << far.Stderr() << near.Stderr();
  // Paced (the file's 11.8 h in about 3 s): unpaced, the best-effort input lost a few
  // hundred of its 3,436 messages on the service's own host.
  Child replay(lab.Exec("svc", env,
                        {kExe, "replay", "--input", dir + "/station.csv", "--domain",
                         std::to_string(domain), "--profile", "goniobias_udp", "--speed", "15000",
                         "--batch", "50", "--wait-match-s", "30"}),
               dir + "/replay.out", dir + "/replay.err");
  ASSERT_EQ(replay.Wait(seconds(60)).value_or(-1), 0) << replay.Stderr();
  // Every sample that reached the service is in the pool before the drain: samples_received
  // unchanged over two status periods after the replay ended. Then the drain closes every
  // channel's second pass (a lost input message costs samples, never a pass: 50 samples are 5 s of
  // a leg, the gap is 600 s).
  const auto received = [&] {
    std::vector<std::uint64_t> r;
    for (const json& j : testing::ReadJsonLines(near.Stdout())) {
      if (j.value("type", "") == "service_status") r.push_back(j.value("samples_received", 0ull));
    }
    return r;
  };
  const std::size_t statuses_at_end = received().size();
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        const std::vector<std::uint64_t> r = received();
        return r.size() >= statuses_at_end + 3 && r.back() > 0 && r.back() == r[r.size() - 2] &&
               r.back() == r[r.size() - 3];
      },
      seconds(30)))
      << "the service's samples_received did not settle";
  serve.Signal(SIGTERM);
  ASSERT_EQ(serve.Wait(seconds(20)).value_or(-1), 0) << serve.Stderr();
  ASSERT_TRUE(near.Wait(seconds(30)).has_value()) << "the near monitor did not see the shutdown";
  ASSERT_TRUE(far.Wait(seconds(30)).has_value()) << "the far monitor did not see the shutdown";
  const LinkCounts to_far = out_of_service.Counts(), to_service = out_of_monitor.Counts();
  discovery.Signal(SIGINT);  // the server stops on SIGINT only (docs/deploy.md)
  EXPECT_TRUE(discovery.Wait(seconds(10)).has_value());

  const NetemSensorsSeen near_seen = NetemSensorsRead(near), far_seen = NetemSensorsRead(far);
  const int near_wrong = NetemSensorsCheckComplete(near_seen, "near monitor");
  const int far_wrong = NetemSensorsCheckComplete(far_seen, "far monitor");
  // The same samples: each far record is the near one of its key, field for field.
  for (const auto& [key, j] : far_seen.sensors) {
    const auto it = near_seen.sensors.find(key);
    if (it != near_seen.sensors.end()) {
      EXPECT_EQ(j, it->second) << key.first << " " << key.second;
    }
  }
  for (const auto& [key, j] : far_seen.passes) {
    const auto it = near_seen.passes.find(key);
    if (it != near_seen.passes.end()) {
      EXPECT_EQ(j, it->second) << key.first << " " << key.second;
    }
  }
  for (int k = 0; k < kNetemSensors; ++k) {
    char sensor[8];
    std::snprintf(sensor, sizeof sensor, "S%03d", k);
    const auto last = std::make_pair(std::string(sensor), std::uint64_t{kNetemSensorsPasses});
    ASSERT_TRUE(far_seen.sensors.count(last) && near_seen.sensors.count(last)) << sensor;
    EXPECT_EQ(far_seen.sensors.at(last), near_seen.sensors.at(last)) << sensor;
  }
  EXPECT_GT(to_far.dropped, 0u);
  EXPECT_GT(to_service.dropped, 0u);
  std::printf(
      "[ info ] impairment: %s\n"
      "[ info ] out of the service: %llu datagrams, %llu dropped, %llu duplicated, %llu "
      "overtaken; out of the far monitor: %llu datagrams, %llu dropped\n"
      "[ info ] %zu sensor and %zu pass estimates near, %zu and %zu far; %d missing or repeated "
      "near, %d far\n",
      out_of_service.how().c_str(), static_cast<unsigned long long>(to_far.queued),
      static_cast<unsigned long long>(to_far.dropped),
      static_cast<unsigned long long>(to_far.duplicated),
      static_cast<unsigned long long>(to_far.overtaken),
      static_cast<unsigned long long>(to_service.queued),
      static_cast<unsigned long long>(to_service.dropped), near_seen.sensors.size(),
      near_seen.passes.size(), far_seen.sensors.size(), far_seen.passes.size(), near_wrong,
      far_wrong);
}

}  // namespace
}  // namespace goniobias::service
