// Several service instances on one DDS domain: k-of-n sharding (default, SHARED ownership) and a
// hot-standby pair with EXCLUSIVE ownership turned on explicitly. Real processes, loopback UDP, a
// test-only domain per test; waits are on conditions (child exit, records seen by a monitor) with
// generous deadlines.
//
// Attribution: BiasEstimate has no publisher field. The monitor tags every record with the GUID
// prefix of the participant that wrote it (from the sample's publication handle); an instance's
// ServiceStatus carries the same prefix and names the instance, so prefix -> service name.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <string>

#include "integration/process_util.h"
#include "shard/shard_filter.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;
using testing::ReadJsonLines;

using testing::kExe;

bool HasNumbers(const std::string& status) {
  return status == "ok" || status == "weak_geometry" || status == "non_planar" ||
         status == "segmented" || status == "model_sensitive";
}

// The number after `key ` in the serve's final log line ("... received 123 ...").
std::uint64_t LogNumber(const std::string& log, const std::string& key) {
  std::smatch m;
  const std::regex re("stopped after drain.* " + key + " ([0-9]+)");
  if (!std::regex_search(log, m, re)) return 0;
  return std::stoull(m[1].str());
}

std::map<std::string, std::string> PublisherNames(const std::vector<json>& lines) {
  std::map<std::string, std::string> names;
  for (const json& j : lines) {
    if (j.at("type") == "service_status") names[j.at("publisher")] = j.at("service_name");
  }
  return names;
}

