// A sensor's S_beta from all the passes of all its channels (sensor_id.h, pass.h).
//
// Model: a local level (random walk) over time, S(t2) = S(t1) + w, var(w) = q (t2 - t1), observed
// by each pass estimate z_k = S(t_k) + e_k, var(e_k) = sigma_k^2 (the pass's own, honest sigma),
// at the pass's mid time t_k. A scalar Kalman filter: q = 0 is a constant bias (the estimate is
// then exactly the inverse-variance mean of the passes); q > 0 follows a bias that drifts slowly
// over days and forgets old passes at that rate.
//
// Consistency: each pass's normalised innovation squared nu_k = (z_k - S_pred)^2 / (P_pred +
// sigma_k^2) is chi-square(1) when the model holds. A pass with nu_k above the
// chi-square(1) quantile of pass_false_alarm is not folded in:
//   - if the next pass agrees with the state again, the pass was alone: it is named among the
//     disagreeing passes and the sensor is `inconsistent` (its sigma widened, below);
//   - if the next pass is also beyond the gate and agrees with the first (their difference
//     within the same gate), the sensor was re-mounted (a step): the filter restarts from the
//     first of the two, the passes before it no longer count, status `step_detected`. A step is
//     so found within two passes of it.
// The sum of the nu_k since the last restart (those of the disagreeing passes included) is the
// sensor's consistency statistic, chi-square(dof) with dof = innovations counted; above its
// quantile at consistency_false_alarm the sensor is `inconsistent` too. An inconsistent sensor's
// sigma is the filter's times sqrt(max(1, chi2 / dof)) (the Birge ratio): the scatter of the
// passes, not their claimed sigmas, sets it.
//
// Incremental: Add() per finished pass (any channel of the sensor), Estimate() any time.
// Passes are expected in non-decreasing mid time; an older one is applied with no process noise
// for its (negative) interval. Memory: one record per pass seen (tens of bytes), for naming.
// Thread safety: none (one sensor belongs to one worker; shards follow sensors).
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "goniobias/core/estimator.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/pointing_model.h"

namespace goniobias::core {

struct SensorCombinerConfig {
  double process_noise_rad2_per_s = 0.0;  // q: variance growth of S per second (0 = constant)
  double pass_false_alarm = 1e-3;         // per-pass innovation gate (chi-square(1))
  double consistency_false_alarm = 1e-3;  // the sensor's chi-square test over its passes
  // The sensor's pointing model (pointing_model.h). Beyond s_beta alone (the default, which fits
  // nothing: the combiner above is that model), it is refitted over the bins of the sensor's ok
  // passes, the newest max_model_passes, whenever a pass closes (service/pipeline).
  PointingFitConfig pointing;
  int max_model_passes = 1000;
};

// True when `config` asks for more than s_beta alone: the passes then keep their bins.
inline bool ModelsPointing(const SensorCombinerConfig& config) {
  return config.pointing.terms != PointingTermSet{PointingTerm::kSBeta} ||
         config.pointing.candidates.Count() > 0;
}

enum class SensorStatus : std::uint8_t {
  kOk,            // the passes agree within their sigmas
  kInconsistent,  // passes disagree beyond noise: named, not averaged in, sigma widened
  kStepDetected,  // the bias changed (re-mount): estimated from the passes after the step
  kNoPasses,      // no pass with status ok yet
};
constexpr std::string_view ToString(SensorStatus s) {
  switch (s) {
    case SensorStatus::kOk:
      return "ok";
    case SensorStatus::kInconsistent:
      return "inconsistent";
    case SensorStatus::kStepDetected:
      return "step_detected";
    case SensorStatus::kNoPasses:
      return "no_passes";
  }
  return "unknown";
}

// One pass as the combiner sees it. `id` is the caller's label (an index into its own list).
struct PassObservation {
  int id = 0;
  std::int64_t t_first_ns = 0, t_last_ns = 0;
  double s_beta_rad = kNaN, sigma_s_beta_rad = kNaN;
  [[nodiscard]] std::int64_t mid_t_ns() const { return t_first_ns + (t_last_ns - t_first_ns) / 2; }
};

struct SensorEstimate {
  SensorStatus status = SensorStatus::kNoPasses;
  std::string_view reason;                // "" when ok
  double s_beta_rad = kNaN;               // at t_estimate_ns (the last pass used)
  double sigma_s_beta_rad = kNaN;         // honest: widened when inconsistent
  double filter_sigma_s_beta_rad = kNaN;  // sqrt(P) before widening
  int passes_seen = 0;                    // every pass added, any status
  int passes_used = 0;                    // folded in since the last restart
  double consistency_chi2 = kNaN;         // sum of normalised innovations squared
  int consistency_dof = 0;
  double consistency_threshold = kNaN;
  std::vector<int> disagreeing_pass_ids;  // since the last restart, in time order
  int steps_detected = 0;
  std::int64_t step_t_ns = 0;  // first sample of the first pass after the latest step
  std::int64_t t_first_ns = 0, t_last_ns = 0;  // span of the passes used
  std::int64_t t_estimate_ns = 0;
  // The sensor's pointing model after the same pass, when it models more than s_beta
  // (SensorCombinerConfig::pointing): set by the service's sensor pipeline, never by the
  // combiner, whose numbers above stay the s_beta-only combination.
  std::optional<PointingFit> pointing;
};

class SensorCombiner {
 public:
  explicit SensorCombiner(const SensorCombinerConfig& config = {});

  // A finished pass: counted as seen; folded in (or gated) when its status is ok.
  void Add(const PassEstimate& pass, int id);
  // A pass estimate given directly (finite, sigma > 0; otherwise only counted as seen).
  void Add(const PassObservation& pass);

  [[nodiscard]] SensorEstimate Estimate() const;

 private:
  struct Pending {
    PassObservation obs;
    double nis = 0.0;
  };
  void Restart(const PassObservation& obs);
  void Update(const PassObservation& obs, double nis);

  SensorCombinerConfig config_;
  double gate_ = 0.0;
  bool has_state_ = false;
  double x_ = 0.0, p_ = 0.0;  // state and its variance at t_
  std::int64_t t_ = 0;
  int seen_ = 0, used_ = 0;
  double sum_nis_ = 0.0;
  int dof_ = 0;
  std::vector<int> disagreeing_;
  bool has_pending_ = false;
  Pending pending_;
  int steps_ = 0;
  std::int64_t step_t_ns_ = 0;
  std::int64_t span_first_ns_ = 0, span_last_ns_ = 0;
};

}  // namespace goniobias::core
