// A station of real scale, offline: `goniobias example --station-scale` (core/synthetic_station.h)
// fed to `goniobias estimate`. Straight legs, many near the zenith, two channels per sensor, one
// constant bias per sensor: every sensor `ok` and within 4 sigma at its combined CRLB, no `ok`
// pass beyond 4 sigma, no manoeuvre split. The full-size station (100 sensors, 30 days) is
// bench/station_scale.py; this is its small copy.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "goniobias/core/fit.h"
#include "goniobias/core/synthetic_leg.h"
#include "goniobias/core/synthetic_station.h"
#include "service/cli/command_runner.h"

namespace goniobias::cli {
namespace {

using goniobias::testing::RunGoniobias;
using goniobias::testing::TempPath;
using nlohmann::json;

constexpr std::uint64_t kSeed = 22;

core::StationSpec SmallStation() {
  core::StationSpec spec;
  spec.n_sensors = 12;
  spec.channels_per_sensor = 2;
  spec.passes_per_sensor = 6;
  spec.days = 2.0;
  return spec;
}

// The CRLB of one leg from its noise-free samples at the truth and its plane, computed here from
// the leg generator (not from the truth file, which the command under test wrote).
double LegCrlbRad(const core::StationLeg& leg) {
  core::StraightLegSpec clean = leg.spec;
  clean.add_noise = false;
  std::mt19937_64 rng(0);
  const std::array<double, 3> n = core::StraightLegNormal(leg.spec);
  return core::CrlbSigmaSBetaRad(core::MakeStraightLeg(clean, rng), leg.spec.s_beta_rad,
                                 Eigen::Vector3d(n[0], n[1], n[2]));
}

TEST(StationScale, EverySensorOkWithin4SigmaAtItsCombinedCrlbAndNoFalseSplit) {
  const std::string csv = TempPath("station_scale.csv"), truth_path = TempPath("truth.json");
  const core::StationSpec spec = SmallStation();
  const auto ex = RunGoniobias(
      "example --station-scale --sensors 12 --channels-per-sensor 2 "
      "--passes-per-sensor 6 --days 2 --seed " +
      std::to_string(kSeed) + " -o " + csv + " --truth-out " + truth_path);
  ASSERT_EQ(ex.exit_code, 0) << ex.err;

  // The generator's truth, and the truth file agrees with it.
  const core::SyntheticStation station = core::MakeStation(spec, kSeed);
  json truth;
  std::ifstream(truth_path) >> truth;
  ASSERT_EQ(truth["sensors"].size(), 12u);
  ASSERT_EQ(truth["legs"].size(), 72u);
  // Per channel, the CRLB of each of its legs in time order (legs are in start order): with no
  // manoeuvre split, pass k of a channel is its leg k.
  std::map<std::string, double> truth_arcsec, all_legs_info_per_rad2;
  std::map<std::string, std::vector<double>> leg_crlb_rad;
  int near_overhead = 0;
  for (const core::StationLeg& leg : station.legs) {
    const core::StationSensor& s = station.sensors[static_cast<std::size_t>(leg.sensor)];
    truth_arcsec[s.sensor_id] = s.s_beta_rad * core::kRadToArcsec;
    const double crlb_rad = LegCrlbRad(leg);
    if (std::isfinite(crlb_rad)) all_legs_info_per_rad2[s.sensor_id] += 1.0 / (crlb_rad * crlb_rad);
    leg_crlb_rad[s.channel_ids[static_cast<std::size_t>(leg.channel)]].push_back(crlb_rad);
  }
  for (const json& leg : truth["legs"]) near_overhead += leg["max_elevation_deg"] > 75.0;
  for (const auto& [id, arcsec] : truth_arcsec) {
    EXPECT_DOUBLE_EQ(truth["sensors"][id]["s_beta_arcsec"].get<double>(), arcsec) << id;
  }
  // The point of the case: legs near the zenith, where azimuth turns fast.
  EXPECT_GE(near_overhead, 10) << "legs above 75 deg";

  // The file is in time order, as a live recording (and replay) holds it.
  {
    std::ifstream in(csv);
    std::string line;
    double last_t_s = -1.0;
    std::size_t rows = 0, backwards = 0;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#' || line.starts_with("channel_id")) continue;
      const std::size_t a = line.find(',');
      const double t_s = std::stod(line.substr(a + 1));
      backwards += t_s < last_t_s;
      last_t_s = t_s;
      ++rows;
    }
    EXPECT_EQ(backwards, 0u);
    EXPECT_GT(rows, 72u * 1500u);
  }

