// Internal to the wire conversions (wire.h): the rules every IDL struct shares, so that each
// topic's conversion file (wire.cc, wire_sensor.cc, wire_corrected.cc) applies them alike.
// Thread-safe; never allocates.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string_view>

namespace goniobias::service::wire::internal {

// The wire's numbers are never NaN or infinite (wire.h).
inline double Finite(double x) { return std::isfinite(x) ? x : 0.0; }

inline std::uint32_t NonNegative(int x) { return x < 0 ? 0u : static_cast<std::uint32_t>(x); }

// Through a terminated copy and operator=(const char*), not fixed_string::assign(data, n): in
// Fast DDS 2.9 assign writes no terminator, and the generated serializer sends c_str(), so a
// shorter string written into a reused wire object went out with the tail of the longer one
// before it (wire_test.cc). No allocation: the bound is 128 characters at most.
template <typename FixedString>
void Assign(FixedString& dst, std::string_view s) {
  std::array<char, FixedString::max_size + 1> terminated{};
  const std::size_t n = std::min(s.size(), FixedString::max_size);
  std::copy_n(s.data(), n, terminated.data());
  terminated[n] = '\0';
  dst = terminated.data();
}

}  // namespace goniobias::service::wire::internal
