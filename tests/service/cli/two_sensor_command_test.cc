// The offline two-sensor estimate: the station file, the association of channels into joint
// tracks, `estimate --station` end to end on a simulated two-sensor CSV, and the two-sensor
// `plan` (its numbers are core::PlanTwoSensor's).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli/association.h"
#include "cli/estimate_command.h"
#include "cli/joint_tracks.h"
#include "cli/plan_command.h"
#include "cli/station_file.h"
#include "goniobias/core/synthetic_two_sensor.h"
#include "goniobias/core/two_sensor.h"
#include "io/csv_reader.h"
#include "service/cli/command_runner.h"

namespace goniobias::cli {
namespace {

using goniobias::testing::RunGoniobias;
using goniobias::testing::TempPath;
using io::CsvData;
using io::CsvError;
using io::CsvRow;
using io::ReadCsv;
using nlohmann::json;

constexpr double kArcsec = core::kArcsecToRad;

// ---- station file ------------------------------------------------------------------------------

std::string ParseError(const std::string& text) {
  StationSensors sensors;
  std::string error;
  EXPECT_FALSE(ParseStationFile(text, &sensors, &error)) << text;
  return error;
}

TEST(StationFile, ReadsEverySensorsPosition) {
  StationSensors sut;
  std::string error;
  ASSERT_TRUE(ParseStationFile(R"({"sensors": {
      // comments are allowed, as in the config files
      "A": {"lat_deg": 45.0, "lon_deg": 7.0, "height_m": 300},
      "B": {"lat_deg": -90, "lon_deg": 359.5, "height_m": -20.5}}})",
                               &sut, &error))
      << error;
  ASSERT_EQ(sut.size(), 2u);
  EXPECT_EQ(sut.at("A").lat_deg, 45.0);
  EXPECT_EQ(sut.at("A").lon_deg, 7.0);
  EXPECT_EQ(sut.at("A").height_m, 300.0);
  EXPECT_EQ(sut.at("B").lat_deg, -90.0);
  EXPECT_EQ(sut.at("B").lon_deg, 359.5);
  EXPECT_EQ(sut.at("B").height_m, -20.5);
}

TEST(StationFile, RefusesEachBadFieldNamingSensorAndField) {
  EXPECT_EQ(ParseError(R"({"sensors": {"B": {"lat_deg": 1, "lon_deg": 2}}})"),
            R"(sensor "B": missing "height_m")");
  EXPECT_EQ(ParseError(R"({"sensors": {"B": {"lat_deg": "45", "lon_deg": 2, "height_m": 0}}})"),
            R"(sensor "B": "lat_deg" must be a number, not "45")");
  EXPECT_EQ(ParseError(R"({"sensors": {"C": {"lat_deg": 95, "lon_deg": 2, "height_m": 0}}})"),
            R"(sensor "C": "lat_deg" 95 outside [-90, 90])");
  EXPECT_EQ(ParseError(R"({"sensors": {"C": {"lat_deg": 5, "lon_deg": 360, "height_m": 0}}})"),
            R"(sensor "C": "lon_deg" 360 outside [-180, 360))");
  EXPECT_EQ(ParseError(R"({"sensors": {"C": {"lat_deg": 5, "lon_deg": -180.5, "height_m": 0}}})"),
            R"(sensor "C": "lon_deg" -180.5 outside [-180, 360))");
  EXPECT_EQ(ParseError(R"({"sensors": {"C": {"lat_deg": 5, "lon_deg": 1, "height_km": 0.3}}})"),
            R"(sensor "C": unknown key "height_km" (expected lat_deg, lon_deg, height_m); )"
            R"(sensor "C": missing "height_m")");
  // JSON has no NaN or infinity: an overflowing number is the parser's error.
  EXPECT_NE(ParseError(R"({"sensors": {"C": {"lat_deg": 1e999, "lon_deg": 1, "height_m": 0}}})")
                .find("not valid JSON: [json.exception.out_of_range.406] number overflow"),
            std::string::npos);
  EXPECT_EQ(ParseError(R"({"sensors": {"A": {"lat_deg": 1, "lon_deg": 2, "height_m": 0, )"
                       R"("lat_deg": 3}}})"),
            R"(duplicate key "lat_deg" in object "sensors.A")");
  EXPECT_EQ(ParseError(R"({"sensors": {}})"),
            R"("sensors" must be an object with at least one sensor)");
  EXPECT_NE(ParseError(R"({"sensor": {}})").find("the top level must be an object"),
            std::string::npos);
  // Every problem at once, not the first only.
  const std::string all = ParseError(
      R"({"sensors": {"A": {"lat_deg": 91, "lon_deg": 2, "height_m": 0}, "B": {"lat_deg": 1}}})");
  EXPECT_NE(all.find(R"(sensor "A": "lat_deg" 91)"), std::string::npos) << all;
  EXPECT_NE(all.find(R"(sensor "B": missing "lon_deg")"), std::string::npos) << all;
  EXPECT_NE(all.find(R"(sensor "B": missing "height_m")"), std::string::npos) << all;
}

