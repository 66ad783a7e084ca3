// The fault scenarios that poisoned a channel before the plausibility checks, live: real serve /
// simulate / monitor processes on loopback UDP. Samples stamped in the year 2100 (before, one of
// them made every later sample of its channel `time_backwards` for good, and the estimate froze
// at 2100) and finite but absurd samples (sigma 1e300 or 1e-300, alpha 1e300: every fit of the
// window failed, or an `ok` estimate 3.7 sigma off) are refused and counted exactly by reason;
// the faulty channels refuse nothing else and, like the clean ones, end `ok` within 4 sigma;
// the accounting identity holds per channel and for the service.
#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "integration/process_util.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;

using testing::kExe;

// serve + monitor + simulate on loopback: 20 channels at 25 Hz for 8 s, the first 6 with the
// given faults at 8 % (none when `faults` is empty); what the monitor saw of the channels and the
// service, and the truth. Ends with the service's accounting identity.
struct FaultSetup {
  std::string name{}, seed{}, faults{};
  std::string failpoint{};                // GONIOBIAS_FAILPOINT for serve ("" = unset)
  int http_port = 0;                      // > 0: serve's --http-port
  int serve_exit = 0;                     // serve's expected exit status after SIGINT
  std::function<void()> while_running{};  // called once the simulator started
};

struct FaultRun {
  json truth, service;
  std::map<std::string, json> status, estimate;
  std::string serve_log;
};

void RunFaults(const FaultSetup& setup, FaultRun* out) {
  const int domain = testing::TestDomain(8);
  const std::string dir = testing::TempDir(setup.name);
  std::vector<std::string> serve_args = {kExe,
                                         "serve",
                                         "--domain",
                                         std::to_string(domain),
                                         "--profile",
                                         "goniobias_udp_loopback",
                                         "--workers",
                                         "2",
                                         "--max-channels",
                                         "64",
                                         "--estimate-period-ms",
                                         "500",
                                         "--status-period-ms",
                                         "300",
                                         "--log-level",
                                         "info"};
  if (setup.http_port > 0) {
    serve_args.insert(serve_args.end(), {"--http-port", std::to_string(setup.http_port)});
  }
  if (!setup.failpoint.empty()) ::setenv("GONIOBIAS_FAILPOINT", setup.failpoint.c_str(), 1);
  Child serve(serve_args, dir + "/serve.out", dir + "/serve.err");
  ::unsetenv("GONIOBIAS_FAILPOINT");
  Child monitor({kExe, "monitor", "--domain", std::to_string(domain), "--json", "--status",
                 "--until-shutdown", "--duration-s", "120"},
                dir + "/monitor.out", dir + "/monitor.err");
  std::vector<std::string> sim_args = {
      kExe,     "simulate",  "--domain",    std::to_string(domain), "--channels",
      "20",     "--rate-hz", "25",          "--duration-s",         "8",
      "--seed", setup.seed,  "--truth-out", dir + "/truth.json",    "--no-truth-stdout"};
  if (!setup.faults.empty()) {
    sim_args.insert(sim_args.end(),
                    {"--faults", setup.faults, "--fault-channels", "6", "--fault-rate", "0.08"});
  }
  Child sim(sim_args, dir + "/sim.out", dir + "/sim.err");
  if (setup.while_running) setup.while_running();
  ASSERT_EQ(sim.Wait(seconds(60)).value_or(-1), 0) << sim.Stderr();
  serve.Signal(SIGINT);
  ASSERT_EQ(serve.Wait(seconds(20)).value_or(-1), setup.serve_exit) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value());
  out->serve_log = serve.Stderr() + Child::Slurp(dir + "/serve.out");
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

// Sum of a channel status's refusals, after checking received = accepted + that sum.
std::uint64_t RejectedChecked(const std::string& id, const json& status) {
  std::uint64_t rejected = 0;
  for (const auto& [k, v] : status.at("rejected").items()) rejected += v.get<std::uint64_t>();
  EXPECT_EQ(status.at("samples_received").get<std::uint64_t>(),
            status.at("samples_accepted").get<std::uint64_t>() + rejected)
      << id;
  return rejected;
}

