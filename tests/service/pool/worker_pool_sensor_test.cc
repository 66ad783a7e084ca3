// Sensors and passes on the workers (PoolOptions::passes, sensor_map): one worker owns every
// channel of a sensor, each finished pass is published once with the numbers core's offline
// functions give for the same samples, and an idle channel's pass ends without a next sample.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "pool/worker_pool.h"
#include "pool_test_util.h"

namespace goniobias::service {
namespace {

using testing::MakeChannel;
using testing::PlanarChannel;
using testing::RecordingSink;
using testing::WaitFor;

class SensorSink : public RecordingSink {
 public:
  struct Pass {
    std::string channel, sensor;
    std::uint32_t worker;
    core::PassEstimate pass;
  };
  struct Sensor {
    core::SensorEstimate last;
    std::uint64_t seq = 0;
    std::uint32_t worker = 0;
    int updates = 0;
  };
  void OnPass(std::string_view channel, std::string_view sensor, std::uint32_t worker,
              const core::PassEstimate& p) noexcept override {
    std::lock_guard<std::mutex> lock(m_);
    passes_.push_back({std::string(channel), std::string(sensor), worker, p});
  }
  void OnSensor(std::string_view sensor, std::uint32_t worker, const core::SensorEstimate& e,
                std::uint64_t seq) noexcept override {
    std::lock_guard<std::mutex> lock(m_);
    Sensor& s = sensors_[std::string(sensor)];
    s.last = e;
    s.last.reason = {};
    s.seq = seq;
    s.worker = worker;
    ++s.updates;
  }
  std::vector<Pass> passes() {
    std::lock_guard<std::mutex> lock(m_);
    return passes_;
  }
  std::map<std::string, Sensor> sensors() {
    std::lock_guard<std::mutex> lock(m_);
    return sensors_;
  }

