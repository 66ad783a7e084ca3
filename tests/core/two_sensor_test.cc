#include "goniobias/core/two_sensor.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "goniobias/core/synthetic_two_sensor.h"

namespace goniobias::core {
namespace {

// Two sensors 8 km apart east-west at 45 deg N, a 300 s constant-velocity leg at 10 Hz, 5 arcsec
// noise: the typical case of docs/two_sensor.md (the generator's defaults).
TwoSensorScenario TypicalScenario() {
  TwoSensorScenario sc;
  sc.s_beta_rad = {20.0 * kArcsecToRad, -35.0 * kArcsecToRad};
  sc.s_alpha_rad = {60.0 * kArcsecToRad, -45.0 * kArcsecToRad};
  return sc;
}

// Another leg: north-west bound, descending, higher, passing ~11 km from the sensors.
TwoSensorScenario CrossingLegScenario() {
  TwoSensorScenario sc = TypicalScenario();
  sc.leg.start_enu_m = Eigen::Vector3d(30000.0, -10000.0, 9000.0);
  sc.leg.velocity_enu_mps = Eigen::Vector3d(-150.0, 120.0, -5.0);
  return sc;
}

// A 2 km north-south baseline at 30 deg N, the typical leg.
TwoSensorScenario ShortBaselineScenario() {
  TwoSensorScenario sc = TypicalScenario();
  sc.sensors = {GeodeticPosition{30.0, -5.0, 20.0}, GeodeticPosition{30.01804, -5.0, 60.0}};
  return sc;
}

Result<TwoSensorEstimate> FitScenario(const TwoSensorScenario& sc, const TwoSensorTracks& tracks,
                                      const TwoSensorOptions& options = {}) {
  const SensorTrack a{sc.sensors[0], tracks.samples[0], 0.0};
  const SensorTrack b{sc.sensors[1], tracks.samples[1], 0.0};
  return EstimateTwoSensor(a, b, options);
}

TwoSensorPlanInput PlanFor(const TwoSensorScenario& sc) {
  TwoSensorPlanInput in;
  in.sensors = sc.sensors;
  in.leg = sc.leg;
  in.rate_hz = sc.rate_hz;
  in.sigma_beta_rad = sc.sigma_beta_rad;
  in.sigma_alpha_rad = sc.sigma_alpha_rad;
  return in;
}

std::array<double, 4> TrueBiases(const TwoSensorScenario& sc) {
  return {sc.s_beta_rad[0], sc.s_alpha_rad[0], sc.s_beta_rad[1], sc.s_alpha_rad[1]};
}
std::array<double, 4> Biases(const TwoSensorEstimate& e) {
  return {e.sensors[0].s_beta_rad, e.sensors[0].s_alpha_rad, e.sensors[1].s_beta_rad,
          e.sensors[1].s_alpha_rad};
}
std::array<double, 4> Sigmas(const TwoSensorEstimate& e) {
  return {e.sensors[0].sigma_s_beta_rad, e.sensors[0].sigma_s_alpha_rad,
          e.sensors[1].sigma_s_beta_rad, e.sensors[1].sigma_s_alpha_rad};
}
std::array<double, 4> Sigmas(const TwoSensorPlan& p) {
  return {p.sigma_s_beta_rad[0], p.sigma_s_alpha_rad[0], p.sigma_s_beta_rad[1],
          p.sigma_s_alpha_rad[1]};
}
// Noise-free data: iterate to the rounding floor rather than to statistical irrelevance.
TwoSensorOptions ExactOptions() {
  TwoSensorOptions options;
  options.min_chi2_decrement = 1e-16;
  return options;
}

constexpr std::array<const char*, 4> kBiasNames = {"S_beta_0", "S_alpha_0", "S_beta_1",
                                                   "S_alpha_1"};

TEST(TwoSensor, RecoversAllFourBiasesExactlyWithoutNoise) {
  for (const TwoSensorScenario& base :
       {TypicalScenario(), CrossingLegScenario(), ShortBaselineScenario()}) {
    TwoSensorScenario sc = base;
    sc.add_noise = false;
    std::mt19937_64 rng(1);
    const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
    const Result<TwoSensorEstimate> sut = FitScenario(sc, tracks, ExactOptions());
    ASSERT_TRUE(sut.ok()) << ToString(sut.error().code);
    EXPECT_EQ(sut->status, EstimateStatus::kOk) << sut->reason;
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(Biases(*sut)[i], TrueBiases(sc)[i], 1e-9) << kBiasNames[i];
    }
    EXPECT_LT(sut->chi2, 1e-6);
    // The trajectory at t_ref.
    const StationFrame f0 = MakeStationFrame(sc.sensors[0]);
    const double t_ref_s = static_cast<double>(sut->t_ref_ns - sc.t0_ns) * 1e-9;
    const Eigen::Vector3d p = f0.ecef_m + f0.enu_to_ecef * LegPositionEnu(sc.leg, t_ref_s);
    EXPECT_LT((sut->position_ecef_m - p).norm(), 1e-3);
    EXPECT_LT((sut->velocity_ecef_mps - f0.enu_to_ecef * sc.leg.velocity_enu_mps).norm(), 1e-6);
  }
}

TEST(TwoSensor, ConvergesFromZeroStartsWithDegreeSizeBiases) {
  const unsigned seed = 4;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    TwoSensorScenario sc = trial % 2 ? TypicalScenario() : CrossingLegScenario();
    sc.s_beta_rad = {0.5 * kDegToRad * u(rng), 0.5 * kDegToRad * u(rng)};
    sc.s_alpha_rad = {2.0 * kDegToRad * u(rng), 2.0 * kDegToRad * u(rng)};
    const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
    const Result<TwoSensorEstimate> sut = FitScenario(sc, tracks);  // starts: all biases 0
    ASSERT_TRUE(sut.ok()) << "seed " << seed << " trial " << trial;
    EXPECT_EQ(sut->status, EstimateStatus::kOk) << "seed " << seed << " trial " << trial;
    for (int i = 0; i < 4; ++i) {
      EXPECT_LT(std::abs(Biases(*sut)[i] - TrueBiases(sc)[i]), 5.0 * Sigmas(*sut)[i])
          << kBiasNames[i] << " seed " << seed << " trial " << trial;
    }
  }
}