// Three shards (k = 0, 1, 2 of 3) and one unsharded reference instance receive the same 300
// channels. Every channel is estimated by exactly one shard, the one ShardOfChannel names; the
// shards' channels together are the reference's; fed the same samples, a shard's final estimate
// is the reference's to the last bit (the estimator is deterministic). Other shards' samples are
// counted, not refused, and create no channel state.
TEST(DdsCluster, ThreeShardsEstimateEveryChannelOnceAndAgreeWithOneInstance) {
  const int domain = testing::TestDomain(5);
  const std::string dir = testing::TempDir("shards");
  constexpr int kChannels = 300;
  constexpr std::uint32_t kShards = 3;
  {
    std::ofstream o(dir + "/reference.json");
    o << R"({"dds": {"service_name": "reference", "topics": {"estimates": "RefBiasEstimates",
             "channel_status": "RefChannelStatus", "service_status": "RefServiceStatus"}}})";
  }
  auto serve_args = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = {kExe,
                                  "serve",
                                  "--domain",
                                  std::to_string(domain),
                                  "--workers",
                                  "1",
                                  "--max-channels",
                                  "400",
                                  "--estimate-period-ms",
                                  "500",
                                  "--status-period-ms",
                                  "300",
                                  "--log-level",
                                  "info"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  std::vector<std::unique_ptr<Child>> shards;
  for (std::uint32_t k = 0; k < kShards; ++k) {
    shards.push_back(std::make_unique<Child>(
        serve_args({"--shard-index", std::to_string(k), "--shard-count", std::to_string(kShards)}),
        dir + "/shard" + std::to_string(k) + ".out", dir + "/shard" + std::to_string(k) + ".err"));
    ASSERT_TRUE(shards.back()->started());
  }
  Child reference(serve_args({"--config", dir + "/reference.json"}), dir + "/ref.out",
                  dir + "/ref.err");
  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
                 "--until-shutdown", "--shutdowns", "3", "--duration-s", "120"},
                dir + "/monitor.out", dir + "/monitor.err");
  Child ref_monitor(
      {kExe, "monitor", "--domain", std::to_string(domain), "--json", "--until-shutdown",
       "--estimates-topic", "RefBiasEstimates", "--channel-status-topic", "RefChannelStatus",
       "--service-status-topic", "RefServiceStatus", "--duration-s", "120"},
      dir + "/ref_monitor.out", dir + "/ref_monitor.err");
  // 20 Hz for 6 s = 120 samples per channel in batches of 10; sent once all four services match.
  Child sim({kExe,
             "simulate",
             "--domain",
             std::to_string(domain),
             "--channels",
             std::to_string(kChannels),
             "--rate-hz",
             "20",
             "--duration-s",
             "6",
             "--batch",
             "10",
             "--seed",
             "20261215",
             "--wait-readers",
             "4",
             "--wait-match-s",
             "30",
             "--truth-out",
             dir + "/truth.json",
             "--no-truth-stdout"},
            dir + "/sim.out", dir + "/sim.err");
  const auto sim_rc = sim.Wait(seconds(90));
  ASSERT_TRUE(sim_rc.has_value()) << "simulate did not finish";
  ASSERT_EQ(*sim_rc, 0) << sim.Stderr();
  for (auto& s : shards) s->Signal(SIGTERM);
  reference.Signal(SIGTERM);
  for (auto& s : shards) {
    const auto rc = s->Wait(seconds(15));
    ASSERT_TRUE(rc.has_value());
    EXPECT_EQ(*rc, 0) << s->Stderr();
  }
  ASSERT_EQ(reference.Wait(seconds(15)).value_or(-1), 0) << reference.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value()) << "monitor did not see 3 shutdowns";
  ASSERT_TRUE(ref_monitor.Wait(seconds(30)).has_value());

  const json truth = json::parse(Child::Slurp(dir + "/truth.json"));
  const std::vector<json> lines = ReadJsonLines(monitor.Stdout());
  const auto names = PublisherNames(lines);
  std::map<std::string, std::set<std::string>> publishers_of;  // channel -> instances
  std::map<std::string, json> final_estimate, final_service;
  for (const json& j : lines) {
    if (j.at("type") == "estimate") {
      const std::string id = j.at("channel_id");
      publishers_of[id].insert(names.count(j.at("publisher")) ? names.at(j.at("publisher"))
                                                              : std::string("unknown"));
      final_estimate[id] = j;
    } else if (j.at("type") == "service_status") {
      final_service[j.at("service_name")] = j;
    }
  }
  std::map<std::string, json> ref_final;
  for (const json& j : ReadJsonLines(ref_monitor.Stdout())) {
    if (j.at("type") == "estimate") ref_final[j.at("channel_id")] = j;
  }

  // Exactly one instance per channel, the one the stable hash names; every channel covered.
  std::map<std::uint32_t, int> expected_per_shard;
  int wrong_owner = 0;
  for (const auto& [id, t] : truth.at("channels").items()) {
    const std::uint32_t k = ShardOfChannel(id, kShards);
    ++expected_per_shard[k];
    ASSERT_TRUE(publishers_of.count(id)) << id << " was estimated by no shard";
    const std::string want = "goniobias-" + std::to_string(k) + "-of-3";
    EXPECT_EQ(publishers_of[id], std::set<std::string>{want}) << id;
    if (publishers_of[id] != std::set<std::string>{want}) ++wrong_owner;
  }
  EXPECT_EQ(publishers_of.size(), static_cast<std::size_t>(kChannels));
  EXPECT_EQ(ref_final.size(), static_cast<std::size_t>(kChannels));
  for (const auto& [id, e] : ref_final) EXPECT_TRUE(final_estimate.count(id)) << id;

  // No state for other shards' channels: each shard's channel count is its share, exactly.
  std::uint64_t ref_received = LogNumber(reference.Stderr(), "received");
  EXPECT_EQ(ref_received,
            LogNumber(reference.Stderr(), "accepted") + LogNumber(reference.Stderr(), "rejected"));
  std::uint64_t sum_received = 0;
  for (std::uint32_t k = 0; k < kShards; ++k) {
    const std::string name = "goniobias-" + std::to_string(k) + "-of-3";
    ASSERT_TRUE(final_service.count(name)) << name;
    EXPECT_TRUE(final_service[name].at("shutting_down").get<bool>());
    EXPECT_EQ(final_service[name].at("channels_active").get<int>(), expected_per_shard[k]) << name;
    EXPECT_EQ(final_service[name].at("samples_rejected").get<int>(), 0) << name;
    const std::string log = shards[k]->Stderr();
    const std::uint64_t received = LogNumber(log, "received");
    const std::uint64_t other = LogNumber(log, "other_shard");
    // The accounting identity per instance, on its stop line: another shard's samples are not
    // received by this one (they are counted apart, as other_shard).
    EXPECT_EQ(received, LogNumber(log, "accepted") + LogNumber(log, "rejected")) << name;
    sum_received += received;
    EXPECT_GT(other, 0u) << name;
    // What DDS delivered to this instance is split into own + other shards' samples. Each
    // instance is a separate best-effort reader: allow 1 % difference from the reference's input.
    EXPECT_NEAR(static_cast<double>(received + other), static_cast<double>(ref_received),
                0.01 * static_cast<double>(ref_received))
        << name;
    std::printf("[ info ] %s: %d channels, received %llu, other shard %llu\n", name.c_str(),
                expected_per_shard[k], static_cast<unsigned long long>(received),
                static_cast<unsigned long long>(other));
  }
  EXPECT_NEAR(static_cast<double>(sum_received), static_cast<double>(ref_received),
              0.01 * static_cast<double>(ref_received));

  // The union equals the single instance: same numbers wherever both saw the same samples.
  int same_input = 0, outside = 0;
  double max_diff = 0;
  for (const auto& [id, r] : ref_final) {
    if (!final_estimate.count(id)) continue;
    const json& e = final_estimate[id];
    if (e.at("t_ns") == r.at("t_ns") && e.at("t_first_ns") == r.at("t_first_ns") &&
        e.at("n_samples_window") == r.at("n_samples_window")) {
      ++same_input;
      EXPECT_EQ(e.at("status"), r.at("status")) << id;
      const double d =
          std::abs(e.at("s_beta_rad").get<double>() - r.at("s_beta_rad").get<double>());
      max_diff = std::max(max_diff, d);
      EXPECT_LE(d, 1e-12) << id;
      EXPECT_LE(
          std::abs(e.at("sigma_s_beta_rad").get<double>() - r.at("sigma_s_beta_rad").get<double>()),
          1e-12)
          << id;
    }
    const std::string status = e.at("status");
    if (HasNumbers(status)) {
      const double z = (e.at("s_beta_rad").get<double>() -
                        truth.at("channels").at(id).at("s_beta_rad").get<double>()) /
                       e.at("sigma_s_beta_rad").get<double>();
      if (std::abs(z) > 4.0) ++outside;
    }
  }
  EXPECT_GE(same_input, kChannels * 95 / 100) << "inputs differ on too many channels";
  EXPECT_LE(outside, 1);
  std::printf(
      "[ info ] %d channels, wrong owner %d, same input as the reference %d, max |dS| %.3g "
      "rad, beyond 4 sigma %d\n",
      kChannels, wrong_owner, same_input, max_diff, outside);
}

