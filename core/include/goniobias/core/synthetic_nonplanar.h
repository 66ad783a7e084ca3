// Synthetic tracks that break the planar model on purpose (docs/method.md, validity tests), for the
// validity tests and the accuracy grid: a plane that turns slowly (theta and mu linear in time), an
// out-of-plane wobble, and a manoeuvre (the plane turns about the current direction at one
// instant). Deterministic for a given seed, like synthetic.h, whose conventions it follows.
#pragma once

#include <random>
#include <vector>

#include "goniobias/core/synthetic.h"
#include "goniobias/core/types.h"

namespace goniobias::core {

struct NonPlanarSpec {
  TrackSpec base;                   // geometry, biases, noise, timing of the planar track
  double inclination_turn_rad = 0;  // theta changes linearly by this over the track
  double node_turn_rad = 0;         // mu changes linearly by this over the track
  double wobble_amplitude_rad = 0;  // out-of-plane displacement A sin(2 pi cycles f + phase)
  double wobble_cycles = 1.0;
  double wobble_phase_rad = 0.0;
  double manoeuvre_fraction = -1.0;  // in (0, 1): the plane turns at this fraction of the track
  double manoeuvre_turn_rad = 0.0;   // rotation of the plane about the direction at that instant
};

// The measured track (biases and noise as in MakeTrack).
std::vector<Sample> MakeNonPlanarTrack(const NonPlanarSpec& spec, std::mt19937_64& rng);

}  // namespace goniobias::core