TEST(StationFile, LoadNamesTheFile) {
  const std::string path = TempPath("station_bad.json");
  std::ofstream(path) << R"({"sensors": {"A": {"lat_deg": 1, "lon_deg": 2}}})";
  StationSensors sut;
  std::string error;
  EXPECT_FALSE(LoadStationFile(path, &sut, &error));
  EXPECT_EQ(error, path + R"(: sensor "A": missing "height_m")");
  EXPECT_FALSE(LoadStationFile(path + ".missing", &sut, &error));
  EXPECT_EQ(error, path + ".missing: cannot read");
  std::filesystem::remove(path);
}

// ---- association -------------------------------------------------------------------------------

constexpr std::int64_t kS = 1'000'000'000;

StationSensors StationOf(std::initializer_list<const char*> ids) {
  StationSensors s;
  double lon_deg = 7.0;
  for (const char* id : ids) s[id] = {45.0, lon_deg += 0.05, 300.0};
  return s;
}

TEST(Association, PairsChannelsOfTwoSensorsThatShareATargetAndOverlap) {
  const std::vector<ChannelSpan> channels = {{"A/TGT-1", 0, 300 * kS, true},
                                             {"A/TGT-2", 0, 300 * kS, true},
                                             {"B/TGT-1", 100 * kS, 500 * kS, true}};
  const Association sut = AssociateChannels(channels, {}, StationOf({"A", "B"}));
  ASSERT_EQ(sut.pairs.size(), 1u);
  EXPECT_EQ(sut.pairs[0].target_id, "TGT-1");
  EXPECT_EQ(sut.pairs[0].channel[0], 0u);
  EXPECT_EQ(sut.pairs[0].channel[1], 2u);
  EXPECT_EQ(sut.pairs[0].sensor_id[0], "A");
  EXPECT_EQ(sut.pairs[0].sensor_id[1], "B");
  EXPECT_EQ(sut.pairs[0].overlap_ns, 200 * kS);
  ASSERT_EQ(sut.not_joint.size(), 1u);
  EXPECT_EQ(sut.not_joint[0].channel, 1u);
  EXPECT_EQ(sut.not_joint[0].reason, R"(no other sensor in the station file sees target "TGT-2")");
}

TEST(Association, NoOverlapNoJointTrack) {
  const std::vector<ChannelSpan> channels = {{"A/TGT-1", 0, 300 * kS, true},
                                             {"B/TGT-1", 300 * kS, 500 * kS, true}};
  const Association sut = AssociateChannels(channels, {}, StationOf({"A", "B"}));
  EXPECT_TRUE(sut.pairs.empty());
  ASSERT_EQ(sut.not_joint.size(), 2u);
  for (const NotJointTracked& n : sut.not_joint) {
    EXPECT_EQ(n.reason, R"(no time overlap with another sensor's channel of target "TGT-1")");
  }
}