TEST(TwoSensor, QuadraticModelRecoversACurvedSpanExactly) {
  TwoSensorScenario sc = TypicalScenario();
  sc.leg.duration_s = 60.0;
  sc.leg.acceleration_enu_mps2 = Eigen::Vector3d(0.0, 3.0, -0.2);
  sc.add_noise = false;
  std::mt19937_64 rng(1);
  const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
  TwoSensorOptions options = ExactOptions();
  options.model = TrajectoryModel::kQuadratic;
  const Result<TwoSensorEstimate> sut = FitScenario(sc, tracks, options);
  ASSERT_TRUE(sut.ok()) << ToString(sut.error().code);
  for (int i = 0; i < 4; ++i)
    EXPECT_NEAR(Biases(*sut)[i], TrueBiases(sc)[i], 1e-9) << kBiasNames[i];
  const StationFrame f0 = MakeStationFrame(sc.sensors[0]);
  EXPECT_LT((sut->acceleration_ecef_mps2 - f0.enu_to_ecef * sc.leg.acceleration_enu_mps2).norm(),
            1e-6);
  // The constant-velocity model cannot follow the curve (1.3 km off a line): never ok.
  TwoSensorScenario noisy = sc;
  noisy.add_noise = true;
  const TwoSensorTracks noisy_tracks = MakeTwoSensorTracks(noisy, rng);
  const Result<TwoSensorEstimate> line = FitScenario(noisy, noisy_tracks);
  EXPECT_TRUE(!line.ok() || line->status == EstimateStatus::kNonPlanar);
}

