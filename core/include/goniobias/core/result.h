// The error vocabulary of goniobias::core: one typed error code and one result type.
//
// Bad data is a value, never an exception: every core function that can fail on its inputs
// returns a Result<T> (the value, or an Error) or, when it has nothing to return but success, a
// Status (= Result<void>). A broken precondition stated in a header comment is a bug in the caller,
// not bad data: it is checked in debug builds only (core/src/internal/expects.h) and never reported
// through these types. std::expected is C++23 and GCC 12 lacks it; Result follows its shape (ok(),
// value(), error(), operator*, operator->, value_or) so that a later switch is a rename.
//
// Cost: Status is 8 bytes, trivially copyable, returned in one register; no Result ever allocates
// unless its T or E does.
#pragma once

#include <cassert>
#include <cstdint>
#include <optional>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>

namespace goniobias::core {

// Why data could not be used.
enum class ErrorCode : std::uint8_t {
  kNonFinite,           // a NaN or infinite angle or sigma
  kBetaOutOfRange,      // beta outside [-90 deg, 90 deg]
  kInvalidSigma,        // a negative sigma, or no sigma known at all
  kTimeBackwards,       // a sample older than the newest one already accepted
  kTooFewSamples,       // fewer than three usable samples
  kDegenerateGeometry,  // alphas coincide mod 180 deg, beta near +-90 deg, plane through the pole
  kNoRootInBound,       // no root of the cubic within the prior bound on |S_beta|
  kFitDiverged,         // the likelihood fit did not converge
  // Appended (values are stable): plausibility bounds of a sample (SampleBounds, types.h).
  kSigmaOutOfBounds,  // a non-zero sigma outside [min_sigma_rad, max_sigma_rad]
  kAlphaOutOfRange,   // |alpha| beyond max_abs_alpha_rad before it is wrapped
  kTimeOutOfRange,    // |t_ns| >= kMaxAbsTimeNs (types.h): differences would overflow
};

// Stable, machine-readable names (used in JSON and on the DDS status topic).
constexpr std::string_view ToString(ErrorCode code) {
  switch (code) {
    case ErrorCode::kNonFinite:
      return "non_finite";
    case ErrorCode::kBetaOutOfRange:
      return "beta_out_of_range";
    case ErrorCode::kInvalidSigma:
      return "invalid_sigma";
    case ErrorCode::kTimeBackwards:
      return "time_backwards";
    case ErrorCode::kTooFewSamples:
      return "too_few_samples";
    case ErrorCode::kDegenerateGeometry:
      return "degenerate_geometry";
    case ErrorCode::kNoRootInBound:
      return "no_root_in_bound";
    case ErrorCode::kFitDiverged:
      return "fit_diverged";
    case ErrorCode::kSigmaOutOfBounds:
      return "sigma_out_of_bounds";
    case ErrorCode::kAlphaOutOfRange:
      return "alpha_out_of_range";
    case ErrorCode::kTimeOutOfRange:
      return "time_out_of_range";
  }
  return "unknown";
}

// A typed error with the index of the offending sample (-1 when it concerns the whole set).
struct Error {
  ErrorCode code;
  int sample_index = -1;
  friend constexpr bool operator==(const Error&, const Error&) = default;
};

// The value of a computation that can fail on its data, or the reason it failed. E is Error
// except where a caller needs more than one reason at once (config validation: a list).
// value() / operator* / operator-> on an error, and error() on a value, are bugs (asserted in debug
// builds; in release std::get reports them by throwing std::bad_variant_access).
template <typename T, typename E = Error>
class [[nodiscard]] Result {
  static_assert(!std::is_same_v<std::remove_cv_t<T>, E>, "value and error types must differ");

 public:
  using value_type = T;
  using error_type = E;

  Result(T value) : v_(std::in_place_index<0>, std::move(value)) {}  // NOLINT: implicit by design
  Result(E error) : v_(std::in_place_index<1>, std::move(error)) {}  // NOLINT: implicit by design

  [[nodiscard]] bool ok() const { return v_.index() == 0; }
  [[nodiscard]] bool has_value() const { return ok(); }
  explicit operator bool() const { return ok(); }

  const T& value() const& {
    assert(ok() && "Result::value() on an error");
    return std::get<0>(v_);
  }
  T& value() & {
    assert(ok() && "Result::value() on an error");
    return std::get<0>(v_);
  }
  T&& value() && {
    assert(ok() && "Result::value() on an error");
    return std::get<0>(std::move(v_));
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }
  template <typename U>
  T value_or(U&& fallback) const& {
    return ok() ? std::get<0>(v_) : static_cast<T>(std::forward<U>(fallback));
  }

  const E& error() const& {
    assert(!ok() && "Result::error() on a value");
    return std::get<1>(v_);
  }

 private:
  std::variant<T, E> v_;
};

// Success, or the reason for failure: the result of a check. Default-constructed = success
// (`return {};`), like std::expected<void, E>.
template <typename E>
class [[nodiscard]] Result<void, E> {
 public:
  using value_type = void;
  using error_type = E;

  Result() = default;
  Result(E error) : error_(std::move(error)) {}  // NOLINT(google-explicit-constructor): by design

  [[nodiscard]] bool ok() const { return !error_.has_value(); }
  [[nodiscard]] bool has_value() const { return ok(); }
  explicit operator bool() const { return ok(); }

  const E& error() const& {
    assert(!ok() && "Status::error() on success");
    return *error_;
  }

 private:
  std::optional<E> error_;
};

// Status, the result of a check: Result<void, Error>, laid out flat in 8 bytes (code, flag, index)
// so that it travels in one register. ChannelEstimator::Add returns one per sample; the generic
// form (std::optional<Error>, 12 bytes in two registers) made GCC assemble it on the stack and
// reload it wider than it was stored, a store-forwarding stall that cost ~5 ns per Add.
template <>
class [[nodiscard]] Result<void, Error> {
 public:
  using value_type = void;
  using error_type = Error;

  constexpr Result() = default;
  constexpr Result(Error error)  // NOLINT(google-explicit-constructor): by design
      : code_(error.code), ok_(false), sample_index_(error.sample_index) {}

  [[nodiscard]] constexpr bool ok() const { return ok_; }
  [[nodiscard]] constexpr bool has_value() const { return ok_; }
  constexpr explicit operator bool() const { return ok_; }

  // By value: an Error is 8 bytes.
  constexpr Error error() const {
    assert(!ok_ && "Status::error() on success");
    return Error{code_, sample_index_};
  }

 private:
  ErrorCode code_ = ErrorCode::kNonFinite;  // meaningful only when !ok_
  bool ok_ = true;
  std::int32_t sample_index_ = -1;
};

using Status = Result<void>;

static_assert(std::is_trivially_copyable_v<Status> && sizeof(Status) == 8,
              "Status is returned per sample: keep it one register wide");

}  // namespace goniobias::core