TEST(Association, SensorNotInTheStationFileIsNotJointTracked) {
  const std::vector<ChannelSpan> channels = {
      {"A/TGT-1", 0, 300 * kS, true}, {"C/TGT-1", 0, 300 * kS, true}, {"LONE", 0, 300 * kS, true}};
  const Association sut = AssociateChannels(channels, {}, StationOf({"A", "B"}));
  EXPECT_TRUE(sut.pairs.empty());
  ASSERT_EQ(sut.not_joint.size(), 3u);
  EXPECT_EQ(sut.not_joint[0].reason, R"(no other sensor in the station file sees target "TGT-1")");
  EXPECT_EQ(sut.not_joint[1].sensor_id, "C");
  EXPECT_EQ(sut.not_joint[1].reason, R"(sensor "C" not in the station file)");
  EXPECT_EQ(sut.not_joint[2].reason, "no target in the channel id (expected SENSOR/TARGET)");
}

TEST(Association, ThreeSensorsOnOneTargetGiveEveryPair) {
  const std::vector<ChannelSpan> channels = {
      {"A/T", 0, 300 * kS, true}, {"B/T", 0, 300 * kS, true}, {"C/T", 0, 300 * kS, true}};
  const Association sut = AssociateChannels(channels, {}, StationOf({"A", "B", "C"}));
  ASSERT_EQ(sut.pairs.size(), 3u);
  EXPECT_EQ(sut.pairs[0].channel, (std::array<std::size_t, 2>{0, 1}));
  EXPECT_EQ(sut.pairs[1].channel, (std::array<std::size_t, 2>{0, 2}));
  EXPECT_EQ(sut.pairs[2].channel, (std::array<std::size_t, 2>{1, 2}));
  EXPECT_TRUE(sut.not_joint.empty());
}

TEST(Association, FollowsTheSensorMapAndNeverPairsOneSensorWithItself) {
  // The map moves X/T to sensor B (the id still names target T); A/T and A2/T map to one sensor.
  const core::SensorMap map = {{"X/T", "B"}, {"A2/T", "A"}};
  const std::vector<ChannelSpan> channels = {
      {"A/T", 0, 300 * kS, true}, {"A2/T", 0, 300 * kS, true}, {"X/T", 0, 300 * kS, true}};
  const Association sut = AssociateChannels(channels, map, StationOf({"A", "B"}));
  ASSERT_EQ(sut.pairs.size(), 2u);
  EXPECT_EQ(sut.pairs[0].sensor_id[1], "B");
  EXPECT_EQ(sut.pairs[1].channel, (std::array<std::size_t, 2>{1, 2}));
  EXPECT_EQ(sut.pairs[1].sensor_id[0], "A");
}

// ---- estimate --station ------------------------------------------------------------------------

core::TwoSensorScenario Scenario() {
  core::TwoSensorScenario sc;  // 8 km east-west at 45 N, 300 s leg at 10 Hz, 5" noise
  sc.s_beta_rad = {20.0 * kArcsec, -35.0 * kArcsec};
  sc.s_alpha_rad = {60.0 * kArcsec, -45.0 * kArcsec};
  return sc;
}

std::string StationJson(const core::TwoSensorScenario& sc) {
  std::ostringstream s;
  s.precision(17);
  s << R"({"sensors": {)";
  const char* ids[2] = {"A", "B"};
  for (int k = 0; k < 2; ++k) {
    s << (k ? ", " : "") << '"' << ids[k] << R"(": {"lat_deg": )" << sc.sensors[k].lat_deg
      << R"(, "lon_deg": )" << sc.sensors[k].lon_deg << R"(, "height_m": )"
      << sc.sensors[k].height_m << "}";
  }
  s << "}}";
  return s.str();
}

