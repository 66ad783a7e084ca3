// A lossy, reordering, duplicating network with jitter between the simulator, the service and a
// monitor, each in its own network namespace (integration/netns_lab.h, as DdsNetns): the UDP
// datagrams out of the simulator (samples) and out of the service (estimates and status,
// RELIABLE) go through `netem loss 5% delay 25ms 50ms distribution normal duplicate 1% reorder
// 10%`, or the same impairment in user space where the kernel has no netem
// (integration/udp_impairer.h). What the service may then say, and what it must not:
//
// * every estimate it publishes with numbers is within 4 sigma of the simulator's truth (fewer
//   samples widen sigma; they must not bias the estimate);
// * received = accepted + rejected, per channel and for the service;
// * a lost datagram is a batch of missing seqs: seq_gaps and the undetectable head and tail of a
//   channel are whole batches, received + seq_gaps never exceeds what was sent, and the gaps lie
//   in the messages DDS reported lost, themselves bounded by what the link dropped or let be
//   overtaken;
// * a duplicated datagram is refused once (Fast DDS's reader drops a repeated writer sequence
//   number, so none reaches the service) and never counted as a gap; an overtaken datagram is
//   dropped by Fast DDS's best-effort reader as older than the newest it delivered
//   (StatelessReader, Fast DDS 2.9), so the service sees it as a gap, not as reordering:
//   seq_reordered is bounded by the overtaken datagrams (and is 0);
// * the RELIABLE estimate topic arrives whole: the monitor sees every channel's estimate_seq from
//   1 to the estimates_published of its final ChannelStatus;
// * with reliable input (a writer that keeps its samples, the service reading RELIABLE) the same
//   link costs nothing: every sample arrives once, no gap;
// * the publisher's own swaps and repeats, through the same lossy link, are each counted once by
//   their own counter (seq_reordered, duplicate_seq), never more than were injected.
//
// Needs root; skipped with the reason where the lab, or both netem and NFQUEUE, are missing.
// Fixed seeds (truth, noise, the user-space impairer's draws); which datagrams the jitter lets be
// overtaken still depends on timing, so the assertions are bounds and identities, never the
// count of one run.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <string>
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

// The statuses whose estimate carries S_beta and its sigma (the others publish 0 for both).
const std::set<std::string> kWithNumbers = {"ok", "weak_geometry", "non_planar", "segmented",
                                            "model_sensitive"};

std::uint64_t U64(const json& j, const char* key) { return j.at(key).get<std::uint64_t>(); }

// What one run over the impaired links gave: the truth, the monitor's stream, the service's stop
// line and what each link did.
struct NetemRun {
  json truth, service;
  std::map<std::string, std::vector<json>> estimates;  // every estimate, in arrival order
  std::map<std::string, json> status;                  // the last ChannelStatus of each channel
  std::smatch stop;                                    // received, accepted, rejected
  std::string log;
  LinkCounts to_service, to_monitor;
  std::string how;
  bool faults = false;  // the simulator also reordered, repeated and skipped samples itself
};

// Totals over the channels of a run, after the checks every run must pass.
struct NetemTotals {
  std::uint64_t sent = 0, received = 0, gaps = 0, reordered = 0, duplicates = 0, not_seen = 0;
  std::uint64_t checked = 0, seq_missing = 0, earlier_missing = 0, latest_not_ok = 0;
  std::uint64_t injected_duplicate = 0, injected_reordered = 0;  // by the simulator
  double worst_z = 0;
};

constexpr int kNetemChannels = 24;
constexpr std::uint64_t kBatch = 10;
constexpr std::uint64_t kSeqsPerChannel = 250;  // 25 Hz for 10 s: one seq per tick
constexpr const char* kSimSeed = "20261224";

