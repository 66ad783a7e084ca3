// Compensated angles: a sample's beta with the estimated bias taken out, and how much that
// correction adds to the sample's uncertainty. One rule for the service (CorrectedAngleSamples)
// and `goniobias estimate --corrected-out` (docs/service.md, "Compensated angles").
//
// Rule: the sensor's estimate when it has a number (the combination of every pass of every
// channel of the sensor: the most samples behind it); else the channel's latest estimate with
// status ok (the channel's own window, before any pass of its sensor finished); else none: the
// sample goes out uncorrected (beta_corrected = beta) and says so. The corrected sigma is the
// root-sum-square of the sample's and the applied estimate's sigma: the correction error is
// common to every sample corrected by the same estimate, so it adds to each sample's error.
// Sign: S_beta = measured - true, so corrected beta = beta - S_beta (docs/method.md §1).
//
// Pure functions on plain data: thread-safe, never allocate, never throw.
#pragma once

#include <cmath>
#include <cstdint>
#include <string_view>

#include "goniobias/core/types.h"

namespace goniobias::core {

// Which estimate corrected a sample. Stable names (ToString): they appear in the CSV of
// `estimate --corrected-out`; the IDL enum CorrectionSource mirrors the order.
enum class CorrectionSource : std::uint8_t { kNone, kSensor, kChannel };

constexpr std::string_view ToString(CorrectionSource s) {
  switch (s) {
    case CorrectionSource::kNone:
      return "none";
    case CorrectionSource::kSensor:
      return "sensor";
    case CorrectionSource::kChannel:
      return "channel";
  }
  return "unknown";
}

// An estimate that may correct samples. `valid` false: there is none (yet).
struct CorrectionEstimate {
  bool valid = false;
  double s_beta_rad = 0.0;
  double sigma_s_beta_rad = 0.0;
  std::int64_t t_ns = 0;  // epoch of the estimate (its newest sample or pass)
  std::uint64_t seq = 0;  // the estimate's sequence number (estimate_seq; 0 offline)
};

// True when `e` may be applied: marked valid, finite, sigma finite and >= 0.
inline bool Usable(const CorrectionEstimate& e) {
  return e.valid && std::isfinite(e.s_beta_rad) && std::isfinite(e.sigma_s_beta_rad) &&
         e.sigma_s_beta_rad >= 0.0;
}

// The estimate applied and where it came from.
struct AppliedCorrection {
  CorrectionSource source = CorrectionSource::kNone;
  CorrectionEstimate estimate;  // zeros with kNone
};

// The rule above: the sensor's estimate if usable, else the channel's, else none.
inline AppliedCorrection ChooseCorrection(const CorrectionEstimate& sensor,
                                          const CorrectionEstimate& channel) {
  if (Usable(sensor)) return {CorrectionSource::kSensor, sensor};
  if (Usable(channel)) return {CorrectionSource::kChannel, channel};
  return {};
}

struct CorrectedBeta {
  double beta_corrected_rad = 0.0;
  double sigma_beta_corrected_rad = 0.0;
};

// `sigma_beta_rad` is the sample's resolved sigma (a zero on the wire already replaced by the
// channel's default). With kNone the sample is returned unchanged.
inline CorrectedBeta ApplyCorrection(double beta_rad, double sigma_beta_rad,
                                     const AppliedCorrection& c) {
  if (c.source == CorrectionSource::kNone) return {beta_rad, sigma_beta_rad};
  return {beta_rad - c.estimate.s_beta_rad,
          std::hypot(sigma_beta_rad, c.estimate.sigma_s_beta_rad)};
}

}  // namespace goniobias::core
