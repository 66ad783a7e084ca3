#include "cli/corrected_writer.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>

#include "cli/channel_stream.h"
#include "goniobias/core/compensation.h"

namespace goniobias::cli {

using nlohmann::json;

const char* const kCorrectedCsvHeader =
    "channel_id,sensor_id,t_s,beta_rad,alpha_rad,sigma_beta_rad,beta_corrected_rad,"
    "sigma_beta_corrected_rad,correction_source,estimate_id,estimate_s_beta_rad,"
    "estimate_sigma_s_beta_rad,estimate_t_s";

namespace {

double NumberOr(const json& j, const char* key, double fallback) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

// t_ns as seconds with every nanosecond: a double would round an epoch to ~0.2 us.
std::string Seconds(std::int64_t t_ns) {
  char buf[32];
  const bool neg = t_ns < 0;
  const std::uint64_t a =
      neg ? 0 - static_cast<std::uint64_t>(t_ns) : static_cast<std::uint64_t>(t_ns);
  std::snprintf(buf, sizeof buf, "%s%llu.%09llu", neg ? "-" : "",
                static_cast<unsigned long long>(a / 1'000'000'000ULL),
                static_cast<unsigned long long>(a % 1'000'000'000ULL));
  return buf;
}

}  // namespace

CorrectedCsvWriter::CorrectedCsvWriter(
    const json& report, const std::map<std::string, core::BiasEstimate>& channel_estimates,
    const EstimateSettings& settings, std::ostream& out)
    : channel_estimates_(channel_estimates),
      settings_(settings),
      row_rules_(RowRules(settings)),
      out_(out) {
  // The sensors' final estimates, as the report states them (null numbers: none).
  for (const json& s : report.value("sensors", json::array())) {
    core::CorrectionEstimate e;
    e.valid = s["s_beta_rad"].is_number() && s["sigma_s_beta_rad"].is_number();
    e.s_beta_rad = NumberOr(s, "s_beta_rad", 0.0);
    e.sigma_s_beta_rad = NumberOr(s, "sigma_s_beta_rad", 0.0);
    e.t_ns = static_cast<std::int64_t>(std::llround(NumberOr(s, "t_estimate_s", 0.0) * 1e9));
    sensors_.emplace(s["sensor_id"].get<std::string>(), e);
  }
  for (const json& c : report.value("channels", json::array())) {
    sensor_of_.emplace(c["channel_id"].get<std::string>(), c.value("sensor_id", ""));
  }
  out_ << kCorrectedCsvHeader << "\n";
}

const CorrectedCsvWriter::Correction& CorrectedCsvWriter::CorrectionOf(
    const std::string& channel_id) {
  if (last_ != nullptr && *last_channel_ == channel_id) return *last_;
  auto it = corrections_.find(channel_id);
  if (it == corrections_.end()) {
    Correction c;
    c.sensor_id = sensor_of_[channel_id];
    core::CorrectionEstimate channel;
    if (auto e = channel_estimates_.find(channel_id); e != channel_estimates_.end()) {
      // The channel's own estimate only with status ok, as live (the rule in compensation.h).
      channel.valid = e->second.status == core::EstimateStatus::kOk;
      channel.s_beta_rad = e->second.s_beta_rad;
      channel.sigma_s_beta_rad = e->second.sigma_s_beta_rad;
      channel.t_ns = e->second.t_last_ns;
    }
    const auto sensor = sensors_.find(c.sensor_id);
    c.applied = core::ChooseCorrection(
        sensor != sensors_.end() ? sensor->second : core::CorrectionEstimate{}, channel);
    c.estimate_id = c.applied.source == core::CorrectionSource::kSensor    ? c.sensor_id
                    : c.applied.source == core::CorrectionSource::kChannel ? channel_id
                                                                           : std::string();
    it = corrections_.emplace(channel_id, std::move(c)).first;
  }
  last_channel_ = &it->first;
  last_ = &it->second;
  return *last_;
}

void CorrectedCsvWriter::Write(const std::string& channel_id, const core::Sample& as_read) {
  std::string reason;
  const std::optional<core::Sample> accepted = AcceptRow(as_read, row_rules_, &reason);
  if (!accepted) return;
  const core::Sample& s = *accepted;
  const Correction& c = CorrectionOf(channel_id);
  const core::CorrectedBeta b = core::ApplyCorrection(s.beta_rad, s.sigma_beta_rad, c.applied);
  char row[512];
  std::snprintf(row, sizeof row, ",%s,%.17g,%.17g,%.17g,%.17g,%.17g,%s,", Seconds(s.t_ns).c_str(),
                s.beta_rad, s.alpha_rad, s.sigma_beta_rad, b.beta_corrected_rad,
                b.sigma_beta_corrected_rad, std::string(core::ToString(c.applied.source)).c_str());
  out_ << channel_id << ',' << c.sensor_id << row << c.estimate_id;
  std::snprintf(row, sizeof row, ",%.17g,%.17g,%s", c.applied.estimate.s_beta_rad,
                c.applied.estimate.sigma_s_beta_rad, Seconds(c.applied.estimate.t_ns).c_str());
  out_ << row << "\n";
}

void WriteCorrectedCsv(const json& report,
                       const std::map<std::string, core::BiasEstimate>& channel_estimates,
                       std::span<const io::RecordedRow> rows, const EstimateSettings& settings,
                       std::ostream& out) {
  CorrectedCsvWriter writer(report, channel_estimates, settings, out);
  for (const io::RecordedRow& r : rows) writer.Write(r.channel_id, r.sample);
}

}  // namespace goniobias::cli
