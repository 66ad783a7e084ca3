// Units the test suites share, defined once: a suite is compiled in unity batches
// (GONIOBIAS_UNITY_TESTS, tests/CMakeLists.txt), where two test files that each defined the same
// constant would define it twice in one translation unit. A test file names the ones it uses with
// a using-declaration.
#pragma once

#include <cstdint>
#include <limits>

namespace goniobias::test_units {

inline constexpr std::int64_t kSecondNs = 1'000'000'000LL;
inline constexpr std::int64_t kHourNs = 3600 * kSecondNs;
inline constexpr std::int64_t kDayNs = 86'400 * kSecondNs;
inline constexpr double kArcsecPerRad = 206264.80624709636;
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace goniobias::test_units
