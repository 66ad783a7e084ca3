// `goniobias plan` (sensor sizing): the library entry point and the real process (exit codes,
// human-readable text with units, JSON keys).
#include "cli/plan_command.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "service/cli/command_runner.h"

namespace goniobias::cli {
namespace {

using PlanProcess = goniobias::testing::CommandResult;
using goniobias::testing::RunGoniobias;

TEST(PlanCommand, PrintsTheAchievableSigmaWithUnits) {
  const PlanProcess sut =
      RunGoniobias("plan --inclination-deg 30 --arc-deg 60 --samples 201 --sigma-arcsec 10");
  ASSERT_EQ(sut.exit_code, 0) << sut.err;
  EXPECT_NE(sut.out.find("achievable sigma of S_beta"), std::string::npos) << sut.out;
  EXPECT_NE(sut.out.find("15.97 arcsec"), std::string::npos) << sut.out;  // fit_test: CRLB
}

TEST(PlanCommand, TargetModeJsonInvertsTheBound) {
  const PlanProcess sut = RunGoniobias(
      "plan --inclination-deg 30 --arc-deg 60 --rate-hz 1 --duration-s 200 "
      "--target-sigma-arcsec 15.97 --json");
  ASSERT_EQ(sut.exit_code, 0) << sut.err;
  const nlohmann::json j = nlohmann::json::parse(sut.out);
  EXPECT_EQ(j["mode"], "max_sensor_noise");
  EXPECT_EQ(j["n_samples"], 201);
  EXPECT_NEAR(j["sigma_beta_arcsec"].get<double>(), 10.0, 0.01);
  EXPECT_NEAR(j["sigma_alpha_arcsec"].get<double>(), 10.0, 0.01);
  EXPECT_TRUE(j["weak_geometry"].is_null());
}

TEST(PlanCommand, RefusesAnUnobservableGeometryWithExitCode2) {
  const PlanProcess sut =
      RunGoniobias("plan --inclination-deg 90 --arc-deg 60 --samples 100 --sigma-arcsec 3");
  EXPECT_EQ(sut.exit_code, 2);
  EXPECT_NE(sut.err.find("unobservable"), std::string::npos) << sut.err;
}

TEST(PlanCommand, NeedsSamplesAndANoiseOrATarget) {
  EXPECT_EQ(RunGoniobias("plan --inclination-deg 30 --arc-deg 60 --sigma-arcsec 3").exit_code, 2);
  EXPECT_EQ(RunGoniobias("plan --inclination-deg 30 --arc-deg 60 --samples 100").exit_code, 2);
  EXPECT_NE(RunGoniobias("plan --inclination-deg 30 --arc-deg 60 --samples 100 --rate-hz 1 "
                         "--duration-s 10 --sigma-arcsec 3")
                .exit_code,
            0);  // --samples excludes --rate-hz (CLI11 parse error)
}

TEST(PlanCommand, RunPlanWarnsAboutWeakGeometry) {
  PlanArgs args;
  args.inclination_deg = 1.0;
  args.arc_deg = 60.0;
  args.samples = 100;
  args.sigma_arcsec = 2.0;
  std::ostringstream out, err;
  EXPECT_EQ(RunPlan(args, out, err), 0);
  EXPECT_NE(out.str().find("warning: weak geometry: near-equatorial"), std::string::npos)
      << out.str();
}

}  // namespace
}  // namespace goniobias::cli
