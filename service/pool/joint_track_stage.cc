#include "pool/joint_track_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "goniobias/core/sensor_id.h"
#include "pipeline/joint_fit_outcome.h"

namespace goniobias::service {

JointTrackStage::JointTrackStage(JointTrackOptions options, Publish publish)
    : options_(std::move(options)), publish_(std::move(publish)) {
  inbox_.reserve(options_.max_inbox);
}

JointTrackStage::~JointTrackStage() { Stop(); }

bool JointTrackStage::Submit(ClosedPass&& pass) noexcept {
  counters_.passes_received.fetch_add(1, std::memory_order_relaxed);
  try {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_ && !started_) {
        // Stopped for good: nobody would process it.
      } else if (inbox_.size() < options_.max_inbox) {
        inbox_.push_back(std::move(pass));
        wake_.notify_one();
        return true;
      }
    }
  } catch (...) {
  }
  counters_.passes_dropped.fetch_add(1, std::memory_order_relaxed);
  return false;
}

JointState JointTrackStage::OnSensorEstimate(std::string_view sensor_id,
                                             const core::SensorEstimate& e, std::uint64_t seq) {
  const std::lock_guard<std::mutex> lock(mutex_);
  auto it = single_.find(sensor_id);
  if (it == single_.end()) it = single_.try_emplace(std::string(sensor_id)).first;
  it->second = {true, e, seq};
  const auto j = joint_.find(sensor_id);
  return j == joint_.end() ? JointState{} : j->second;
}

JointState JointTrackStage::Joint(std::string_view sensor_id) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto j = joint_.find(sensor_id);
  return j == joint_.end() ? JointState{} : j->second;
}

std::size_t JointTrackStage::ProcessPending() {
  std::vector<ClosedPass> taken;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    taken.swap(inbox_);
    inbox_.reserve(options_.max_inbox);
  }
  for (const ClosedPass& pass : taken) Pair(pass);
  return taken.size();
}

void JointTrackStage::Pair(const ClosedPass& pass) {
  const std::string_view target = core::TargetIdOf(pass.channel_id);
  if (target.empty() || !InStation(pass.sensor_id)) return;
  if (pass.truncated) {
    // Its samples are a prefix of the pass: fitted against a whole partner pass the overlap and
    // the trajectory would be misjudged, so it is left out (raise station.max_pass_samples).
    counters_.passes_truncated.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  auto it = recent_.find(target);
  if (it == recent_.end()) it = recent_.try_emplace(std::string(target)).first;
  std::deque<ClosedPass>& kept = it->second;
  for (const ClosedPass& other : kept) {
    if (other.sensor_id == pass.sensor_id) continue;  // one sensor: nothing to triangulate
    // The offline association's rule: the two spans overlap.
    const std::int64_t overlap_ns =
        std::min(other.t_last_ns, pass.t_last_ns) - std::max(other.t_first_ns, pass.t_first_ns);
    if (overlap_ns <= 0) continue;
    const JointFit fit = Fit(other, pass, overlap_ns);
    counters_.fits_run.fetch_add(1, std::memory_order_relaxed);
    const bool ok = fit.status == core::EstimateStatus::kOk;
    (ok ? counters_.fits_ok : counters_.fits_refused).fetch_add(1, std::memory_order_relaxed);
    std::array<JointState, 2> joint;
    std::array<SingleSensorState, 2> single;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      for (int k = 0; k < 2; ++k) {
        const std::string& id = fit.sensor_id[k];
        auto j = joint_.find(id);
        if (j == joint_.end()) j = joint_.try_emplace(id).first;
        JointState& s = j->second;
        s.has_fit = true;
        s.status = fit.status;
        s.reason = fit.reason;
        s.partner_sensor_id = fit.sensor_id[1 - k];
        s.chi2 = fit.fit_ran ? fit.estimate.chi2 : core::kNaN;
        s.chi2_threshold = fit.fit_ran ? fit.estimate.chi2_threshold : core::kNaN;
        s.dof = fit.fit_ran ? fit.estimate.dof : 0;
        ++s.fits;
        if (ok) {
          // Only an ok fit moves the numbers: a refused one leaves the last ok S_alpha and
          // never touches S_beta.
          const core::SensorBiases& b = fit.estimate.sensors[static_cast<std::size_t>(k)];
          s.has_ok = true;
          ++s.fits_ok;
          s.s_alpha_rad = b.s_alpha_rad;
          s.sigma_s_alpha_rad = b.sigma_s_alpha_rad;
          s.s_beta_rad = b.s_beta_rad;
          s.sigma_s_beta_rad = b.sigma_s_beta_rad;
        }
        joint[static_cast<std::size_t>(k)] = s;
        if (const auto si = single_.find(id); si != single_.end()) {
          single[static_cast<std::size_t>(k)] = si->second;
        }
      }
    }
    if (publish_) publish_(fit, joint, single);
  }
  kept.push_back(pass);
  while (kept.size() > options_.max_passes_per_target) kept.pop_front();
}

JointFit JointTrackStage::Fit(const ClosedPass& first, const ClosedPass& second,
                              std::int64_t overlap_ns) {
  JointFit out;
  out.target_id = std::string(core::TargetIdOf(first.channel_id));
  out.channel_id = {first.channel_id, second.channel_id};
  out.sensor_id = {first.sensor_id, second.sensor_id};
  out.overlap_ns = overlap_ns;
  const core::SensorTrack t0{options_.station.find(first.sensor_id)->second, first.samples,
                             first.s_beta_start_rad};
  const core::SensorTrack t1{options_.station.find(second.sensor_id)->second, second.samples,
                             second.s_beta_start_rad};
  const core::Result<core::TwoSensorEstimate> r = core::EstimateTwoSensor(t0, t1, options_.fit);
  if (!r) {
    out.status = JointFitStatusOf(r.error().code);
    out.reason = JointFitReason(r.error(), first.samples.size());
    return out;
  }
  out.fit_ran = true;
  out.estimate = *r;
  out.status = r->status;
  out.reason = std::string(r->reason);
  return out;
}

void JointTrackStage::Start() {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (started_ || stopping_) return;
  started_ = true;
  thread_ = std::thread([this] {
    for (;;) {
      bool stop = false;
      {
        std::unique_lock<std::mutex> wait_lock(mutex_);
        wake_.wait_for(wait_lock, std::chrono::milliseconds(options_.idle_wait_ms),
                       [this] { return stopping_ || !inbox_.empty(); });
        stop = stopping_;
      }
      try {
        ProcessPending();
      } catch (...) {
        // A fit that throws (allocation) loses its passes, never the stage thread.
        counters_.passes_dropped.fetch_add(1, std::memory_order_relaxed);
      }
      if (stop) return;
    }
  });
}

void JointTrackStage::Stop() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ && !started_) return;
    stopping_ = true;
    wake_.notify_one();
  }
  if (thread_.joinable()) thread_.join();
  const std::lock_guard<std::mutex> lock(mutex_);
  started_ = false;
}

}  // namespace goniobias::service
