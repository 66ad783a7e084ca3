// A recorded station for the live sensor tests: per channel `passes` passes 3600 s apart in
// sample time, 240 samples 0.5 s apart each, on a plane of random inclination and node; the
// channel's sensor bias plus Gaussian noise of the declared 5 arcsec on both angles. Rows in time
// order (as a station records them), CSV in degrees with the sigmas in arcsec.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace goniobias::service::testing {

constexpr double kStationSigmaArcsec = 5.0;

struct StationChannel {
  std::string id, sensor;
  double truth_arcsec;  // the sensor's S_beta
};

// (channel, t in ms) -> true beta in rad (no bias, no noise).
using StationTruth = std::map<std::pair<std::string, std::int64_t>, double>;

inline nlohmann::json ParseOrEmpty(const std::string& text) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  return j.is_discarded() ? nlohmann::json::object() : j;
}

// (t_s, CSV line) of a station's samples, in the order they were made.
using StationRows = std::vector<std::pair<double, std::string>>;

// Appends passes `first` .. `first + passes - 1` of every channel to `rows`, drawing from `rng`
// (a test that records a station night by night passes the same rng on); `truth` (optional)
// receives every true beta.
inline void AddStationPasses(const std::vector<StationChannel>& channels, int first, int passes,
                             std::mt19937_64& rng, StationRows* rows,
                             StationTruth* truth = nullptr) {
  constexpr double kArcsecPerRad = 206264.80624709636;
  constexpr double kPi = 3.14159265358979323846;
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t c = 0; c < channels.size(); ++c) {
    for (int pass = first; pass < first + passes; ++pass) {
      const double incl = (45.0 + 20.0 * u(rng)) * kPi / 180.0;
      const double node = kPi * u(rng);
      const double alpha0 = -node - 0.5 + 0.2 * u(rng);
      const double t0 = 1000.0 + 3600.0 * pass + 7.0 * static_cast<double>(c);
      for (int i = 0; i < 240; ++i) {
        const double alpha = alpha0 + 0.01 * i;
        const double beta = std::atan(std::tan(incl) * std::sin(alpha + node));
        const double b =
            beta + (channels[c].truth_arcsec + kStationSigmaArcsec * noise(rng)) / kArcsecPerRad;
        const double a = alpha + kStationSigmaArcsec * noise(rng) / kArcsecPerRad;
        const double t = t0 + 0.5 * i;
        // The CSV rounds beta to 1e-12 deg (4e-9 arcsec): negligible against the noise.
        if (truth != nullptr) (*truth)[{channels[c].id, std::llround(t * 1e3)}] = beta;
        char line[256];
        std::snprintf(line, sizeof line, "%s,%.3f,%.12f,%.12f,%.1f,%.1f\n", channels[c].id.c_str(),
                      t, b * 180.0 / kPi, a * 180.0 / kPi, kStationSigmaArcsec,
                      kStationSigmaArcsec);
        rows->emplace_back(t, line);
      }
    }
  }
}

// Writes `rows` to `path` in time order (as a station records them) and returns the path.
inline std::string WriteStationRows(const std::string& path, StationRows rows) {
  std::stable_sort(rows.begin(), rows.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  std::ofstream o(path);
  o << "channel_id,t_s,beta_deg,alpha_deg,sigma_beta_arcsec,sigma_alpha_arcsec\n";
  for (const auto& r : rows) o << r.second;
  return path;
}

// Writes the station to `path` and returns it; `truth` (optional) receives every true beta.
inline std::string WriteStation(const std::string& path,
                                const std::vector<StationChannel>& channels, int passes,
                                std::uint64_t seed, StationTruth* truth = nullptr) {
  std::mt19937_64 rng(seed);
  StationRows rows;
  AddStationPasses(channels, 0, passes, rng, &rows, truth);
  return WriteStationRows(path, std::move(rows));
}

}  // namespace goniobias::service::testing
