// The data of one pass bin while it fills (the tracker's member; the math that acts on it is
// core-internal: src/internal/pass_bins.h, which explains why a bin is a sum of unit vectors).
#pragma once

#include <array>
#include <cstdint>

namespace goniobias::core {

// A sample's local frame: direction u, e_b = du/dbeta and the unit azimuth direction e_a (unit
// vectors, north-east-up for az/el; e_a has no up component).
struct PassBinFrame {
  std::array<double, 3> u{}, eb{};
  std::array<double, 2> ea{};
};

// Running sums of one bin. Time offsets from t0 summed in double (a bin of 2^14 samples spaced
// just under a pass gap sums beyond int64; exact below 2^53 ns, 104 days).
struct PassBinSums {
  std::int64_t t0_ns = 0;
  double dt_sum_ns = 0.0;
  std::array<double, 3> u{};    // sum of unit directions
  std::array<double, 6> cov{};  // sum of tangent covariances: xx, xy, xz, yy, yz, zz
  int count = 0;
};

}  // namespace goniobias::core
