// What a channel's pipeline hands out (docs/service.md): per channel its estimates, its finished
// passes (with the recorded samples of a station sensor's pass) and its compensated samples, per
// sensor its estimates. The pool's workers call it; the DDS publisher, the sensor store and tests
// implement it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "goniobias/core/compensation.h"
#include "goniobias/core/estimator.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/sensor_estimate.h"
#include "goniobias/core/types.h"

namespace goniobias::service {

// One accepted sample with its correction (PoolOptions::compensation).
struct CorrectedSample {
  std::uint64_t seq = 0;
  core::Sample sample;  // as received; a zero sigma replaced by the channel's default
  core::CorrectedBeta corrected;
  core::AppliedCorrection applied;
};

// Corrected samples of one channel handed over at once: at most this many (the IDL batch bound).
inline constexpr std::size_t kMaxCorrectedBatch = 1024;

// Receives everything a channel's pipeline produces. Called on the worker thread that owns the
// channel; calls for one channel are never concurrent, calls for different channels are. Must not
// throw. Every callback is pure: a sink says what it does with each topic (a decorator derives from
// ForwardingSink, so that a topic it does not handle goes on rather than vanishing).
class EstimateSink {
 public:
  virtual ~EstimateSink() = default;
  virtual void OnEstimate(std::string_view channel_id, std::uint32_t worker,
                          const core::BiasEstimate& estimate, std::uint64_t estimate_seq,
                          bool final_estimate) noexcept = 0;
  // A finished pass of `channel_id` (PoolOptions::passes). Same thread rules as OnEstimate.
  virtual void OnPass(std::string_view channel_id, std::string_view sensor_id, std::uint32_t worker,
                      const core::PassEstimate& pass) noexcept = 0;
  // The sensor's estimate after a pass of one of its channels was added. Called on the worker
  // that owns the sensor (all its channels); sensor_seq is 1, 2, ... per sensor.
  virtual void OnSensor(std::string_view sensor_id, std::uint32_t worker,
                        const core::SensorEstimate& estimate,
                        std::uint64_t sensor_seq) noexcept = 0;
  // A closed pass of a channel of a station sensor (PassOptions::joint_sensors) with the raw
  // samples it holds (valid, sigmas resolved, alpha normalised, time order) and whether recording
  // stopped at max_pass_samples. Called after the OnPass and OnSensor of the same pass; same thread
  // rules. The span is valid during the call only (copy what is kept).
  virtual void OnPassSamples(std::string_view channel_id, std::string_view sensor_id,
                             const core::PassEstimate& pass, std::span<const core::Sample> samples,
                             bool truncated) noexcept = 0;
  // Accepted samples of `channel_id` with their corrections (PoolOptions::compensation), in
  // arrival order, at most kMaxCorrectedBatch: consecutive samples of the channel within one
  // worker round. Same thread rules as OnEstimate; the span is valid during the call only.
  virtual void OnCorrected(std::string_view channel_id, std::string_view sensor_id,
                           std::uint32_t worker,
                           std::span<const CorrectedSample> samples) noexcept = 0;
};

// The base of a decorator (the store's sink, a test's recorder): every callback goes on to `next`
// unless the decorator overrides it (and calls the base to pass it on). next == nullptr: the
// calls end here (a recorder that is the last sink).
class ForwardingSink : public EstimateSink {
 public:
  explicit ForwardingSink(EstimateSink* next = nullptr) : next_(next) {}
  void OnEstimate(std::string_view channel_id, std::uint32_t worker,
                  const core::BiasEstimate& estimate, std::uint64_t estimate_seq,
                  bool final_estimate) noexcept override {
    if (next_ != nullptr)
      next_->OnEstimate(channel_id, worker, estimate, estimate_seq, final_estimate);
  }
  void OnPass(std::string_view channel_id, std::string_view sensor_id, std::uint32_t worker,
              const core::PassEstimate& pass) noexcept override {
    if (next_ != nullptr) next_->OnPass(channel_id, sensor_id, worker, pass);
  }
  void OnSensor(std::string_view sensor_id, std::uint32_t worker,
                const core::SensorEstimate& estimate, std::uint64_t sensor_seq) noexcept override {
    if (next_ != nullptr) next_->OnSensor(sensor_id, worker, estimate, sensor_seq);
  }
  void OnPassSamples(std::string_view channel_id, std::string_view sensor_id,
                     const core::PassEstimate& pass, std::span<const core::Sample> samples,
                     bool truncated) noexcept override {
    if (next_ != nullptr) next_->OnPassSamples(channel_id, sensor_id, pass, samples, truncated);
  }
  void OnCorrected(std::string_view channel_id, std::string_view sensor_id, std::uint32_t worker,
                   std::span<const CorrectedSample> samples) noexcept override {
    if (next_ != nullptr) next_->OnCorrected(channel_id, sensor_id, worker, samples);
  }

 protected:
  EstimateSink* next() const { return next_; }

 private:
  EstimateSink* const next_;
};

// One input sample as it crosses the queue: fixed size, trivially copyable.
struct InputSample {
  std::uint64_t seq = 0;
  core::Sample sample;
};

}  // namespace goniobias::service
