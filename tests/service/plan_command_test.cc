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

namespace goniobias::cli {
namespace {

struct PlanProcess {
  int exit_code;
  std::string out;
  std::string err;
};

PlanProcess RunGoniobias(const std::string& args) {
  const std::string err_path = std::filesystem::temp_directory_path() /
                               ("goniobias_plan_err_" + std::to_string(::getpid()));
  FILE* p = ::popen((std::string(GONIOBIAS_EXE) + " " + args + " 2>" + err_path).c_str(), "r");
  std::string out;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = ::pclose(p);
  std::ifstream ef(err_path);
  std::stringstream es;
  es << ef.rdbuf();
  std::filesystem::remove(err_path);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out, es.str()};
}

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