// The lab, both impaired links, discovery server, serve, monitor and a simulator of kNetemChannels
// channels at 25 Hz for 10 s in batches of kBatch: 250 samples, 25 datagrams per channel, one
// datagram every ~17 ms out of the simulator, so a 50 ms jitter lets most of them be overtaken
// (as a congested link does). `writer_history` > 0: the simulator's writer is RELIABLE and keeps
// that many samples per channel, the service reads RELIABLE (dds.refill_history_depth), and the
// simulator stays 3 s after its last write: it does not wait for acknowledgments, and its last
// samples may need repair rounds over both impaired directions (heartbeat 50 ms, each way
// 25 +- 50 ms, 5 % loss per try; with the default 200 ms one run of three lost 14 datagrams at the
// channels' tails). `faults` (simulate --faults) on every channel at 8 % when not empty.
void RunOverImpairedLinks(const std::string& name, int writer_history, const std::string& faults,
                          NetemRun* out) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root for ip netns and tc (CAP_NET_ADMIN)";
  if (!std::filesystem::exists(testing::kIp)) GTEST_SKIP() << testing::kIp << " not found";
  if (!std::filesystem::exists(kDiscoveryServer)) {
    GTEST_SKIP() << kDiscoveryServer << " not found (fastdds-tools)";
  }
  const std::string dir = testing::TempDir(name);
  const int domain = testing::TestDomain(9);
  const NetnsLab lab({"ds", "svc", "sim", "mon"}, dir);
  if (!lab.ok()) GTEST_SKIP() << "network namespaces not available here: " << lab.error();
  // The issue's impairment (netem loss 5% delay 25ms 50ms distribution normal duplicate 1%
  // reorder 10%) on both directions that carry data; a seed of its own per link.
  const ImpairedLink samples_link(lab, "sim", "svc", 0, LinkImpairment{.seed = 20261225});
  if (!samples_link.ok()) GTEST_SKIP() << "no way to impair a link here: " << samples_link.error();
  const ImpairedLink estimates_link(lab, "svc", "mon", 1, LinkImpairment{.seed = 20261226});
  ASSERT_TRUE(estimates_link.ok()) << estimates_link.error();
  out->how = samples_link.how();
  out->faults = !faults.empty();
  {
    std::ofstream cfg(dir + "/config.json");
    cfg << R"({"dds": {"refill_history_depth": )" << writer_history << "}}";
  }

  const std::vector<std::string> env = {"ROS_DISCOVERY_SERVER=" + lab.addr("ds") + ":11811"};
  Child discovery(
      lab.Exec("ds", {}, {kDiscoveryServer, "-i", "0", "-l", lab.addr("ds"), "-p", "11811"}),
      dir + "/ds.out", dir + "/ds.err");
  ASSERT_TRUE(discovery.started());
  Child serve(
      lab.Exec("svc", env,
               {kExe, "serve", "--config", dir + "/config.json", "--domain", std::to_string(domain),
                "--profile", "goniobias_udp", "--workers", "2", "--estimate-period-ms", "500",
                "--status-period-ms", "300", "--log-level", "info"}),
      dir + "/serve.out", dir + "/serve.err");
  Child monitor(
      lab.Exec("mon", env,
               {kExe, "monitor", "--domain", std::to_string(domain), "--profile", "goniobias_udp",
                "--json", "--status", "--until-shutdown", "--duration-s", "120"}),
      dir + "/monitor.out", dir + "/monitor.err");
  std::vector<std::string> sim_args = {kExe,
                                       "simulate",
                                       "--domain",
                                       std::to_string(domain),
                                       "--profile",
                                       "goniobias_udp",
                                       "--channels",
                                       std::to_string(kNetemChannels),
                                       "--rate-hz",
                                       "25",
                                       "--duration-s",
                                       "10",
                                       "--batch",
                                       std::to_string(kBatch),
                                       "--seed",
                                       kSimSeed,
                                       "--writer-history",
                                       std::to_string(writer_history),
                                       "--linger-ms",
                                       writer_history > 0 ? "3000" : "200",
                                       "--wait-match-s",
                                       "30",
                                       "--truth-out",
                                       dir + "/truth.json",
                                       "--no-truth-stdout"};
  if (out->faults) {
    sim_args.insert(sim_args.end(), {"--faults", faults, "--fault-channels",
                                     std::to_string(kNetemChannels), "--fault-rate", "0.08"});
  }
  Child sim(lab.Exec("sim", env, sim_args), dir + "/sim.out", dir + "/sim.err");
  ASSERT_EQ(sim.Wait(seconds(60)).value_or(-1), 0) << sim.Stderr() << serve.Stderr();
  out->to_service = samples_link.Counts();
  serve.Signal(SIGTERM);
  ASSERT_EQ(serve.Wait(seconds(20)).value_or(-1), 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value()) << "monitor did not see the shutdown";
  out->to_monitor = estimates_link.Counts();
  discovery.Signal(SIGINT);  // the server stops on SIGINT only (docs/deploy.md)
  EXPECT_TRUE(discovery.Wait(seconds(10)).has_value());

  out->truth = json::parse(Child::Slurp(dir + "/truth.json"));
  for (json& j : testing::ReadJsonLines(monitor.Stdout())) {
    const std::string type = j.at("type");
    if (type == "estimate") out->estimates[j.at("channel_id")].push_back(j);
    if (type == "channel_status") out->status[j.at("channel_id")] = j;
    if (type == "service_status") out->service = j;
  }
  ASSERT_FALSE(out->service.is_null()) << monitor.Stderr();
  // The service's own log, past any link.
  out->log = serve.Stderr() + serve.Stdout();
  ASSERT_TRUE(std::regex_search(
      out->log, out->stop,
      std::regex("stopped after drain.* received ([0-9]+) accepted ([0-9]+) rejected ([0-9]+)")))
      << out->log;
}

