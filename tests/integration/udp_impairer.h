// A lossy, jittery, reordering and duplicating link for the network-namespace tests, applied to the
// UDP datagrams a host sends out of its eth0. Two ways, the first the kernel offers:
//
// * `tc qdisc add dev eth0 root netem ...` (Debian's iproute2; the kernel's sch_netem). Its counts
//   are what `tc -s qdisc` reports: drops (the loss) and packets sent; netem does not say how many
//   it reordered or duplicated.
// * Where the kernel has no netem (CONFIG_NET_SCH_NETEM unset, as on some VM kernels): the same
//   impairment in user space. iptables in the host's namespace duplicates every N-th datagram to
//   the peer (TEE) and queues every datagram (NFQUEUE) to a thread of this process, which drops it
//   with the loss probability, or gives its verdict after a delay drawn as netem draws it (normal,
//   mean `delay_ms`, sigma `jitter_ms`, clipped at 0; `reorder` of them at once, as netem sends
//   its reordered share), from a fixed seed. It counts what it did, including every datagram
//   released after one that was queued later ("overtaken": what a receiver sees out of order).
//
// Needs root (CAP_NET_ADMIN). Everything is undone with the namespace (the lab deletes it); the
// thread is stopped and joined by RAII.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <linux/netfilter.h>
#include <linux/netfilter/nfnetlink.h>
#include <linux/netfilter/nfnetlink_queue.h>
#include <linux/netlink.h>
#include <poll.h>
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <future>
#include <memory>
#include <nlohmann/json.hpp>
#include <queue>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "integration/netns_lab.h"

namespace goniobias::service::testing {

inline const std::string kTc = "/usr/sbin/tc";
inline const std::string kIptables = "/usr/sbin/iptables";

struct LinkImpairment {
  double loss = 0.05;       // probability a datagram is dropped
  double delay_ms = 25.0;   // mean delay
  double jitter_ms = 50.0;  // sigma of the delay (normal, clipped at 0)
  double duplicate = 0.01;  // share of datagrams to the peer sent twice
  double reorder = 0.10;    // share sent at once, ahead of the delayed ones
  std::uint64_t seed = 1;   // the user-space impairer's draws
};

// What the impairment did to the datagrams out of one host. `overtaken` and `duplicated` are
// known only to the user-space impairer; netem reports drops and what it sent.
struct LinkCounts {
  std::uint64_t queued = 0;      // datagrams that entered the impairment (duplicates included)
  std::uint64_t dropped = 0;     // lost on purpose
  std::uint64_t duplicated = 0;  // extra copies made
  std::uint64_t overtaken = 0;   // released after a datagram that was queued after them
  bool reorder_known = false;    // overtaken and duplicated are counts (user space), not 0 (netem)
};

// User-space impairer: an NFQUEUE listener in `netns_path`'s namespace on queue `queue`.
class NfqueueImpairer {
 public:
  NfqueueImpairer(const std::string& netns_path, std::uint16_t queue, const LinkImpairment& spec)
      : queue_(queue), spec_(spec) {
    std::promise<std::string> ready;
    std::future<std::string> started = ready.get_future();
    thread_ = std::thread([this, netns_path, &ready] { Loop(netns_path, &ready); });
    error_ = started.get();
    if (!error_.empty()) {
      thread_.join();
    }
  }
  ~NfqueueImpairer() {
    stop_.store(true, std::memory_order_relaxed);
    if (thread_.joinable()) thread_.join();
  }
  NfqueueImpairer(const NfqueueImpairer&) = delete;
  NfqueueImpairer& operator=(const NfqueueImpairer&) = delete;

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }

  // Thread-safe: relaxed loads of counters the impairer thread alone writes (a snapshot, each
  // counter exact once the traffic has stopped).
  LinkCounts counts() const {
    LinkCounts c;
    c.queued = queued_.load(std::memory_order_relaxed);
    c.dropped = dropped_.load(std::memory_order_relaxed);
    c.overtaken = overtaken_.load(std::memory_order_relaxed);
    c.reorder_known = true;
    return c;
  }

 private:
  struct Held {
    std::int64_t release_ns;
    std::uint64_t arrival;
    std::uint32_t id_be;  // packet id as the kernel sent it (network order)
    bool operator>(const Held& o) const {
      return release_ns != o.release_ns ? release_ns > o.release_ns : arrival > o.arrival;
    }
  };

