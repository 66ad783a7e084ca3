// `goniobias estimate` over a CSV file too large to hold: the rows are parsed and estimated as
// they are read (CsvRowReader, ChannelStream), so memory grows with the channels (each holds its
// pass buffer) and not with the rows, and the cores share the work: the calling thread reads and
// parses, workers estimate, each the channels of its shard (index modulo the worker count), so a
// channel's rows stay in order. Estimating costs ~10x parsing (the pass fits and the bins' frames,
// perf on the station file), hence one worker per core beside a mostly idle reader. The report is
// built in the channels' order of first appearance once all are finished, so it is the same
// bytes whatever the thread count.
//
// It needs each channel's rows in time order (non-decreasing t_s; the channels may interleave
// freely, as a recorder writes them). A row earlier than its channel's previous one ends the
// streaming run with kOutOfOrder: the caller then reads the file into memory and sorts it, as
// for a TDM (what `estimate` did for every file before): correct, but memory grows with the rows.
#pragma once

#include <istream>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "cli/estimate_command.h"
#include "io/recorded_data.h"

namespace goniobias::cli {

enum class StreamOutcome {
  kDone,        // *report filled
  kMalformed,   // *error says where (as ReadCsv)
  kOutOfOrder,  // *note says which channel, line and times; nothing estimated
};

// Its implicit special members copy or move a json and a map, which throw only on allocation
// failure, as every container here does.
// NOLINTNEXTLINE(bugprone-exception-escape)
struct StreamedEstimate {
  nlohmann::json report;                     // as EstimateChannels'
  std::vector<std::string> ignored_columns;  // header columns not used
  // Per channel id its summary estimate (what --corrected-out applies when the sensor has none).
  std::map<std::string, core::BiasEstimate> channel_estimates;
};

// Estimates every channel of the CSV `in` as it is read: threads 1 reads and estimates on the
// calling thread; n >= 2 reads on the calling thread and estimates on n workers. Thread-safe for
// distinct streams; rethrows on the calling thread what a worker threw.
StreamOutcome StreamEstimateCsv(std::istream& in, const EstimateSettings& settings, int threads,
                                StreamedEstimate* out, io::ReadError* error, std::string* note);

// --corrected-out of a streamed run: reads the CSV `in` again and writes, in the file's row
// order, every row the estimator accepted with the correction of its sensor, else of its
// channel (corrected_writer.h). Memory: the channels' corrections. Returns false when the file
// no longer parses.
bool WriteCorrectedFromCsv(std::istream& in, const nlohmann::json& report,
                           const std::map<std::string, core::BiasEstimate>& channel_estimates,
                           const EstimateSettings& settings, std::ostream& out);

}  // namespace goniobias::cli
