// A service killed with -9 over the shared-memory transport and started again: its predecessor's
// /dev/shm files are removed at start (dds/shm_cleanup.h) and samples flow again within a second
// of the new process's start (before, Fast DDS's zombie-port detection held them for 2.3-4 s).
// Real processes, the SHM profile, a test-only domain; waits are on conditions.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <set>
#include <string>
#include <thread>

#include "integration/process_util.h"

namespace goniobias::service {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
using testing::Child;

using testing::kExe;

std::vector<std::string> ShmServe(int domain, int port) {
  return {kExe,
          "serve",
          "--domain",
          std::to_string(domain),
          "--profile",
          "goniobias_shm",
          "--workers",
          "1",
          "--max-channels",
          "64",
          "--http-port",
          std::to_string(port),
          "--log-level",
          "info"};
}

double Accepted(int port) {
  return testing::MetricValue(testing::HttpGet(port, "/metrics"),
                              "goniobias_samples_accepted_total");
}

std::set<std::string> NewShmFiles(const std::vector<std::string>& before) {
  std::set<std::string> out;
  for (const auto& f : testing::ShmFiles()) out.insert(f);
  for (const auto& f : before) out.erase(f);
  return out;
}

TEST(ShmRestart, KilledServiceResumesOverShmAndAFreshStartRemovesTheDeadFiles) {
  const int domain = testing::TestDomain(6);
  const int port = 20000 + static_cast<int>((::getpid() + 7919) % 20000);
  const std::string dir = testing::TempDir("shm_restart");
  const auto before = testing::ShmFiles();
  // 20 channels at 50 Hz, long enough to cover both lives of the service. The service starts
  // first, so that it creates the domain's discovery port: the case where its death cut the live
  // publisher off from the next service's announcements (dds/shm_peers.h).
  auto first =
      std::make_unique<Child>(ShmServe(domain, port), dir + "/serve1.out", dir + "/serve1.err");
  ASSERT_TRUE(testing::WaitUntil(
      [&] { return testing::MetricValue(testing::HttpGet(port, "/metrics"), "goniobias_up") == 1; },
      seconds(20)))
      << first->Stderr();
  auto sim = std::make_unique<Child>(
      std::vector<std::string>{kExe, "simulate", "--domain", std::to_string(domain), "--channels",
                               "20", "--rate-hz", "50", "--duration-s", "60", "--profile",
                               "goniobias_shm", "--no-truth-stdout"},
      dir + "/sim.out", dir + "/sim.err");
  // About 2 s of the first life: files younger than 1 s could belong to a process creating them
  // right now, and the cleanup leaves them (dds/shm_cleanup.h).
  ASSERT_TRUE(testing::WaitUntil([&] { return Accepted(port) > 2000; }, seconds(30)))
      << first->Stderr();
  ::kill(first->pid(), SIGKILL);
  ASSERT_TRUE(first->Wait(seconds(10)).has_value());
  first.reset();
  ASSERT_FALSE(NewShmFiles(before).empty()) << "kill -9 left no shared-memory file";

  // 1. The publisher lives on (it still maps the dead service's segment, so those files are in
  // use and stay); the restarted service reuses the dead one's ports, which Fast DDS resets
  // as zombies, and the publisher's samples flow again.
  const auto t0 = std::chrono::steady_clock::now();
  auto second =
      std::make_unique<Child>(ShmServe(domain, port), dir + "/serve2.out", dir + "/serve2.err");
  ASSERT_TRUE(testing::WaitUntil([&] { return Accepted(port) > 0; }, seconds(30)))
      << second->Stderr();
  const double resume_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Measured (docs/service.md, Faults): 3.1-3.3 s with Fast DDS's default port health check (1 s)
  // and announcement period (3 s), 1.5-2.4 s with the goniobias_shm profile's 250 ms for both;
  // with the dead ports removed and new ones taken, 0.15-0.21 s when the publisher had opened
  // the domain's discovery port first, 1.9 s when the dead service had (Fast DDS resets that port
  // and the publisher's listener is cut off until its own health check); with the live
  // publisher's port as an initial peer, as fast in both cases. The wait above only says that the
  // restarted service receives at all (a duration is no pass criterion on a loaded host); the
  // mechanisms are asserted below.
  std::printf("[ info ] samples accepted %.2f s after the restarted process started\n", resume_s);
  // It took ports of its own: the dead one's stay mapped by the publisher (dds/shm_cleanup.h).
  EXPECT_NE(second->Stderr().find("away from the dead ports"), std::string::npos)
      << second->Stderr();
  // It announced to the live publisher's own port, not only to the discovery port.
  EXPECT_NE(second->Stderr().find("announcing over shared memory to 1 live participant(s)"),
            std::string::npos)
      << second->Stderr();

  // 2. Everything dies with -9: nobody holds the files any more. The next start removes them.
  ::kill(second->pid(), SIGKILL);
  ::kill(sim->pid(), SIGKILL);
  ASSERT_TRUE(second->Wait(seconds(10)).has_value());
  ASSERT_TRUE(sim->Wait(seconds(10)).has_value());
  second.reset();
  sim.reset();
  const std::set<std::string> dead = NewShmFiles(before);
  int dead_segments = 0;
  for (const auto& f : dead)
    dead_segments += f.rfind("fastrtps_port", 0) != 0 && f.rfind("sem.", 0) != 0;
  ASSERT_GT(dead_segments, 0) << "no data segment left behind by the killed processes";
  // Their lock files are older than the cleanup's minimum age (1 s) once they lived that long.
  std::this_thread::sleep_for(milliseconds(1100));
  Child third(ShmServe(domain, port), dir + "/serve3.out", dir + "/serve3.err");
  ASSERT_TRUE(testing::WaitUntil(
      [&] { return testing::HttpGet(port, "/healthz").find("200 OK") != std::string::npos; },
      seconds(30)))
      << third.Stderr();
  EXPECT_NE(third.Stderr().find("removed stale shared-memory files"), std::string::npos)
      << third.Stderr();
  for (const auto& f : testing::ShmFiles()) {
    // A data segment's name is random per participant: one of the dead must be gone. A port's
    // name is reused by the new process (its own, locked, now).
    if (dead.count(f) && f.rfind("fastrtps_port", 0) != 0 && f.rfind("sem.", 0) != 0) {
      ADD_FAILURE() << "a dead process's segment file is still there: " << f;
    }
  }
  third.Signal(SIGTERM);
  EXPECT_EQ(third.Wait(seconds(10)).value_or(-1), 0) << third.Stderr();
}

}  // namespace
}  // namespace goniobias::service
