// Synthetic tracks on a great circle with known biases and noise: the ground truth for tests,
// benchmarks and the DDS simulator. Deterministic for a given seed (std::mt19937_64 and the
// libstdc++ normal distribution).
//
// Geometry (eq. 5 of the paper; docs/method.md, sign convention): the plane
// tan(beta) = tan(theta) sin(alpha + mu) has unit normal n = (sin theta sin mu, sin theta cos mu,
// -cos theta). The track starts at the ascending node
// e1 = (-cos mu, sin mu, 0) (alpha = pi - mu, beta = 0) and moves by phase phi along
// u(phi) = cos(phi) e1 + sin(phi) e2, e2 = n x e1, so beta grows with phi for theta > 0.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "goniobias/core/types.h"

namespace goniobias::core {

struct TrackSpec {
  double inclination_rad = 30.0 * kDegToRad;  // theta; 0 = equatorial plane
  double node_rad = 20.0 * kDegToRad;         // mu
  double phase_start_rad = 0.0;               // phase of the first sample from the node
  double arc_rad = 60.0 * kDegToRad;          // phase span of the track
  int n_samples = 201;
  double s_beta_rad = 0.0;                       // bias added to every beta (measured - true)
  double s_alpha_rad = 0.0;                      // bias added to every alpha
  double sigma_beta_rad = 10.0 * kArcsecToRad;   // noise actually added, and the sigma reported
  double sigma_alpha_rad = 10.0 * kArcsecToRad;  // noise actually added, and the sigma reported
  bool add_noise = true;  // false: report the sigmas but add no noise (exact-recovery tests)
  std::int64_t t0_ns = 0;
  std::int64_t dt_ns = 1'000'000'000;
};

struct Direction {
  double beta_rad;
  double alpha_rad;
};

// True (bias- and noise-free) direction at phase phi of the plane (theta, mu).
Direction PlaneDirection(double inclination_rad, double node_rad, double phase_rad);

// A measured track: evenly spaced phases, biases and Gaussian noise added, alpha normalised.
std::vector<Sample> MakeTrack(const TrackSpec& spec, std::mt19937_64& rng);

}  // namespace goniobias::core
