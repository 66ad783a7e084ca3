// The fault scenarios that poisoned a channel before the plausibility checks, live: real serve /
// simulate / monitor processes on loopback UDP. Samples stamped in the year 2100 (before, one of
// them made every later sample of its channel `time_backwards` for good, and the estimate froze
// at 2100) and finite but absurd samples (sigma 1e300 or 1e-300, alpha 1e300: every fit of the
// window failed, or an `ok` estimate 3.7 sigma off) are refused and counted exactly by reason;
// the faulty channels refuse nothing else and, like the clean ones, end `ok` within 4 sigma;
// the accounting identity holds per channel and for the service.
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "integration/process_util.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;

const std::string kExe = GONIOBIAS_EXE;

// serve + monitor + simulate on loopback: 20 channels at 25 Hz for 8 s, the first 6 with the
// given faults at 8 %; what the monitor saw of the channels and the service, and the truth. Ends
// with the service's accounting identity.
struct FaultRun {
  json truth, service;
  std::map<std::string, json> status, estimate;
};

void RunFaults(const std::string& name, const std::string& seed, const std::string& faults,
               FaultRun* out) {
  const int domain = testing::TestDomain(8);
  const std::string dir = testing::TempDir(name);
  Child serve({kExe, "serve", "--domain", std::to_string(domain), "--profile",
               "goniobias_udp_loopback", "--workers", "2", "--max-channels", "64",
               "--estimate-period-ms", "500", "--status-period-ms", "300", "--log-level", "info"},
              dir + "/serve.out", dir + "/serve.err");
  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
                 "--until-shutdown", "--duration-s", "120"},
                dir + "/monitor.out", dir + "/monitor.err");
  Child sim({kExe,
             "simulate",
             "--domain",
             std::to_string(domain),
             "--channels",
             "20",
             "--rate-hz",
             "25",
             "--duration-s",
             "8",
             "--seed",
             seed,
             "--faults",
             faults,
             "--fault-channels",
             "6",
             "--fault-rate",
             "0.08",
             "--truth-out",
             dir + "/truth.json",
             "--no-truth-stdout"},
            dir + "/sim.out", dir + "/sim.err");
  ASSERT_EQ(sim.Wait(seconds(60)).value_or(-1), 0) << sim.Stderr();
  serve.Signal(SIGINT);
  ASSERT_EQ(serve.Wait(seconds(20)).value_or(-1), 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value());
  out->truth = json::parse(Child::Slurp(dir + "/truth.json"));
  for (json& j : testing::ReadJsonLines(monitor.Stdout())) {
    const std::string type = j.at("type");
    if (type == "channel_status") out->status[j.at("channel_id")] = j;
    if (type == "estimate") out->estimate[j.at("channel_id")] = j;
    if (type == "service_status") out->service = j;
  }
  ASSERT_FALSE(out->service.is_null()) << monitor.Stderr();
  const json& service = out->service;
  const auto u64 = [](const json& j, const char* k) { return j.at(k).get<std::uint64_t>(); };
  EXPECT_EQ(u64(service, "samples_received"),
            u64(service, "samples_accepted") + u64(service, "samples_rejected"))
      << service.dump();
}

TEST(FaultsLive, FutureAndAbsurdSamplesAreRefusedByReasonAndPoisonNoChannel) {
  FaultRun run;
  RunFaults("faults_live", "91", "future,absurd", &run);
  if (HasFatalFailure()) return;
  const json& truth = run.truth;
  const std::map<std::string, json>& status = run.status;
  const std::map<std::string, json>& estimate = run.estimate;
  const auto u64 = [](const json& j, const char* k) { return j.at(k).get<std::uint64_t>(); };

  std::uint64_t future = 0, absurd_sigma = 0, absurd_alpha = 0, exact = 0;
  for (const auto& [id, t] : truth.at("channels").items()) {
    ASSERT_TRUE(status.count(id)) << id;
    const json& s = status.at(id);
    const json& r = s.at("rejected");
    std::uint64_t rejected = 0;
    for (const auto& [k, v] : r.items()) rejected += v.get<std::uint64_t>();
    EXPECT_EQ(u64(s, "samples_received"), u64(s, "samples_accepted") + rejected) << id;
    const json& inj = t.at("injected");
    future += u64(inj, "future");
    absurd_sigma += u64(inj, "absurd_sigma");
    absurd_alpha += u64(inj, "absurd_alpha");
    // Nothing else refused: the future samples did not turn the channel's later ones backwards.
    EXPECT_EQ(u64(r, "time_backwards"), 0u) << id << ": " << s.dump();
    EXPECT_EQ(rejected, u64(r, "time_in_future") + u64(r, "sigma_out_of_bounds") +
                            u64(r, "alpha_out_of_range"))
        << id << ": " << s.dump();
    if (u64(s, "samples_received") == u64(t, "samples_sent")) {  // no DDS loss: exact counts
      ++exact;
      EXPECT_EQ(u64(r, "time_in_future"), u64(inj, "future")) << id;
      EXPECT_EQ(u64(r, "sigma_out_of_bounds"), u64(inj, "absurd_sigma")) << id;
      EXPECT_EQ(u64(r, "alpha_out_of_range"), u64(inj, "absurd_alpha")) << id;
    }
    ASSERT_TRUE(estimate.count(id)) << id;
    const json& e = estimate.at(id);
    EXPECT_EQ(e.at("status"), "ok") << id << " " << e.dump();
    EXPECT_LT(e.at("t_ns").get<std::int64_t>(), 4'000'000'000'000'000'000) << id;  // not 2100
    const double z = (e.at("s_beta_rad").get<double>() - t.at("s_beta_rad").get<double>()) /
                     e.at("sigma_s_beta_rad").get<double>();
    EXPECT_LT(std::abs(z), 4.0) << id << " " << e.dump();
  }
  // The faults happened (the seed's draw), and every channel was compared exactly on a loopback.
  EXPECT_GT(future, 0u);
  EXPECT_GT(absurd_sigma, 0u);
  EXPECT_GT(absurd_alpha, 0u);
  EXPECT_GE(exact, 18u);
  std::printf("[ info ] injected: %lu future, %lu absurd sigma, %lu absurd alpha; exact on %lu\n",
              static_cast<unsigned long>(future), static_cast<unsigned long>(absurd_sigma),
              static_cast<unsigned long>(absurd_alpha), static_cast<unsigned long>(exact));
}