  static std::int64_t NowNs() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }

  // Appends a netlink attribute to `buf` (4-byte aligned).
  static void PutAttr(std::vector<char>* buf, std::uint16_t type, const void* data,
                      std::size_t len) {
    nlattr a{};
    a.nla_len = static_cast<std::uint16_t>(NLA_HDRLEN + len);
    a.nla_type = type;
    const std::size_t at = buf->size();
    buf->resize(at + NLA_ALIGN(a.nla_len), 0);
    std::memcpy(buf->data() + at, &a, sizeof a);
    std::memcpy(buf->data() + at + NLA_HDRLEN, data, len);
  }

  // One nfnetlink queue message with `attrs` (already encoded); true when sent whole.
  bool Send(std::uint8_t msg_type, const std::vector<char>& attrs, bool ack) const {
    std::vector<char> m(NLMSG_HDRLEN + NLMSG_ALIGN(sizeof(nfgenmsg)));
    auto* h = reinterpret_cast<nlmsghdr*>(m.data());
    h->nlmsg_type = static_cast<std::uint16_t>((NFNL_SUBSYS_QUEUE << 8) | msg_type);
    h->nlmsg_flags = static_cast<std::uint16_t>(NLM_F_REQUEST | (ack ? NLM_F_ACK : 0));
    auto* g = reinterpret_cast<nfgenmsg*>(m.data() + NLMSG_HDRLEN);
    g->nfgen_family = AF_UNSPEC;
    g->version = NFNETLINK_V0;
    g->res_id = htons(queue_);
    m.insert(m.end(), attrs.begin(), attrs.end());
    reinterpret_cast<nlmsghdr*>(m.data())->nlmsg_len = static_cast<std::uint32_t>(m.size());
    return ::send(fd_, m.data(), m.size(), 0) == static_cast<ssize_t>(m.size());
  }

  // The kernel's answer to a request sent with NLM_F_ACK: "" for success, else why not.
  std::string Ack() const {
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n < static_cast<ssize_t>(NLMSG_HDRLEN + sizeof(nlmsgerr))) return "no netlink ack";
    const auto* h = reinterpret_cast<const nlmsghdr*>(buf);
    if (h->nlmsg_type != NLMSG_ERROR) return "unexpected netlink answer";
    const auto* e = reinterpret_cast<const nlmsgerr*>(NLMSG_DATA(h));
    return e->error == 0 ? "" : std::string("nfqueue: ") + std::strerror(-e->error);
  }

  std::string Open(const std::string& netns_path) {
    // setns(2) moves this thread alone into the namespace; the socket belongs to it for good.
    const int ns = ::open(netns_path.c_str(), O_RDONLY | O_CLOEXEC);
    if (ns < 0) return "open " + netns_path + ": " + std::strerror(errno);
    const int rc = ::setns(ns, CLONE_NEWNET);
    ::close(ns);
    if (rc != 0) return std::string("setns: ") + std::strerror(errno);
    fd_ = ::socket(AF_NETLINK, SOCK_RAW | SOCK_CLOEXEC, NETLINK_NETFILTER);
    if (fd_ < 0) return std::string("netlink socket: ") + std::strerror(errno);
    const int rcvbuf = 4 << 20;
    (void)::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    sockaddr_nl addr{};
    addr.nl_family = AF_NETLINK;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      return std::string("netlink bind: ") + std::strerror(errno);
    }
    std::vector<char> a;
    nfqnl_msg_config_cmd cmd{};
    cmd.command = NFQNL_CFG_CMD_BIND;
    cmd.pf = htons(AF_INET);
    PutAttr(&a, NFQA_CFG_CMD, &cmd, sizeof cmd);
    if (!Send(NFQNL_MSG_CONFIG, a, true)) return "nfqueue bind: not sent";
    if (std::string e = Ack(); !e.empty())
      return e + " (bind queue " + std::to_string(queue_) + ")";
    a.clear();
    nfqnl_msg_config_params params{};
    params.copy_range = htonl(0);
    params.copy_mode = NFQNL_COPY_META;  // the verdict needs the id only
    PutAttr(&a, NFQA_CFG_PARAMS, &params, sizeof params);
    const std::uint32_t maxlen = htonl(8192);
    PutAttr(&a, NFQA_CFG_QUEUE_MAXLEN, &maxlen, sizeof maxlen);
    if (!Send(NFQNL_MSG_CONFIG, a, true)) return "nfqueue params: not sent";
    return Ack();
  }

  void Verdict(std::uint32_t id_be, std::uint32_t verdict) const {
    std::vector<char> a;
    nfqnl_msg_verdict_hdr v{};
    v.verdict = htonl(verdict);
    v.id = id_be;
    PutAttr(&a, NFQA_VERDICT_HDR, &v, sizeof v);
    (void)Send(NFQNL_MSG_VERDICT, a, false);
  }

  // Each queued datagram: dropped, or held until its release time.
  void Take(const char* buf, ssize_t n, std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::normal_distribution<double> delay(spec_.delay_ms, spec_.jitter_ms);
    for (auto* h = reinterpret_cast<const nlmsghdr*>(buf); NLMSG_OK(h, n); h = NLMSG_NEXT(h, n)) {
      if ((h->nlmsg_type & 0xff) != NFQNL_MSG_PACKET) continue;
      const char* p = static_cast<const char*>(NLMSG_DATA(h)) + NLMSG_ALIGN(sizeof(nfgenmsg));
      const char* end = reinterpret_cast<const char*>(h) + h->nlmsg_len;
      while (p + NLA_HDRLEN <= end) {
        nlattr a;
        std::memcpy(&a, p, sizeof a);
        if (a.nla_len < NLA_HDRLEN) break;
        if ((a.nla_type & NLA_TYPE_MASK) == NFQA_PACKET_HDR) {
          nfqnl_msg_packet_hdr ph;
          std::memcpy(&ph, p + NLA_HDRLEN, sizeof ph);
          const std::uint64_t arrival = queued_.load(std::memory_order_relaxed);
          queued_.store(arrival + 1, std::memory_order_relaxed);
          if (u(rng) < spec_.loss) {
            dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
            Verdict(ph.packet_id, NF_DROP);
          } else {
            const double ms = u(rng) < spec_.reorder ? 0.0 : std::max(0.0, delay(rng));
            held_.push({NowNs() + static_cast<std::int64_t>(ms * 1e6), arrival, ph.packet_id});
          }
          break;
        }
        p += NLA_ALIGN(a.nla_len);
      }
    }
  }

  void Release() {
    const std::int64_t now = NowNs();
    while (!held_.empty() && held_.top().release_ns <= now) {
      const Held h = held_.top();
      held_.pop();
      if (released_any_ && h.arrival < max_released_) {
        overtaken_.store(overtaken_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      }
      released_any_ = true;
      max_released_ = std::max(max_released_, h.arrival);
      Verdict(h.id_be, NF_ACCEPT);
    }
  }

  void Loop(const std::string& netns_path, std::promise<std::string>* ready) {
    const std::string error = Open(netns_path);
    ready->set_value(error);  // `ready` is not touched again: the constructor returns after this
    if (!error.empty()) {
      if (fd_ >= 0) ::close(fd_);
      return;
    }
    std::mt19937_64 rng(spec_.seed);
    std::vector<char> buf(1 << 16);
    while (!stop_.load(std::memory_order_relaxed)) {
      int timeout_ms = 20;  // stop_ is seen within this
      if (!held_.empty()) {
        const std::int64_t wait_ns = held_.top().release_ns - NowNs();
        timeout_ms = static_cast<int>(std::clamp<std::int64_t>(wait_ns / 1'000'000, 0, 20));
      }
      pollfd pfd{fd_, POLLIN, 0};
      if (::poll(&pfd, 1, timeout_ms) > 0 && (pfd.revents & POLLIN) != 0) {
        const ssize_t n = ::recv(fd_, buf.data(), buf.size(), MSG_DONTWAIT);
        if (n > 0) Take(buf.data(), n, rng);
      }
      Release();
    }
    // What is still held goes out: the namespace outlives this thread.
    while (!held_.empty()) {
      Verdict(held_.top().id_be, NF_ACCEPT);
      held_.pop();
    }
    ::close(fd_);
  }

  std::uint16_t queue_;
  LinkImpairment spec_;
  std::string error_;
  int fd_ = -1;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  // Written by the impairer thread only; read by counts().
  std::atomic<std::uint64_t> queued_{0}, dropped_{0}, overtaken_{0};
  std::priority_queue<Held, std::vector<Held>, std::greater<>> held_;
  bool released_any_ = false;
  std::uint64_t max_released_ = 0;
};

