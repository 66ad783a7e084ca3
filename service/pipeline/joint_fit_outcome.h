// What a two-sensor fit that could not run reports (core::EstimateTwoSensor's error), the one map
// of both paths: the live joint-track stage (service/pool/joint_track_stage.h) and `goniobias
// estimate --station` (service/cli/joint_tracks.h) give the same status and reason for the same
// tracks.
#pragma once

#include <cstddef>
#include <string>

#include "goniobias/core/estimator.h"
#include "goniobias/core/result.h"

namespace goniobias::service {

// The error in the vocabulary of estimates (a joint track is published as an estimate):
// too_few_samples, fit_diverged, and degenerate_geometry for every refusal of the inputs'
// geometry or sigmas. Thread-safe, never allocates.
core::EstimateStatus JointFitStatusOf(core::ErrorCode code);

// Why, for a person: the error and, when it names a sample, which of the two inputs (the first has
// n_first samples) and where. Thread-safe; allocates the text.
std::string JointFitReason(const core::Error& e, std::size_t n_first);

}  // namespace goniobias::service
