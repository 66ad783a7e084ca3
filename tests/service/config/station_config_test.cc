// station.*: the sensors' positions (the station file's keys, the same parser), the joint model,
// the clock offset and the per-pass sample bound; off by default and in the example file,
// reach the pool and the memory estimate, round-trip through --print-config's JSON, and every
// bad value is refused with the field named.
#include <gtest/gtest.h>

#include <string>

#include "config/service_config.h"

namespace goniobias::service {
namespace {

constexpr const char* kTwoSensors =
    R"({"station": {"sensors": {"A": {"lat_deg": 45.0, "lon_deg": 7.0, "height_m": 300.0},
                               "B": {"lat_deg": 45.0, "lon_deg": 7.1014625, "height_m": 350.0}},
                   "joint_model": "quadratic", "estimate_clock_offset": true,
                   "max_pass_samples": 4096}})";

// Parses `json` and returns the errors ("" when it parsed).
std::string ErrorsOf(const std::string& json) {
  ServiceConfig c;
  std::string errors;
  return ParseServiceConfig(json, &c, &errors) ? std::string() : errors;
}

TEST(StationConfig, OffByDefaultAndInTheExampleFile) {
  ServiceConfig c;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig("{}", &c, &errors)) << errors;
  EXPECT_TRUE(c.station.sensors.empty());
  EXPECT_EQ(c.station.joint_model, core::TrajectoryModel::kConstantVelocity);
  EXPECT_FALSE(c.station.estimate_clock_offset);
  EXPECT_EQ(c.station.max_pass_samples, 8192u);
  EXPECT_TRUE(ToPoolOptions(c).passes.joint_sensors.empty());
  const ServiceConfig example =
      LoadServiceConfigFile(std::string(GONIOBIAS_SOURCE_DIR_CONFIG) + "/goniobias.json");
  EXPECT_TRUE(example.station.sensors.empty());
  EXPECT_EQ(example.station.max_pass_samples, 8192u);
}

TEST(StationConfig, TwoSensorsReachThePoolAndTheMemoryEstimateAndRoundTrip) {
  ServiceConfig c;
  std::string errors;
  ASSERT_TRUE(ParseServiceConfig(kTwoSensors, &c, &errors)) << errors;
  ASSERT_EQ(c.station.sensors.size(), 2u);
  EXPECT_DOUBLE_EQ(c.station.sensors.at("B").lon_deg, 7.1014625);
  EXPECT_DOUBLE_EQ(c.station.sensors.at("B").height_m, 350.0);
  EXPECT_EQ(c.station.joint_model, core::TrajectoryModel::kQuadratic);
  EXPECT_TRUE(c.station.estimate_clock_offset);
  EXPECT_EQ(c.station.max_pass_samples, 4096u);
  const PoolOptions p = ToPoolOptions(c);
  EXPECT_EQ(p.passes.joint_sensors.size(), 2u);
  EXPECT_TRUE(p.passes.joint_sensors.contains("A"));
  EXPECT_EQ(p.passes.max_pass_samples, 4096u);

  // The recorded samples are counted: 2 x max_channels x max_pass_samples x 40 B more.
  ServiceConfig none;
  ASSERT_TRUE(ParseServiceConfig("{}", &none, &errors)) << errors;
  EXPECT_EQ(EstimatedMemoryBytes(c) - EstimatedMemoryBytes(none),
            2ull * c.max_channels * 4096 * sizeof(core::Sample));

  ServiceConfig again;
  ASSERT_TRUE(ParseServiceConfig(ToJson(c), &again, &errors)) << errors;
  EXPECT_EQ(again.station.sensors.size(), 2u);
  EXPECT_DOUBLE_EQ(again.station.sensors.at("A").lat_deg, 45.0);
  EXPECT_EQ(again.station.joint_model, core::TrajectoryModel::kQuadratic);
  EXPECT_TRUE(again.station.estimate_clock_offset);
  EXPECT_EQ(again.station.max_pass_samples, 4096u);
}

TEST(StationConfig, EachBadValueIsRefusedWithItsField) {
  const auto sensor = [](const std::string& fields) {
    return R"({"station": {"sensors": {"A": {"lat_deg": 45.0, "lon_deg": 7.0, "height_m": 1.0},
              "B": {)" +
           fields + "}}}}";
  };
  struct Case {
    std::string json, expect;
  };
  const Case cases[] = {
      {sensor(R"("lat_deg": 95.0, "lon_deg": 7.0, "height_m": 1.0)"),
       R"(station.sensors: sensor "B": "lat_deg" 95.0 outside [-90, 90])"},
      {sensor(R"("lat_deg": 45.0, "lon_deg": 360.0, "height_m": 1.0)"),
       R"(sensor "B": "lon_deg" 360.0 outside [-180, 360))"},
      {sensor(R"("lat_deg": 45.0, "lon_deg": 7.0)"), R"(sensor "B": missing "height_m")"},
      {sensor(R"("lat_deg": 45.0, "lon_deg": 7.0, "height_km": 1.0)"),
       R"(sensor "B": unknown key "height_km")"},
      {sensor(R"("lat_deg": "45", "lon_deg": 7.0, "height_m": 1.0)"),
       R"(sensor "B": "lat_deg" must be a number)"},
      {R"({"station": {"sensors": []}})", "station.sensors: \"sensors\" must be an object"},
      {R"({"station": {"sensors": {"A": {"lat_deg": 45.0, "lon_deg": 7.0, "height_m": 1.0}}}})",
       "station.sensors: one sensor (\"A\") cannot form a joint track"},
      {R"({"station": {"joint_model": "cubic"}})",
       "station.joint_model: one of constant_velocity quadratic"},
      {R"({"station": {"estimate_clock_offset": 1}})",
       "station.estimate_clock_offset: must be true or false"},
      {R"({"station": {"max_pass_samples": 8}})", "station.max_pass_samples: must be in [16"},
      {R"({"station": {"max_pass_samples": 100.5}})",
       "station.max_pass_samples: must be an integer"},
      {R"({"station": {"sensor": {}}})", "station.sensor: unknown key"},
  };
  for (const Case& c : cases) {
    const std::string errors = ErrorsOf(c.json);
    EXPECT_NE(errors.find(c.expect), std::string::npos)
        << "config: " << c.json << "\nerrors: " << errors << "\nexpected: " << c.expect;
  }
}

TEST(StationConfig, NeedsPassesAndFitsTheMemoryBudget) {
  std::string json = kTwoSensors;
  json.insert(1, R"("passes": {"enabled": false}, )");
  EXPECT_NE(ErrorsOf(json).find("needs passes.enabled = true"), std::string::npos)
      << ErrorsOf(json);
  // 1024 channels x 2^22 samples x 80 B is far beyond the default budget: refused at start.
  std::string big = kTwoSensors;
  big.replace(big.find("4096"), 4, "4194304");
  EXPECT_NE(ErrorsOf(big).find("pool.memory_budget_mb"), std::string::npos) << ErrorsOf(big);
}

}  // namespace
}  // namespace goniobias::service
