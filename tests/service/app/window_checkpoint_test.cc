// The window checkpoint of `serve`: its directory is created at start (or the service refuses to
// start, saying why), it is written there, and /readyz reports a checkpoint that fails to be
// written until a write succeeds again; on a full or read-only disk (a tmpfs of the test's own)
// the failure is logged once, the last file stays whole, and writing resumes by itself; a damaged
// file is refused at start. Real files; no DDS.
#include "app/window_checkpoint.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>

#include "app/readiness.h"
#include "common/clock.h"
#include "pool/checkpoint.h"
#include "service/app/log_capture.h"
#include "service/store/tmpfs_mount.h"

namespace goniobias::service {
namespace {

namespace fs = std::filesystem;

fs::path FreshDir(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("goniobias_ckpt_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  return p;
}

// A drained pool of two channels with samples in their windows.
struct TwoChannels {
  WorkerPool pool{[] {
                    PoolOptions o;
                    o.workers = 1;
                    o.queue_capacity = 1024;
                    return o;
                  }(),
                  nullptr};
  TwoChannels() {
    pool.Start();
    for (std::uint64_t i = 1; i <= 20; ++i) {
      for (const char* id : {"s/a", "s/b"}) {
        InputSample s;
        s.seq = i;
        s.sample.t_ns = static_cast<std::int64_t>(i) * 100'000'000;
        s.sample.alpha_rad = 0.01 * static_cast<double>(i);
        s.sample.beta_rad = std::atan(std::tan(0.7) * std::sin(s.sample.alpha_rad));
        s.sample.sigma_beta_rad = s.sample.sigma_alpha_rad = 1e-5;
        pool.Submit(id, s, 1);
      }
    }
    pool.StopAndDrain();
  }
};

TEST(WindowCheckpoint, CreatesItsMissingDirectoryAtStartAndWritesThere) {
  const fs::path root = FreshDir("missing");
  CheckpointConfig c;
  c.dir = (root / "nested" / "ckpt").string();
  WindowCheckpoint sut(c);
  EXPECT_TRUE(fs::is_directory(c.dir)) << "created at start, before any write";
  TwoChannels two;
  sut.MaybeWrite(two.pool, SteadyMs(), true);
  EXPECT_EQ(sut.failure(), "");
  bool missing = true;
  const CheckpointReadResult r = ReadCheckpointFile(sut.path(), &missing);
  EXPECT_FALSE(missing);
  EXPECT_EQ(r.error, "");
  EXPECT_EQ(r.channels.size(), 2u);
  fs::remove_all(root);
}

TEST(WindowCheckpoint, RefusesToStartWhenTheDirectoryCannotBeCreated) {
  const fs::path root = FreshDir("underfile");
  fs::create_directories(root);
  const fs::path file = root / "a_file";
  std::ofstream(file) << "not a directory\n";
  CheckpointConfig c;
  c.dir = (file / "ckpt").string();
  try {
    WindowCheckpoint sut(c);
    ADD_FAILURE() << "started with checkpoint.dir under a file";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("checkpoint.dir"), std::string::npos) << what;
    EXPECT_NE(what.find(c.dir), std::string::npos) << what;
  }
  fs::remove_all(root);
}

TEST(ServeReadiness, ReportsAWindowCheckpointThatFailsUntilItIsWrittenAgain) {
  const fs::path root = FreshDir("readyz");
  CheckpointConfig c;
  c.dir = (root / "ckpt").string();
  fs::create_directories(c.dir);
  WindowCheckpoint sut(c);
  TwoChannels two;
  ReadinessInputs in;
  in.dds_peer = true;
  in.checkpoint = &sut;
  sut.MaybeWrite(two.pool, SteadyMs(), true);
  EXPECT_TRUE(ServeReadiness(two.pool, in).first) << ServeReadiness(two.pool, in).second;

  // The directory replaced by a file under the running service: no write can succeed.
  fs::remove_all(c.dir);
  std::ofstream(c.dir) << "in the way\n";
  sut.MaybeWrite(two.pool, SteadyMs(), true);
  EXPECT_NE(sut.failure(), "");
  const HttpEndpoint::Readiness failing = ServeReadiness(two.pool, in);
  EXPECT_FALSE(failing.first);
  EXPECT_NE(failing.second.find("window checkpoint"), std::string::npos) << failing.second;

  // Removed again: the next write recreates the directory and the service is ready again.
  fs::remove(c.dir);
  sut.MaybeWrite(two.pool, SteadyMs(), true);
  EXPECT_EQ(sut.failure(), "");
  EXPECT_TRUE(ServeReadiness(two.pool, in).first) << ServeReadiness(two.pool, in).second;
  EXPECT_TRUE(fs::exists(sut.path()));
  fs::remove_all(root);
}

// A checkpoint on a disk of the test's own that refuses (`refuse`) and then writes again
// (`restore`): one log line for the condition, /readyz failing meanwhile, the last file whole,
// then one line when it is written again.
void ExpectFailsOnceThenRecovers(test_util::TmpfsMount& m, const std::function<void()>& refuse,
                                 const std::function<void()>& restore, const std::string& why) {
  CheckpointConfig c;
  c.dir = (m.dir() / "ckpt").string();
  WindowCheckpoint sut(c);
  TwoChannels two;
  ReadinessInputs in;
  in.dds_peer = true;
  in.checkpoint = &sut;
  test_util::LogCapture log;
  sut.MaybeWrite(two.pool, SteadyMs(), true);
  ASSERT_EQ(sut.failure(), "");
  refuse();
  for (int i = 0; i < 5; ++i) sut.MaybeWrite(two.pool, SteadyMs(), true);
  EXPECT_NE(sut.failure().find(why), std::string::npos) << sut.failure();
  const HttpEndpoint::Readiness failing = ServeReadiness(two.pool, in);
  EXPECT_FALSE(failing.first);
  EXPECT_NE(failing.second.find("window checkpoint failing"), std::string::npos) << failing.second;
  EXPECT_EQ(log.Lines("window checkpoint not written"), 1) << log.text();
  EXPECT_FALSE(fs::exists(sut.path() + ".tmp")) << "a failed write leaves no partial file";
  bool missing = true;
  const CheckpointReadResult last = ReadCheckpointFile(sut.path(), &missing);
  EXPECT_EQ(last.error, "") << "the last checkpoint stays whole";
  EXPECT_EQ(last.channels.size(), 2u);
  restore();
  sut.MaybeWrite(two.pool, SteadyMs(), true);
  EXPECT_EQ(sut.failure(), "");
  EXPECT_TRUE(ServeReadiness(two.pool, in).first) << ServeReadiness(two.pool, in).second;
  EXPECT_EQ(log.Lines("window checkpoint written again"), 1) << log.text();
}

TEST(WindowCheckpointDisk, FullDiskFailsOnceKeepsTheLastFileAndWritesAgainWhenSpaceReturns) {
  test_util::TmpfsMount m("ckpt_full");
  if (!m.mounted()) GTEST_SKIP() << m.why_not();
  ExpectFailsOnceThenRecovers(
      m, [&] { ASSERT_GT(m.Fill(), 0u); }, [&] { m.Free(); }, "No space left");
}

TEST(WindowCheckpointDisk, ReadOnlyRemountFailsOnceAndWritesAgainWhenWritable) {
  test_util::TmpfsMount m("ckpt_ro");
  if (!m.mounted()) GTEST_SKIP() << m.why_not();
  // Between writes the checkpoint holds no file open, so the kernel lets the disk go read-only.
  ExpectFailsOnceThenRecovers(
      m, [&] { ASSERT_EQ(m.Remount(true), ""); }, [&] { ASSERT_EQ(m.Remount(false), ""); },
      "Read-only file system");
}

TEST(WindowCheckpoint, DamagedFileIsRefusedAtStartSayingWhyAndMovedAside) {
  const fs::path root = FreshDir("damaged");
  CheckpointConfig c;
  c.dir = (root / "ckpt").string();
  WindowCheckpoint sut(c);
  {
    TwoChannels two;
    sut.MaybeWrite(two.pool, SteadyMs(), true);
  }
  const auto size = fs::file_size(sut.path());
  fs::resize_file(sut.path(), size / 2);
  PoolOptions o;
  o.workers = 1;
  WorkerPool fresh(o, nullptr);
  test_util::LogCapture log;
  sut.Restore(fresh);
  EXPECT_EQ(log.Lines("window checkpoint refused"), 1) << log.text();
  EXPECT_EQ(log.Lines("moved aside"), 1) << log.text();
  EXPECT_EQ(fresh.registry().live(), 0u) << "nothing of a damaged file is loaded";
  EXPECT_TRUE(fs::exists(sut.path() + ".corrupt"));
  EXPECT_FALSE(fs::exists(sut.path()));
  fs::remove_all(root);
}

}  // namespace
}  // namespace goniobias::service