TEST(TwoSensor, PlanGivesTheTypicalCaseBounds) {
  const Result<TwoSensorPlan> plan = PlanTwoSensor(PlanFor(TypicalScenario()));
  ASSERT_TRUE(plan.ok());
  EXPECT_EQ(plan->status, EstimateStatus::kOk) << plan->reason;
  EXPECT_EQ(plan->n_samples_per_sensor, 3001);
  std::printf("typical-case CRLB (arcsec): S_beta %.3f %.3f  S_alpha %.3f %.3f\n",
              plan->sigma_s_beta_rad[0] * kRadToArcsec, plan->sigma_s_beta_rad[1] * kRadToArcsec,
              plan->sigma_s_alpha_rad[0] * kRadToArcsec, plan->sigma_s_alpha_rad[1] * kRadToArcsec);
  for (double s : Sigmas(*plan)) {
    EXPECT_GT(s * kRadToArcsec, 0.2);
    EXPECT_LT(s * kRadToArcsec, 1.2);
  }
  // Linear in the noise.
  TwoSensorPlanInput doubled = PlanFor(TypicalScenario());
  doubled.sigma_beta_rad *= 2.0;
  doubled.sigma_alpha_rad *= 2.0;
  const Result<TwoSensorPlan> plan2 = PlanTwoSensor(doubled);
  ASSERT_TRUE(plan2.ok());
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(Sigmas(*plan2)[i], 2.0 * Sigmas(*plan)[i], 1e-12);
}

// The bound from the analytic Jacobian (PlanTwoSensor) against one from central differences of
// the geodesy functions alone, with another trajectory parametrisation (start point and velocity
// in ENU; the bound of the biases does not depend on how the nuisance is parametrised).
TEST(TwoSensor, PlanMatchesTheBoundFromNumericalDerivatives) {
  for (const bool clock : {false, true}) {
    const TwoSensorScenario sc = CrossingLegScenario();
    TwoSensorPlanInput in = PlanFor(sc);
    in.rate_hz = 1.0;
    in.options.estimate_clock_offset = clock;
    const Result<TwoSensorPlan> plan = PlanTwoSensor(in);
    ASSERT_TRUE(plan.ok());
    const StationFrame f0 = MakeStationFrame(sc.sensors[0]);
    const std::array<StationFrame, 2> frames = {f0, MakeStationFrame(sc.sensors[1])};
    const int n = static_cast<int>(std::floor(sc.leg.duration_s * in.rate_hz)) + 1;
    const int np = clock ? 11 : 10;  // 4 biases, start (3), velocity (3), clock
    Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(4 * n, np);
    // Predicted (el, az) of sensor k at time t for trajectory parameters theta (biases excluded).
    const auto predict = [&](int k, double t_s, const Eigen::VectorXd& theta) {
      const double t_true = k == 1 && clock ? t_s - theta[10] : t_s;
      const Eigen::Vector3d p = theta.segment<3>(4) + theta.segment<3>(7) * t_true;
      const AzEl d =
          AzElOfPoint(frames[static_cast<std::size_t>(k)], f0.ecef_m + f0.enu_to_ecef * p);
      return Eigen::Vector2d(d.el_rad, d.az_rad);
    };
    Eigen::VectorXd theta = Eigen::VectorXd::Zero(np);
    theta.segment<3>(4) = sc.leg.start_enu_m;
    theta.segment<3>(7) = sc.leg.velocity_enu_mps;
    const std::array<double, 11> step = {0, 0, 0, 0, 1e-2, 1e-2, 1e-2, 1e-5, 1e-5, 1e-5, 1e-5};
    for (int k = 0; k < 2; ++k) {
      for (int i = 0; i < n; ++i) {
        const int row = 4 * i + 2 * k;
        const double t_s = i / in.rate_hz;
        jac(row, 2 * k) = 1.0 / in.sigma_beta_rad;  // el depends on S_beta_k
        jac(row + 1, 2 * k + 1) = 1.0 / in.sigma_alpha_rad;
        for (int j = 4; j < np; ++j) {
          Eigen::VectorXd hi = theta, lo = theta;
          hi[j] += step[static_cast<std::size_t>(j)];
          lo[j] -= step[static_cast<std::size_t>(j)];
          const Eigen::Vector2d d = (predict(k, t_s, hi) - predict(k, t_s, lo)) /
                                    (2.0 * step[static_cast<std::size_t>(j)]);
          jac(row, j) = d[0] / in.sigma_beta_rad;
          jac(row + 1, j) = NormalizeAlphaRad(d[1]) / in.sigma_alpha_rad;
        }
      }
    }
    const Eigen::MatrixXd cov = (jac.transpose() * jac).inverse();
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(Sigmas(*plan)[i], std::sqrt(cov(i, i)), 1e-4 * std::sqrt(cov(i, i)))
          << kBiasNames[i] << (clock ? " with clock offset" : "");
    }
    if (clock) {
      EXPECT_NEAR(plan->sigma_clock_offset_s, std::sqrt(cov(10, 10)),
                  1e-4 * std::sqrt(cov(10, 10)));
    }
  }
}

