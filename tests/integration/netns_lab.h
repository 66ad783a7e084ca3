// A network of Linux namespaces for the live tests that need real network stacks: one namespace
// per host, each with eth0 on a veth pair to a bridge in a namespace of its own, so that every
// datagram between two hosts crosses veth, bridge, IP and UDP, and no two processes share a
// loopback interface or shared memory. Needs root (CAP_NET_ADMIN, CAP_SYS_ADMIN) for
// `ip netns add`; a lab that could not be built says why (`error()`), and the tests skip.
// Namespaces have a unique name per run and are deleted by RAII even when an assertion fails.
#pragma once

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "integration/process_util.h"

namespace goniobias::service::testing {

inline const std::string kIp = "/usr/sbin/ip";

// Runs a short command to completion; returns its exit code (-1 on timeout) and keeps stderr.
inline int Run(const std::vector<std::string>& args, const std::string& dir,
               std::string* err = nullptr) {
  Child c(args, dir + "/cmd.out", dir + "/cmd.err");
  const int rc = c.Wait(std::chrono::seconds(20)).value_or(-1);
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

  // Runs `args` inside host's namespace to completion; its exit code (-1 on timeout), with its
  // output in `out` when given.
  int RunIn(const std::string& host, const std::vector<std::string>& args,
            std::string* out = nullptr) const {
    std::vector<std::string> a = {kIp, "netns", "exec", ns(host)};
    a.insert(a.end(), args.begin(), args.end());
    return Run(a, dir_, out);
  }

  // The file that names host's namespace (for setns(2)).
  std::string NetnsPath(const std::string& host) const { return "/run/netns/" + ns(host); }

  // Bytes received on host's eth0 (from `ip -s -j link`), or -1.
  double RxBytes(const std::string& host) const {
    std::string out;
    if (Run({kIp, "-n", ns(host), "-s", "-j", "link", "show", "eth0"}, dir_, &out) != 0) return -1;
    const auto open = out.find('[');
    if (open == std::string::npos) return -1;
    const nlohmann::json j = nlohmann::json::parse(out.substr(open), nullptr, false);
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

}  // namespace goniobias::service::testing