  const auto r = RunGoniobias("estimate --input " + csv);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json out = json::parse(r.out);

  // The bound of what a sensor can use: the combined CRLB of its legs whose pass is `ok` (a pass
  // the estimator calls weak_geometry or non_planar is left out by design; docs/sensors.md
  // "Station scale" counts them).
  int manoeuvre_splits = 0, ok_passes = 0, ok_passes_beyond_4_sigma = 0;
  std::map<std::string, double> ok_legs_info_per_rad2;
  for (const json& ch : out["channels"]) {
    const std::string id = ch["channel_id"];
    const std::string sensor = ch["sensor_id"];
    const double want = truth_arcsec.at(sensor);
    ASSERT_EQ(ch["passes"].size(), leg_crlb_rad.at(id).size()) << id;
    for (const json& p : ch["passes"]) {
      manoeuvre_splits += p["end"] == "manoeuvre";
      if (p["status"] != "ok") continue;
      ++ok_passes;
      const double crlb_rad = leg_crlb_rad.at(id)[p["pass_index"].get<std::size_t>()];
      ok_legs_info_per_rad2[sensor] += 1.0 / (crlb_rad * crlb_rad);
      const double z =
          (p["s_beta_arcsec"].get<double>() - want) / p["sigma_s_beta_arcsec"].get<double>();
      if (std::abs(z) > 4.0) {
        ++ok_passes_beyond_4_sigma;
        ADD_FAILURE() << id << " pass " << p["pass_index"] << " z " << z << " seed " << kSeed;
      }
    }
  }
  EXPECT_EQ(manoeuvre_splits, 0);
  EXPECT_EQ(ok_passes_beyond_4_sigma, 0);
  EXPECT_GE(ok_passes, 60) << "of 72";