// Monte Carlo: the RMSE of each bias within 1.10x its CRLB (PlanTwoSensor at the truth) and the
// NEES (mean of (error / reported sigma)^2) in [0.8, 1.25]. With 400 trials the NEES of one
// bias has a sampling sigma of sqrt(2 / 400) = 0.07, so both bands are ~3 sampling sigmas.
void CheckMonteCarlo(const char* name, const TwoSensorScenario& sc, unsigned seed, int trials) {
  const Result<TwoSensorPlan> plan = PlanTwoSensor(PlanFor(sc));
  ASSERT_TRUE(plan.ok());
  ASSERT_EQ(plan->status, EstimateStatus::kOk) << plan->reason;
  const std::array<double, 4> crlb = Sigmas(*plan);
  std::array<double, 4> sum_sq{}, sum_nees{};
  int n_rejected = 0, max_iterations = 0;
  std::mt19937_64 rng(seed);
  for (int t = 0; t < trials; ++t) {
    const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
    const Result<TwoSensorEstimate> sut = FitScenario(sc, tracks);
    ASSERT_TRUE(sut.ok()) << "seed " << seed << " trial " << t << ": "
                          << ToString(sut.error().code);
    ASSERT_TRUE(HasEstimate(sut->status)) << "seed " << seed << " trial " << t;
    if (sut->status == EstimateStatus::kNonPlanar) ++n_rejected;
    max_iterations = std::max(max_iterations, sut->iterations);
    for (int i = 0; i < 4; ++i) {
      const double err = Biases(*sut)[i] - TrueBiases(sc)[i];
      sum_sq[i] += err * err;
      sum_nees[i] += err * err / (Sigmas(*sut)[i] * Sigmas(*sut)[i]);
    }
  }
  for (int i = 0; i < 4; ++i) {
    const double rmse = std::sqrt(sum_sq[i] / trials);
    const double nees = sum_nees[i] / trials;
    std::printf("%-16s %-9s CRLB %.3f arcsec  RMSE/CRLB %.3f  NEES %.3f\n", name, kBiasNames[i],
                crlb[i] * kRadToArcsec, rmse / crlb[i], nees);
    EXPECT_LT(rmse, 1.10 * crlb[i]) << name << " " << kBiasNames[i] << " seed " << seed;
    EXPECT_GT(nees, 0.8) << name << " " << kBiasNames[i] << " seed " << seed;
    EXPECT_LT(nees, 1.25) << name << " " << kBiasNames[i] << " seed " << seed;
  }
  std::printf("%-16s rejected %d of %d, at most %d iterations\n", name, n_rejected, trials,
              max_iterations);
  // The chi-square test false-alarms at 1e-3 per fit: a few in 400 would already be suspicious.
  EXPECT_LE(n_rejected, 3) << name << " seed " << seed;
}

constexpr int kMonteCarloTrials = 400;