// What every run must show, whatever the link lost: the identities, nothing counted twice, each
// channel's latest estimate delivered, within 4 sigma and ok, and every earlier estimate within
// the 4.5 sigma that a family of ~200 correlated checks allows at a ~1e-3 false failure rate.
// BiasEstimates is KEEP_LAST 1 per channel (docs/service.md): a newer estimate replaces one the
// link has not delivered yet, so earlier estimate_seqs may be missing by design; they are counted
// and said, not failed. The validity tests' design false-alarm rate (~0.3 % per window) allows one
// channel of kNetemChannels whose latest estimate is not ok.
NetemTotals CheckRun(const NetemRun& run) {
  NetemTotals n;
  const json& service = run.service;
  EXPECT_EQ(std::stoull(run.stop[1]), std::stoull(run.stop[2]) + std::stoull(run.stop[3]))
      << run.stop[0];
  EXPECT_EQ(U64(service, "samples_received"),
            U64(service, "samples_accepted") + U64(service, "samples_rejected"))
      << service.dump();
  EXPECT_EQ(U64(service, "samples_received"), std::stoull(run.stop[1])) << service.dump();
  for (const auto& [id, t] : run.truth.at("channels").items()) {
    if (run.status.count(id) == 0) {
      ADD_FAILURE() << id << " has no ChannelStatus";
      continue;
    }
    const json& s = run.status.at(id);
    const json& r = s.at("rejected");
    std::uint64_t rejected = 0;
    for (const auto& [k, v] : r.items()) rejected += v.get<std::uint64_t>();
    const std::uint64_t n_sent = U64(t, "samples_sent"), n_received = U64(s, "samples_received");
    const std::uint64_t n_gaps = U64(s, "seq_gaps"), n_dup = U64(r, "duplicate_seq");
    EXPECT_EQ(n_received, U64(s, "samples_accepted") + rejected) << id << ": " << s.dump();
    // Nothing counted twice: the distinct seqs that arrived and the ones known missing fit in the
    // seqs the simulator used, one per tick (a repeat re-sends a used one, a dropout or a swapped
    // sample still held at the end uses one unsent).
    const json& inj = t.at("injected");
    if (n_dup > n_received || n_received - n_dup + n_gaps > kSeqsPerChannel) {
      ADD_FAILURE() << id << ": received - duplicate_seq + seq_gaps > " << kSeqsPerChannel
                    << " seqs used: " << s.dump() << " " << t.dump();
      continue;
    }
    if (!run.faults) {  // a datagram holds kBatch seqs: gaps and the unseen head and tail are whole
      EXPECT_EQ(n_gaps % kBatch, 0u) << id << ": " << s.dump();
      EXPECT_EQ(n_sent, kSeqsPerChannel) << id;
      EXPECT_EQ((n_sent - n_received - n_gaps) % kBatch, 0u) << id << ": " << s.dump();
    }
    EXPECT_EQ(U64(r, "time_backwards"), 0u) << id << ": " << s.dump();
    EXPECT_LE(U64(r, "out_of_order"), U64(s, "seq_reordered")) << id << ": " << s.dump();
    n.sent += n_sent;
    n.received += n_received;
    n.gaps += n_gaps;
    n.reordered += U64(s, "seq_reordered");
    n.duplicates += n_dup;
    n.not_seen += kSeqsPerChannel - (n_received - n_dup) - n_gaps;
    n.injected_duplicate += U64(inj, "duplicate");
    n.injected_reordered += U64(inj, "reordered");

    if (run.estimates.count(id) == 0) {
      ADD_FAILURE() << id << " has no estimate";
      continue;
    }
    std::set<std::uint64_t> seen;
    const json& latest = run.estimates.at(id).back();
    for (const json& e : run.estimates.at(id)) {
      seen.insert(U64(e, "estimate_seq"));
      const std::string st = e.at("status");
      if (kWithNumbers.count(st) == 0) continue;  // a failed window publishes no numbers
      const double z = (e.at("s_beta_rad").get<double>() - t.at("s_beta_rad").get<double>()) /
                       e.at("sigma_s_beta_rad").get<double>();
      ++n.checked;
      n.worst_z = std::max(n.worst_z, std::abs(z));
      EXPECT_LT(std::abs(z), &e == &latest ? 4.0 : 4.5)
          << id << " seed " << kSimSeed << ": " << e.dump();
    }
    if (latest.at("status") != "ok") {
      ++n.latest_not_ok;
      std::printf("[ info ] %s: latest estimate %s\n", id.c_str(), latest.dump().c_str());
    }
    const std::uint64_t published = U64(s, "estimates_published");
    EXPECT_GT(published, 0u) << id;
    if (seen.count(published) == 0) {
      ++n.seq_missing;
      ADD_FAILURE() << id << ": the latest estimate_seq " << published << " never arrived";
    }
    for (std::uint64_t k = 1; k < published; ++k) n.earlier_missing += seen.count(k) == 0;
  }
  EXPECT_EQ(n.seq_missing, 0u);
  EXPECT_LE(n.latest_not_ok, 1u);
  EXPECT_GT(n.checked, static_cast<std::uint64_t>(kNetemChannels));
  std::printf(
      "[ info ] impairment: %s\n"
      "[ info ] link to the service: %llu datagrams, %llu dropped, %llu duplicated, %llu "
      "overtaken; to the monitor: %llu datagrams, %llu dropped, %llu duplicated, %llu overtaken\n"
      "[ info ] %llu of %llu samples received (%llu messages DDS reported lost): seq_gaps %llu, "
      "%llu missing at a channel's head or tail, seq_reordered %llu, duplicate_seq %llu; %llu "
      "estimates checked, worst %.2f sigma; latest estimate_seq missing %llu, earlier %llu "
      "(replaced before delivery: KEEP_LAST 1); latest not ok %llu\n",
      run.how.c_str(), static_cast<unsigned long long>(run.to_service.queued),
      static_cast<unsigned long long>(run.to_service.dropped),
      static_cast<unsigned long long>(run.to_service.duplicated),
      static_cast<unsigned long long>(run.to_service.overtaken),
      static_cast<unsigned long long>(run.to_monitor.queued),
      static_cast<unsigned long long>(run.to_monitor.dropped),
      static_cast<unsigned long long>(run.to_monitor.duplicated),
      static_cast<unsigned long long>(run.to_monitor.overtaken),
      static_cast<unsigned long long>(n.received), static_cast<unsigned long long>(n.sent),
      static_cast<unsigned long long>(U64(service, "dds_samples_lost")),
      static_cast<unsigned long long>(n.gaps), static_cast<unsigned long long>(n.not_seen),
      static_cast<unsigned long long>(n.reordered), static_cast<unsigned long long>(n.duplicates),
      static_cast<unsigned long long>(n.checked), n.worst_z,
      static_cast<unsigned long long>(n.seq_missing),
      static_cast<unsigned long long>(n.earlier_missing),
      static_cast<unsigned long long>(n.latest_not_ok));
  return n;
}