// A CSV of both sensors' samples under channel ids A/TARGET and B/TARGET (the epochs are whole
// milliseconds, so t_s round-trips exactly), plus a channel of sensor C, absent from the station.
std::string TwoSensorCsv(const core::TwoSensorTracks& tracks, const std::string& target) {
  std::ostringstream csv;
  csv.precision(17);
  csv << "channel_id,t_s,beta_rad,alpha_rad,sigma_beta_rad,sigma_alpha_rad\n";
  const char* ids[3] = {"A/", "B/", "C/"};
  for (int k = 0; k < 3; ++k) {
    for (const core::Sample& s : tracks.samples[k == 2 ? 0 : k]) {
      csv << ids[k] << target << ',' << s.t_ns / 1'000'000 << "e-3," << s.beta_rad << ','
          << s.alpha_rad << ',' << s.sigma_beta_rad << ',' << s.sigma_alpha_rad << "\n";
    }
  }
  return csv.str();
}

json RunEstimateWithStation(const core::TwoSensorScenario& sc, unsigned seed,
                            const std::string& name) {
  std::mt19937_64 rng(seed);
  const core::TwoSensorTracks tracks = core::MakeTwoSensorTracks(sc, rng);
  const std::string dir = TempPath(name);
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/tracks.csv") << TwoSensorCsv(tracks, "TGT-1");
  std::ofstream(dir + "/station.json") << StationJson(sc);
  const auto r = RunGoniobias("estimate --input " + dir + "/tracks.csv --station " + dir +
                              "/station.json --sigma-source declared");
  std::filesystem::remove_all(dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.exit_code == 0 ? json::parse(r.out) : json();
}

TEST(EstimateStation, RecoversBothBiasesOfBothSensorsEndToEnd) {
  const core::TwoSensorScenario sc = Scenario();
  const json out = RunEstimateWithStation(sc, 21, "station_ok");
  ASSERT_TRUE(out.contains("joint_tracks")) << out.dump();
  ASSERT_EQ(out["joint_tracks"].size(), 1u) << "seed 21";
  const json& jt = out["joint_tracks"][0];
  EXPECT_EQ(jt["status"], "ok") << "seed 21 " << jt.dump();
  EXPECT_EQ(jt["channels"], json({"A/TGT-1", "B/TGT-1"}));
  EXPECT_EQ(jt["method"], "two_sensor");
  EXPECT_NEAR(jt["baseline_m"].get<double>(), 8000.0, 50.0);
  EXPECT_NEAR(jt["overlap_s"].get<double>(), 299.9, 0.1);
  EXPECT_EQ(jt["dof"], 2 * (3001 + 3000) - 10);
  for (const char* key :
       {"chi2", "chi2_threshold", "clock_score_chi2", "iterations", "median_parallax_rad"}) {
    EXPECT_TRUE(jt[key].is_number()) << key;
  }
  // Channel C/TGT-1: its sensor is not in the station file.
  ASSERT_EQ(out["not_joint_tracked"].size(), 1u);
  EXPECT_EQ(out["not_joint_tracked"][0]["channel_id"], "C/TGT-1");
  EXPECT_EQ(out["not_joint_tracked"][0]["reason"], R"(sensor "C" not in the station file)");

  int checked = 0;
  for (const json& s : out["sensors"]) {
    const std::string id = s["sensor_id"];
    if (id == "C") {
      EXPECT_TRUE(s["s_alpha_rad"].is_null());
      EXPECT_EQ(s["method"], "pass_combination");
      continue;
    }
    const int k = id == "A" ? 0 : 1;
    ++checked;
    EXPECT_EQ(s["method"], "two_sensor") << s.dump();
    EXPECT_EQ(s["joint_track"], 0);
    EXPECT_TRUE(s["pass_combination"]["sigma_s_beta_rad"].is_number());
    const double err_alpha = s["s_alpha_rad"].get<double>() - sc.s_alpha_rad[k];
    EXPECT_LT(std::abs(err_alpha), 4.0 * s["sigma_s_alpha_rad"].get<double>())
        << "seed 21 sensor " << id;
    const double err_beta = s["s_beta_rad"].get<double>() - sc.s_beta_rad[k];
    EXPECT_LT(std::abs(err_beta), 4.0 * s["sigma_s_beta_rad"].get<double>())
        << "seed 21 sensor " << id;
    EXPECT_LT(s["sigma_s_alpha_arcsec"].get<double>(), 2.0);
    EXPECT_EQ(s["s_beta_rad"], jt["biases"][k]["s_beta_rad"]);
  }
  EXPECT_EQ(checked, 2);
}

TEST(EstimateStation, MisAssociationIsNotOkAndChangesNoSensor) {
  core::TwoSensorScenario sc = Scenario();
  core::TwoSensorLeg other = sc.leg;  // a second aircraft under the same id, on another line
  other.start_enu_m = Eigen::Vector3d(-28000.0, 22000.0, 6500.0);
  other.velocity_enu_mps = Eigen::Vector3d(190.0, -15.0, 0.0);
  sc.leg_sensor1 = other;
  const json out = RunEstimateWithStation(sc, 22, "station_mis");
  ASSERT_EQ(out["joint_tracks"].size(), 1u);
  const json& jt = out["joint_tracks"][0];
  EXPECT_NE(jt["status"], "ok") << "seed 22 " << jt.dump();
  // A status of the estimates' vocabulary, as the live stage publishes it
  // (pipeline/joint_fit_outcome.h).
  bool known = false;
  for (int k = 0; k < 32; ++k) {
    const std::string_view name = core::ToString(static_cast<core::EstimateStatus>(k));
    known = known || (name != "unknown" && jt["status"] == std::string(name));
  }
  EXPECT_TRUE(known) << jt["status"];
  for (const json& s : out["sensors"]) {
    EXPECT_EQ(s["method"], "pass_combination") << s.dump();
    EXPECT_TRUE(s["s_alpha_rad"].is_null());
    EXPECT_TRUE(s["joint_track"].is_null());
  }
}

TEST(EstimateStation, LibraryAndProcessAgreeAndTheTableHasALinePerJointTrack) {
  const core::TwoSensorScenario sc = Scenario();
  std::mt19937_64 rng(23);
  const core::TwoSensorTracks tracks = core::MakeTwoSensorTracks(sc, rng);
  CsvData data;
  CsvError err;
  std::istringstream in(TwoSensorCsv(tracks, "T"));
  ASSERT_TRUE(ReadCsv(in, &data, &err)) << err.message;
  EstimateSettings settings;
  StationSensors station;
  std::string error;
  ASSERT_TRUE(ParseStationFile(StationJson(sc), &station, &error)) << error;
  settings.station = station;
  const json sut = EstimateChannels(data, settings);
  ASSERT_EQ(sut["joint_tracks"].size(), 1u);
  // The joint fit on the same samples, directly: the report carries its numbers.
  std::vector<core::Sample> a, b;
  for (const CsvRow& r : data.rows) {
    core::Sample s = r.sample;
    s.alpha_rad = core::NormalizeAlphaRad(s.alpha_rad);
    if (r.channel_id == "A/T") a.push_back(s);
    if (r.channel_id == "B/T") b.push_back(s);
  }
  const json& ch = sut["channels"];
  const double start_a = ch[0]["s_beta_rad"].get<double>();
  const double start_b = ch[1]["s_beta_rad"].get<double>();
  const auto want =
      core::EstimateTwoSensor({station.at("A"), a, start_a}, {station.at("B"), b, start_b});
  ASSERT_TRUE(want.ok());
  const json& jt = sut["joint_tracks"][0];
  EXPECT_EQ(jt["biases"][0]["s_beta_start_rad"].get<double>(), start_a);
  EXPECT_EQ(jt["biases"][0]["s_alpha_rad"].get<double>(), want->sensors[0].s_alpha_rad);
  EXPECT_EQ(jt["biases"][1]["sigma_s_alpha_rad"].get<double>(), want->sensors[1].sigma_s_alpha_rad);
  EXPECT_EQ(jt["chi2"].get<double>(), want->chi2);
  EXPECT_EQ(jt["iterations"], want->iterations);
  const std::string table = JointTracksTable(sut);
  EXPECT_NE(table.find("joint track T: A/T + B/T: ok; A S_beta"), std::string::npos) << table;
  EXPECT_NE(table.find(R"(not joint-tracked: C/T: sensor "C" not in the station file)"),
            std::string::npos)
      << table;
}

TEST(EstimateStation, UnusableStartFallsBackToZero) {
  core::BiasEstimate none;
  none.status = core::EstimateStatus::kTooFewSamples;
  EXPECT_EQ(SBetaStartRad(none), 0.0);
  core::BiasEstimate ok;
  ok.status = core::EstimateStatus::kOk;
  ok.s_beta_rad = 3e-5;
  EXPECT_EQ(SBetaStartRad(ok), 3e-5);
}

TEST(EstimateStation, BadStationFileExits2WithoutJson) {
  const std::string csv = TempPath("station_any.csv"), st = TempPath("station_bad2.json");
  std::ofstream(csv) << "channel_id,t_s,beta_deg,alpha_deg\nA/T,0,10,20\n";
  std::ofstream(st) << R"({"sensors": {"A": {"lat_deg": 100, "lon_deg": 2, "height_m": 0}}})";
  const auto r = RunGoniobias("estimate --input " + csv + " --station " + st);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find(st + R"(: sensor "A": "lat_deg" 100 outside [-90, 90])"), std::string::npos)
      << r.err;
  EXPECT_EQ(RunGoniobias("estimate --input " + csv + " --joint-model quadratic").exit_code, 2);
  std::filesystem::remove(csv);
  std::filesystem::remove(st);
}

