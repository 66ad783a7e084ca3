#include "cli/corrected_writer.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>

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

void WriteCorrectedCsv(const json& report, const std::vector<EstimatedChannel>& estimated,
                       std::ostream& out) {
  // The sensors' final estimates, as the report states them (null numbers: none).
  std::map<std::string, core::CorrectionEstimate, std::less<>> sensors;
  for (const json& s : report.value("sensors", json::array())) {
    core::CorrectionEstimate e;
    e.valid = s["s_beta_rad"].is_number() && s["sigma_s_beta_rad"].is_number();
    e.s_beta_rad = NumberOr(s, "s_beta_rad", 0.0);
    e.sigma_s_beta_rad = NumberOr(s, "sigma_s_beta_rad", 0.0);
    e.t_ns = static_cast<std::int64_t>(std::llround(NumberOr(s, "t_estimate_s", 0.0) * 1e9));
    sensors.emplace(s["sensor_id"].get<std::string>(), e);
  }
  std::map<std::string, std::string, std::less<>> sensor_of;
  for (const json& c : report.value("channels", json::array())) {
    sensor_of.emplace(c["channel_id"].get<std::string>(), c.value("sensor_id", ""));
  }
  out << kCorrectedCsvHeader << "\n";
  char row[512];
  for (const EstimatedChannel& ch : estimated) {
    const std::string& sensor_id = sensor_of[ch.channel_id];
    core::CorrectionEstimate channel;
    // The channel's own estimate only with status ok, as live (the rule in core/compensation.h).
    channel.valid = ch.estimate.status == core::EstimateStatus::kOk;
    channel.s_beta_rad = ch.estimate.s_beta_rad;
    channel.sigma_s_beta_rad = ch.estimate.sigma_s_beta_rad;
    channel.t_ns = ch.estimate.t_last_ns;
    const auto sensor = sensors.find(sensor_id);
    const core::AppliedCorrection applied = core::ChooseCorrection(
        sensor != sensors.end() ? sensor->second : core::CorrectionEstimate{}, channel);
    const std::string& estimate_id = applied.source == core::CorrectionSource::kSensor ? sensor_id
                                     : applied.source == core::CorrectionSource::kChannel
                                         ? ch.channel_id
                                         : std::string();
    for (const core::Sample& s : ch.samples) {
      const core::CorrectedBeta b = core::ApplyCorrection(s.beta_rad, s.sigma_beta_rad, applied);
      std::snprintf(row, sizeof row, ",%s,%.17g,%.17g,%.17g,%.17g,%.17g,%s,",
                    Seconds(s.t_ns).c_str(), s.beta_rad, s.alpha_rad, s.sigma_beta_rad,
                    b.beta_corrected_rad, b.sigma_beta_corrected_rad,
                    std::string(core::ToString(applied.source)).c_str());
      out << ch.channel_id << ',' << sensor_id << row << estimate_id;
      std::snprintf(row, sizeof row, ",%.17g,%.17g,%s", applied.estimate.s_beta_rad,
                    applied.estimate.sigma_s_beta_rad, Seconds(applied.estimate.t_ns).c_str());
      out << row << "\n";
    }
  }
}

}  // namespace goniobias::cli