// Reordering, duplicates and loss upstream, live: each counted by its own counter. A swapped
// pair's late sample is seq_reordered (not a gap: it arrived) and refused out_of_order (older
// than what the window holds); a duplicate is duplicate_seq; a seq never sent is a seq gap. The
// identity received = accepted + rejected holds, and every channel ends ok within 4 sigma.
TEST(FaultsLive, ReorderedDuplicatedAndLostSamplesEachHaveTheirOwnCounter) {
  FaultRun run;
  RunFaults("faults_reorder", "92", "reorder,dup,dropout", &run);
  if (HasFatalFailure()) return;
  const json& truth = run.truth;
  const std::map<std::string, json>& status = run.status;
  const std::map<std::string, json>& estimate = run.estimate;
  const auto u64 = [](const json& j, const char* k) { return j.at(k).get<std::uint64_t>(); };

  std::uint64_t reordered = 0, duplicates = 0, dropouts = 0, exact = 0;
  for (const auto& [id, t] : truth.at("channels").items()) {
    ASSERT_TRUE(status.count(id)) << id;
    const json& s = status.at(id);
    const json& r = s.at("rejected");
    std::uint64_t rejected = 0;
    for (const auto& [k, v] : r.items()) rejected += v.get<std::uint64_t>();
    EXPECT_EQ(u64(s, "samples_received"), u64(s, "samples_accepted") + rejected) << id;
    const json& inj = t.at("injected");
    reordered += u64(inj, "reordered");
    duplicates += u64(inj, "duplicate");
    dropouts += u64(inj, "dropout");
    EXPECT_EQ(u64(r, "time_backwards"), 0u) << id << ": " << s.dump();
    EXPECT_EQ(rejected, u64(r, "out_of_order") + u64(r, "duplicate_seq")) << id << ": " << s.dump();
    if (u64(s, "samples_received") == u64(t, "samples_sent")) {  // no DDS loss: exact counts
      ++exact;
      EXPECT_EQ(u64(s, "seq_reordered"), u64(inj, "reordered")) << id << ": " << s.dump();
      EXPECT_EQ(u64(r, "out_of_order"), u64(inj, "reordered")) << id;
      EXPECT_EQ(u64(r, "duplicate_seq"), u64(inj, "duplicate")) << id;
      EXPECT_EQ(u64(s, "seq_gaps"), u64(inj, "dropout_detectable")) << id << ": " << s.dump();
    }
    ASSERT_TRUE(estimate.count(id)) << id;
    const json& e = estimate.at(id);
    EXPECT_EQ(e.at("status"), "ok") << id << " " << e.dump();
    const double z = (e.at("s_beta_rad").get<double>() - t.at("s_beta_rad").get<double>()) /
                     e.at("sigma_s_beta_rad").get<double>();
    EXPECT_LT(std::abs(z), 4.0) << id << " " << e.dump();
  }
  EXPECT_GT(reordered, 0u);
  EXPECT_GT(duplicates, 0u);
  EXPECT_GT(dropouts, 0u);
  EXPECT_GE(exact, 18u);
  std::printf("[ info ] injected: %lu reordered, %lu duplicates, %lu dropouts; exact on %lu\n",
              static_cast<unsigned long>(reordered), static_cast<unsigned long>(duplicates),
              static_cast<unsigned long>(dropouts), static_cast<unsigned long>(exact));
}

