// The sensor store on a disk that refuses: a full tmpfs, a read-only one, the file removed under
// the open store, and a second process on the same directory. What is asserted: every write is
// whole or absent (a restart reads back exactly the writes that returned true, with SQLite's check
// passing), the refusal is named (condition()), the store writes again by itself when the disk
// does, a removed file loses nothing, and a second store on one directory is refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "service/store/tmpfs_mount.h"
#include "store/sensor_store.h"

namespace goniobias::service {
namespace {

namespace fs = std::filesystem;
using goniobias::test_util::TmpfsMount;

core::PassEstimate Pass(int index) {
  core::PassEstimate p;
  p.index = index;
  p.t_first_ns = (index + 1) * 3600'000'000'000LL;
  p.t_last_ns = p.t_first_ns + 300'000'000'000;
  p.n_raw_samples = 600;
  p.end = core::PassEnd::kGap;
  p.estimate.status = core::EstimateStatus::kOk;
  p.estimate.s_beta_rad = 1.5e-4 + 1e-7 * index;
  p.estimate.sigma_s_beta_rad = 1.5e-5;
  return p;
}

// Sensor "S"'s estimate_seq-th pass (1-based), its estimate filled enough to be a real row.
bool Write(SensorStore& store, std::uint64_t seq) {
  core::SensorEstimate e;
  e.s_beta_rad = 1.5e-4;
  e.sigma_s_beta_rad = 1e-5;
  e.passes_seen = e.passes_used = static_cast<int>(seq);
  e.reason = "a reason long enough to take some room in every row of the store, as real ones do";
  return store.Record("S", seq, "S/F1", Pass(static_cast<int>(seq) - 1), e,
                      static_cast<std::int64_t>(seq));
}

// A restart: what the store holds of "S", checked (a rebuilt store would say it was unreadable).
std::size_t PassesAfterRestart(const std::string& dir) {
  SensorStore::OpenReport r;
  auto store = SensorStore::Open(dir, &r);
  EXPECT_FALSE(r.rebuilt) << "the store was unreadable after the fault: " << r.problem;
  const auto it = r.sensors.find("S");
  return it == r.sensors.end() ? 0 : it->second.passes.size();
}

// A store under `dir` holding passes 1..n of "S", closed again.
void StoreWithPasses(const std::string& dir, std::uint64_t n) {
  SensorStore::OpenReport r;
  auto store = SensorStore::Open(dir, &r);
  for (std::uint64_t seq = 1; seq <= n; ++seq)
    ASSERT_TRUE(Write(*store, seq)) << store->last_error();
}

// A fresh directory on the ordinary temporary disk (no tmpfs needed).
std::string FreshDiskDir(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("goniobias_store_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p.string();
}

#define SKIP_UNLESS_MOUNTED(m) \
  if (!(m).mounted()) GTEST_SKIP() << (m).why_not()

TEST(SensorStoreDisk, FullDiskRefusesWholeWritesAsDiskFullAndWritesAgainWhenSpaceReturns) {
  TmpfsMount m("store_full");
  SKIP_UNLESS_MOUNTED(m);
  const std::string dir = (m.dir() / "store").string();
  std::uint64_t seq = 0, stored = 0;
  {
    SensorStore::OpenReport r;
    auto sut = SensorStore::Open(dir, &r);
    for (int i = 0; i < 10; ++i) stored += Write(*sut, ++seq) ? 1 : 0;
    ASSERT_EQ(stored, 10u) << sut->last_error();
    ASSERT_GT(m.Fill(), 0u);
    int refused = 0;
    // The log's free pages take a few writes; then every write is refused.
    for (int i = 0; i < 400 && refused < 20; ++i) {
      if (Write(*sut, ++seq)) {
        ++stored;
      } else {
        ++refused;
        EXPECT_EQ(sut->condition(), SensorStore::kDiskFull) << sut->last_error();
      }
    }
    ASSERT_EQ(refused, 20) << "the full disk never refused a write";
    m.Free();
    EXPECT_TRUE(Write(*sut, ++seq)) << sut->last_error();
    ++stored;
    EXPECT_EQ(sut->condition(), "");
  }
  EXPECT_EQ(PassesAfterRestart(dir), stored) << "exactly the writes that returned true";
}

TEST(SensorStoreDisk, RestartOnAFullDiskLoadsEverythingAndWritesWhenSpaceReturns) {
  TmpfsMount m("store_full_start");
  SKIP_UNLESS_MOUNTED(m);
  const std::string dir = (m.dir() / "store").string();
  StoreWithPasses(dir, 10);
  ASSERT_GT(m.Fill(), 0u);
  SensorStore::OpenReport r;
  auto sut = SensorStore::Open(dir, &r);
  EXPECT_FALSE(r.rebuilt) << "a full disk is not a damaged file: " << r.problem;
  EXPECT_NE(r.read_only.find(SensorStore::kDiskFull), std::string::npos) << r.read_only;
  EXPECT_EQ(sut->condition(), SensorStore::kDiskFull) << "degraded before the first write";
  ASSERT_EQ(r.sensors.count("S"), 1u);
  EXPECT_EQ(r.sensors.at("S").passes.size(), 10u);
  EXPECT_FALSE(Write(*sut, 11));
  EXPECT_EQ(sut->condition(), SensorStore::kDiskFull) << sut->last_error();
  m.Free();
  EXPECT_TRUE(Write(*sut, 11)) << sut->last_error();
  sut.reset();
  EXPECT_EQ(PassesAfterRestart(dir), 11u);
}

TEST(SensorStoreDisk, ReadOnlyDiskAtStartNeverMovesTheFileAsideAndWritesWhenWritableAgain) {
  TmpfsMount m("store_ro");
  SKIP_UNLESS_MOUNTED(m);
  const std::string dir = (m.dir() / "store").string();
  StoreWithPasses(dir, 5);
  ASSERT_EQ(m.Remount(true), "");
  std::unique_ptr<SensorStore> sut;
  try {
    SensorStore::OpenReport r;
    sut = SensorStore::Open(dir, &r);
    EXPECT_FALSE(r.rebuilt) << "a read-only disk is not a damaged file: " << r.problem;
    EXPECT_EQ(r.sensors.at("S").passes.size(), 5u);
    EXPECT_FALSE(Write(*sut, 6));
    EXPECT_EQ(sut->condition(), SensorStore::kReadOnly) << sut->last_error();
    EXPECT_FALSE(Write(*sut, 6));
    EXPECT_EQ(sut->condition(), SensorStore::kReadOnly) << sut->last_error();
  } catch (const std::runtime_error& e) {
    ADD_FAILURE() << "a store on a read-only disk must open for reading: " << e.what();
  }
  ASSERT_EQ(m.Remount(false), "");
  if (sut) {
    EXPECT_TRUE(Write(*sut, 6)) << sut->last_error();
    EXPECT_EQ(sut->condition(), "");
    sut.reset();
  }
  EXPECT_EQ(PassesAfterRestart(dir), 6u);
  for (const auto& entry : fs::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().string().find(".corrupt"), std::string::npos)
        << "moved aside: " << entry.path();
  }
}

TEST(SensorStoreDisk, FileRemovedUnderTheOpenStoreIsWrittenAgainWithEveryRow) {
  const std::string dir = FreshDiskDir("removed");
  {
    SensorStore::OpenReport r;
    auto sut = SensorStore::Open(dir, &r);
    for (std::uint64_t seq = 1; seq <= 5; ++seq) ASSERT_TRUE(Write(*sut, seq));
    fs::remove(sut->path());
    for (std::uint64_t seq = 6; seq <= 8; ++seq) ASSERT_TRUE(Write(*sut, seq)) << sut->last_error();
    EXPECT_EQ(sut->recreations(), 1u);
    EXPECT_TRUE(fs::exists(sut->path()));
    // The whole directory this time (its lock file with it).
    fs::remove_all(dir);
    for (std::uint64_t seq = 9; seq <= 10; ++seq) {
      ASSERT_TRUE(Write(*sut, seq)) << sut->last_error();
    }
    EXPECT_EQ(sut->recreations(), 2u);
    EXPECT_TRUE(fs::exists(fs::path(dir) / SensorStore::kLockFileName));
  }
  EXPECT_EQ(PassesAfterRestart(dir), 10u) << "the rows written before and after the removal";
  fs::remove_all(dir);
}

TEST(SensorStoreDisk, SecondStoreOnOneDirectoryIsRefusedNamingTheHolder) {
  const std::string dir = FreshDiskDir("twice");
  SensorStore::OpenReport r;
  auto first = SensorStore::Open(dir, &r);
  ASSERT_TRUE(Write(*first, 1));
  try {
    SensorStore::OpenReport r2;
    auto second = SensorStore::Open(dir, &r2);
    ADD_FAILURE() << "a second store opened the directory the first one writes";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("in use by another process"), std::string::npos) << what;
    EXPECT_NE(what.find("pid " + std::to_string(::getpid())), std::string::npos) << what;
    EXPECT_NE(what.find(dir), std::string::npos) << what;
  }
  EXPECT_TRUE(Write(*first, 2)) << "the first store goes on";
  first.reset();
  EXPECT_EQ(PassesAfterRestart(dir), 2u) << "free again once the first one is closed";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace goniobias::service