  // The combiner's design false-alarm rate: per sensor about (passes - 1) x pass_false_alarm +
  // consistency_false_alarm = 5e-3 + 1e-3, so 0.07 of 12 sensors are expected `inconsistent` or
  // `step_detected` by chance; 2 or more would have probability 0.003 under the design.
  ASSERT_EQ(out["sensors"].size(), 12u);
  int flagged = 0;
  double max_ratio = 0.0, max_ratio_all_legs = 0.0;
  for (const json& s : out["sensors"]) {
    const std::string id = s["sensor_id"];
    const std::string status = s["status"];
    if (status == "inconsistent" || status == "step_detected") {
      ++flagged;
      continue;
    }
    EXPECT_EQ(status, "ok") << id << " seed " << kSeed;
    const double sigma = s["sigma_s_beta_arcsec"].get<double>();
    const double z = (s["s_beta_arcsec"].get<double>() - truth_arcsec.at(id)) / sigma;
    EXPECT_LT(std::abs(z), 4.0) << id << " seed " << kSeed;
    const double crlb_arcsec = core::kRadToArcsec / std::sqrt(ok_legs_info_per_rad2.at(id));
    EXPECT_LE(sigma, 1.1 * crlb_arcsec) << id << " seed " << kSeed;
    max_ratio = std::max(max_ratio, sigma / crlb_arcsec);
    max_ratio_all_legs = std::max(
        max_ratio_all_legs, sigma * std::sqrt(all_legs_info_per_rad2.at(id)) / core::kRadToArcsec);
  }
  EXPECT_LE(flagged, 1) << "sensors inconsistent or step_detected, seed " << kSeed;
  std::printf(
      "station scale: %d of 72 passes ok, %d flagged sensors, sensor sigma / CRLB <= %.3f "
      "(ok legs), <= %.3f (all legs)\n",
      ok_passes, flagged, max_ratio, max_ratio_all_legs);
  RecordProperty("max_sigma_over_crlb_of_ok_legs", std::to_string(max_ratio));
  RecordProperty("max_sigma_over_crlb_of_all_legs", std::to_string(max_ratio_all_legs));
  std::filesystem::remove(csv);
  std::filesystem::remove(truth_path);
}

// The generator itself (core/synthetic_station.h), checked here beside its only consumer's test.
TEST(StationScale, GeneratorIsDeterministicStreamsInTimeOrderAndKeepsEachSensorsPassesApart) {
  const core::StationSpec spec = SmallStation();
  const core::SyntheticStation sut = core::MakeStation(spec, kSeed);
  const core::SyntheticStation again = core::MakeStation(spec, kSeed);
  const core::SyntheticStation other = core::MakeStation(spec, kSeed + 1);
  ASSERT_EQ(sut.legs.size(), 72u);
  ASSERT_EQ(sut.sensors.size(), 12u);
  EXPECT_EQ(sut.sensors[3].channel_ids, (std::vector<std::string>{"S003/T1", "S003/T2"}));
  std::map<int, std::vector<std::pair<std::int64_t, std::int64_t>>> spans;  // sensor -> legs
  std::size_t n_samples = 0;
  for (std::size_t i = 0; i < sut.legs.size(); ++i) {
    EXPECT_EQ(sut.legs[i].spec.t0_ns, again.legs[i].spec.t0_ns);
    EXPECT_EQ(sut.legs[i].noise_seed, again.legs[i].noise_seed);
    if (i > 0) {
      EXPECT_LE(sut.legs[i - 1].spec.t0_ns, sut.legs[i].spec.t0_ns);
    }
    const std::vector<core::Sample> samples = core::MakeStationLeg(sut.legs[i]);
    ASSERT_FALSE(samples.empty());
    n_samples += samples.size();
    spans[sut.legs[i].sensor].emplace_back(samples.front().t_ns, samples.back().t_ns);
  }
  EXPECT_NE(sut.legs[0].spec.t0_ns, other.legs[0].spec.t0_ns);
  for (auto& [sensor, legs] : spans) {
    ASSERT_EQ(legs.size(), 6u);
    std::sort(legs.begin(), legs.end());
    for (std::size_t k = 1; k < legs.size(); ++k) {
      EXPECT_GT(legs[k].first - legs[k - 1].second, 60'000'000'000LL) << "sensor " << sensor;
    }
  }
  std::size_t streamed = 0;
  std::int64_t last_t_ns = std::numeric_limits<std::int64_t>::min();
  bool in_order = true;
  core::ForEachStationSample(sut, [&](const core::StationLeg&, const core::Sample& s) {
    in_order = in_order && s.t_ns >= last_t_ns;
    last_t_ns = s.t_ns;
    ++streamed;
  });
  EXPECT_TRUE(in_order);
  EXPECT_EQ(streamed, n_samples);
}

TEST(StationScale, ExampleRefusesASpanTooShortForItsPassesAndSaysWhy) {
  const auto r = RunGoniobias("example --station-scale --passes-per-sensor 100 --days 0.1 -o " +
                              TempPath("short.csv"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("days too short"), std::string::npos) << r.err;
  const auto help = RunGoniobias("example --help");
  for (const char* flag :
       {"--station-scale", "--sensors", "--channels-per-sensor", "--passes-per-sensor", "--days"}) {
    EXPECT_NE(help.out.find(flag), std::string::npos) << flag;
  }
}

}  // namespace
}  // namespace goniobias::cli