// A worker thread that stops anyway, live. No input can stop one any more (every exception of a
// channel's processing fails that channel alone), so GONIOBIAS_FAILPOINT stands in for a bug in
// the worker loop. Measured before, when a config's windows could not be allocated: both workers
// stopped with /healthz 200, no log line and exit 0, and the samples queued to them were counted
// nowhere. Now: logged at error level, /healthz and /readyz 503 naming the worker, its channels'
// samples refused worker_stopped (the identity holds), the other worker's channels ok within
// 4 sigma, exit status 1.
TEST(FaultsLive, AStoppedWorkerFailsHealthIsLoggedAndCountsWhatItIsSent) {
  const int domain = testing::TestDomain(8);
  const int port = 25000 + static_cast<int>(::getpid() % 20000);
  const std::string dir = testing::TempDir("faults_worker_stop");
  ::setenv("GONIOBIAS_FAILPOINT", "worker_stop:0:100", 1);
  Child serve(
      {kExe, "serve", "--domain", std::to_string(domain), "--profile", "goniobias_udp_loopback",
       "--workers", "2", "--max-channels", "64", "--estimate-period-ms", "500",
       "--status-period-ms", "300", "--http-port", std::to_string(port), "--log-level", "info"},
      dir + "/serve.out", dir + "/serve.err");
  ::unsetenv("GONIOBIAS_FAILPOINT");
  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
                 "--until-shutdown", "--duration-s", "120"},
                dir + "/monitor.out", dir + "/monitor.err");
  Child sim({kExe, "simulate", "--domain", std::to_string(domain), "--channels", "20", "--rate-hz",
             "25", "--duration-s", "8", "--seed", "93", "--truth-out", dir + "/truth.json",
             "--no-truth-stdout"},
            dir + "/sim.out", dir + "/sim.err");
  const auto status_line = [&](const std::string& path) {
    const std::string r = testing::HttpGet(port, path);
    return r.substr(0, r.find('\r'));
  };
  EXPECT_TRUE(testing::WaitUntil(
      [&] { return status_line("/healthz").find("503") != std::string::npos; }, seconds(60)))
      << status_line("/healthz");
  const std::string ready = testing::HttpGet(port, "/readyz");
  EXPECT_NE(ready.find("503"), std::string::npos) << ready;
  EXPECT_NE(ready.find("worker 0 stopped"), std::string::npos) << ready;
  ASSERT_EQ(sim.Wait(seconds(60)).value_or(-1), 0) << sim.Stderr();
  serve.Signal(SIGINT);
  EXPECT_EQ(serve.Wait(seconds(20)).value_or(-1), 1) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value());
  const std::string log = serve.Stderr() + Child::Slurp(dir + "/serve.out");
  EXPECT_NE(log.find("worker 0 stopped by an exception"), std::string::npos) << log;

  const json truth = json::parse(Child::Slurp(dir + "/truth.json"));
  std::map<std::string, json> status, estimate;
  json service;
  for (json& j : testing::ReadJsonLines(monitor.Stdout())) {
    const std::string type = j.at("type");
    if (type == "channel_status") status[j.at("channel_id")] = j;
    if (type == "estimate") estimate[j.at("channel_id")] = j;
    if (type == "service_status") service = j;
  }
  ASSERT_FALSE(service.is_null()) << monitor.Stderr();
  const auto u64 = [](const json& j, const char* k) { return j.at(k).get<std::uint64_t>(); };
  EXPECT_EQ(u64(service, "samples_received"),
            u64(service, "samples_accepted") + u64(service, "samples_rejected"))
      << service.dump();
  int on_dead = 0, on_live = 0;
  for (const auto& [id, t] : truth.at("channels").items()) {
    ASSERT_TRUE(status.count(id)) << id;
    const json& s = status.at(id);
    const json& r = s.at("rejected");
    std::uint64_t rejected = 0;
    for (const auto& [k, v] : r.items()) rejected += v.get<std::uint64_t>();
    EXPECT_EQ(u64(s, "samples_received"), u64(s, "samples_accepted") + rejected) << id;
    EXPECT_EQ(rejected, u64(r, "worker_stopped")) << id << ": " << s.dump();
    if (u64(s, "worker") == 0) {
      ++on_dead;
      EXPECT_GT(u64(r, "worker_stopped"), 0u) << id << ": " << s.dump();
      continue;
    }
    ++on_live;
    EXPECT_EQ(u64(r, "worker_stopped"), 0u) << id;
    ASSERT_TRUE(estimate.count(id)) << id;
    const json& e = estimate.at(id);
    EXPECT_EQ(e.at("status"), "ok") << id << " " << e.dump();
    const double z = (e.at("s_beta_rad").get<double>() - t.at("s_beta_rad").get<double>()) /
                     e.at("sigma_s_beta_rad").get<double>();
    EXPECT_LT(std::abs(z), 4.0) << id << " " << e.dump();
  }
  // Both workers had channels (the seed's ids hash to both).
  EXPECT_GT(on_dead, 0);
  EXPECT_GT(on_live, 0);
  std::printf("[ info ] channels on the stopped worker %d, on the live one %d\n", on_dead, on_live);
}

}  // namespace
}  // namespace goniobias::service