 private:
  std::mutex m_;
  std::vector<Pass> passes_;
  std::map<std::string, Sensor> sensors_;
};

PoolOptions SensorOptions(std::uint32_t workers) {
  PoolOptions o;
  o.workers = workers;
  o.queue_capacity = 1 << 14;
  o.max_channels = 256;
  o.estimate_period_ms = 0;
  o.idle_wait_us = 1000;
  o.passes.enabled = true;
  o.passes.config.gap_ns = 60'000'000'000LL;
  o.passes.idle_timeout_ms = 3'600'000;  // never during these tests unless a test sets it
  return o;
}

// Sample i of pass `pass` of a channel: passes an hour apart in sample time, each on its own
// plane (the target came back on another track), the same sensor bias.
InputSample PassSample(const PlanarChannel& c, int pass, std::uint64_t i, std::mt19937_64& rng) {
  InputSample s = c.At(i, rng);
  s.seq = static_cast<std::uint64_t>(pass) * 1'000'000 + i + 1;
  s.sample.t_ns += static_cast<std::int64_t>(pass) * 3'600'000'000'000LL;
  return s;
}

TEST(WorkerPoolSensors, EveryChannelOfASensorLandsOnOneWorker) {
  PoolOptions o = SensorOptions(4);
  o.passes.enabled = false;                // the worker choice alone
  o.sensor_map = {{"LOOSE-TRACK", "S1"}};  // an explicit assignment follows the map
  RecordingSink sink;
  WorkerPool sut(o, &sink);
  sut.Start();
  std::mt19937_64 rng(7);
  const PlanarChannel c = MakeChannel(rng);
  std::vector<std::string> ids = {"LOOSE-TRACK"};
  for (int s = 0; s < 6; ++s) {
    for (int t = 0; t < 8; ++t) ids.push_back("S" + std::to_string(s) + "/T" + std::to_string(t));
  }
  for (std::uint64_t i = 0; i < 20; ++i) {
    for (const std::string& id : ids)
      ASSERT_EQ(sut.Submit(id, c.At(i, rng), 1), SubmitResult::kQueued);
  }
  sut.StopAndDrain();
  const auto got = sink.snapshot();
  ASSERT_EQ(got.size(), ids.size());
  std::map<std::string, std::uint32_t> worker_of_sensor;
  for (const auto& [id, e] : got) {
    const std::string sensor(core::SensorIdOf(id, o.sensor_map));
    EXPECT_EQ(e.worker, sut.WorkerOfSensor(sensor)) << id;
    const auto [it, first] = worker_of_sensor.try_emplace(sensor, e.worker);
    EXPECT_EQ(it->second, e.worker) << id << " is not on the worker of its sensor " << sensor;
  }
  for (std::uint32_t i = 0; i < sut.registry().size(); ++i) {
    const std::string id(sut.registry().id(i));
    EXPECT_EQ(sut.WorkerOf(i), worker_of_sensor.at(std::string(core::SensorIdOf(id, o.sensor_map))))
        << id;
  }
  // The six sensors are spread over more than one worker (the choice is a hash, not a constant).
  std::vector<std::uint32_t> used;
  used.reserve(worker_of_sensor.size());
  for (const auto& [sensor, w] : worker_of_sensor) used.push_back(w);
  std::sort(used.begin(), used.end());
  EXPECT_GT(std::unique(used.begin(), used.end()) - used.begin(), 1);
}

TEST(WorkerPoolSensors, PassesAndSensorsAreWhatCoreGivesForTheSameSamples) {
  const PoolOptions o = SensorOptions(3);
  SensorSink sink;
  WorkerPool sut(o, &sink);
  sut.Start();
  std::mt19937_64 rng(11);
  const double truth_rad = 40.0 * core::kArcsecToRad;
  // Two sensors, two channels each, two passes per channel on different planes.
  const std::vector<std::string> ids = {"A/1", "A/2", "B/1", "B/2"};
  std::map<std::string, std::vector<core::Sample>> fed;
  for (int pass = 0; pass < 2; ++pass) {
    std::map<std::string, PlanarChannel> planes;
    for (const std::string& id : ids) {
      PlanarChannel c = MakeChannel(rng);
      c.s_beta_rad = truth_rad;
      planes[id] = c;
    }
    for (std::uint64_t i = 0; i < 200; ++i) {
      for (const std::string& id : ids) {
        const InputSample s = PassSample(planes[id], pass, i, rng);
        ASSERT_EQ(sut.Submit(id, s, 1), SubmitResult::kQueued);
        core::Sample resolved = s.sample;
        resolved.alpha_rad = core::NormalizeAlphaRad(resolved.alpha_rad);
        fed[id].push_back(resolved);
      }
    }
  }
  sut.StopAndDrain();
  const auto passes = sink.passes();
  ASSERT_EQ(passes.size(), 8u);  // 4 channels x 2 passes, each published once
  core::PassConfig pc = o.passes.config;
  pc.estimator = o.channel.estimator;
  std::map<std::string, std::vector<core::PassEstimate>> offline;
  for (const auto& [id, samples] : fed) offline[id] = core::EstimatePasses(samples, pc);
  std::map<std::string, int> seen;
  for (const SensorSink::Pass& p : passes) {
    EXPECT_EQ(p.sensor, core::DefaultSensorId(p.channel));
    const int k = seen[p.channel]++;
    ASSERT_LT(k, 2) << p.channel;
    const core::PassEstimate& want = offline[p.channel][static_cast<std::size_t>(k)];
    EXPECT_EQ(p.pass.index, want.index) << p.channel;
    EXPECT_EQ(p.pass.n_raw_samples, 200) << p.channel;
    EXPECT_EQ(p.pass.t_first_ns, want.t_first_ns) << p.channel;
    EXPECT_EQ(p.pass.t_last_ns, want.t_last_ns) << p.channel;
    EXPECT_EQ(p.pass.estimate.status, want.estimate.status) << p.channel;
    EXPECT_DOUBLE_EQ(p.pass.estimate.s_beta_rad, want.estimate.s_beta_rad) << p.channel;
    EXPECT_DOUBLE_EQ(p.pass.estimate.sigma_s_beta_rad, want.estimate.sigma_s_beta_rad);
    // The first pass ended at the gap, the last one at the end of data (the drain).
    EXPECT_EQ(p.pass.end, k == 0 ? core::PassEnd::kGap : core::PassEnd::kOpen) << p.channel;
  }
  const auto sensors = sink.sensors();
  ASSERT_EQ(sensors.size(), 2u);
  for (const auto& [sensor, s] : sensors) {
    EXPECT_EQ(s.updates, 4) << sensor;
    EXPECT_EQ(s.seq, 4u) << sensor;
    EXPECT_EQ(s.worker, sut.WorkerOfSensor(sensor)) << sensor;
    EXPECT_EQ(s.last.passes_seen, 4) << sensor;
    // The offline combination (estimate_command.cc): the sensor's passes by end time.
    std::vector<core::PassEstimate> all;
    for (const std::string& id : ids) {
      if (core::DefaultSensorId(id) != sensor) continue;
      all.insert(all.end(), offline[id].begin(), offline[id].end());
    }
    std::stable_sort(all.begin(), all.end(),
                     [](const auto& a, const auto& b) { return a.t_last_ns < b.t_last_ns; });
    core::SensorCombiner combiner(o.passes.sensor);
    for (std::size_t i = 0; i < all.size(); ++i) combiner.Add(all[i], static_cast<int>(i));
    const core::SensorEstimate want = combiner.Estimate();
    EXPECT_EQ(s.last.status, want.status) << sensor;
    EXPECT_EQ(s.last.passes_used, want.passes_used) << sensor;
    // q = 0: the inverse-variance mean, independent of the order up to rounding.
    EXPECT_NEAR(s.last.s_beta_rad, want.s_beta_rad, 1e-3 * want.sigma_s_beta_rad) << sensor;
    EXPECT_NEAR(s.last.sigma_s_beta_rad, want.sigma_s_beta_rad, 1e-6 * want.sigma_s_beta_rad);
    EXPECT_LT(std::abs(s.last.s_beta_rad - truth_rad), 4.0 * s.last.sigma_s_beta_rad) << sensor;
  }
}

TEST(WorkerPoolSensors, AnIdleChannelFinishesItsPassWithoutANextSample) {
  PoolOptions o = SensorOptions(2);
  // Far above the time the worker needs for 100 samples even under ThreadSanitizer on a loaded
  // host: with 50 ms, a worker preempted in the middle of the pass (or a producer preempted
  // between two samples, when the pool ran while they were submitted) closed it after 32 of them.
  o.passes.idle_timeout_ms = 1000;
  SensorSink sink;
  WorkerPool sut(o, &sink);
  std::mt19937_64 rng(5);
  const PlanarChannel c = MakeChannel(rng);
  // Queued before the workers start: the whole pass is there at once, whatever the scheduling.
  for (std::uint64_t i = 0; i < 100; ++i) {
    ASSERT_EQ(sut.Submit("THEO-1/F1", PassSample(c, 0, i, rng), 1), SubmitResult::kQueued);
  }
  sut.Start();
  // Published while the pool still runs: the idle timeout closed it, not the drain.
  ASSERT_TRUE(WaitFor([&] { return sink.passes().size() == 1; }));
  EXPECT_EQ(sink.passes()[0].pass.end, core::PassEnd::kGap);
  EXPECT_EQ(sink.passes()[0].pass.n_raw_samples, 100);
  ASSERT_TRUE(WaitFor([&] { return sink.sensors().count("THEO-1") == 1; }));
  // A second pass after the timeout gets the next index; the drain closes it.
  for (std::uint64_t i = 0; i < 100; ++i) {
    ASSERT_EQ(sut.Submit("THEO-1/F1", PassSample(c, 1, i, rng), 1), SubmitResult::kQueued);
  }
  sut.StopAndDrain();
  const auto passes = sink.passes();
  ASSERT_EQ(passes.size(), 2u);
  EXPECT_EQ(passes[1].pass.index, 1);
  EXPECT_EQ(passes[1].pass.n_raw_samples, 100);
  EXPECT_EQ(sink.sensors().at("THEO-1").last.passes_seen, 2);
}

}  // namespace
}  // namespace goniobias::service

