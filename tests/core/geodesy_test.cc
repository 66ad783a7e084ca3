#include "goniobias/core/geodesy.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "goniobias/core/types.h"

namespace goniobias::core {
namespace {

constexpr double kMicrometre = 1e-6;

TEST(GeodeticToEcef, MatchesKnownPointsOnTheEllipsoid) {
  const Eigen::Vector3d origin = GeodeticToEcef({0.0, 0.0, 0.0});
  EXPECT_NEAR(origin.x(), 6378137.0, kMicrometre);
  EXPECT_NEAR(origin.y(), 0.0, kMicrometre);
  EXPECT_NEAR(origin.z(), 0.0, kMicrometre);
  // The semi-minor axis b = a (1 - f) = 6356752.314245 m (NIMA TR8350.2 table 3.3).
  const Eigen::Vector3d pole = GeodeticToEcef({90.0, 0.0, 0.0});
  EXPECT_NEAR(pole.x(), 0.0, kMicrometre);
  EXPECT_NEAR(pole.y(), 0.0, kMicrometre);
  EXPECT_NEAR(pole.z(), 6356752.314245, kMicrometre);
  const Eigen::Vector3d east = GeodeticToEcef({0.0, 90.0, 100.0});
  EXPECT_NEAR(east.x(), 0.0, kMicrometre);
  EXPECT_NEAR(east.y(), 6378237.0, kMicrometre);
  const Eigen::Vector3d south = GeodeticToEcef({-90.0, 0.0, 1000.0});
  EXPECT_NEAR(south.z(), -6357752.314245, kMicrometre);
}

TEST(EcefToGeodetic, RoundTripsToAMicrometreEverywhere) {
  const unsigned seed = 3;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 2000; ++trial) {
    GeodeticPosition p{-90.0 + 180.0 * u(rng), -180.0 + 360.0 * u(rng),
                       -500.0 + 40'000'000.0 * u(rng) * u(rng) * u(rng)};
    if (trial < 4) p.lat_deg = (trial % 2 ? 1.0 : -1.0) * (90.0 - 1e-9 * trial);  // at the poles
    const Eigen::Vector3d ecef = GeodeticToEcef(p);
    const GeodeticPosition back = EcefToGeodetic(ecef);
    EXPECT_LT((GeodeticToEcef(back) - ecef).norm(), kMicrometre)
        << "seed " << seed << " trial " << trial;
    EXPECT_NEAR(back.height_m, p.height_m, kMicrometre) << "seed " << seed << " trial " << trial;
    EXPECT_NEAR(back.lat_deg, p.lat_deg, 1e-11) << "seed " << seed << " trial " << trial;
    if (std::abs(p.lat_deg) < 89.9) {
      EXPECT_NEAR(NormalizeAlphaRad((back.lon_deg - p.lon_deg) * kDegToRad), 0.0, 1e-13)
          << "seed " << seed << " trial " << trial;
    }
  }
}

TEST(EnuFrame, IsOrthonormalRightHandedWithUpAlongTheEllipsoidNormal) {
  const GeodeticPosition p{45.0, 7.0, 300.0};
  const Eigen::Matrix3d r = EnuToEcefRotation(p.lat_deg, p.lon_deg);
  EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-15);
  // Up is the direction in which a height change moves the point.
  const Eigen::Vector3d dh =
      GeodeticToEcef({p.lat_deg, p.lon_deg, p.height_m + 1.0}) - GeodeticToEcef(p);
  EXPECT_LT((dh - r.col(2)).norm(), 1e-9);
  // North is the direction of increasing latitude, east of increasing longitude.
  const Eigen::Vector3d dn =
      GeodeticToEcef({p.lat_deg + 1e-6, p.lon_deg, p.height_m}) - GeodeticToEcef(p);
  EXPECT_GT(dn.normalized().dot(r.col(1)), 1.0 - 1e-12);
  const Eigen::Vector3d de =
      GeodeticToEcef({p.lat_deg, p.lon_deg + 1e-6, p.height_m}) - GeodeticToEcef(p);
  EXPECT_GT(de.normalized().dot(r.col(0)), 1.0 - 1e-12);
}