// ---- plan, two sensors -------------------------------------------------------------------------

PlanArgs TwoSensorArgs(const std::string& station_path) {
  PlanArgs a;
  a.station = station_path;
  a.sensors = {"A", "B"};
  a.leg_start_enu_m = {-30000.0, 20000.0, 6000.0};
  a.leg_velocity_enu_mps = {200.0, 0.0, 0.0};
  a.duration_s = 300.0;
  a.rate_hz = 10.0;
  a.sigma_arcsec = 5.0;
  a.json = true;
  return a;
}

TEST(PlanTwoSensorCommand, NumbersAreThoseOfTheCorePlan) {
  const core::TwoSensorScenario sc = Scenario();
  StationSensors station;
  std::string error;
  ASSERT_TRUE(ParseStationFile(StationJson(sc), &station, &error)) << error;
  const PlanArgs args = TwoSensorArgs("station.json");
  std::ostringstream out, err;
  ASSERT_EQ(RunTwoSensorPlan(args, station, out, err), 0) << err.str();
  const json sut = json::parse(out.str());

  core::TwoSensorPlanInput in;
  in.sensors = sc.sensors;
  in.leg = core::TwoSensorLeg{};  // the same leg: core's default
  in.rate_hz = 10.0;
  in.sigma_beta_rad = in.sigma_alpha_rad = 5.0 * kArcsec;
  const auto want = core::PlanTwoSensor(in);
  ASSERT_TRUE(want.ok());
  EXPECT_EQ(sut["mode"], "two_sensor");
  EXPECT_EQ(sut["status"], "ok");
  EXPECT_TRUE(sut["reason"].is_null());
  EXPECT_EQ(sut["n_samples_per_sensor"], want->n_samples_per_sensor);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(sut["sensors"][k]["sigma_s_beta_rad"].get<double>(), want->sigma_s_beta_rad[k]);
    EXPECT_EQ(sut["sensors"][k]["sigma_s_alpha_rad"].get<double>(), want->sigma_s_alpha_rad[k]);
  }
  EXPECT_NEAR(sut["sensors"][0]["sigma_s_alpha_arcsec"].get<double>(), 0.856, 0.01);
  EXPECT_TRUE(sut["sigma_clock_offset_s"].is_null());
}

