// CleanStaleShm on a scratch directory laid out as Fast DDS lays out /dev/shm: only the files of
// segments and ports whose lock no one holds, and that are old enough, are removed.
#include "dds/shm_cleanup.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace goniobias::service {
namespace {

namespace fs = std::filesystem;

class ShmCleanupTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/goniobias_shm_test_XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    for (const int fd : held_fds_) ::close(fd);
    fs::remove_all(dir_);
  }
  // Creates the file, with its modification time age_s seconds in the past.
  void Make(const std::string& name, int age_s = 60) {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path).put('x');
    const struct timespec t[2] = {{time(nullptr) - age_s, 0}, {time(nullptr) - age_s, 0}};
    ASSERT_EQ(::utimensat(AT_FDCWD, path.c_str(), t, 0), 0);
  }
  // Holds a flock on the file, as its live owner (exclusive) or a live listener of a multicast
  // port (shared) would (another open file description: flock conflicts across them even within
  // one process).
  void Hold(const std::string& name, bool shared = false) {
    const int fd = ::open((dir_ + "/" + name).c_str(), O_WRONLY | O_APPEND);
    ASSERT_GE(fd, 0);
    held_fds_.push_back(fd);
    ASSERT_EQ(::flock(fd, (shared ? LOCK_SH : LOCK_EX) | LOCK_NB), 0);
  }
  bool Exists(const std::string& name) const { return fs::exists(dir_ + "/" + name); }

  std::string dir_;
  std::vector<int> held_fds_;
};

TEST_F(ShmCleanupTest, RemovesOnlyWhatNoLiveProcessHolds) {
  // A dead participant: data segment and its lock, nobody holds it.
  Make("fastrtps_0f82c07a57fe3eb4");
  Make("fastrtps_0f82c07a57fe3eb4_el");
  // A live participant: its lock is held.
  Make("fastrtps_1111222233334444");
  Make("fastrtps_1111222233334444_el");
  Hold("fastrtps_1111222233334444_el");
  // A dead unicast port, and a multicast port whose opener died (kept: see below), each with its
  // semaphore file.
  Make("fastrtps_port26660");
  Make("fastrtps_port26660_el");
  Make("sem.fastrtps_port26660_mutex");
  Make("fastrtps_port26650");
  Make("fastrtps_port26650_sl");
  Make("sem.fastrtps_port26650_mutex");
  // Being created right now: unlocked but fresh. (The file times have whole seconds and a
  // sanitizer build is slow: the age limit below is far from both 0 s and the dead files' 60 s.)
  Make("fastrtps_aaaabbbbccccdddd", 0);
  Make("fastrtps_aaaabbbbccccdddd_el", 0);
  // Not Fast DDS's.
  Make("libpod_lock");
  Make("fastrtps_short_el");

  const ShmCleanup r = CleanStaleShm(dir_, 30000);
  EXPECT_EQ(r.segments_removed, 1);
  EXPECT_EQ(r.ports_removed, 1);
  EXPECT_EQ(r.multicast_kept, 1);
  EXPECT_EQ(r.in_use, 1);
  EXPECT_EQ(r.too_recent, 1);
  EXPECT_TRUE(r.errors.empty()) << r.errors.front();
  EXPECT_EQ(r.removed_ports, std::vector<int>{26660});
  EXPECT_TRUE(r.live_ports.empty());

  for (const char* gone :
       {"fastrtps_0f82c07a57fe3eb4", "fastrtps_0f82c07a57fe3eb4_el", "fastrtps_port26660",
        "fastrtps_port26660_el", "sem.fastrtps_port26660_mutex"}) {
    EXPECT_FALSE(Exists(gone)) << gone;
  }
  for (const char* kept :
       {"fastrtps_1111222233334444", "fastrtps_1111222233334444_el", "fastrtps_aaaabbbbccccdddd",
        "fastrtps_aaaabbbbccccdddd_el", "libpod_lock", "fastrtps_short_el", "fastrtps_port26650",
        "fastrtps_port26650_sl", "sem.fastrtps_port26650_mutex"}) {
    EXPECT_TRUE(Exists(kept)) << kept;
  }
}

// The discovery (multicast) port: only its first opener holds its `_sl` lock, so a free lock does
// not mean that nobody listens (a live publisher that opened it later holds no lock on it).
// Before, the port of a dead first opener was removed, and the publisher and the restarted service
// no longer heard each other's announcements. It is never removed now, held or not.
TEST_F(ShmCleanupTest, AMulticastPortIsNeverRemovedWhateverItsLock) {
  Make("fastrtps_port26650");
  Make("fastrtps_port26650_sl");
  Make("sem.fastrtps_port26650_mutex");
  Make("fastrtps_port26660");
  Make("fastrtps_port26660_el");
  const ShmCleanup r = CleanStaleShm(dir_, 30000);
  EXPECT_EQ(r.multicast_kept, 1);
  EXPECT_EQ(r.in_use, 0);
  EXPECT_EQ(r.removed_ports, std::vector<int>{26660});
  for (const char* kept :
       {"fastrtps_port26650", "fastrtps_port26650_sl", "sem.fastrtps_port26650_mutex"}) {
    EXPECT_TRUE(Exists(kept)) << kept;
  }
  EXPECT_FALSE(Exists("fastrtps_port26660"));
}

TEST_F(ShmCleanupTest, ReportsTheNumbersOfLivePorts) {
  Make("fastrtps_port7412");
  Make("fastrtps_port7412_el");
  Hold("fastrtps_port7412_el");
  const ShmCleanup r = CleanStaleShm(dir_, 30000);
  EXPECT_EQ(r.live_ports, std::vector<int>{7412});
  EXPECT_TRUE(r.removed_ports.empty());
}

// Domain 77: ports from 7400 + 250 * 77 = 26650 (the shared multicast discovery port);
// participant p listens on 26660 + 2p (metatraffic) and 26661 + 2p (user data).
TEST(ParticipantIdAvoiding, TakesTheLowestIdWhosePortsAreNeitherDeadNorLive) {
  // Nothing dead on this domain (another domain's ports, the multicast port): Fast DDS chooses.
  EXPECT_EQ(ParticipantIdAvoiding(77, {}, {26660}), -1);
  EXPECT_EQ(ParticipantIdAvoiding(77, {26650}, {}), -1);
  EXPECT_EQ(ParticipantIdAvoiding(77, {7410, 7411}, {}), -1);
  // The dead service was participant 0; the publisher that outlived it is participant 1.
  EXPECT_EQ(ParticipantIdAvoiding(77, {26660, 26661, 26650}, {26662, 26663}), 2);
  // Only its user-data port was left: id 0 is still avoided.
  EXPECT_EQ(ParticipantIdAvoiding(77, {26661}, {}), 1);
  // A dead participant 3 with 0..2 free: 0.
  EXPECT_EQ(ParticipantIdAvoiding(77, {26666, 26667}, {}), 0);
}

TEST_F(ShmCleanupTest, AMissingDirectoryIsAnErrorNotACrash) {
  const ShmCleanup r = CleanStaleShm(dir_ + "/absent");
  EXPECT_EQ(r.segments_removed + r.ports_removed + r.in_use, 0);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_NE(r.errors[0].find("absent"), std::string::npos);
}

}  // namespace
}  // namespace goniobias::service
