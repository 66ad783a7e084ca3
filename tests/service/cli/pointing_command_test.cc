// `goniobias estimate --pointing-terms / --pointing-candidates`: a sensor's pointing model from
// the bins of its channels' passes (docs/method.md §10), in the sensor's "pointing_model", from a
// real file through the real executable. A sensor whose legs carry five pointing terms gets all
// five back within their sigmas; flexure offered as a candidate is selected where it is present;
// a bad term name is refused with the name; without the flags the report is today's.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "goniobias/core/pointing_model.h"
#include "goniobias/core/synthetic_leg.h"
#include "service/cli/command_runner.h"
#include "service/cli/samples_csv.h"

namespace goniobias::cli {
namespace {

using goniobias::testing::RunCommand;
using goniobias::testing::TempPath;
using goniobias::testing::ToCsv;
using nlohmann::json;
constexpr double kAs = core::kArcsecToRad;

core::PointingTerms FiveTerms() {
  core::PointingTerms t;
  t[core::PointingTerm::kSBeta] = 60.0 * kAs;
  t[core::PointingTerm::kRefraction] = 20.0 * kAs;
  t[core::PointingTerm::kFlexure] = -40.0 * kAs;
  t[core::PointingTerm::kCollimation] = 30.0 * kAs;
  t[core::PointingTerm::kAxisSkew] = -25.0 * kAs;
  return t;
}

// Twelve station legs per sensor at 2 Hz, split between two channels of it, an hour apart.
// Times are whole milliseconds so that the CSV round trip is exact.
std::map<std::string, std::vector<core::Sample>> Station(
    const std::map<std::string, core::PointingTerms>& sensors, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::map<std::string, std::vector<core::Sample>> out;
  for (const auto& [sensor, terms] : sensors) {
    for (int leg = 0; leg < 12; ++leg) {
      core::StraightLegSpec spec = core::RandomStationLeg(rng);
      spec.dt_ns = 500'000'000;
      spec.t0_ns = static_cast<std::int64_t>(leg) * 3'600'000'000'000LL;
      spec.pointing = terms;
      const std::string channel = sensor + (leg % 2 == 0 ? "/T1" : "/T2");
      for (const core::Sample& s : core::MakeStraightLeg(spec, rng)) out[channel].push_back(s);
    }
  }
  return out;
}

const json& SensorOf(const json& report, const std::string& id) {
  for (const json& s : report["sensors"])
    if (s["sensor_id"] == id) return s;
  ADD_FAILURE() << "no sensor " << id;
  static const json kNone;
  return kNone;
}

TEST(GoniobiasEstimatePointing, EveryTermOfASensorsModelComesBackWithinItsSigma) {
  core::PointingTerms flexure_only;
  flexure_only[core::PointingTerm::kSBeta] = -20.0 * kAs;
  flexure_only[core::PointingTerm::kFlexure] = 45.0 * kAs;
  const std::string csv = TempPath("pointing.csv");
  std::ofstream(csv) << ToCsv(Station({{"MOUNT-A", FiveTerms()}, {"MOUNT-B", flexure_only}}, 3));
  const std::string exe = std::string(GONIOBIAS_EXE) + " estimate --input " + csv;

  const auto all = RunCommand(exe +
                              " --pointing-terms s_beta,refraction,flexure,collimation,"
                              "axis_skew");
  ASSERT_EQ(all.exit_code, 0) << all.err;
  const json all_report = json::parse(all.out);
  const json& a = SensorOf(all_report, "MOUNT-A");
  const json& m = a["pointing_model"];
  ASSERT_EQ(m["status"], "ok") << m.dump(1);
  ASSERT_EQ(m["estimated_terms"].size(), 5u);
  // Every pass's bins, whatever its own s_beta-only status: the distortion makes some of them
  // non_planar or splits them at false manoeuvres, and the sensor's s_beta-only combination is
  // not ok, as it should not be.
  EXPECT_GE(m["passes_used"].get<int>(), 12);
  EXPECT_NE(a["status"], "ok");
  EXPECT_EQ(m["covariance_arcsec2"].size(), 5u);
  for (int i = 0; i < core::kPointingTermCount; ++i) {
    const std::string name(core::ToString(static_cast<core::PointingTerm>(i)));
    const json& t = m["terms"][name];
    EXPECT_EQ(t["state"], "estimated") << name;
    EXPECT_NEAR(t["value_arcsec"].get<double>(), FiveTerms().rad[i] / kAs,
                4.0 * t["sigma_arcsec"].get<double>())
        << name;
    EXPECT_NEAR(std::sqrt(m["covariance_arcsec2"][i][i].get<double>()),
                t["sigma_arcsec"].get<double>(), 1e-9);
  }

  // s_beta configured, the four others offered: MOUNT-B has flexure and nothing else.
  const auto sel = RunCommand(exe +
                              " --pointing-candidates refraction,flexure,collimation,"
                              "axis_skew");
  ASSERT_EQ(sel.exit_code, 0) << sel.err;
  const json sel_report = json::parse(sel.out);
  const json& b = SensorOf(sel_report, "MOUNT-B")["pointing_model"];
  ASSERT_EQ(b["status"], "ok") << b.dump(1);
  EXPECT_EQ(b["terms"]["flexure"]["state"], "estimated");
  EXPECT_NEAR(b["terms"]["flexure"]["value_arcsec"].get<double>(), 45.0,
              4.0 * b["terms"]["flexure"]["sigma_arcsec"].get<double>());
  for (const char* held : {"refraction", "collimation", "axis_skew"})
    EXPECT_EQ(b["terms"][held]["state"], "held_not_significant") << held;
  EXPECT_TRUE(b["terms"]["refraction"]["selection_chi2_drop"].is_number());

  // Without the flags: no model, today's report.
  const auto plain = RunCommand(exe);
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const json plain_report = json::parse(plain.out);
  EXPECT_FALSE(SensorOf(plain_report, "MOUNT-A").contains("pointing_model"));
}

TEST(GoniobiasEstimatePointing, AnUnknownTermIsRefusedByName) {
  const std::string csv = TempPath("pointing_bad.csv");
  std::ofstream(csv) << ToCsv(Station({{"MOUNT-A", FiveTerms()}}, 4));
  const std::string exe = std::string(GONIOBIAS_EXE) + " estimate --input " + csv;
  for (const std::string& flag : {std::string(" --pointing-terms s_beta,droop"),
                                  std::string(" --pointing-candidates flexure,flexure"),
                                  std::string(" --pointing-terms \"\"")}) {
    const auto r = RunCommand(exe + flag);
    EXPECT_EQ(r.exit_code, 2) << flag;
    EXPECT_TRUE(r.out.empty()) << flag;
    EXPECT_NE(r.err.find("estimate: "), std::string::npos) << flag << ": " << r.err;
  }
  EXPECT_NE(RunCommand(exe + " --pointing-terms s_beta,droop").err.find("'droop': unknown"),
            std::string::npos);
}

}  // namespace
}  // namespace goniobias::cli
