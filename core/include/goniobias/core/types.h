// Plain data types shared by every part of goniobias::core: angle samples, unit constants and the
// sample check; the error vocabulary (ErrorCode, Error, Result, Status) is in result.h, included
// here. Angles are radians everywhere in core; the unit is in every name.
//
// Conventions (docs/method.md, sign convention):
//   beta  - latitude-like angle (elevation, declination), in [-pi/2, pi/2];
//   alpha - longitude-like angle (azimuth, right ascension), any value, normalised to (-pi, pi];
//   S_beta = measured - true, so the corrected angle is beta_measured - S_beta.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

#include "goniobias/core/result.h"

namespace goniobias::core {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDegToRad = kPi / 180.0;
inline constexpr double kRadToDeg = 180.0 / kPi;
inline constexpr double kArcsecToRad = kDegToRad / 3600.0;
inline constexpr double kRadToArcsec = 1.0 / kArcsecToRad;

// One measured direction. sigma_*_rad is the 1-sigma noise of that sample; 0 means "use the
// default of the channel" and is resolved before estimation (ChannelEstimator::Add does it; the
// estimators themselves require sigmas > 0).
struct Sample {
  std::int64_t t_ns = 0;
  double beta_rad = 0.0;
  double alpha_rad = 0.0;
  double sigma_beta_rad = 0.0;
  double sigma_alpha_rad = 0.0;
};

// A sample's |t_ns| must stay below this: 2^62 ns, 146 years either side of whatever epoch the
// channel counts from. Every time difference core takes (gaps, windows, bin centres) is then
// below 2^63 and representable (the limit itself is excluded: 2^62 - (-2^62) is 2^63): two raw
// int64 stamps can be 2^64 apart, and one sample stamped near INT64_MIN (a recorded t_s of
// -1e300 rounds there) made the next difference undefined behaviour.
inline constexpr std::int64_t kMaxAbsTimeNs = std::int64_t{1} << 62;

// Wraps alpha into (-pi, pi]. Any number of 360-degree turns is accepted.
inline double NormalizeAlphaRad(double alpha_rad) {
  double a = std::remainder(alpha_rad, 2.0 * kPi);  // in [-pi, pi]
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

// Checks a time stamp: |t_ns| < kMaxAbsTimeNs. Error: kTimeOutOfRange.
inline Status CheckTime(std::int64_t t_ns) {
  if (t_ns <= -kMaxAbsTimeNs || t_ns >= kMaxAbsTimeNs) return Error{ErrorCode::kTimeOutOfRange};
  return {};
}

// Checks one sample: finite angles and sigmas, beta within [-pi/2, pi/2], sigmas >= 0 (0 = "the
// channel's default", see Sample), |t_ns| < kMaxAbsTimeNs. Errors: kNonFinite, kBetaOutOfRange,
// kInvalidSigma, kTimeOutOfRange (with sample_index -1: the caller knows which sample it checked).
// Thread-safe, never allocates.
inline Status CheckSample(const Sample& s) {
  if (!std::isfinite(s.beta_rad) || !std::isfinite(s.alpha_rad) ||
      !std::isfinite(s.sigma_beta_rad) || !std::isfinite(s.sigma_alpha_rad)) {
    return Error{ErrorCode::kNonFinite};
  }
  if (std::abs(s.beta_rad) > kPi / 2.0) return Error{ErrorCode::kBetaOutOfRange};
  if (s.sigma_beta_rad < 0.0 || s.sigma_alpha_rad < 0.0) return Error{ErrorCode::kInvalidSigma};
  return CheckTime(s.t_ns);
}

// What a plausible sample looks like beyond CheckSample's hard rules. A finite but absurd value
// poisons every window it sits in: one sigma of 1e300 rad makes the weights of all other samples
// vanish and every fit fail; one of 1e-300 rad makes that sample outweigh the window (an `ok`
// estimate 3.7 sigma off, measured); an alpha of 1e300 rad has no digits left below a turn.
struct SampleBounds {
  double min_sigma_rad = 1e-9;  // 0.2 milliarcsecond: finer than any goniometer
  double max_sigma_rad = 0.1;   // 5.7 deg: coarser carries no information on an arcsecond bias
  double max_abs_alpha_rad = 8.0 * kPi;  // four turns either way (unwrapped azimuths of a track)
};

// Checks a sample that passed CheckSample against `bounds`; a zero sigma (the channel's default)
// is not checked. Errors: kSigmaOutOfBounds, kAlphaOutOfRange. Thread-safe, never allocates.
inline Status CheckSampleBounds(const Sample& s, const SampleBounds& bounds) {
  const auto out = [&](double sigma) {
    return sigma != 0.0 && (sigma < bounds.min_sigma_rad || sigma > bounds.max_sigma_rad);
  };
  if (out(s.sigma_beta_rad) || out(s.sigma_alpha_rad)) return Error{ErrorCode::kSigmaOutOfBounds};
  if (std::abs(s.alpha_rad) > bounds.max_abs_alpha_rad) return Error{ErrorCode::kAlphaOutOfRange};
  return {};
}

}  // namespace goniobias::core