TEST(TwoSensorMonteCarlo, TypicalCaseReachesTheCramerRaoBound) {
  CheckMonteCarlo("8km_EW_east_leg", TypicalScenario(), 101, kMonteCarloTrials);
}
TEST(TwoSensorMonteCarlo, CrossingLegReachesTheCramerRaoBound) {
  CheckMonteCarlo("8km_EW_NW_leg", CrossingLegScenario(), 202, kMonteCarloTrials);
}
TEST(TwoSensorMonteCarlo, ShortBaselineReachesTheCramerRaoBound) {
  CheckMonteCarlo("2km_NS_east_leg", ShortBaselineScenario(), 303, kMonteCarloTrials);
}

TEST(TwoSensorObservability, VerticalBaselineIsDegenerate) {
  TwoSensorScenario sc = TypicalScenario();
  sc.sensors[1] = sc.sensors[0];
  sc.sensors[1].height_m += 150.0;  // a second sensor up the same mast
  std::mt19937_64 rng(7);
  const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
  const Result<TwoSensorEstimate> sut = FitScenario(sc, tracks);
  ASSERT_TRUE(sut.ok()) << ToString(sut.error().code);
  EXPECT_EQ(sut->status, EstimateStatus::kDegenerateGeometry) << sut->reason;
  EXPECT_NE(std::string(sut->reason).find("vertical baseline"), std::string::npos) << sut->reason;
  EXPECT_LT(sut->reciprocal_condition, 1e-12);
  EXPECT_TRUE(std::isnan(sut->sensors[0].s_alpha_rad));
  const Result<TwoSensorPlan> plan = PlanTwoSensor(PlanFor(sc));
  ASSERT_TRUE(plan.ok());
  EXPECT_EQ(plan->status, EstimateStatus::kDegenerateGeometry);
}

TEST(TwoSensorObservability, NearlyVerticalBaselineIsWeak) {
  TwoSensorScenario sc = TypicalScenario();
  sc.sensors[1] = sc.sensors[0];
  sc.sensors[1].height_m += 500.0;
  sc.sensors[1].lon_deg += 1.0 / 78'800.0;  // ~1 m east of the mast: 0.1 deg from the vertical
  const Result<TwoSensorPlan> plan = PlanTwoSensor(PlanFor(sc));
  ASSERT_TRUE(plan.ok());
  EXPECT_NE(plan->status, EstimateStatus::kOk);
  EXPECT_NE(std::string(plan->reason).find("vertical baseline"), std::string::npos) << plan->reason;
}

TEST(TwoSensorObservability, TargetAlongTheBaselineIsFlagged) {
  TwoSensorScenario sc = TypicalScenario();
  // Beyond sensor 1 on the extension of the east-west baseline, 300 m up, flying east along it.
  sc.leg.start_enu_m = Eigen::Vector3d(16000.0, 0.0, 300.0);
  sc.leg.velocity_enu_mps = Eigen::Vector3d(150.0, 0.0, 0.0);
  std::mt19937_64 rng(9);
  const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
  const Result<TwoSensorEstimate> sut = FitScenario(sc, tracks);
  ASSERT_TRUE(sut.ok()) << "seed 9 " << ToString(sut.error().code);
  EXPECT_EQ(sut->status, EstimateStatus::kWeakGeometry) << "seed 9";
  EXPECT_NE(std::string(sut->reason).find("baseline"), std::string::npos) << sut->reason;
  EXPECT_LT(sut->median_parallax_rad, 0.1 * kDegToRad);
  const Result<TwoSensorPlan> plan = PlanTwoSensor(PlanFor(sc));
  ASSERT_TRUE(plan.ok());
  EXPECT_NE(plan->status, EstimateStatus::kOk);
}

