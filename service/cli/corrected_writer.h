// `goniobias estimate --corrected-out FILE.csv`: every accepted sample with its beta corrected by
// the estimated bias (core/compensation.h: the sensor's estimate, else the channel's ok estimate,
// else uncorrected and flagged), the widened sigma and which estimate was applied. Offline the
// estimates are the final ones of the file (the sensor's combination of all its passes, the
// channel's estimate over all its samples); the service applies the latest estimate it has when
// a sample arrives (docs/service.md, "Compensated angles").
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <span>
#include <string>

#include "cli/estimate_command.h"
#include "goniobias/core/channel_estimator.h"
#include "goniobias/core/compensation.h"
#include "io/recorded_data.h"

namespace goniobias::cli {

// The header line (no newline): units in every column name.
extern const char* const kCorrectedCsvHeader;

// Writes the header, then one row per accepted row of `rows` (AcceptRow), in their order (the
// file's). `report` is what EstimateChannels returned for the same data (its "sensors" and its
// channels' "sensor_id"); `channel_estimates` each channel's summary estimate. Never throws on
// data. A streamed run writes the same from a second read of its file (estimate_stream.h).
void WriteCorrectedCsv(const nlohmann::json& report,
                       const std::map<std::string, core::BiasEstimate>& channel_estimates,
                       std::span<const io::RecordedRow> rows, const EstimateSettings& settings,
                       std::ostream& out);

// The row by row form both use: the header at construction, then Write per row as read.
class CorrectedCsvWriter {
 public:
  CorrectedCsvWriter(const nlohmann::json& report,
                     const std::map<std::string, core::BiasEstimate>& channel_estimates,
                     const EstimateSettings& settings, std::ostream& out);
  // Writes `as_read` of `channel_id` if the estimator accepts it (else nothing).
  void Write(const std::string& channel_id, const core::Sample& as_read);

 private:
  struct Correction {
    std::string sensor_id;
    std::string estimate_id;
    core::AppliedCorrection applied;
  };
  const Correction& CorrectionOf(const std::string& channel_id);

  const std::map<std::string, core::BiasEstimate>& channel_estimates_;
  const EstimateSettings& settings_;
  core::ChannelConfig row_rules_;  // RowRules(settings_)
  std::ostream& out_;
  std::map<std::string, core::CorrectionEstimate, std::less<>> sensors_;
  std::map<std::string, std::string, std::less<>> sensor_of_;
  std::map<std::string, Correction, std::less<>> corrections_;  // by channel, filled as met
  const std::string* last_channel_ = nullptr;                   // a cache: rows come in runs
  const Correction* last_ = nullptr;
};

}  // namespace goniobias::cli