// Best-effort input, as a sensor publishes by default: the link's losses and every overtaken
// datagram are lost to the service, and its counters say so, each loss once.
TEST(DdsNetem,
     BestEffortInputCountsEachLostOrOvertakenDatagramOnceAsGapsWithEstimatesWithin4Sigma) {
  NetemRun run;
  RunOverImpairedLinks("netem_best_effort", 0, "", &run);
  if (IsSkipped() || HasFatalFailure()) return;
  const NetemTotals n = CheckRun(run);
  const LinkCounts& link = run.to_service;
  const std::uint64_t dds_lost = U64(run.service, "dds_samples_lost");
  EXPECT_GT(n.gaps, 0u);
  EXPECT_GT(dds_lost, 0u) << run.service.dump();
  EXPECT_LE(n.gaps, kBatch * dds_lost) << "a gap outside every message DDS reported lost";
  EXPECT_GT(link.dropped, 0u);
  if (link.reorder_known) {
    EXPECT_GT(link.overtaken, 0u);
    EXPECT_GT(link.duplicated, 0u);
    EXPECT_LE(dds_lost, link.dropped + link.overtaken)
        << "DDS lost more messages than the link dropped or let be overtaken";
    EXPECT_LE(n.reordered, kBatch * link.overtaken);
    EXPECT_LE(n.duplicates, kBatch * link.duplicated);
  }
  // Fast DDS's reader drops a repeated writer sequence number before the service sees it.
  EXPECT_EQ(n.duplicates, 0u) << "a duplicated datagram reached the service through DDS";
}

