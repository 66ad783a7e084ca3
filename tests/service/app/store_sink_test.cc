// The store's sink sits between the pool and the DDS sink: what it does not store it must pass on,
// every callback of the pool's sink interface, or turning the store on would silently drop a
// topic (the corrected samples were dropped so when the store and compensation met). On a disk
// that refuses (a full tmpfs of the test's own) every sensor estimate is still passed on, the
// condition is logged once, /readyz says "store degraded", and both clear with the next write.
#include "app/store_sink.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <string>

#include "app/readiness.h"
#include "service/app/log_capture.h"
#include "service/store/tmpfs_mount.h"

namespace goniobias::service {
namespace {

class CountingSink : public ForwardingSink {
 public:
  void OnEstimate(std::string_view, std::uint32_t, const core::BiasEstimate&, std::uint64_t seq,
                  bool) noexcept override {
    ++estimates;
    last_seq = seq;
  }
  void OnCorrected(std::string_view channel, std::string_view sensor, std::uint32_t,
                   std::span<const CorrectedSample> samples) noexcept override {
    corrected += samples.size();
    last_channel = std::string(channel);
    last_sensor = std::string(sensor);
  }
  void OnSensor(std::string_view, std::uint32_t, const core::SensorEstimate&,
                std::uint64_t) noexcept override {
    ++sensors;
  }
  int estimates = 0;
  std::uint64_t sensors = 0;
  std::uint64_t last_seq = 0;
  std::size_t corrected = 0;
  std::string last_channel, last_sensor;
};

TEST(StoringSink, PassesEstimatesAndCorrectedSamplesOn) {
  CountingSink next;
  // Neither call touches the store.
  StoringSink sut(&next, nullptr, 2);
  sut.OnEstimate("S1/T", 1, core::BiasEstimate{}, 7, false);
  std::array<CorrectedSample, 3> samples{};
  sut.OnCorrected("S1/T", "S1", 1, samples);
  EXPECT_EQ(next.estimates, 1);
  EXPECT_EQ(next.last_seq, 7u);
  EXPECT_EQ(next.corrected, 3u);
  EXPECT_EQ(next.last_channel, "S1/T");
  EXPECT_EQ(next.last_sensor, "S1");
}

// One finished pass of sensor "S" through the sink, as a worker hands it on.
void FinishPass(StoringSink& sut, std::uint64_t seq) {
  core::PassEstimate p;
  p.index = static_cast<int>(seq) - 1;
  p.t_first_ns = static_cast<std::int64_t>(seq) * 3600'000'000'000;
  p.t_last_ns = p.t_first_ns + 300'000'000'000;
  p.estimate.status = core::EstimateStatus::kOk;
  p.estimate.s_beta_rad = 1.5e-4;
  p.estimate.sigma_s_beta_rad = 1.5e-5;
  sut.OnPass("S/F1", "S", 0, p);
  core::SensorEstimate e;
  e.s_beta_rad = 1.5e-4;
  e.sigma_s_beta_rad = 1e-5;
  e.reason = "a reason long enough to take some room in every row of the store";
  sut.OnSensor("S", 0, e, seq);
}

HttpEndpoint::Readiness ReadinessWith(const StoringSink& sink) {
  PoolOptions o;
  o.workers = 1;
  const WorkerPool pool(o, nullptr);
  ReadinessInputs in;
  in.dds_peer = true;
  in.store = &sink;
  return ServeReadiness(pool, in);
}

TEST(StoringSinkDisk, FullDiskIsLoggedOnceSaysStoreDegradedAndClearsWhenSpaceReturns) {
  test_util::TmpfsMount m("sink_full");
  if (!m.mounted()) GTEST_SKIP() << m.why_not();
  SensorStore::OpenReport report;
  auto store = SensorStore::Open((m.dir() / "store").string(), &report);
  CountingSink next;
  StoringSink sut(&next, store.get(), 1);
  test_util::LogCapture log;
  std::uint64_t seq = 0;
  for (int i = 0; i < 5; ++i) FinishPass(sut, ++seq);
  ASSERT_EQ(sut.write_failures(), 0u);
  EXPECT_TRUE(ReadinessWith(sut).first);
  ASSERT_GT(m.Fill(), 0u);
  for (int i = 0; i < 400 && sut.write_failures() < 30; ++i) FinishPass(sut, ++seq);
  ASSERT_EQ(sut.write_failures(), 30u) << "the full disk never refused 30 writes";
  EXPECT_EQ(next.sensors, seq) << "every sensor estimate is published, stored or not";
  EXPECT_EQ(log.Lines("not stored ("), 1) << log.text();
  EXPECT_NE(sut.failure().find(SensorStore::kDiskFull), std::string::npos) << sut.failure();
  const HttpEndpoint::Readiness degraded = ReadinessWith(sut);
  EXPECT_FALSE(degraded.first);
  EXPECT_NE(degraded.second.find("store degraded"), std::string::npos) << degraded.second;

  m.Free();
  FinishPass(sut, ++seq);
  EXPECT_EQ(sut.write_failures(), 30u);
  EXPECT_EQ(sut.failure(), "");
  EXPECT_TRUE(ReadinessWith(sut).first) << ReadinessWith(sut).second;
  EXPECT_EQ(log.Lines("written again after 'disk full' (30 writes not stored meanwhile)"), 1)
      << log.text();
  EXPECT_EQ(log.Lines("not stored ("), 1) << log.text();
}

TEST(StoringSinkDisk, StoreLoadedReadOnlyAtStartIsDegradedAtOnceAndLoggedOnce) {
  test_util::TmpfsMount m("sink_full_start");
  if (!m.mounted()) GTEST_SKIP() << m.why_not();
  const std::string dir = (m.dir() / "store").string();
  {
    SensorStore::OpenReport report;
    auto store = SensorStore::Open(dir, &report);
    CountingSink next;
    StoringSink sut(&next, store.get(), 1);
    FinishPass(sut, 1);
    ASSERT_EQ(sut.write_failures(), 0u);
  }
  ASSERT_GT(m.Fill(), 0u);
  test_util::LogCapture log;
  SensorStore::OpenReport report;
  auto store = SensorStore::Open(dir, &report);
  ASSERT_FALSE(report.read_only.empty()) << "the full disk let the store open for writing";
  PassOptions options;
  RestoreFromStore(report, &options);
  CountingSink next;
  StoringSink sut(&next, store.get(), 1);
  const HttpEndpoint::Readiness degraded = ReadinessWith(sut);
  EXPECT_FALSE(degraded.first);
  EXPECT_NE(degraded.second.find("store degraded (disk full"), std::string::npos)
      << degraded.second;
  for (std::uint64_t seq = 2; seq <= 5; ++seq) FinishPass(sut, seq);
  EXPECT_EQ(sut.write_failures(), 4u);
  EXPECT_EQ(next.sensors, 4u);
  EXPECT_EQ(log.Lines("the disk refuses writing (disk full"), 1) << log.text();
  EXPECT_EQ(log.Lines("not stored ("), 0) << "the same condition, logged at start\n" << log.text();
  m.Free();
  FinishPass(sut, 6);
  EXPECT_EQ(sut.failure(), "");
  EXPECT_EQ(log.Lines("written again after 'disk full' (4 writes not stored meanwhile)"), 1)
      << log.text();
}

TEST(StoringSinkDisk, StoreFileRemovedIsLoggedOnceAndEveryPassStaysStored) {
  const std::string dir = (std::filesystem::temp_directory_path() /
                           ("goniobias_sink_removed_" + std::to_string(::getpid())))
                              .string();
  std::filesystem::remove_all(dir);
  {
    SensorStore::OpenReport report;
    auto store = SensorStore::Open(dir, &report);
    CountingSink next;
    StoringSink sut(&next, store.get(), 1);
    test_util::LogCapture log;
    FinishPass(sut, 1);
    std::filesystem::remove(store->path());
    for (std::uint64_t seq = 2; seq <= 4; ++seq) FinishPass(sut, seq);
    EXPECT_EQ(sut.write_failures(), 0u);
    EXPECT_EQ(log.Lines("was removed under the running service"), 1) << log.text();
    EXPECT_TRUE(ReadinessWith(sut).first);
  }
  SensorStore::OpenReport report;
  auto store = SensorStore::Open(dir, &report);
  EXPECT_EQ(report.sensors.at("S").passes.size(), 4u);
  store.reset();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace goniobias::service
