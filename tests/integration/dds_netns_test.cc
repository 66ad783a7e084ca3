// Across hosts without shared memory: the discovery server, the service, the simulator
// and a monitor each run in their own Linux network namespace, joined by veth pairs to a bridge in
// a fifth namespace, so every sample crosses a real network stack (veth, bridge, IP, UDP) and no
// process shares a loopback interface or a shared-memory transport with another. Profile
// goniobias_udp (UDPv4 on every interface, no SHM); discovery through ROS_DISCOVERY_SERVER with
// multicast switched off on every interface (so nothing can rely on SIMPLE discovery's multicast).
//
// Needs root (CAP_NET_ADMIN, CAP_SYS_ADMIN) for `ip netns add`; skipped with a message otherwise.
// Namespaces have a unique name per run and are deleted by RAII even when an assertion fails;
// the children are killed (SIGKILL) before that, by their own RAII.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "integration/netns_lab.h"
#include "integration/process_util.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;
using testing::kIp;
using testing::NetnsLab;

using testing::kDiscoveryServer;
using testing::kExe;

// 60 channels: the service in one namespace, the simulator in another, the discovery server in a
// third, the monitor in a fourth. Every channel's final estimate within 4 sigma of the truth, the
// samples counted by the service crossed the service's veth, and the service stops cleanly.
TEST(DdsNetns, ServiceSimulatorAndDiscoveryServerInSeparateNetworkNamespaces) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root for ip netns (CAP_NET_ADMIN, CAP_SYS_ADMIN)";
  if (!std::filesystem::exists(kIp)) GTEST_SKIP() << kIp << " not found (iproute2)";
  if (!std::filesystem::exists(kDiscoveryServer)) {
    GTEST_SKIP() << kDiscoveryServer << " not found (fastdds-tools)";
  }
  const std::string dir = testing::TempDir("netns");
  const int domain = testing::TestDomain(7);
  constexpr int kChannels = 60;
  const NetnsLab lab({"ds", "svc", "sim", "mon"}, dir);
  if (!lab.ok()) GTEST_SKIP() << "network namespaces not available here: " << lab.error();

  const std::string server = lab.addr("ds") + ":11811";
  const std::vector<std::string> client_env = {"ROS_DISCOVERY_SERVER=" + server};
  Child discovery(
      lab.Exec("ds", {}, {kDiscoveryServer, "-i", "0", "-l", lab.addr("ds"), "-p", "11811"}),
      dir + "/ds.out", dir + "/ds.err");
  ASSERT_TRUE(discovery.started());
  Child serve(lab.Exec("svc", client_env,
                       {kExe, "serve", "--domain", std::to_string(domain), "--profile",
                        "goniobias_udp", "--workers", "2", "--estimate-period-ms", "500",
                        "--status-period-ms", "300", "--log-level", "info"}),
              dir + "/serve.out", dir + "/serve.err");
  Child monitor(
      lab.Exec("mon", client_env,
               {kExe, "monitor", "--domain", std::to_string(domain), "--profile", "goniobias_udp",
                "--json", "--status", "--until-shutdown", "--duration-s", "90"}),
      dir + "/monitor.out", dir + "/monitor.err");
  const double rx_before = lab.RxBytes("svc");
  // 20 Hz for 8 s = 160 samples per channel, batches of 10.
  Child sim(lab.Exec("sim", client_env,
                     {kExe,
                      "simulate",
                      "--domain",
                      std::to_string(domain),
                      "--profile",
                      "goniobias_udp",
                      "--channels",
                      std::to_string(kChannels),
                      "--rate-hz",
                      "20",
                      "--duration-s",
                      "8",
                      "--batch",
                      "10",
                      "--seed",
                      "20261216",
                      "--wait-match-s",
                      "30",
                      "--truth-out",
                      dir + "/truth.json",
                      "--no-truth-stdout"}),
            dir + "/sim.out", dir + "/sim.err");
  const auto sim_rc = sim.Wait(seconds(60));
  ASSERT_TRUE(sim_rc.has_value()) << "simulate did not finish";
  ASSERT_EQ(*sim_rc, 0) << sim.Stderr() << serve.Stderr();
  const double rx_after = lab.RxBytes("svc");
  serve.Signal(SIGTERM);
  const auto serve_rc = serve.Wait(seconds(15));
  ASSERT_TRUE(serve_rc.has_value());
  EXPECT_EQ(*serve_rc, 0) << serve.Stderr();
  ASSERT_TRUE(monitor.Wait(seconds(30)).has_value()) << "monitor did not see the shutdown";
  discovery.Signal(SIGINT);  // the server stops on SIGINT only (docs/deploy.md)
  EXPECT_TRUE(discovery.Wait(seconds(10)).has_value());

  const json truth = json::parse(Child::Slurp(dir + "/truth.json"));
  std::uint64_t sent = 0;
  for (const auto& [id, t] : truth.at("channels").items())
    sent += t.at("samples_sent").get<std::uint64_t>();
  std::map<std::string, json> final_estimate;
  json service;
  for (json& j : testing::ReadJsonLines(monitor.Stdout())) {
    if (j.at("type") == "estimate") final_estimate[j.at("channel_id")] = j;
    if (j.at("type") == "service_status") service = j;
  }
  ASSERT_FALSE(service.is_null()) << monitor.Stderr();
  const auto received = service.at("samples_received").get<std::uint64_t>();
  EXPECT_GE(received, sent * 95 / 100) << "more than 5 % lost between namespaces";
  // Every received sample crossed the service's veth: at least 48 bytes of payload each.
  EXPECT_GE(rx_after - rx_before, 48.0 * static_cast<double>(received));
  ASSERT_EQ(final_estimate.size(), static_cast<std::size_t>(kChannels));
  int outside = 0, not_ok = 0;
  double worst_z = 0;
  for (const auto& [id, t] : truth.at("channels").items()) {
    ASSERT_TRUE(final_estimate.count(id)) << id;
    const json& e = final_estimate[id];
    const std::string status = e.at("status");
    if (status != "ok") ++not_ok;
    if (!(status == "ok" || status == "weak_geometry" || status == "non_planar" ||
          status == "segmented" || status == "model_sensitive")) {
      ADD_FAILURE() << id << " has no estimate: " << e.dump();
      continue;
    }
    const double z = (e.at("s_beta_rad").get<double>() - t.at("s_beta_rad").get<double>()) /
                     e.at("sigma_s_beta_rad").get<double>();
    worst_z = std::max(worst_z, std::abs(z));
    if (std::abs(z) > 4.0) {
      ++outside;
      ADD_FAILURE() << id << " is " << z << " sigma from the truth: " << e.dump();
    }
  }
  EXPECT_LE(not_ok, 2);
  std::printf(
      "[ info ] %d channels across namespaces: %llu of %llu samples received, %.0f bytes "
      "on the service's veth, %d not ok, %d beyond 4 sigma, worst %.2f sigma\n",
      kChannels, static_cast<unsigned long long>(received), static_cast<unsigned long long>(sent),
      rx_after - rx_before, not_ok, outside, worst_z);
}

}  // namespace
}  // namespace goniobias::service
