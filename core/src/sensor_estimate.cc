// The sensor combiner (sensor_estimate.h): a scalar local-level Kalman filter over pass estimates
// with an innovation gate, lone-outlier naming and step restart.
#include "goniobias/core/sensor_estimate.h"

#include <algorithm>
#include <cmath>

#include "internal/validity.h"

namespace goniobias::core {

SensorCombiner::SensorCombiner(const SensorCombinerConfig& config)
    : config_(config), gate_(internal::ChiSquareUpperQuantile(1, config.pass_false_alarm)) {}

void SensorCombiner::Add(const PassEstimate& pass, int id) {
  if (pass.estimate.status != EstimateStatus::kOk) {
    ++seen_;
    return;
  }
  PassObservation obs;
  obs.id = id;
  obs.t_first_ns = pass.t_first_ns;
  obs.t_last_ns = pass.t_last_ns;
  obs.s_beta_rad = pass.estimate.s_beta_rad;
  obs.sigma_s_beta_rad = pass.estimate.sigma_s_beta_rad;
  Add(obs);
}

void SensorCombiner::Restart(const PassObservation& obs) {
  x_ = obs.s_beta_rad;
  p_ = obs.sigma_s_beta_rad * obs.sigma_s_beta_rad;
  t_ = obs.mid_t_ns();
  has_state_ = true;
  used_ = 1;
  sum_nis_ = 0.0;
  dof_ = 0;
  disagreeing_.clear();
  span_first_ns_ = obs.t_first_ns;
  span_last_ns_ = obs.t_last_ns;
}

void SensorCombiner::Update(const PassObservation& obs, double nis) {
  const double dt_s = std::max<double>(0.0, static_cast<double>(obs.mid_t_ns() - t_) * 1e-9);
  const double p_pred = p_ + config_.process_noise_rad2_per_s * dt_s;
  const double r = obs.sigma_s_beta_rad * obs.sigma_s_beta_rad;
  const double k = p_pred / (p_pred + r);
  x_ += k * (obs.s_beta_rad - x_);
  p_ = (1.0 - k) * p_pred;
  t_ = std::max(t_, obs.mid_t_ns());
  ++used_;
  sum_nis_ += nis;
  ++dof_;
  span_first_ns_ = std::min(span_first_ns_, obs.t_first_ns);
  span_last_ns_ = std::max(span_last_ns_, obs.t_last_ns);
}

void SensorCombiner::Add(const PassObservation& obs) {
  ++seen_;
  if (!std::isfinite(obs.s_beta_rad) || !(obs.sigma_s_beta_rad > 0.0) ||
      !std::isfinite(obs.sigma_s_beta_rad)) {
    return;
  }
  if (!has_state_) {
    Restart(obs);
    return;
  }
  const double dt_s = std::max<double>(0.0, static_cast<double>(obs.mid_t_ns() - t_) * 1e-9);
  const double p_pred = p_ + config_.process_noise_rad2_per_s * dt_s;
  const double r = obs.sigma_s_beta_rad * obs.sigma_s_beta_rad;
  const double v = obs.s_beta_rad - x_;
  const double nis = v * v / (p_pred + r);
  if (nis <= gate_) {
    if (has_pending_) {  // the gated pass was alone: an outlier, named
      disagreeing_.push_back(pending_.obs.id);
      sum_nis_ += pending_.nis;
      ++dof_;
      has_pending_ = false;
    }
    Update(obs, nis);
    return;
  }
  if (has_pending_) {
    const PassObservation& a = pending_.obs;
    const double dt_ab_s =
        std::max<double>(0.0, static_cast<double>(obs.mid_t_ns() - a.mid_t_ns()) * 1e-9);
    const double d = obs.s_beta_rad - a.s_beta_rad;
    const double var =
        a.sigma_s_beta_rad * a.sigma_s_beta_rad + r + config_.process_noise_rad2_per_s * dt_ab_s;
    if (d * d / var <= gate_) {  // two passes agree with each other, not with the state: a step
      ++steps_;
      step_t_ns_ = a.t_first_ns;
      const int seen = seen_;
      Restart(a);
      seen_ = seen;
      const double p_pred_ab = p_ + config_.process_noise_rad2_per_s * dt_ab_s;
      Update(obs, d * d / (p_pred_ab + r));
      has_pending_ = false;
      return;
    }
    disagreeing_.push_back(a.id);  // the earlier one was alone; this one waits for the next
    sum_nis_ += pending_.nis;
    ++dof_;
  }
  pending_ = {obs, nis};
  has_pending_ = true;
}

SensorEstimate SensorCombiner::Estimate() const {
  SensorEstimate e;
  e.passes_seen = seen_;
  if (!has_state_) {
    e.reason = "no pass with status ok";
    return e;
  }
  e.s_beta_rad = x_;
  e.filter_sigma_s_beta_rad = std::sqrt(p_);
  e.passes_used = used_;
  e.disagreeing_pass_ids = disagreeing_;
  double chi2 = sum_nis_;
  int dof = dof_;
  if (has_pending_) {  // the newest pass is beyond the gate: a lone outlier or a step's start
    e.disagreeing_pass_ids.push_back(pending_.obs.id);
    chi2 += pending_.nis;
    ++dof;
  }
  e.consistency_chi2 = chi2;
  e.consistency_dof = dof;
  e.steps_detected = steps_;
  e.step_t_ns = step_t_ns_;
  e.t_first_ns = span_first_ns_;
  e.t_last_ns = span_last_ns_;
  e.t_estimate_ns = t_;
  e.sigma_s_beta_rad = e.filter_sigma_s_beta_rad;
  if (dof > 0) {
    e.consistency_threshold =
        internal::ChiSquareUpperQuantile(dof, config_.consistency_false_alarm);
  }
  const bool chi2_rejects = dof > 0 && chi2 > e.consistency_threshold;
  if (!e.disagreeing_pass_ids.empty() || chi2_rejects) {
    e.status = SensorStatus::kInconsistent;
    e.reason = e.disagreeing_pass_ids.empty()
                   ? "the passes scatter beyond their sigmas (chi-square above its threshold): "
                     "sigma widened by sqrt(chi2 / dof)"
                   : "passes disagree with the others beyond noise: not averaged in, named in "
                     "disagreeing_passes; sigma widened by sqrt(chi2 / dof)";
    e.sigma_s_beta_rad *= std::sqrt(std::max(1.0, chi2 / dof));
  } else if (steps_ > 0) {
    e.status = SensorStatus::kStepDetected;
    e.reason = "the bias changed (re-mount): estimated from the passes since step_t_s";
  } else {
    e.status = SensorStatus::kOk;
  }
  return e;
}

}  // namespace goniobias::core