TEST(PlanTwoSensorCommand, ProcessPrintsTextAndJsonAndRefusesBadArguments) {
  const std::string st = TempPath("plan_station.json");
  std::ofstream(st) << StationJson(Scenario());
  const std::string base = "plan --station " + st +
                           " --sensors A,B --leg-start-enu-m -30000,20000,6000 "
                           "--leg-velocity-enu-mps 200,0,0 --duration-s 300 --rate-hz 10 ";
  {
    const auto r = RunGoniobias(base + "--sigma-arcsec 5");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("achievable sigmas"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("  A: S_beta 0.40"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("status: ok"), std::string::npos) << r.out;
  }
  {
    const auto r = RunGoniobias(base + "--sigma-arcsec 5 --estimate-clock-offset --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = json::parse(r.out);
    EXPECT_TRUE(j["sigma_clock_offset_s"].is_number());
    EXPECT_EQ(j["estimate_clock_offset"], true);
  }
  EXPECT_EQ(RunGoniobias(base).exit_code, 2);  // no noise
  EXPECT_EQ(RunGoniobias(base + "--sigma-arcsec 5 --inclination-deg 30").exit_code, 2);
  const auto missing = RunGoniobias(
      "plan --station " + st +
      " --sensors A,Z --leg-start-enu-m 1000,20000,6000 --leg-velocity-enu-mps 200,0,0 "
      "--duration-s 300 --rate-hz 10 --sigma-arcsec 5");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find(R"(sensor "Z" is not in )" + st), std::string::npos) << missing.err;
  // The one-sensor plan still needs its geometry.
  EXPECT_EQ(RunGoniobias("plan --samples 100 --sigma-arcsec 3").exit_code, 2);
  const auto help = RunGoniobias("plan --help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* flag : {"--station", "--sensors", "--leg-start-enu-m", "--leg-velocity-enu-mps",
                           "--leg-acceleration-enu-mps2", "--model", "--estimate-clock-offset"}) {
    EXPECT_NE(help.out.find(flag), std::string::npos) << flag;
  }
  EXPECT_NE(RunGoniobias("estimate --help").out.find("--station"), std::string::npos);
  std::filesystem::remove(st);
}

