// Plain data types shared by every part of goniobias::core: angle samples, typed errors and a
// small result type. Angles are radians everywhere in core; the unit is in every name.
//
// Conventions (METHOD.md §1):
//   beta  - latitude-like angle (elevation, declination), in [-pi/2, pi/2];
//   alpha - longitude-like angle (azimuth, right ascension), any value, normalised to (-pi, pi];
//   S_beta = measured - true, so the corrected angle is beta_measured - S_beta.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>
#include <string_view>
#include <utility>
#include <variant>

namespace goniobias::core {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDegToRad = kPi / 180.0;
inline constexpr double kRadToDeg = 180.0 / kPi;
inline constexpr double kArcsecToRad = kDegToRad / 3600.0;
inline constexpr double kRadToArcsec = 1.0 / kArcsecToRad;

// One measured direction. sigma_*_rad is the 1-sigma noise of that sample; 0 means "use the
// default of the channel" and is resolved before estimation (ResolveSigmas).
struct Sample {
  std::int64_t t_ns = 0;
  double beta_rad = 0.0;
  double alpha_rad = 0.0;
  double sigma_beta_rad = 0.0;
  double sigma_alpha_rad = 0.0;
};

// Why data could not be used. Bad data is a value, never an exception (STYLE.md).
enum class ErrorCode : std::uint8_t {
  kNonFinite,           // a NaN or infinite angle or sigma
  kBetaOutOfRange,      // beta outside [-90 deg, 90 deg]
  kInvalidSigma,        // a negative sigma, or no sigma known at all
  kTimeBackwards,       // a sample older than the newest one already accepted
  kTooFewSamples,       // fewer than three usable samples
  kDegenerateGeometry,  // alphas coincide mod 180 deg, beta near +-90 deg, plane through the pole
  kNoRootInBound,       // no root of the cubic within the prior bound on |S_beta|
  kFitDiverged,         // the likelihood fit did not converge
};

// Stable, machine-readable names (used in JSON and on the DDS status topic).
constexpr std::string_view ToString(ErrorCode code) {
  switch (code) {
    case ErrorCode::kNonFinite: return "non_finite";
    case ErrorCode::kBetaOutOfRange: return "beta_out_of_range";
    case ErrorCode::kInvalidSigma: return "invalid_sigma";
    case ErrorCode::kTimeBackwards: return "time_backwards";
    case ErrorCode::kTooFewSamples: return "too_few_samples";
    case ErrorCode::kDegenerateGeometry: return "degenerate_geometry";
    case ErrorCode::kNoRootInBound: return "no_root_in_bound";
    case ErrorCode::kFitDiverged: return "fit_diverged";
  }
  return "unknown";
}

// A typed error with the index of the offending sample (-1 when it concerns the whole set).
struct Error {
  ErrorCode code;
  int sample_index = -1;
};

// Minimal expected-like result (std::expected is C++23; GCC 12 lacks it).
template <typename T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}  // NOLINT(google-explicit-constructor): by design
  Result(Error error) : v_(error) {}         // NOLINT(google-explicit-constructor): by design
  [[nodiscard]] bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  const T& value() const& { return std::get<0>(v_); }
  T& value() & { return std::get<0>(v_); }
  const T& operator*() const& { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }
  [[nodiscard]] Error error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

// Wraps alpha into (-pi, pi]. Any number of 360-degree turns is accepted.
inline double NormalizeAlphaRad(double alpha_rad) {
  double a = std::remainder(alpha_rad, 2.0 * kPi);  // in [-pi, pi]
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

// Checks one sample: finite angles and sigmas, beta within [-pi/2, pi/2], sigmas >= 0.
// Returns the error code, or nothing when the sample is valid. Never allocates.
inline std::variant<std::monostate, ErrorCode> CheckSample(const Sample& s) {
  if (!std::isfinite(s.beta_rad) || !std::isfinite(s.alpha_rad) ||
      !std::isfinite(s.sigma_beta_rad) || !std::isfinite(s.sigma_alpha_rad)) {
    return ErrorCode::kNonFinite;
  }
  if (std::abs(s.beta_rad) > kPi / 2.0) return ErrorCode::kBetaOutOfRange;
  if (s.sigma_beta_rad < 0.0 || s.sigma_alpha_rad < 0.0) return ErrorCode::kInvalidSigma;
  return std::monostate{};
}

}  // namespace goniobias::core
