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
#include <sstream>
#include <string>
#include <vector>

#include "integration/process_util.h"

namespace goniobias::service {
namespace {

using nlohmann::json;
using std::chrono::seconds;
using testing::Child;

using testing::kExe;
const std::string kIp = "/usr/sbin/ip";
using testing::kDiscoveryServer;

// Runs a short command to completion; returns its exit code (-1 on timeout) and keeps stderr.
int Run(const std::vector<std::string>& args, const std::string& dir, std::string* err = nullptr) {
  Child c(args, dir + "/cmd.out", dir + "/cmd.err");
  const int rc = c.Wait(seconds(20)).value_or(-1);
  if (err != nullptr) *err = c.Stderr() + c.Stdout();
  return rc;
}

// Hosts 10.231.0.<i+1>/24, namespace <prefix>-<name>, each with eth0 on a bridge in <prefix>-br.
class NetnsLab {
 public:
  NetnsLab(const std::vector<std::string>& hosts, const std::string& dir)
      : prefix_(
            "gb" + std::to_string(::getpid()) + "x" +
            std::to_string(std::chrono::steady_clock::now().time_since_epoch().count() % 100000)),
        dir_(dir) {
    RemoveStale();
    if (!Add(prefix_ + "-br")) return;
    const std::string br = prefix_ + "-br";
    if (!Ok({kIp, "-n", br, "link", "set", "lo", "up"}) ||
        !Ok({kIp, "-n", br, "link", "add", "br0", "type", "bridge"}) ||
        !Ok({kIp, "-n", br, "link", "set", "br0", "up"})) {
      return;
    }
    for (std::size_t i = 0; i < hosts.size(); ++i) {
      const std::string ns = prefix_ + "-" + hosts[i];
      const std::string addr = "10.231.0." + std::to_string(i + 1);
      const std::string v = "v" + std::to_string(i);
      if (!Add(ns) ||
          !Ok({kIp, "-n", br, "link", "add", v, "type", "veth", "peer", "name", "eth0", "netns",
               ns}) ||
          !Ok({kIp, "-n", br, "link", "set", v, "master", "br0", "up"}) ||
          !Ok({kIp, "-n", ns, "addr", "add", addr + "/24", "dev", "eth0"}) ||
          !Ok({kIp, "-n", ns, "link", "set", "eth0", "multicast", "off", "up"}) ||
          !Ok({kIp, "-n", ns, "link", "set", "lo", "up"})) {
        return;
      }
      ns_[hosts[i]] = ns;
      addr_[hosts[i]] = addr;
    }
    ok_ = true;
  }
  ~NetnsLab() {
    // Reverse order; deleting a namespace also deletes its end of every veth pair.
    for (auto it = created_.rbegin(); it != created_.rend(); ++it) {
      Run({kIp, "netns", "del", *it}, dir_);
    }
  }
  NetnsLab(const NetnsLab&) = delete;
  NetnsLab& operator=(const NetnsLab&) = delete;

  bool ok() const { return ok_; }
  const std::string& error() const { return error_; }
  const std::string& ns(const std::string& host) const { return ns_.at(host); }
  const std::string& addr(const std::string& host) const { return addr_.at(host); }

  // argv that runs `args` inside host's namespace with `env` (NAME=VALUE) set.
  std::vector<std::string> Exec(const std::string& host, const std::vector<std::string>& env,
                                const std::vector<std::string>& args) const {
    std::vector<std::string> a = {kIp, "netns", "exec", ns(host), "env"};  // ip execs, no fork
    a.insert(a.end(), env.begin(), env.end());
    a.insert(a.end(), args.begin(), args.end());
    return a;
  }

  // Bytes received on host's eth0 (from `ip -s -j link`), or -1.
  double RxBytes(const std::string& host) const {
    std::string out;
    if (Run({kIp, "-n", ns(host), "-s", "-j", "link", "show", "eth0"}, dir_, &out) != 0) return -1;
    const json j = json::parse(out.substr(out.find('[')), nullptr, false);
    if (j.is_discarded() || j.empty()) return -1;
    return j[0].at("stats64").at("rx").at("bytes").get<double>();
  }

 private:
  // Namespaces of earlier runs whose test process died without its destructors (SIGKILL, a
  // crash): named gb<pid>x..., removed when that pid no longer exists.
  void RemoveStale() {
    std::string out;
    if (Run({kIp, "netns", "list"}, dir_, &out) != 0) return;
    std::istringstream in(out);
    std::string name;
    while (in >> name) {
      if (name.rfind("gb", 0) != 0) continue;
      const auto x = name.find('x');
      if (x == std::string::npos || x == 2) continue;
      const std::string pid = name.substr(2, x - 2);
      if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
      if (std::filesystem::exists("/proc/" + pid)) continue;
      Run({kIp, "netns", "del", name}, dir_);
    }
  }

  bool Add(const std::string& ns) {
    std::string err;
    if (Run({kIp, "netns", "add", ns}, dir_, &err) != 0) {
      error_ = "ip netns add " + ns + ": " + err;
      return false;
    }
    created_.push_back(ns);
    return true;
  }
  bool Ok(const std::vector<std::string>& args) {
    std::string err;
    if (Run(args, dir_, &err) == 0) return true;
    error_ = args[3] + " ...: " + err;
    return false;
  }

  std::string prefix_, dir_, error_;
  bool ok_ = false;
  std::vector<std::string> created_;
  std::map<std::string, std::string> ns_, addr_;
};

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
