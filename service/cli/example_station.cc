// `goniobias example --station-scale` (example_station.h).
#include "cli/example_station.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/exit_code.h"

namespace goniobias::cli {

using core::kRadToArcsec;
using core::kRadToDeg;
using nlohmann::json;

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

// The truth of every sensor and leg; the CRLB of a sensor combines its legs' as independent
// measurements of one constant: 1 / sqrt(sum 1 / crlb_k^2).
json StationTruth(const core::StationSpec& spec, std::uint64_t seed,
                  const core::SyntheticStation& station) {
  std::vector<double> information(station.sensors.size(), 0.0);
  json legs = json::array();
  for (const core::StationLeg& leg : station.legs) {
    const core::StationSensor& sensor = station.sensors[static_cast<std::size_t>(leg.sensor)];
    const double crlb_rad = core::StationLegCrlbSigmaSBetaRad(leg);
    if (crlb_rad > 0.0)
      information[static_cast<std::size_t>(leg.sensor)] += 1.0 / (crlb_rad * crlb_rad);
    // A level leg is highest at its closest approach, or at the end nearer to it.
    const std::array<double, 3>& p = leg.spec.start_enu_m;
    const std::array<double, 3>& v = leg.spec.velocity_enu_mps;
    const double t_closest_s = std::clamp(
        -(p[0] * v[0] + p[1] * v[1]) / (v[0] * v[0] + v[1] * v[1]), 0.0, leg.spec.duration_s);
    const double max_elevation_deg =
        std::atan2(p[2], std::hypot(p[0] + v[0] * t_closest_s, p[1] + v[1] * t_closest_s)) *
        kRadToDeg;
    legs.push_back({{"channel_id", sensor.channel_ids[static_cast<std::size_t>(leg.channel)]},
                    {"t_first_s", static_cast<double>(leg.spec.t0_ns) * 1e-9},
                    {"duration_s", leg.spec.duration_s},
                    {"start_range_m", std::hypot(leg.spec.start_enu_m[0], leg.spec.start_enu_m[1])},
                    {"height_m", leg.spec.start_enu_m[2]},
                    {"max_elevation_deg", max_elevation_deg},
                    {"crlb_sigma_s_beta_arcsec",
                     std::isfinite(crlb_rad) ? json(crlb_rad * kRadToArcsec) : json(nullptr)}});
  }
  json sensors = json::object();
  for (std::size_t k = 0; k < station.sensors.size(); ++k) {
    const core::StationSensor& s = station.sensors[k];
    const double crlb_rad = information[k] > 0.0 ? 1.0 / std::sqrt(information[k])
                                                 : std::numeric_limits<double>::infinity();
    sensors[s.sensor_id] = {
        {"channels", s.channel_ids},
        {"s_beta_rad", s.s_beta_rad},
        {"s_beta_arcsec", s.s_beta_rad * kRadToArcsec},
        {"s_alpha_rad", s.s_alpha_rad},
        {"s_alpha_arcsec", s.s_alpha_rad * kRadToArcsec},
        {"sigma_beta_arcsec", s.sigma_beta_rad * kRadToArcsec},
        {"sigma_alpha_arcsec", s.sigma_alpha_rad * kRadToArcsec},
        {"crlb_sigma_s_beta_arcsec",
         std::isfinite(crlb_rad) ? json(crlb_rad * kRadToArcsec) : json(nullptr)}};
  }
  return {{"generator",
           {{"kind", "station_scale"},
            {"seed", seed},
            {"sensors", spec.n_sensors},
            {"channels_per_sensor", spec.channels_per_sensor},
            {"passes_per_sensor", spec.passes_per_sensor},
            {"days", spec.days}}},
          {"sensors", sensors},
          {"legs", legs}};
}

}  // namespace

int WriteStationScaleExample(const core::StationSpec& spec, std::uint64_t seed,
                             const std::string& csv_path, const std::string& truth_path) {
  if (const std::string why = core::CheckStationSpec(spec); !why.empty()) {
    std::fprintf(stderr, "example --station-scale: %s\n", why.c_str());
    return kExitUsage;
  }
  const core::SyntheticStation station = core::MakeStation(spec, seed);
  std::unique_ptr<std::FILE, FileCloser> out(std::fopen(csv_path.c_str(), "w"));
  if (!out) {
    std::fprintf(stderr, "%s: cannot write file\n", csv_path.c_str());
    return kExitUsage;
  }
  std::fprintf(out.get(),
               "# goniobias example: station scale, %d sensors x %d channels, %d straight legs "
               "per sensor over %g days, seed %llu\n",
               spec.n_sensors, spec.channels_per_sensor, spec.passes_per_sensor, spec.days,
               static_cast<unsigned long long>(seed));
  std::fputs("channel_id,t_s,beta_deg,alpha_deg,sigma_beta_arcsec,sigma_alpha_arcsec\n", out.get());
  std::size_t n_rows = 0;
  bool write_ok = true;
  core::ForEachStationSample(station, [&](const core::StationLeg& leg, const core::Sample& s) {
    const core::StationSensor& sensor = station.sensors[static_cast<std::size_t>(leg.sensor)];
    // Times are whole milliseconds (t_s to 3 decimals is exact); 1e-11 deg is 4e-8 arcsec.
    const long long t_ms = s.t_ns / 1'000'000;
    const int written =
        std::fprintf(out.get(), "%s,%lld.%03lld,%.11f,%.11f,%.9g,%.9g\n",
                     sensor.channel_ids[static_cast<std::size_t>(leg.channel)].c_str(), t_ms / 1000,
                     t_ms % 1000, s.beta_rad * kRadToDeg, s.alpha_rad * kRadToDeg,
                     s.sigma_beta_rad * kRadToArcsec, s.sigma_alpha_rad * kRadToArcsec);
    write_ok = write_ok && written > 0;
    ++n_rows;
  });
  if (!write_ok || std::fclose(out.release()) != 0) {
    std::fprintf(stderr, "%s: cannot write file\n", csv_path.c_str());
    return kExitUsage;
  }
  if (!truth_path.empty()) {
    std::ofstream tf(truth_path);
    tf << StationTruth(spec, seed, station).dump(2) << "\n";
    if (!tf) {
      std::fprintf(stderr, "%s: cannot write file\n", truth_path.c_str());
      return kExitUsage;
    }
  }
  std::fprintf(stderr, "example: wrote %d sensors x %d channels, %zu legs, %zu rows to %s\n",
               spec.n_sensors, spec.channels_per_sensor, station.legs.size(), n_rows,
               csv_path.c_str());
  return kExitOk;
}

}  // namespace goniobias::cli
