// Compensation's memory: `serve --compensation true` adds a writer of corrected-sample batches.
// Fast DDS's default memory policy preallocated every one of its history slots at the largest
// batch (~49 KiB), 289 MB resident before the first sample at the default 1,000 channels against
// 43 MB without compensation. Its slots now grow on demand (service/dds/endpoints.h).
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>

#include "integration/process_util.h"

namespace goniobias::service {
namespace {

using std::chrono::seconds;
using testing::Child;

using testing::kExe;

// VmRSS of a process in kB, 0 when unreadable.
std::int64_t ResidentKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) {
      std::istringstream fields(line.substr(6));
      std::int64_t kb = 0;
      fields >> kb;
      return kb;
    }
  }
  return 0;
}

// Starts `serve` with or without compensation, waits until its HTTP endpoint answers /readyz (it
// starts after every DDS endpoint was created, so every preallocation is done; with no peer on
// the domain the answer is "not ready: no DDS peer") and returns its resident memory.
std::int64_t ReadyServiceResidentKb(bool compensation, int k) {
  const int domain = testing::TestDomain(k);
  const std::string dir = testing::TempDir(compensation ? "comp_mem_on" : "comp_mem_off");
  const int http_port = 20000 + static_cast<int>((::getpid() + 7919 + k) % 20000);
  Child serve({kExe, "serve", "--domain", std::to_string(domain), "--compensation",
               compensation ? "true" : "false", "--http-port", std::to_string(http_port)},
              dir + "/serve.out", dir + "/serve.err");
  EXPECT_TRUE(serve.started());
  const bool ready = testing::WaitUntil(
      [&] {
        const std::string r = testing::HttpGet(http_port, "/readyz");
        return r.find("\r\n\r\nready") != std::string::npos ||
               r.find("no DDS peer") != std::string::npos;
      },
      seconds(30));
  EXPECT_TRUE(ready) << serve.Stderr();
  const std::int64_t kb = ResidentKb(serve.pid());
  serve.Signal(SIGTERM);
  EXPECT_EQ(serve.Wait(seconds(20)), 0) << serve.Stderr();
  return kb;
}

TEST(CompensationMemory, TheCorrectedWriterCostsTensOfMegabytesAtMostBeforeTheFirstSample) {
  const std::int64_t plain_kb = ReadyServiceResidentKb(false, 3);
  const std::int64_t compensated_kb = ReadyServiceResidentKb(true, 4);
  ASSERT_GT(plain_kb, 0);
  ASSERT_GT(compensated_kb, 0);
  std::printf("[ MEMORY   ] serve resident when ready: %lld kB plain, %lld kB with compensation\n",
              static_cast<long long>(plain_kb), static_cast<long long>(compensated_kb));
  EXPECT_LT(compensated_kb - plain_kb, 32 * 1024) << "compensation adds more than 32 MB";
}

}  // namespace
}  // namespace goniobias::service
