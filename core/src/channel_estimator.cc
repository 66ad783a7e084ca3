#include "goniobias/core/channel_estimator.h"

#include <cmath>

#include "internal/expects.h"

namespace goniobias::core {

Result<void, ConfigProblems> Validate(const ChannelConfig& c) {
  ConfigProblems problems;
  const auto check = [&problems](bool ok, std::string_view field, std::string_view message) {
    if (!ok) problems.push_back({field, message});
  };
  const EstimatorOptions& e = c.estimator;
  check(c.window_samples >= 3, "window_samples", "must be >= 3");
  check(c.window_ns >= 0 && c.window_ns <= kMaxAbsTimeNs, "window_ns",
        "must be in [0, 2^62] (0 = no time bound)");
  check(c.min_samples >= 3 && c.min_samples <= c.window_samples, "min_samples",
        "must be in [3, window_samples]");
  check(c.recompute_every_ns >= 0 && c.recompute_every_ns <= kMaxAbsTimeNs, "recompute_every_ns",
        "must be in [0, 2^62] (0 = off)");
  check(c.recompute_every_samples > 0 || c.recompute_every_ns != 0, "recompute_every",
        "recompute_every_samples and recompute_every_ns must not both be 0");
  check(c.default_sigma_beta_rad > 0.0 && std::isfinite(c.default_sigma_beta_rad),
        "default_sigma_beta_rad", "must be finite and > 0");
  check(c.default_sigma_alpha_rad > 0.0 && std::isfinite(c.default_sigma_alpha_rad),
        "default_sigma_alpha_rad", "must be finite and > 0");
  const SampleBounds& b = c.bounds;
  check(
      b.min_sigma_rad > 0.0 && b.min_sigma_rad < b.max_sigma_rad && std::isfinite(b.max_sigma_rad),
      "bounds.sigma", "need 0 < min_sigma_rad < max_sigma_rad, both finite");
  const auto within = [&b](double sigma) {
    // An invalid default is reported above, once.
    return !(sigma > 0.0 && std::isfinite(sigma)) ||
           (sigma >= b.min_sigma_rad && sigma <= b.max_sigma_rad);
  };
  check(within(c.default_sigma_beta_rad) && within(c.default_sigma_alpha_rad), "bounds.sigma",
        "the default sigmas must lie within [min_sigma_rad, max_sigma_rad]");
  check(b.max_abs_alpha_rad >= kPi && std::isfinite(b.max_abs_alpha_rad),
        "bounds.max_abs_alpha_rad", "must be finite and >= pi");
  check(e.window.max_abs_bias_rad > 0.0 && e.window.max_abs_bias_rad < kPi / 4.0,
        "max_abs_bias_rad", "must be in (0, 45 deg)");
  check(e.max_sigma_rad > 0.0, "max_sigma_rad", "must be > 0");
  check(e.chi2_false_alarm > 0.0 && e.chi2_false_alarm < 0.5, "chi2_false_alarm",
        "must be in (0, 0.5)");
  check(e.drift_false_alarm > 0.0 && e.drift_false_alarm < 0.5, "drift_false_alarm",
        "must be in (0, 0.5)");
  check(e.plane_turn_prior_rad >= 0.0 && std::isfinite(e.plane_turn_prior_rad),
        "plane_turn_prior_rad", "must be finite and >= 0 (0 = no prior)");
  check(e.declared_sigma_tolerance >= 1.0 && std::isfinite(e.declared_sigma_tolerance),
        "declared_sigma_tolerance", "must be finite and >= 1");
  check(e.fit.max_iterations >= 1, "fit.max_iterations", "must be >= 1");
  check(e.fit.huber_k > 0.0, "fit.huber_k", "must be > 0");
  check(e.fit.outlier_threshold >= 0.0, "fit.outlier_threshold", "must be >= 0 (0 = off)");
  check(e.fit.max_outlier_fraction >= 0.0 && e.fit.max_outlier_fraction < 0.5,
        "fit.max_outlier_fraction", "must be in [0, 0.5)");
  check(c.pass_gap_ns >= 0 && c.pass_gap_ns <= kMaxAbsTimeNs, "pass_gap_ns",
        "must be in [0, 2^62] (0 = windows span gaps)");
  if (problems.empty()) return {};
  return problems;
}

ChannelEstimator::ChannelEstimator(const ChannelConfig& config)
    : config_(config),
      ring_(config.window_samples < 3 ? 3 : config.window_samples),
      defaulted_(ring_.size(), 0) {
  GONIOBIAS_EXPECTS(Validate(config).ok());
}

void ChannelEstimator::StaggerCadence(std::uint32_t offset) {
  GONIOBIAS_EXPECTS(accepted_ == 0);
  if (config_.recompute_every_samples > 0) {
    first_due_samples_ = config_.min_samples + offset % config_.recompute_every_samples;
  }
}

Result<Sample> ResolveSample(const Sample& as_read, const ChannelConfig& config) {
  if (Status check = CheckSample(as_read); !check) return check.error();
  if (Status check = CheckSampleBounds(as_read, config.bounds); !check) return check.error();
  Sample s = as_read;
  s.alpha_rad = NormalizeAlphaRad(s.alpha_rad);
  if (s.sigma_beta_rad == 0.0) s.sigma_beta_rad = config.default_sigma_beta_rad;
  if (s.sigma_alpha_rad == 0.0) s.sigma_alpha_rad = config.default_sigma_alpha_rad;
  return s;
}

Result<Sample> ChannelEstimator::Add(const Sample& sample) {
  const Result<Sample> resolved = ResolveSample(sample, config_);
  if (!resolved) return resolved;
  if (has_last_ && sample.t_ns < last_t_ns_) return Error{ErrorCode::kTimeBackwards};
  const Sample& s = *resolved;
  const std::uint8_t defaulted =
      sample.sigma_beta_rad == 0.0 || sample.sigma_alpha_rad == 0.0 ? 1 : 0;

  if (!has_last_) last_estimate_t_ns_ = s.t_ns;
  // A new pass: the window holds only its samples from now on. |t_ns| < 2^62 (CheckSample), so
  // the difference cannot overflow.
  if (has_last_ && config_.pass_gap_ns > 0 && s.t_ns - last_t_ns_ > config_.pass_gap_ns) {
    head_ = 0;
    size_ = 0;
    n_defaulted_ = 0;
  }
  if (size_ == ring_.size()) {  // full: overwrite the oldest
    n_defaulted_ -= defaulted_[head_];
    ring_[head_] = s;
    defaulted_[head_] = defaulted;
    head_ = (head_ + 1) % ring_.size();
  } else {
    const std::size_t slot = (head_ + size_) % ring_.size();
    ring_[slot] = s;
    defaulted_[slot] = defaulted;
    ++size_;
  }
  n_defaulted_ += defaulted;
  if (config_.window_ns > 0) {
    while (size_ > 0 && at(0).t_ns < s.t_ns - config_.window_ns) {
      n_defaulted_ -= defaulted_[head_];
      head_ = (head_ + 1) % ring_.size();
      --size_;
    }
  }
  last_t_ns_ = s.t_ns;
  has_last_ = true;
  ++accepted_;
  ++since_estimate_;
  return s;
}

void ChannelEstimator::CopyWindow(std::vector<Sample>* samples,
                                  std::vector<std::uint8_t>* sigma_defaulted) const {
  samples->clear();
  sigma_defaulted->clear();
  for (std::size_t i = 0; i < size_; ++i) {
    samples->push_back(at(i));
    sigma_defaulted->push_back(defaulted_[(head_ + i) % ring_.size()]);
  }
}

Status ChannelEstimator::Readd(const Sample& stored, bool sigma_defaulted) {
  if (const Result<Sample> added = Add(stored); !added) return added.error();
  if (sigma_defaulted) {  // Add saw non-zero (already defaulted) sigmas and marked it 0
    defaulted_[(head_ + size_ - 1) % ring_.size()] = 1;
    ++n_defaulted_;
  }
  return {};
}

void ChannelEstimator::Restart() {
  head_ = 0;
  size_ = 0;
  n_defaulted_ = 0;  // the flags of the emptied slots are overwritten before they are read
  has_last_ = false;
  since_estimate_ = 0;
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
  EstimatorOptions options = config_.estimator;  // a copy of plain values, no allocation
  if (config_.sigma_source) {
    options.sigma_source = *config_.sigma_source;
  } else if (n_defaulted_ > 0) {
    options.sigma_source = SigmaSource::kResiduals;
  }
  return EstimateBias(scratch, options);
}

}  // namespace goniobias::core
