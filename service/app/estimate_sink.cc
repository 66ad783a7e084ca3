// Estimate sink of `serve` (see estimate_sink.h).
#include "app/estimate_sink.h"

#include <algorithm>

#include "common/clock.h"

namespace goniobias::service {

void DdsEstimateSink::OnEstimate(std::string_view channel_id, std::uint32_t /*worker*/,
                                 const core::BiasEstimate& e, std::uint64_t estimate_seq,
                                 bool /*final_estimate*/) noexcept {
  const bool window_filling =
      static_cast<std::size_t>(std::max(e.n_samples_window, 0)) < window_samples_;
  const bool short_span = e.t_first_ns == 0 || e.t_last_ns - e.t_first_ns < warmup_ns_;
  if (warmup_ns_ > 0 && window_filling && short_span) {
    held_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  try {
    publisher_->WriteEstimate(channel_id, e, estimate_seq, WallNs());
  } catch (...) {
    failures_.fetch_add(1, std::memory_order_relaxed);
  }
}

void DdsEstimateSink::OnPass(std::string_view channel_id, std::string_view sensor_id,
                             std::uint32_t /*worker*/, const core::PassEstimate& pass) noexcept {
  try {
    publisher_->WritePassEstimate(channel_id, sensor_id, pass, WallNs());
  } catch (...) {
    failures_.fetch_add(1, std::memory_order_relaxed);
  }
}

void DdsEstimateSink::OnSensor(std::string_view sensor_id, std::uint32_t /*worker*/,
                               const core::SensorEstimate& e, std::uint64_t sensor_seq) noexcept {
  try {
    publisher_->WriteSensorEstimate(sensor_id, e, sensor_seq, WallNs());
  } catch (...) {
    failures_.fetch_add(1, std::memory_order_relaxed);
  }
}

void DdsEstimateSink::OnCorrected(std::string_view channel_id, std::string_view sensor_id,
                                  std::uint32_t /*worker*/,
                                  std::span<const CorrectedSample> samples) noexcept {
  try {
    publisher_->WriteCorrectedSamples(channel_id, sensor_id, samples);
  } catch (...) {
    failures_.fetch_add(1, std::memory_order_relaxed);
  }
}

}  // namespace goniobias::service
