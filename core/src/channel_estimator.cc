#include "goniobias/core/channel_estimator.h"

#include <cmath>

namespace goniobias::core {

bool IsValid(const ChannelConfig& c, const char** field) {
  const char* bad = nullptr;
  if (c.window_samples < 3) bad = "window_samples";
  else if (c.window_ns < 0) bad = "window_ns";
  else if (c.min_samples < 3 || c.min_samples > c.window_samples) bad = "min_samples";
  else if (c.recompute_every_ns < 0) bad = "recompute_every_ns";
  else if (c.recompute_every_samples == 0 && c.recompute_every_ns == 0) bad = "recompute_every";
  else if (!(c.default_sigma_beta_rad > 0.0) || !std::isfinite(c.default_sigma_beta_rad))
    bad = "default_sigma_beta_rad";
  else if (!(c.default_sigma_alpha_rad > 0.0) || !std::isfinite(c.default_sigma_alpha_rad))
    bad = "default_sigma_alpha_rad";
  else if (!(c.estimator.window.max_abs_bias_rad > 0.0) ||
           c.estimator.window.max_abs_bias_rad >= kPi / 4.0)
    bad = "max_abs_bias_rad";
  else if (!(c.estimator.max_sigma_rad > 0.0)) bad = "max_sigma_rad";
  else if (!(c.estimator.chi2_false_alarm > 0.0 && c.estimator.chi2_false_alarm < 0.5))
    bad = "chi2_false_alarm";
  else if (!(c.estimator.drift_false_alarm > 0.0 && c.estimator.drift_false_alarm < 0.5))
    bad = "drift_false_alarm";
  else if (!(c.estimator.plane_turn_prior_rad >= 0.0) ||
           !std::isfinite(c.estimator.plane_turn_prior_rad))
    bad = "plane_turn_prior_rad";
  else if (c.estimator.fit.max_iterations < 1) bad = "fit.max_iterations";
  else if (!(c.estimator.fit.huber_k > 0.0)) bad = "fit.huber_k";
  else if (!(c.estimator.fit.outlier_threshold >= 0.0)) bad = "fit.outlier_threshold";
  else if (!(c.estimator.fit.max_outlier_fraction >= 0.0 &&
             c.estimator.fit.max_outlier_fraction < 0.5))
    bad = "fit.max_outlier_fraction";
  if (field != nullptr) *field = bad;
  return bad == nullptr;
}

ChannelEstimator::ChannelEstimator(const ChannelConfig& config)
    : config_(config), ring_(config.window_samples < 3 ? 3 : config.window_samples) {}

std::optional<ErrorCode> ChannelEstimator::Add(const Sample& sample) {
  auto check = CheckSample(sample);
  if (check.index() == 1) return std::get<1>(check);
  if (has_last_ && sample.t_ns < last_t_ns_) return ErrorCode::kTimeBackwards;

  Sample s = sample;
  s.alpha_rad = NormalizeAlphaRad(s.alpha_rad);
  if (s.sigma_beta_rad == 0.0) s.sigma_beta_rad = config_.default_sigma_beta_rad;
  if (s.sigma_alpha_rad == 0.0) s.sigma_alpha_rad = config_.default_sigma_alpha_rad;

  if (!has_last_) last_estimate_t_ns_ = s.t_ns;
  if (size_ == ring_.size()) {  // full: overwrite the oldest
    ring_[head_] = s;
    head_ = (head_ + 1) % ring_.size();
  } else {
    ring_[(head_ + size_) % ring_.size()] = s;
    ++size_;
  }
  if (config_.window_ns > 0) {
    while (size_ > 0 && at(0).t_ns < s.t_ns - config_.window_ns) {
      head_ = (head_ + 1) % ring_.size();
      --size_;
    }
  }
  last_t_ns_ = s.t_ns;
  has_last_ = true;
  ++accepted_;
  ++since_estimate_;
  return std::nullopt;
}

bool ChannelEstimator::EstimateDue() const {
  if (size_ < config_.min_samples || since_estimate_ == 0 || accepted_ < first_due_samples_)
    return false;
  if (accepted_ == first_due_samples_ && first_due_samples_ > 0) return true;  // staggered first
  if (config_.recompute_every_samples > 0 && since_estimate_ >= config_.recompute_every_samples)
    return true;
  return config_.recompute_every_ns > 0 &&
         last_t_ns_ - last_estimate_t_ns_ >= config_.recompute_every_ns;
}

BiasEstimate ChannelEstimator::Estimate(std::vector<Sample>& scratch) {
  scratch.clear();
  for (std::size_t i = 0; i < size_; ++i) scratch.push_back(at(i));
  since_estimate_ = 0;
  last_estimate_t_ns_ = last_t_ns_;
  if (size_ < config_.min_samples) {
    BiasEstimate e;
    e.status = EstimateStatus::kTooFewSamples;
    e.reason = "fewer samples in the window than min_samples";
    e.n_samples = static_cast<int>(size_);
    return e;
  }
  return EstimateBias(scratch, config_.estimator);
}

}  // namespace goniobias::core
