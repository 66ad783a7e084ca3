// Estimate sink of `serve` (see estimate_sink.h).
#include "app/estimate_sink.h"

#include <algorithm>
#include <cmath>

#include "common/clock.h"
#include "dds/wire.h"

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

void ApplyJointState(const JointState& j, SensorEstimateRecord* r) {
  r->joint_fits = static_cast<std::uint32_t>(j.fits);
  r->joint_fits_ok = static_cast<std::uint32_t>(j.fits_ok);
  if (!j.has_fit) return;
  r->joint_status = j.status;
  r->joint_reason = j.reason;
  r->joint_partner_sensor_id = j.partner_sensor_id;
  r->joint_chi2 = j.chi2;
  r->joint_dof = static_cast<std::uint32_t>(std::max(0, j.dof));
  r->joint_chi2_threshold = j.chi2_threshold;
  if (!j.has_ok) return;  // a refused fit changes nothing below
  r->s_alpha_rad = j.s_alpha_rad;
  r->sigma_s_alpha_rad = j.sigma_s_alpha_rad;
  r->joint_s_beta_rad = j.s_beta_rad;
  r->joint_sigma_s_beta_rad = j.sigma_s_beta_rad;
  const bool combination_usable = r->status != core::SensorStatus::kNoPasses &&
                                  std::isfinite(r->sigma_s_beta_rad) && r->sigma_s_beta_rad > 0;
  if (std::isfinite(j.s_beta_rad) && std::isfinite(j.sigma_s_beta_rad) &&
      (!combination_usable || j.sigma_s_beta_rad < r->sigma_s_beta_rad)) {
    r->s_beta_rad = j.s_beta_rad;
    r->sigma_s_beta_rad = j.sigma_s_beta_rad;
    r->method = "two_sensor";
  }
}

void DdsEstimateSink::OnSensor(std::string_view sensor_id, std::uint32_t /*worker*/,
                               const core::SensorEstimate& e, std::uint64_t sensor_seq) noexcept {
  try {
    SensorEstimateRecord r = wire::ToRecord(sensor_id, e, sensor_seq, WallNs());
    if (joint_ != nullptr && joint_->InStation(sensor_id)) {
      ApplyJointState(joint_->OnSensorEstimate(sensor_id, e, sensor_seq), &r);
    }
    publisher_->WriteSensorEstimate(r);
  } catch (...) {
    failures_.fetch_add(1, std::memory_order_relaxed);
  }
}

void DdsEstimateSink::OnPassSamples(std::string_view channel_id, std::string_view sensor_id,
                                    const core::PassEstimate& pass,
                                    std::span<const core::Sample> samples,
                                    bool truncated) noexcept {
  if (joint_ == nullptr) return;
  try {
    ClosedPass p;
    p.channel_id = std::string(channel_id);
    p.sensor_id = std::string(sensor_id);
    p.t_first_ns = pass.t_first_ns;
    p.t_last_ns = pass.t_last_ns;
    p.samples.assign(samples.begin(), samples.end());
    p.truncated = truncated;
    // The fit starts from the pass's own S_beta when it has one (docs/two_sensor.md).
    if (core::HasEstimate(pass.estimate.status) && std::isfinite(pass.estimate.s_beta_rad)) {
      p.s_beta_start_rad = pass.estimate.s_beta_rad;
    }
    joint_->Submit(std::move(p));
  } catch (...) {
    failures_.fetch_add(1, std::memory_order_relaxed);
  }
}

void DdsEstimateSink::PublishJoint(const JointFit& fit, const std::array<JointState, 2>& joint,
                                   const std::array<SingleSensorState, 2>& single) noexcept {
  try {
    for (std::size_t k = 0; k < 2; ++k) {
      // Never false in serve: a pass reaches the stage after its sensor's estimate did.
      if (!single[k].has) continue;
      SensorEstimateRecord r =
          wire::ToRecord(fit.sensor_id[k], single[k].estimate, single[k].seq, WallNs());
      ApplyJointState(joint[k], &r);
      publisher_->WriteSensorEstimate(r);
    }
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
