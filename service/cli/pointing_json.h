// A sensor's pointing model (core/pointing_model.h) as JSON, for `goniobias estimate`'s report:
// status, every term's state, value and sigma (arcseconds, and radians for the estimated ones),
// its significance and variance inflation, the covariance and correlation of the estimated terms,
// and the goodness of fit. NaN is never written as a number (null).
#pragma once

#include <nlohmann/json.hpp>

#include "goniobias/core/pointing_model.h"

namespace goniobias::cli {

nlohmann::json PointingModelToJson(const core::PointingFit& fit,
                                   const core::PointingFitConfig& config);

}  // namespace goniobias::cli