// The built-in two-sensor example, as a user runs it from the README: both biases of both sensors
// come back within 4 sigma of the truth the example wrote, from the joint fit.
TEST(ExampleTwoSensor, EstimateWithItsStationRecoversTheFourBiases) {
  const std::string dir = TempPath("example_two_sensor");
  std::filesystem::create_directories(dir);
  const auto ex = RunGoniobias("example -o " + dir + "/two.csv --station-out " + dir +
                               "/station.json --truth-out " + dir + "/truth.json --seed 3");
  ASSERT_EQ(ex.exit_code, 0) << ex.err;
  const auto r =
      RunGoniobias("estimate --input " + dir + "/two.csv --station " + dir + "/station.json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json out = json::parse(r.out);
  json truth;
  std::ifstream(dir + "/truth.json") >> truth;
  std::filesystem::remove_all(dir);
  ASSERT_EQ(out["joint_tracks"].size(), 1u);
  EXPECT_EQ(out["joint_tracks"][0]["status"], "ok");
  ASSERT_EQ(out["sensors"].size(), 2u);
  for (const json& s : out["sensors"]) {
    const std::string id = s["sensor_id"];
    SCOPED_TRACE(id);
    EXPECT_EQ(s["method"], "two_sensor");
    const json& t = truth["sensors"][id];
    for (const char* bias : {"s_beta", "s_alpha"}) {
      const double err =
          s[std::string(bias) + "_rad"].get<double>() - t[std::string(bias) + "_rad"].get<double>();
      const double sigma = s["sigma_" + std::string(bias) + "_rad"].get<double>();
      EXPECT_GT(sigma, 0.0) << bias;
      EXPECT_LT(sigma, 2.0 * core::kArcsecToRad) << bias;  // the plan's ~0.4-0.9 arcsec
      EXPECT_LT(std::abs(err), 4.0 * sigma) << bias;
    }
  }
}

}  // namespace
}  // namespace goniobias::cli