struct Seen {
  std::vector<json> lines;
  std::map<std::string, std::string> names;
};

Seen Read(const Child& monitor) {
  Seen s;
  s.lines = ReadJsonLines(monitor.Stdout());
  s.names = PublisherNames(s.lines);
  return s;
}

// A standby pair of one shard: primary (strength 20) and standby (strength 10), EXCLUSIVE
// ownership, 1 s lease. kill -9 of the primary: every channel's estimates continue from the
// standby within the lease + 1 s. The primary restarts with an empty window and holds its
// estimates back until the window is full (--warmup-ms), then takes every channel over once,
// with a full window; the consumer (monitor, t_ns order) sees no duplicate and no backwards
// estimate. A second monitor (--unordered) records what DDS itself delivered, for the report.
TEST(DdsCluster, StandbyTakesOverWithinTheLeaseAndRestartedPrimaryTakesBackInOrder) {
  const int domain = testing::TestDomain(6);
  const std::string dir = testing::TempDir("standby");
  constexpr int kChannels = 50;
  constexpr double kLeaseS = 1.0;
  {
    std::ofstream o(dir + "/pair.json");
    o << R"({"estimator": {"window_samples": 64, "recompute_every_samples": 8,
             "estimate_period_ms": 200}, "pool": {"workers": 1},
             "ownership": {"exclusive": true, "liveliness_lease_ms": 1000, "warmup_ms": 600000},
             "status": {"period_ms": 300}})";
  }
  auto serve_args = [&](const std::string& name, int strength) {
    return std::vector<std::string>{kExe,
                                    "serve",
                                    "--config",
                                    dir + "/pair.json",
                                    "--domain",
                                    std::to_string(domain),
                                    "--service-name",
                                    name,
                                    "--ownership-strength",
                                    std::to_string(strength)};
  };
  auto primary = std::make_unique<Child>(serve_args("primary", 20), dir + "/primary.out",
                                         dir + "/primary.err");
  Child standby(serve_args("standby", 10), dir + "/standby.out", dir + "/standby.err");
  Child monitor(
      {kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
       "--until-shutdown", "--shutdowns", "2", "--duration-s", "120", "--exclusive-ownership"},
      dir + "/monitor.out", dir + "/monitor.err");
  Child raw(
      {kExe, "monitor", "--domain", std::to_string(domain), "--json", "--unordered",
       "--until-shutdown", "--shutdowns", "2", "--duration-s", "120", "--exclusive-ownership"},
      dir + "/raw.out", dir + "/raw.err");
  Child sim({kExe, "simulate", "--domain", std::to_string(domain), "--channels",
             std::to_string(kChannels), "--rate-hz", "20", "--duration-s", "20", "--seed", "606",
             "--wait-readers", "2", "--wait-match-s", "30", "--truth-out", dir + "/truth.json",
             "--no-truth-stdout"},
            dir + "/sim.out", dir + "/sim.err");

  // Phase 1: the primary owns every channel with a full window.
  std::string old_primary;
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        const Seen s = Read(monitor);
        std::set<std::string> full;
        for (const json& j : s.lines) {
          if (j.at("type") != "estimate" || !s.names.count(j.at("publisher"))) continue;
          if (s.names.at(j.at("publisher")) == "primary" && j.at("n_samples_window") == 64) {
            full.insert(j.at("channel_id"));
            old_primary = j.at("publisher");
          }
        }
        return full.size() == kChannels;
      },
      seconds(40)))
      << "the primary never owned every channel";
  const std::int64_t kill_ns = testing::WallNs();
  primary->Signal(SIGKILL);
  ASSERT_TRUE(primary->Wait(seconds(5)).has_value());

  // Phase 2: the standby continues every channel.
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        const Seen s = Read(monitor);
        std::set<std::string> cont;
        for (const json& j : s.lines) {
          if (j.at("type") == "estimate" && j.at("published_t_ns").get<std::int64_t>() > kill_ns &&
              s.names.count(j.at("publisher")) && s.names.at(j.at("publisher")) == "standby") {
            cont.insert(j.at("channel_id"));
          }
        }
        return cont.size() == kChannels;
      },
      seconds(15)))
      << "the standby did not take every channel over";
  const std::int64_t restart_ns = testing::WallNs();
  primary = std::make_unique<Child>(serve_args("primary", 20), dir + "/primary2.out",
                                    dir + "/primary2.err");

  // Phase 3: the restarted primary (a new participant) takes every channel back.
  ASSERT_TRUE(testing::WaitUntil(
      [&] {
        const Seen s = Read(monitor);
        std::map<std::string, std::string> latest;
        for (const json& j : s.lines) {
          if (j.at("type") == "estimate") latest[j.at("channel_id")] = j.at("publisher");
        }
        int back = 0;
        for (const auto& [id, p] : latest) {
          if (p != old_primary && s.names.count(p) && s.names.at(p) == "primary") ++back;
        }
        return back == kChannels;
      },
      seconds(30)))
      << "the restarted primary did not take every channel back";
  ASSERT_EQ(sim.Wait(seconds(60)).value_or(-1), 0) << sim.Stderr();
  primary->Signal(SIGTERM);
  standby.Signal(SIGTERM);
  EXPECT_EQ(primary->Wait(seconds(15)).value_or(-1), 0) << primary->Stderr();
  EXPECT_EQ(standby.Wait(seconds(15)).value_or(-1), 0) << standby.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value());
  ASSERT_TRUE(raw.Wait(seconds(30)).has_value());

  const json truth = json::parse(Child::Slurp(dir + "/truth.json"));
  const Seen s = Read(monitor);
  std::map<std::string, std::vector<json>> stream;
  for (const json& j : s.lines) {
    if (j.at("type") == "estimate") stream[j.at("channel_id")].push_back(j);
  }
  ASSERT_EQ(stream.size(), static_cast<std::size_t>(kChannels));
  double worst_failover_s = 0, worst_takeover_s = 0, max_jump_sigma = 0, max_step_sigma = 0;
  int not_in_order = 0, flaps = 0, outside = 0;
  for (const auto& [id, v] : stream) {
    // What the consumer sees: t_ns strictly increasing (no duplicate, nothing backwards).
    for (std::size_t i = 1; i < v.size(); ++i) {
      if (v[i].at("t_ns").get<std::int64_t>() <= v[i - 1].at("t_ns").get<std::int64_t>()) {
        ++not_in_order;
      }
    }
    // Fail-over: first estimate published after the kill.
    for (const json& j : v) {
      const auto pub = j.at("published_t_ns").get<std::int64_t>();
      if (pub > kill_ns) {
        worst_failover_s = std::max(worst_failover_s, static_cast<double>(pub - kill_ns) * 1e-9);
        break;
      }
    }
    // Take-over: after the restart, exactly one switch (standby -> new primary), with a full
    // window on the new owner's first estimate.
    std::string prev;
    int switches = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const auto pub = v[i].at("published_t_ns").get<std::int64_t>();
      const std::string p = v[i].at("publisher");
      if (i > 0 && v[i - 1].at("publisher") == p && v[i - 1].at("sigma_s_beta_rad") > 0.0) {
        max_step_sigma =
            std::max(max_step_sigma, std::abs(v[i].at("s_beta_rad").get<double>() -
                                              v[i - 1].at("s_beta_rad").get<double>()) /
                                         v[i - 1].at("sigma_s_beta_rad").get<double>());
      }
      if (pub <= restart_ns) {
        prev = p;
        continue;
      }
      if (p != prev && !prev.empty()) {
        ++switches;
        if (s.names.count(p) && s.names.at(p) == "primary") {
          worst_takeover_s =
              std::max(worst_takeover_s, static_cast<double>(pub - restart_ns) * 1e-9);
          EXPECT_EQ(v[i].at("n_samples_window"), 64)
              << id << ": took over before its window was full";
          if (i > 0 && v[i - 1].at("sigma_s_beta_rad") > 0.0) {
            max_jump_sigma =
                std::max(max_jump_sigma, std::abs(v[i].at("s_beta_rad").get<double>() -
                                                  v[i - 1].at("s_beta_rad").get<double>()) /
                                             v[i - 1].at("sigma_s_beta_rad").get<double>());
          }
        }
      }
      prev = p;
    }
    if (switches != 1) ++flaps;
    const json& last = v.back();
    EXPECT_NE(last.at("publisher"), old_primary) << id;
    if (HasNumbers(last.at("status"))) {
      const double z = (last.at("s_beta_rad").get<double>() -
                        truth.at("channels").at(id).at("s_beta_rad").get<double>()) /
                       last.at("sigma_s_beta_rad").get<double>();
      if (std::abs(z) > 4.0) ++outside;
    }
  }
  EXPECT_EQ(not_in_order, 0);
  EXPECT_EQ(flaps, 0) << "channels whose owner changed more than once after the restart";
  EXPECT_LE(worst_failover_s, kLeaseS + 1.0);
  EXPECT_LE(outside, 1);

  // DDS's own delivery, before the consumer-side t_ns order: informational.
  int raw_backwards = 0, raw_duplicates = 0;
  std::map<std::string, std::int64_t> last_t;
  for (const json& j : ReadJsonLines(raw.Stdout())) {
    if (j.at("type") != "estimate") continue;
    const std::string id = j.at("channel_id");
    const auto t = j.at("t_ns").get<std::int64_t>();
    if (last_t.count(id)) {
      if (t < last_t[id]) ++raw_backwards;
      if (t == last_t[id]) ++raw_duplicates;
    }
    last_t[id] = std::max(last_t[id], t);
  }
  std::smatch m;
  const std::string summary = monitor.Stderr();
  const std::regex re("\"estimates_out_of_order_dropped\":([0-9]+)");
  const int dropped = std::regex_search(summary, m, re) ? std::stoi(m[1].str()) : -1;
  std::printf(
      "[ info ] %d channels: fail-over <= %.2f s after kill -9 (lease %.1f s); take-over "
      "by the restarted primary <= %.2f s after its start, full window, jump <= %.2f sigma "
      "(same-writer steps <= %.2f sigma); consumer: %d out of order, %d dropped by t_ns "
      "order; raw DDS stream: %d backwards, %d duplicate t_ns\n",
      kChannels, worst_failover_s, kLeaseS, worst_takeover_s, max_jump_sigma, max_step_sigma,
      not_in_order, dropped, raw_backwards, raw_duplicates);
}

}  // namespace
}  // namespace goniobias::service