// The channel's last estimate is ok and within 4 sigma of the truth.
void ExpectOkWithin4Sigma(const std::string& id, const std::map<std::string, json>& estimate,
                          const json& truth) {
  ASSERT_TRUE(estimate.count(id)) << id;
  const json& e = estimate.at(id);
  EXPECT_EQ(e.at("status"), "ok") << id << " " << e.dump();
  const double z = (e.at("s_beta_rad").get<double>() - truth.at("s_beta_rad").get<double>()) /
                   e.at("sigma_s_beta_rad").get<double>();
  EXPECT_LT(std::abs(z), 4.0) << id << " " << e.dump();
}

TEST(FaultsLive, FutureAndAbsurdSamplesAreRefusedByReasonAndPoisonNoChannel) {
  FaultRun run;
  RunFaults({.name = "faults_live", .seed = "91", .faults = "future,absurd"}, &run);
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
    const std::uint64_t rejected = RejectedChecked(id, s);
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
    ExpectOkWithin4Sigma(id, estimate, t);
    ASSERT_TRUE(estimate.count(id)) << id;
    // Not frozen at the year 2100.
    EXPECT_LT(estimate.at(id).at("t_ns").get<std::int64_t>(), 4'000'000'000'000'000'000) << id;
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
  RunFaults({.name = "faults_reorder", .seed = "92", .faults = "reorder,dup,dropout"}, &run);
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
    const std::uint64_t rejected = RejectedChecked(id, s);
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
    ExpectOkWithin4Sigma(id, estimate, t);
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
  const int port = 25000 + static_cast<int>(::getpid() % 20000);
  const auto status_line = [&](const std::string& path) {
    const std::string r = testing::HttpGet(port, path);
    return r.substr(0, r.find('\r'));
  };
  FaultRun run;
  RunFaults({.name = "faults_worker_stop",
             .seed = "93",
             .failpoint = "worker_stop:0:100",
             .http_port = port,
             .serve_exit = 1,
             .while_running =
                 [&] {
                   EXPECT_TRUE(testing::WaitUntil(
                       [&] { return status_line("/healthz").find("503") != std::string::npos; },
                       seconds(60)))
                       << status_line("/healthz");
                   const std::string ready = testing::HttpGet(port, "/readyz");
                   EXPECT_NE(ready.find("503"), std::string::npos) << ready;
                   EXPECT_NE(ready.find("worker 0 stopped"), std::string::npos) << ready;
                 }},
            &run);
  if (HasFatalFailure()) return;
  EXPECT_NE(run.serve_log.find("worker 0 stopped by an exception"), std::string::npos)
      << run.serve_log;
  const auto u64 = [](const json& j, const char* k) { return j.at(k).get<std::uint64_t>(); };
  int on_dead = 0, on_live = 0;
  for (const auto& [id, t] : run.truth.at("channels").items()) {
    ASSERT_TRUE(run.status.count(id)) << id;
    const json& s = run.status.at(id);
    const json& r = s.at("rejected");
    EXPECT_EQ(RejectedChecked(id, s), u64(r, "worker_stopped")) << id << ": " << s.dump();
    if (u64(s, "worker") == 0) {
      ++on_dead;
      EXPECT_GT(u64(r, "worker_stopped"), 0u) << id << ": " << s.dump();
      continue;
    }
    ++on_live;
    EXPECT_EQ(u64(r, "worker_stopped"), 0u) << id;
    ExpectOkWithin4Sigma(id, run.estimate, t);
  }
  // Both workers had channels (the seed's ids hash to both).
  EXPECT_GT(on_dead, 0);
  EXPECT_GT(on_live, 0);
  std::printf("[ info ] channels on the stopped worker %d, on the live one %d\n", on_dead, on_live);
}

}  // namespace
}  // namespace goniobias::service
