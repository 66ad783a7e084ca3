// The sensor store: records round-trip bit for bit, a replayed combiner gives the stored estimate,
// an unreadable file is reported, moved aside and rebuilt, a missing one is created, and
// concurrent writers (the workers) all land.
#include "store/sensor_store.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace goniobias::service {
namespace {

namespace fs = std::filesystem;
constexpr double kArcsec = 1.0 / 206264.80624709636;

std::string FreshDir(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("goniobias_store_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  return p.string();
}

// Exact equality, NaN equal to NaN: what "bit-identical after reload" means for a double.
bool Same(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

core::PassEstimate Pass(int index, std::int64_t t0_ns, double s_arcsec, double sigma_arcsec,
                        core::EstimateStatus status = core::EstimateStatus::kOk) {
  core::PassEstimate p;
  p.index = index;
  p.t_first_ns = t0_ns;
  p.t_last_ns = t0_ns + 300'000'000'000;
  p.n_raw_samples = 600;
  p.end = core::PassEnd::kGap;
  p.estimate.status = status;
  if (status == core::EstimateStatus::kOk) {
    // Not round numbers: the reload must give back every bit.
    p.estimate.s_beta_rad = s_arcsec * kArcsec * (1.0 + 1e-13);
    p.estimate.sigma_s_beta_rad = sigma_arcsec * kArcsec / 3.0;
    p.estimate.crlb_sigma_s_beta_rad = p.estimate.sigma_s_beta_rad * 0.97;
  }
  return p;
}

// Feeds `passes` to a combiner as the pool does and records each step in the store; returns the
// last estimate.
core::SensorEstimate Feed(SensorStore& store, const std::string& sensor,
                          const std::vector<std::pair<std::string, core::PassEstimate>>& passes,
                          const core::SensorCombinerConfig& config) {
  core::SensorCombiner c(config);
  core::SensorEstimate e;
  std::uint64_t seq = 0;
  for (const auto& [channel, p] : passes) {
    c.Add(p, static_cast<int>(seq));
    ++seq;
    e = c.Estimate();
    EXPECT_TRUE(store.Record(sensor, seq, channel, p, e, 1000 + static_cast<std::int64_t>(seq)))
        << store.last_error();
  }
  return e;
}

std::vector<std::pair<std::string, core::PassEstimate>> Night() {
  const std::int64_t h = 3600'000'000'000;
  return {{"THEO-1/F1", Pass(0, 1 * h, 30.2, 3.1)},
          {"THEO-1/F2", Pass(0, 2 * h, 29.1, 2.9)},
          {"THEO-1/F1", Pass(1, 3 * h, 0.0, 0.0, core::EstimateStatus::kNoRootInBound)},
          {"THEO-1/F2", Pass(1, 4 * h, 90.0, 2.5)},  // an outlier: gated
          {"THEO-1/F1", Pass(2, 5 * h, 31.0, 3.3)}};
}

TEST(SensorStore, MissingStoreIsCreatedEmpty) {
  const std::string dir = FreshDir("missing") + "/nested/dir";
  SensorStore::OpenReport r;
  auto store = SensorStore::Open(dir, &r);
  EXPECT_TRUE(r.created);
  EXPECT_FALSE(r.rebuilt);
  EXPECT_TRUE(r.sensors.empty());
  EXPECT_TRUE(fs::exists(dir + "/" + SensorStore::kFileName));
}

TEST(SensorStore, PassesAndSensorStatesRoundTripBitForBit) {
  const std::string dir = FreshDir("roundtrip");
  const auto night = Night();
  core::SensorEstimate last;
  {
    SensorStore::OpenReport r;
    auto store = SensorStore::Open(dir, &r);
    last = Feed(*store, "THEO-1", night, {});
  }
  ASSERT_EQ(last.disagreeing_pass_ids, std::vector<int>{3}) << "the fixture has one outlier";
  SensorStore::OpenReport r;
  auto store = SensorStore::Open(dir, &r);
  EXPECT_FALSE(r.created);
  EXPECT_FALSE(r.rebuilt);
  ASSERT_EQ(r.sensors.size(), 1u);
  const LoadedSensor& l = r.sensors.at("THEO-1");
  ASSERT_TRUE(l.has_latest);
  EXPECT_EQ(l.latest.estimate_seq, night.size());
  const core::SensorEstimate& e = l.latest.estimate;
  EXPECT_EQ(e.status, last.status);
  EXPECT_EQ(e.reason, last.reason);
  EXPECT_TRUE(Same(e.s_beta_rad, last.s_beta_rad));
  EXPECT_TRUE(Same(e.sigma_s_beta_rad, last.sigma_s_beta_rad));
  EXPECT_TRUE(Same(e.filter_sigma_s_beta_rad, last.filter_sigma_s_beta_rad));
  EXPECT_TRUE(Same(e.consistency_chi2, last.consistency_chi2));
  EXPECT_TRUE(Same(e.consistency_threshold, last.consistency_threshold));
  EXPECT_EQ(e.consistency_dof, last.consistency_dof);
  EXPECT_EQ(e.passes_seen, last.passes_seen);
  EXPECT_EQ(e.passes_used, last.passes_used);
  EXPECT_EQ(e.disagreeing_pass_ids, last.disagreeing_pass_ids);
  EXPECT_EQ(e.steps_detected, last.steps_detected);
  EXPECT_EQ(e.t_first_ns, last.t_first_ns);
  EXPECT_EQ(e.t_last_ns, last.t_last_ns);
  EXPECT_EQ(e.t_estimate_ns, last.t_estimate_ns);
  ASSERT_EQ(l.passes.size(), night.size());
  for (std::size_t i = 0; i < night.size(); ++i) {
    const StoredPass& p = l.passes[i];
    const core::PassEstimate& q = night[i].second;
    SCOPED_TRACE(i);
    EXPECT_EQ(p.pass_id, static_cast<int>(i));
    EXPECT_EQ(p.channel_id, night[i].first);
    EXPECT_EQ(p.pass_index, q.index);
    EXPECT_EQ(p.t_first_ns, q.t_first_ns);
    EXPECT_EQ(p.t_last_ns, q.t_last_ns);
    EXPECT_EQ(p.n_raw_samples, q.n_raw_samples);
    EXPECT_EQ(p.status, core::ToString(q.estimate.status));
    EXPECT_EQ(p.pass_end, "gap");
    EXPECT_TRUE(Same(p.s_beta_rad, q.estimate.s_beta_rad));
    EXPECT_TRUE(Same(p.sigma_s_beta_rad, q.estimate.sigma_s_beta_rad));
    EXPECT_TRUE(Same(p.crlb_sigma_s_beta_rad, q.estimate.crlb_sigma_s_beta_rad));
  }
  // The history reads: every estimate over time, in order.
  const std::vector<StoredSensorState> states = store->States("THEO-1");
  ASSERT_EQ(states.size(), night.size());
  for (std::size_t i = 0; i < states.size(); ++i) EXPECT_EQ(states[i].estimate_seq, i + 1);
  EXPECT_TRUE(store->States("NOPE").empty());
  EXPECT_EQ(store->SensorIds(), std::vector<std::string>{"THEO-1"});
}

TEST(SensorStore, CopiedStateKeepsItsReason) {
  StoredSensorState a;
  a.reason = "passes disagree beyond noise";
  a.estimate.reason = a.reason;
  StoredSensorState b = a;
  a.reason = "overwritten";
  EXPECT_EQ(b.estimate.reason, "passes disagree beyond noise");
}

TEST(SensorStore, ReplayedCombinerGivesTheStoredEstimateAndGoesOn) {
  const std::string dir = FreshDir("replay");
  const auto night = Night();
  core::SensorCombinerConfig config;
  config.process_noise_rad2_per_s = 1e-16;
  core::SensorCombiner reference(config);
  for (std::size_t i = 0; i < night.size(); ++i)
    reference.Add(night[i].second, static_cast<int>(i));
  {
    SensorStore::OpenReport r;
    auto store = SensorStore::Open(dir, &r);
    Feed(*store, "THEO-1", night, config);
  }
  SensorStore::OpenReport r;
  auto store = SensorStore::Open(dir, &r);
  core::SensorCombiner replayed(config);
  for (const core::PassObservation& obs : ObservationsOf(r.sensors.at("THEO-1").passes)) {
    replayed.Add(obs);
  }
  const core::SensorEstimate& stored = r.sensors.at("THEO-1").latest.estimate;
  EXPECT_TRUE(Same(replayed.Estimate().s_beta_rad, stored.s_beta_rad));
  EXPECT_TRUE(Same(replayed.Estimate().sigma_s_beta_rad, stored.sigma_s_beta_rad));
  EXPECT_EQ(replayed.Estimate().passes_seen, stored.passes_seen);
  EXPECT_EQ(replayed.Estimate().disagreeing_pass_ids, stored.disagreeing_pass_ids);
  // The next pass moves the replayed combiner exactly as it moves the one that never stopped.
  const core::PassEstimate next = Pass(3, 6 * 3600'000'000'000LL, 30.5, 3.0);
  replayed.Add(next, 5);
  reference.Add(next, 5);
  EXPECT_TRUE(Same(replayed.Estimate().s_beta_rad, reference.Estimate().s_beta_rad));
  EXPECT_TRUE(Same(replayed.Estimate().sigma_s_beta_rad, reference.Estimate().sigma_s_beta_rad));
  EXPECT_EQ(replayed.Estimate().passes_used, reference.Estimate().passes_used);
}

// Enough rows for a database of several pages, so that a cut in the middle loses pages.
void FillStore(const std::string& dir) {
  SensorStore::OpenReport r;
  auto store = SensorStore::Open(dir, &r);
  core::SensorCombiner c;
  for (int i = 0; i < 400; ++i) {
    const core::PassEstimate p = Pass(i, (i + 1) * 3600'000'000'000LL, 30.0 + (i % 7), 3.0);
    c.Add(p, i);
    ASSERT_TRUE(store->Record("THEO-" + std::to_string(i % 5),
                              static_cast<std::uint64_t>(i / 5 + 1),
                              "THEO-" + std::to_string(i % 5) + "/F1", p, c.Estimate(), i));
  }
}

TEST(SensorStore, TruncatedFileIsReportedMovedAsideAndRebuilt) {
  const std::string dir = FreshDir("truncated");
  FillStore(dir);
  const std::string path = dir + "/" + SensorStore::kFileName;
  ASSERT_FALSE(fs::exists(path + "-wal")) << "a clean close checkpoints the log into the file";
  const auto size = fs::file_size(path);
  ASSERT_GT(size, 4u * 4096u);
  fs::resize_file(path, size / 2 + 100);  // not even a whole number of pages
  SensorStore::OpenReport r;
  auto store = SensorStore::Open(dir, &r);
  EXPECT_TRUE(r.rebuilt);
  EXPECT_FALSE(r.problem.empty());
  EXPECT_TRUE(r.sensors.empty()) << "nothing is loaded from a damaged file";
  ASSERT_FALSE(r.moved_to.empty());
  EXPECT_TRUE(fs::exists(r.moved_to)) << "the damaged file is kept for inspection";
  EXPECT_EQ(fs::file_size(r.moved_to), size / 2 + 100);
  // The new store works.
  EXPECT_TRUE(store->Record("S", 1, "S/1", Pass(0, 1, 1.0, 1.0), core::SensorEstimate{}, 1));
  SensorStore::OpenReport again;
  store.reset();
  store = SensorStore::Open(dir, &again);
  EXPECT_FALSE(again.rebuilt);
  EXPECT_EQ(again.sensors.size(), 1u);
}

TEST(SensorStore, FileThatIsNotADatabaseIsRebuilt) {
  const std::string dir = FreshDir("garbage");
  fs::create_directories(dir);
  {
    std::ofstream o(dir + "/" + SensorStore::kFileName);
    o << std::string(10000, 'x');
  }
  SensorStore::OpenReport r;
  auto store = SensorStore::Open(dir, &r);
  EXPECT_TRUE(r.rebuilt);
  EXPECT_NE(r.problem.find("not a database"), std::string::npos) << r.problem;
}

TEST(SensorStore, ReadOnlyOpenOfAMissingStoreNamesThePath) {
  const std::string dir = FreshDir("readonly_missing");
  try {
    (void)SensorStore::OpenReadOnly(dir);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(dir), std::string::npos) << e.what();
  }
}

// The workers write concurrently (one sensor each here): every record lands, none is torn.
TEST(SensorStore, ConcurrentWritersAllLand) {
  const std::string dir = FreshDir("concurrent");
  constexpr int kThreads = 4, kPerThread = 60;
  {
    SensorStore::OpenReport r;
    auto store = SensorStore::Open(dir, &r);
    std::vector<std::thread> threads;
    threads.reserve(kThreads);
    for (int t = 0; t < kThreads; ++t) {
      threads.emplace_back([&store, t] {
        core::SensorCombiner c;
        const std::string sensor = "S" + std::to_string(t);
        for (int i = 0; i < kPerThread; ++i) {
          const core::PassEstimate p = Pass(i, (i + 1) * 1'000'000'000'000LL, 10.0 * t, 2.0);
          c.Add(p, i);
          EXPECT_TRUE(store->Record(sensor, static_cast<std::uint64_t>(i + 1), sensor + "/x", p,
                                    c.Estimate(), i));
        }
      });
    }
    for (std::thread& th : threads) th.join();
  }
  SensorStore::OpenReport r;
  auto store = SensorStore::Open(dir, &r);
  ASSERT_EQ(r.sensors.size(), static_cast<std::size_t>(kThreads));
  for (int t = 0; t < kThreads; ++t) {
    const LoadedSensor& l = r.sensors.at("S" + std::to_string(t));
    EXPECT_EQ(l.passes.size(), static_cast<std::size_t>(kPerThread));
    EXPECT_EQ(l.latest.estimate_seq, static_cast<std::uint64_t>(kPerThread));
    EXPECT_EQ(l.latest.estimate.passes_seen, kPerThread);
  }
}

}  // namespace
}  // namespace goniobias::service