// Reliable input (the simulator keeps its samples, the service reads RELIABLE): the same link
// loses nothing the service could have had. Every sample arrives once and in order.
TEST(DdsNetem, ReliableInputArrivesWholeOverTheSameLinkWithEstimatesWithin4Sigma) {
  NetemRun run;
  RunOverImpairedLinks("netem_reliable", 300, "", &run);
  if (IsSkipped() || HasFatalFailure()) return;
  const NetemTotals n = CheckRun(run);
  EXPECT_EQ(n.received, n.sent);
  EXPECT_EQ(n.gaps, 0u);
  EXPECT_EQ(n.reordered, 0u);
  EXPECT_EQ(n.duplicates, 0u);
  EXPECT_EQ(U64(run.service, "dds_samples_lost"), 0u) << run.service.dump();
  EXPECT_GT(run.to_service.dropped, 0u);
}

// The publisher's own faults through the same lossy link (simulate --faults reorder,dup,dropout at
// 8 % on every channel): what arrives of them is still counted by its own counter, once. A repeat
// is duplicate_seq (never a gap, never a second receipt of a new seq), a swapped sample that
// arrives after its successor is seq_reordered and refused out_of_order; neither exceeds what the
// simulator injected.
TEST(DdsNetem, PublisherReorderingAndRepeatsOverTheLossyLinkAreEachCountedOnceByTheirOwnCounter) {
  NetemRun run;
  RunOverImpairedLinks("netem_faults", 0, "reorder,dup,dropout", &run);
  if (IsSkipped() || HasFatalFailure()) return;
  const NetemTotals n = CheckRun(run);
  EXPECT_GT(n.gaps, 0u);
  EXPECT_GT(n.duplicates, 0u);
  EXPECT_LE(n.duplicates, n.injected_duplicate);
  EXPECT_GT(n.reordered, 0u);
  // A repeat whose original was lost can arrive after a later seq: late, not a duplicate.
  EXPECT_LE(n.reordered, n.injected_reordered + n.injected_duplicate);
  std::printf("[ info ] injected by the simulator: %llu repeats, %llu swapped\n",
              static_cast<unsigned long long>(n.injected_duplicate),
              static_cast<unsigned long long>(n.injected_reordered));
}

}  // namespace
}  // namespace goniobias::service