TEST(TwoSensorObservability, ShortOverlapIsWeak) {
  TwoSensorScenario sc = TypicalScenario();
  sc.sensor1_start_s = 270.0;  // sensor 1 sees only the last 30 s of the 300 s leg
  std::mt19937_64 rng(10);
  const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
  const Result<TwoSensorEstimate> sut = FitScenario(sc, tracks);
  ASSERT_TRUE(sut.ok()) << ToString(sut.error().code);
  EXPECT_EQ(sut->status, EstimateStatus::kWeakGeometry);
  EXPECT_NE(std::string(sut->reason).find("overlap"), std::string::npos) << sut->reason;
  EXPECT_NEAR(sut->overlap_s, 30.0, 0.2);
  // No overlap at all: nothing to triangulate.
  sc.sensor1_start_s = 400.0;
  sc.sensor1_duration_s = 100.0;
  const TwoSensorTracks apart = MakeTwoSensorTracks(sc, rng);
  const Result<TwoSensorEstimate> none = FitScenario(sc, apart);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, ErrorCode::kTooFewSamples);
}

TEST(TwoSensorModelTest, MisAssociationFailsTheChiSquareTest) {
  TwoSensorScenario sc = TypicalScenario();
  TwoSensorLeg other = sc.leg;  // a second aircraft near the first, on a slightly different line
  other.start_enu_m = Eigen::Vector3d(-28000.0, 22000.0, 6500.0);
  other.velocity_enu_mps = Eigen::Vector3d(190.0, -15.0, 0.0);
  sc.leg_sensor1 = other;
  std::mt19937_64 rng(11);
  const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
  const Result<TwoSensorEstimate> sut = FitScenario(sc, tracks);
  ASSERT_TRUE(sut.ok()) << "seed 11 " << ToString(sut.error().code);
  EXPECT_EQ(sut->status, EstimateStatus::kNonPlanar) << "seed 11 " << sut->reason;
  EXPECT_GT(sut->chi2, 100.0 * sut->chi2_threshold);
  EXPECT_NE(std::string(sut->reason).find("mis-association"), std::string::npos);
}

TEST(TwoSensorModelTest, UnmodelledClockOffsetFailsAChiSquareTest) {
  // Crossing leg: the omnibus chi-square rejects the fit (the biases absorb only part of it).
  {
    TwoSensorScenario sc = CrossingLegScenario();
    sc.clock_offset_s = 0.5;
    std::mt19937_64 rng(12);
    const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
    const Result<TwoSensorEstimate> sut = FitScenario(sc, tracks);
    ASSERT_TRUE(sut.ok()) << ToString(sut.error().code);
    EXPECT_EQ(sut->status, EstimateStatus::kNonPlanar) << "seed 12 " << sut->reason;
    EXPECT_GT(sut->chi2, sut->chi2_threshold);
    EXPECT_GT(sut->clock_score_chi2, sut->clock_score_threshold);
  }
  // Leg parallel to the baseline: the offset acts almost like a scale change of the scene, so the
  // omnibus chi2 barely moves (~+30 on ~12000), yet S_beta_1 is pulled by several sigma. The
  // directed score test (chi-square(1)) sees it.
  for (unsigned seed : {12u, 21u, 22u}) {
    TwoSensorScenario sc = TypicalScenario();
    sc.clock_offset_s = 0.5;
    std::mt19937_64 rng(seed);
    const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
    const Result<TwoSensorEstimate> sut = FitScenario(sc, tracks);
    ASSERT_TRUE(sut.ok()) << ToString(sut.error().code);
    EXPECT_EQ(sut->status, EstimateStatus::kNonPlanar) << "seed " << seed << " " << sut->reason;
    EXPECT_GT(sut->clock_score_chi2, sut->clock_score_threshold) << "seed " << seed;
    EXPECT_NE(std::string(sut->reason).find("clock"), std::string::npos) << sut->reason;
    std::printf("seed %u: chi2 %.1f (threshold %.1f), clock score %.1f (threshold %.1f)\n", seed,
                sut->chi2, sut->chi2_threshold, sut->clock_score_chi2, sut->clock_score_threshold);
  }
}