// Impairs the UDP datagrams `host` sends out of eth0; the duplicates go to `peer` (the host that
// receives the data). Netem when the kernel has it, else the user-space impairer on `queue`.
class ImpairedLink {
 public:
  ImpairedLink(const NetnsLab& lab, const std::string& host, const std::string& peer,
               std::uint16_t queue, const LinkImpairment& spec)
      : lab_(lab), host_(host) {
    const auto pct = [](double share) { return std::to_string(share * 100.0) + "%"; };
    const auto ms = [](double v) { return std::to_string(v) + "ms"; };
    std::string out;
    if (!std::filesystem::exists(kTc)) {
      netem_error_ = kTc + " not found (iproute2)";
    } else if (lab.RunIn(
                   host,
                   {kTc, "qdisc", "add", "dev", "eth0", "root", "netem", "loss", pct(spec.loss),
                    "delay", ms(spec.delay_ms), ms(spec.jitter_ms), "distribution", "normal",
                    "duplicate", pct(spec.duplicate), "reorder", pct(spec.reorder)},
                   &out) == 0) {
      netem_ = true;
      how_ = "tc netem";
      return;
    }
    if (netem_error_.empty()) netem_error_ = Trim(out);
    if (!std::filesystem::exists(kIptables)) {
      error_ = "tc netem: " + netem_error_ + "; " + kIptables + " not found";
      return;
    }
    const std::string every = std::to_string(std::max(1L, std::lround(1.0 / spec.duplicate)));
    impairer_ = std::make_unique<NfqueueImpairer>(lab.NetnsPath(host), queue, spec);
    if (!impairer_->ok()) {
      error_ = "tc netem: " + netem_error_ + "; nfqueue: " + impairer_->error();
      return;
    }
    // The TEE rule comes first: its copy passes through the queue like the original.
    if (lab.RunIn(host, {kIptables, "-A",        "OUTPUT",       "-o",       "eth0",      "-p",
                         "udp",     "-d",        lab.addr(peer), "-m",       "statistic", "--mode",
                         "nth",     "--every",   every,          "--packet", "0",         "-j",
                         "TEE",     "--gateway", lab.addr(peer)},
                  &out) != 0 ||
        lab.RunIn(host,
                  {kIptables, "-A", "OUTPUT", "-o", "eth0", "-p", "udp", "-j", "NFQUEUE",
                   "--queue-num", std::to_string(queue)},
                  &out) != 0) {
      error_ = "tc netem: " + netem_error_ + "; iptables: " + out;
      return;
    }
    how_ = "user-space impairer (NFQUEUE; this kernel has no netem: " + netem_error_ + ")";
  }

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  const std::string& how() const { return how_; }