namespace goniobias::service {
namespace {

// A restart (the sensor store): a sensor restored with three earlier passes goes on from that
// state on its own worker: its next estimate is the restored combiner plus the new pass, its
// sequence and its channel's pass index keep counting.
TEST(WorkerPoolSensors, ARestoredSensorGoesOnFromItsState) {
  PoolOptions o = SensorOptions(3);
  core::SensorCombiner restored(o.passes.sensor);
  std::vector<core::PassObservation> stored;
  for (int k = 0; k < 3; ++k) {
    core::PassObservation obs;
    obs.id = k;
    obs.t_first_ns = 1'000'000'000LL * (k + 1);
    obs.t_last_ns = obs.t_first_ns + 100'000'000'000LL;
    obs.s_beta_rad = (38.0 + k) * core::kArcsecToRad;
    obs.sigma_s_beta_rad = 4.0 * core::kArcsecToRad;
    restored.Add(obs);
    stored.push_back(obs);
  }
  SensorPipeline restored_sensor(o.passes.sensor);
  restored_sensor.Restore(stored, 3, 3);
  o.passes.restored_sensors.insert_or_assign("A", restored_sensor);
  o.passes.restored_next_pass_index["A/1"] = 5;
  SensorSink sink;
  WorkerPool sut(o, &sink);
  sut.Start();
  std::mt19937_64 rng(23);
  PlanarChannel c = MakeChannel(rng);
  c.s_beta_rad = 40.0 * core::kArcsecToRad;
  for (std::uint64_t i = 0; i < 200; ++i) {
    ASSERT_EQ(sut.Submit("A/1", PassSample(c, 30, i, rng), 1), SubmitResult::kQueued);
  }
  sut.StopAndDrain();
  const auto passes = sink.passes();
  ASSERT_EQ(passes.size(), 1u);
  EXPECT_EQ(passes[0].pass.index, 5) << "the channel's pass index goes on";
  core::SensorCombiner want = restored;
  want.Add(passes[0].pass, 3);
  const auto sensors = sink.sensors();
  ASSERT_EQ(sensors.count("A"), 1u);
  const SensorSink::Sensor& s = sensors.at("A");
  EXPECT_EQ(s.seq, 4u) << "the sensor's sequence goes on";
  EXPECT_EQ(s.last.passes_seen, 4);
  EXPECT_EQ(s.last.passes_used, want.Estimate().passes_used);
  EXPECT_EQ(s.last.s_beta_rad, want.Estimate().s_beta_rad);
  EXPECT_EQ(s.last.sigma_s_beta_rad, want.Estimate().sigma_s_beta_rad);
}

}  // namespace
}  // namespace goniobias::service
