// The worker pool's EstimateSink in `serve`: publishes every estimate through the
// EstimatePublisher, except that with ownership.warmup_ms > 0 a channel's estimates are held back
// while its window is still filling: fewer than window_samples samples AND spanning less than
// warmup_ms of sample time.
//
// Why: a restarted primary (stronger) would otherwise take a channel over from the standby with
// an estimate of a dozen samples; held back, it takes over once its window holds what the
// standby's holds (the same samples: the same numbers, the estimator being deterministic). The
// gate is stateless (a window only grows until it is full), so it needs no per-channel table
// shared between workers.
//
// Threads: OnEstimate runs on the workers (concurrently for different channels); counters from
// any thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <string_view>

#include "dds/estimate_publisher.h"
#include "dds/records.h"
#include "pool/joint_track_stage.h"
#include "pool/worker_pool.h"

namespace goniobias::service {

// A sensor's estimate record with its joint-track state (docs/two_sensor.md "Live"): S_alpha and
// the joint fields from `joint`; S_beta taken from the latest ok joint fit when its sigma is below
// the pass combination's (then method "two_sensor"), as `goniobias estimate --station` does.
// A sensor whose latest fit was refused keeps the numbers of its last ok fit (or none).
void ApplyJointState(const JointState& joint, SensorEstimateRecord* r);

class DdsEstimateSink final : public EstimateSink {
 public:
  // `publisher` must outlive every OnEstimate call (declare the pool after both).
  DdsEstimateSink(EstimatePublisher* publisher, std::size_t window_samples, std::int64_t warmup_ms)
      : publisher_(publisher), window_samples_(window_samples), warmup_ns_(warmup_ms * 1'000'000) {}

  void OnEstimate(std::string_view channel_id, std::uint32_t worker, const core::BiasEstimate& e,
                  std::uint64_t estimate_seq, bool final_estimate) noexcept override;
  // Passes and sensors are published as they finish: no warm-up gate (a pass is complete).
  void OnPass(std::string_view channel_id, std::string_view sensor_id, std::uint32_t worker,
              const core::PassEstimate& pass) noexcept override;
  void OnSensor(std::string_view sensor_id, std::uint32_t worker, const core::SensorEstimate& e,
                std::uint64_t sensor_seq) noexcept override;
  // Compensation: one CorrectedAngleSamples message per call; a refused write is counted by the
  // publisher (corrected_samples_failed), never retried.
  void OnCorrected(std::string_view channel_id, std::string_view sensor_id, std::uint32_t worker,
                   std::span<const CorrectedSample> samples) noexcept override;

  // Joint tracks: closed passes of station channels go to `stage` (which must outlive the
  // pool's workers), and every sensor estimate carries the sensor's joint state. Before Start.
  void SetJointStage(JointTrackStage* stage) { joint_ = stage; }
  void OnPassSamples(std::string_view channel_id, std::string_view sensor_id,
                     const core::PassEstimate& pass, std::span<const core::Sample> samples,
                     bool truncated) noexcept override;
  // The stage's Publish: both sensors' records, republished with the fit's outcome.
  void PublishJoint(const JointFit& fit, const std::array<JointState, 2>& joint,
                    const std::array<SingleSensorState, 2>& single) noexcept;

  std::uint64_t failures() const { return failures_.load(std::memory_order_relaxed); }
  std::uint64_t held() const { return held_.load(std::memory_order_relaxed); }

 private:
  EstimatePublisher* const publisher_;
  const std::size_t window_samples_;
  const std::int64_t warmup_ns_;
  JointTrackStage* joint_ = nullptr;
  std::atomic<std::uint64_t> failures_{0};  // exceptions while publishing, counted in /metrics
  std::atomic<std::uint64_t> held_{0};
};

}  // namespace goniobias::service