  // What was done so far. netem: from `tc -s -j qdisc` (drops, and sent less the datagrams the
  // host offered is not known, so duplicates and reordering read 0 with reorder_known false).
  LinkCounts Counts() const {
    LinkCounts c;
    std::string out;
    if (netem_) {
      if (lab_.RunIn(host_, {kTc, "-s", "-j", "qdisc", "show", "dev", "eth0"}, &out) == 0) {
        const auto open = out.find('[');
        const nlohmann::json j = open == std::string::npos
                                     ? nlohmann::json()
                                     : nlohmann::json::parse(out.substr(open), nullptr, false);
        for (const auto& q : j.is_array() ? j : nlohmann::json::array()) {
          if (q.value("kind", "") != "netem") continue;
          c.dropped = q.value("drops", std::uint64_t{0});
          c.queued = q.value("packets", std::uint64_t{0}) + c.dropped;
        }
      }
      return c;
    }
    if (!impairer_) return c;
    c = impairer_->counts();
    // The TEE rule's packet count: the duplicates made.
    if (lab_.RunIn(host_, {kIptables, "-L", "OUTPUT", "-v", "-x", "-n"}, &out) == 0) {
      std::istringstream in(out);
      std::string line;
      while (std::getline(in, line)) {
        std::istringstream f(line);
        std::uint64_t pkts = 0;
        std::string bytes, target;
        if (f >> pkts >> bytes >> target && target == "TEE") c.duplicated = pkts;
      }
    }
    return c;
  }

 private:
  static std::string Trim(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    return s;
  }

  const NetnsLab& lab_;
  std::string host_, how_, error_, netem_error_;
  bool netem_ = false;
  std::unique_ptr<NfqueueImpairer> impairer_;
};

}  // namespace goniobias::service::testing