TEST(AzEl, AzimuthIsClockwiseFromNorthAndElevationFromTheHorizon) {
  EXPECT_NEAR(AzElFromEnu({0.0, 1.0, 0.0}).az_rad, 0.0, 1e-15);
  EXPECT_NEAR(AzElFromEnu({1.0, 0.0, 0.0}).az_rad, kPi / 2.0, 1e-15);
  EXPECT_NEAR(AzElFromEnu({-1.0, 0.0, 0.0}).az_rad, -kPi / 2.0, 1e-15);
  EXPECT_NEAR(AzElFromEnu({0.0, 1.0, 1.0}).el_rad, kPi / 4.0, 1e-15);
  // Straight up at (0, 0) is +x in ECEF.
  const StationFrame s = MakeStationFrame({0.0, 0.0, 0.0});
  EXPECT_LT((RayEcef(s, 0.3, kPi / 2.0) - Eigen::Vector3d(1.0, 0.0, 0.0)).norm(), 1e-15);
}

TEST(AzEl, RayAndPointRoundTrip) {
  const unsigned seed = 8;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 500; ++trial) {
    const StationFrame s =
        MakeStationFrame({-80.0 + 160.0 * u(rng), 360.0 * u(rng), 1000.0 * u(rng)});
    const double az = -kPi + 2.0 * kPi * u(rng), el = -1.4 + 2.8 * u(rng);
    const double range_m = 100.0 + 1e6 * u(rng);
    const AzEl back = AzElOfPoint(s, s.ecef_m + range_m * RayEcef(s, az, el));
    EXPECT_NEAR(NormalizeAlphaRad(back.az_rad - az), 0.0, 1e-12) << "seed " << seed << " " << trial;
    EXPECT_NEAR(back.el_rad, el, 1e-12) << "seed " << seed << " trial " << trial;
  }
}

TEST(Verticals, DifferByAbout260ArcsecOver8Km) {
  // Along a parallel the normals turn by the arc over the prime-vertical radius N; along a
  // meridian by the arc over the meridian radius M (both exact to first order in the arc).
  const double lat = 45.0 * kDegToRad;
  const double w2 = 1.0 - kWgs84EccentricitySq * std::sin(lat) * std::sin(lat);
  const double n_m = kWgs84SemiMajorM / std::sqrt(w2);
  const double m_m = kWgs84SemiMajorM * (1.0 - kWgs84EccentricitySq) / (w2 * std::sqrt(w2));
  const double dlon_deg = 8000.0 / (n_m * std::cos(lat)) * kRadToDeg;
  const double east_rad = AngleBetweenVerticalsRad({45.0, 7.0, 0.0}, {45.0, 7.0 + dlon_deg, 0.0});
  EXPECT_NEAR(east_rad * kRadToArcsec, 8000.0 / n_m * kRadToArcsec, 1e-3);
  EXPECT_NEAR(east_rad * kRadToArcsec, 258.3, 0.1);
  const double dlat_deg = 8000.0 / m_m * kRadToDeg;
  const double north_rad =
      AngleBetweenVerticalsRad({45.0 - dlat_deg / 2, 7.0, 0.0}, {45.0 + dlat_deg / 2, 7.0, 0.0});
  EXPECT_NEAR(north_rad * kRadToArcsec, 8000.0 / m_m * kRadToArcsec, 1e-3);
  EXPECT_GT(north_rad * kRadToArcsec, 255.0);
  EXPECT_LT(north_rad * kRadToArcsec, 265.0);
  // The same tower: identical verticals.
  EXPECT_EQ(AngleBetweenVerticalsRad({45.0, 7.0, 0.0}, {45.0, 7.0, 500.0}), 0.0);
}

}  // namespace
}  // namespace goniobias::core
