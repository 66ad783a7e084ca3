// GONIOBIAS_EXPECTS(cond): checks a precondition that a core header states (sample counts, time
// order, resolved sigmas, span sizes, argument ranges). A breach is a bug in the caller, not bad
// data (bad data is a Result, core/include/goniobias/core/result.h): in a debug build (NDEBUG not
// defined) it prints file:line and the condition to stderr and aborts; otherwise it compiles to
// nothing and `cond` is not evaluated (only type-checked), so a check may be O(N).
//
// Internal to core: its sources and tests include it as "internal/expects.h".
#pragma once

#include <cstdio>
#include <cstdlib>
#include <span>

#include "goniobias/core/types.h"

namespace goniobias::core::internal {

[[noreturn]] inline void ContractViolation(const char* file, int line, const char* condition) {
  std::fprintf(stderr, "%s:%d: goniobias precondition failed: %s\n", file, line, condition);
  std::fflush(stderr);
  std::abort();
}

// Predicates for the common sample contracts (O(N); used inside GONIOBIAS_EXPECTS only).
// Non-decreasing t_ns (equal times allowed).
inline bool IsTimeOrdered(std::span<const Sample> samples) {
  for (std::size_t i = 1; i < samples.size(); ++i) {
    if (samples[i].t_ns < samples[i - 1].t_ns) return false;
  }
  return true;
}
// Every sample passes CheckSample and has both sigmas resolved (> 0).
inline bool AreValidWithResolvedSigmas(std::span<const Sample> samples) {
  for (const Sample& s : samples) {
    if (!CheckSample(s).ok() || !(s.sigma_beta_rad > 0.0) || !(s.sigma_alpha_rad > 0.0)) {
      return false;
    }
  }
  return true;
}

}  // namespace goniobias::core::internal

#ifndef NDEBUG
#define GONIOBIAS_EXPECTS(cond)  \
  ((cond) ? static_cast<void>(0) \
          : ::goniobias::core::internal::ContractViolation(__FILE__, __LINE__, #cond))
#else
#define GONIOBIAS_EXPECTS(cond) static_cast<void>(sizeof(!(cond)))
#endif
