// `goniobias estimate`'s report: the JSON of one estimate, a pass, a combination of passes (a
// sensor's, a multi-pass channel's) and a channel's summary, and the `--table` text. Units in
// every key; NaN is never written as a number (null instead).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli/channel_summary.h"
#include "goniobias/core/estimator.h"
#include "goniobias/core/pass.h"
#include "goniobias/core/sensor_estimate.h"
#include "io/recorded_data.h"

namespace goniobias::cli {

// A number for JSON: null when not finite, so no NaN or inf is ever written as a number.
nlohmann::json NumberOrNull(double v);

// One estimate (a channel's, a pass's) as JSON.
nlohmann::json ReportToJson(const core::BiasEstimate& e);

// One pass: its span, bins and end, and its estimate's fields.
nlohmann::json PassToJson(const core::PassEstimate& p);

// What a TDM said about a channel: its angle type and the corrections its samples contain.
nlohmann::json SourceToJson(const io::ChannelSource& src);

// A combination of passes (CombinePasses: `passes` in the order it took them) as JSON: status,
// numbers, passes seen and used, consistency, disagreeing passes, steps, spans.
nlohmann::json CombinationToJson(const core::SensorEstimate& e,
                                 const std::vector<LabelledPass>& passes,
                                 const core::SensorCombinerConfig& config);

// A channel's summary: the estimate's fields, "summary" ("one_fit" or "pass_combination"),
// "n_passes" and "pass_combination" (null for one fit); "method" is "pass_combination" when the
// numbers come from the passes.
nlohmann::json ChannelSummaryToJson(const ChannelSummary& summary, std::size_t n_passes,
                                    const core::SensorCombinerConfig& config);

// The `--table` text of a report: one line per channel (and its reason), then one per sensor.
std::string EstimateTable(const nlohmann::json& report);

}  // namespace goniobias::cli
