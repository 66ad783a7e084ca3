// Liveness and readiness of `goniobias serve` as a probe sees them (real processes, loopback):
// /readyz is not ready while the service has no DDS peer and becomes ready once the discovery
// server it was pointed at starts later, while /healthz stays 200 throughout; a second instance
// cannot take a port that another one serves.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

#include "integration/process_util.h"

namespace goniobias::service {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;
using testing::Child;

using testing::kDiscoveryServer;
using testing::kExe;

// The HTTP status line of GET path, "" while nothing answers.
std::string StatusOf(int port, const std::string& path) {
  const std::string r = testing::HttpGet(port, path);
  return r.substr(0, r.find('\r'));
}

bool WaitForStatus(int port, const std::string& path, const std::string& code, seconds deadline) {
  return testing::WaitUntil([&] { return StatusOf(port, path).find(code) != std::string::npos; },
                            deadline);
}

std::vector<std::string> ServeArgs(int domain, int port) {
  return {
      kExe,        "serve", "--domain",    std::to_string(domain), "--profile",   "goniobias_udp",
      "--workers", "1",     "--http-port", std::to_string(port),   "--log-level", "info"};
}

TEST(Readiness, NotReadyUntilTheDiscoveryServerStartsWhileLivenessStaysOk) {
  if (!std::filesystem::exists(kDiscoveryServer)) {
    GTEST_SKIP() << kDiscoveryServer << " not found (fastdds-tools)";
  }
  const int domain = testing::TestDomain(8);
  const int port = 21000 + static_cast<int>(::getpid() % 20000);
  const int ds_port = 12000 + static_cast<int>(::getpid() % 1000);
  const std::string dir = testing::TempDir("readyz");
  // The service (a child inheriting this environment) is a client of a server not yet running.
  ::setenv("ROS_DISCOVERY_SERVER", ("127.0.0.1:" + std::to_string(ds_port)).c_str(), 1);
  Child serve(ServeArgs(domain, port), dir + "/serve.out", dir + "/serve.err");
  ::unsetenv("ROS_DISCOVERY_SERVER");
  ASSERT_TRUE(WaitForStatus(port, "/healthz", "200", seconds(20))) << serve.Stderr();
  // Not ready, with the reason, for as long as no peer exists (checked over two seconds).
  for (int i = 0; i < 4; ++i) {
    const std::string r = testing::HttpGet(port, "/readyz");
    EXPECT_NE(r.find("503"), std::string::npos) << r;
    EXPECT_NE(r.find("no DDS peer"), std::string::npos) << r;
    EXPECT_NE(StatusOf(port, "/healthz").find("200"), std::string::npos);
    std::this_thread::sleep_for(milliseconds(500));
  }
  Child discovery({kDiscoveryServer, "-i", "0", "-l", "127.0.0.1", "-p", std::to_string(ds_port)},
                  dir + "/ds.out", dir + "/ds.err");
  ASSERT_TRUE(discovery.started());
  EXPECT_TRUE(WaitForStatus(port, "/readyz", "200", seconds(20)))
      << testing::HttpGet(port, "/readyz") << serve.Stderr();
  EXPECT_NE(StatusOf(port, "/healthz").find("200"), std::string::npos);
  serve.Signal(SIGTERM);
  EXPECT_EQ(serve.Wait(seconds(10)).value_or(-1), 0) << serve.Stderr();
  discovery.Signal(SIGINT);  // the server stops on SIGINT
  (void)discovery.Wait(seconds(5));
}

// Fast DDS resolves ROS_DISCOVERY_SERVER's names once and drops one that does not resolve; serve
// waits for the name instead, alive and not ready, and still stops cleanly on SIGTERM.
TEST(Readiness, WaitsForAnUnresolvableDiscoveryServerNameAliveButNotReady) {
  const int domain = testing::TestDomain(8);
  const int port = 23000 + static_cast<int>(::getpid() % 20000);
  const std::string dir = testing::TempDir("dsname");
  ::setenv("ROS_DISCOVERY_SERVER", "goniobias-ds.invalid:11811", 1);
  Child serve(ServeArgs(domain, port), dir + "/serve.out", dir + "/serve.err");
  ::unsetenv("ROS_DISCOVERY_SERVER");
  ASSERT_TRUE(WaitForStatus(port, "/healthz", "200", seconds(20))) << serve.Stderr();
  const std::string r = testing::HttpGet(port, "/readyz");
  EXPECT_NE(r.find("503"), std::string::npos) << r;
  EXPECT_NE(r.find("discovery server name 'goniobias-ds.invalid' does not resolve"),
            std::string::npos)
      << r;
  serve.Signal(SIGTERM);
  EXPECT_EQ(serve.Wait(seconds(10)).value_or(-1), 0) << serve.Stderr();
  EXPECT_NE(serve.Stderr().find("retrying every second"), std::string::npos) << serve.Stderr();
}

TEST(Readiness, ASecondInstanceCannotTakeAServedPortAndSaysWhy) {
  const int domain = testing::TestDomain(9);
  const int port = 22000 + static_cast<int>(::getpid() % 20000);
  const std::string dir = testing::TempDir("port");
  Child first(ServeArgs(domain, port), dir + "/first.out", dir + "/first.err");
  ASSERT_TRUE(WaitForStatus(port, "/healthz", "200", seconds(20))) << first.Stderr();
  Child second(ServeArgs(domain + 1, port), dir + "/second.out", dir + "/second.err");
  const auto rc = second.Wait(seconds(20));
  ASSERT_TRUE(rc.has_value()) << "the second instance kept running on a port already served";
  EXPECT_NE(*rc, 0);
  EXPECT_NE(second.Stderr().find("cannot bind 127.0.0.1:" + std::to_string(port)),
            std::string::npos)
      << second.Stderr();
  first.Signal(SIGTERM);
  EXPECT_EQ(first.Wait(seconds(10)).value_or(-1), 0) << first.Stderr();
}

}  // namespace
}  // namespace goniobias::service