// With one constant-velocity leg a clock offset d is a constant translation -v d of what sensor 1
// sees: its component along the baseline is nearly a scale change of the scene (harmless to the
// biases), its horizontal component across the baseline is the signature of a common azimuth
// rotation (docs/two_sensor.md). So estimating d costs little for a leg parallel to the baseline
// but inflates sigma(S_alpha) for a crossing leg: flagged weak, and still within 4 sigma.
TEST(TwoSensorModelTest, ClockOffsetOptionRecoversTheOffset) {
  for (const TwoSensorScenario& base : {TypicalScenario(), CrossingLegScenario()}) {
    const bool crossing = base.leg.velocity_enu_mps.y() != 0.0;
    TwoSensorScenario sc = base;
    sc.clock_offset_s = 0.5;
    const unsigned seed = 13;
    std::mt19937_64 rng(seed);
    const TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
    TwoSensorOptions options;
    options.estimate_clock_offset = true;
    const Result<TwoSensorEstimate> sut = FitScenario(sc, tracks, options);
    ASSERT_TRUE(sut.ok()) << ToString(sut.error().code);
    EXPECT_EQ(sut->status, crossing ? EstimateStatus::kWeakGeometry : EstimateStatus::kOk)
        << "seed " << seed << " " << sut->reason;
    ASSERT_TRUE(sut->clock_offset_estimated);
    std::printf("clock offset %.6f s +- %.6f s (true 0.5)\n", sut->clock_offset_s,
                sut->sigma_clock_offset_s);
    EXPECT_LT(std::abs(sut->clock_offset_s - 0.5), 4.0 * sut->sigma_clock_offset_s)
        << "seed " << seed;
    for (int i = 0; i < 4; ++i) {
      EXPECT_LT(std::abs(Biases(*sut)[i] - TrueBiases(sc)[i]), 4.0 * Sigmas(*sut)[i])
          << kBiasNames[i] << " seed " << seed;
    }
  }
}

TEST(TwoSensorInput, RejectsBadSamplesWithTheirIndex) {
  TwoSensorScenario sc = TypicalScenario();
  std::mt19937_64 rng(14);
  TwoSensorTracks tracks = MakeTwoSensorTracks(sc, rng);
  const int n0 = static_cast<int>(tracks.samples[0].size());
  {
    TwoSensorTracks bad = tracks;
    bad.samples[1][5].beta_rad = std::nan("");
    const Result<TwoSensorEstimate> sut = FitScenario(sc, bad);
    ASSERT_FALSE(sut.ok());
    EXPECT_EQ(sut.error().code, ErrorCode::kNonFinite);
    EXPECT_EQ(sut.error().sample_index, n0 + 5);
  }
  {
    TwoSensorTracks bad = tracks;
    bad.samples[0][7].t_ns = bad.samples[0][5].t_ns;
    const Result<TwoSensorEstimate> sut = FitScenario(sc, bad);
    ASSERT_FALSE(sut.ok());
    EXPECT_EQ(sut.error().code, ErrorCode::kTimeBackwards);
    EXPECT_EQ(sut.error().sample_index, 7);
  }
  {
    TwoSensorTracks bad = tracks;
    bad.samples[0][2].sigma_alpha_rad = 0.0;
    const Result<TwoSensorEstimate> sut = FitScenario(sc, bad);
    ASSERT_FALSE(sut.ok());
    EXPECT_EQ(sut.error().code, ErrorCode::kInvalidSigma);
  }
  {
    TwoSensorTracks bad = tracks;
    bad.samples[1].resize(2);
    const Result<TwoSensorEstimate> sut = FitScenario(sc, bad);
    ASSERT_FALSE(sut.ok());
    EXPECT_EQ(sut.error().code, ErrorCode::kTooFewSamples);
  }
  TwoSensorPlanInput in = PlanFor(sc);
  in.sigma_alpha_rad = 0.0;
  EXPECT_EQ(PlanTwoSensor(in).error().code, ErrorCode::kInvalidSigma);
}

}  // namespace
}  // namespace goniobias::core
