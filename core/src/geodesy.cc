// WGS-84 station geometry; the formulas and conventions are in geodesy.h.
#include "goniobias/core/geodesy.h"

#include <Eigen/Geometry>
#include <cmath>

#include "goniobias/core/types.h"

namespace goniobias::core {
namespace {

// Bowring's iteration converges cubically from the spherical start; 5 rounds leave < 1e-9 m
// anywhere above 1 km from the centre. More would only repeat the same digits.
constexpr int kBowringIterations = 5;

}  // namespace

Eigen::Vector3d GeodeticToEcef(const GeodeticPosition& position) {
  const double lat = position.lat_deg * kDegToRad, lon = position.lon_deg * kDegToRad;
  const double sl = std::sin(lat), cl = std::cos(lat);
  // Prime-vertical radius of curvature.
  const double n_m = kWgs84SemiMajorM / std::sqrt(1.0 - kWgs84EccentricitySq * sl * sl);
  const double h = position.height_m;
  return {(n_m + h) * cl * std::cos(lon), (n_m + h) * cl * std::sin(lon),
          (n_m * (1.0 - kWgs84EccentricitySq) + h) * sl};
}

GeodeticPosition EcefToGeodetic(const Eigen::Vector3d& ecef_m) {
  const double a = kWgs84SemiMajorM;
  const double b = a * (1.0 - kWgs84Flattening);
  const double e2 = kWgs84EccentricitySq;
  const double ep2 = e2 / (1.0 - e2);  // second eccentricity squared
  const double p = std::hypot(ecef_m.x(), ecef_m.y());
  const double z = ecef_m.z();
  GeodeticPosition out;
  out.lon_deg = std::atan2(ecef_m.y(), ecef_m.x()) * kRadToDeg;
  // Bowring: parametric latitude u from tan u = (b/a) tan lat, lat from the evolute point.
  double lat = std::atan2(z, p * (1.0 - e2));
  for (int i = 0; i < kBowringIterations; ++i) {
    const double u = std::atan2(b * std::sin(lat), a * std::cos(lat));
    const double su = std::sin(u), cu = std::cos(u);
    lat = std::atan2(z + ep2 * b * su * su * su, p - e2 * a * cu * cu * cu);
  }
  const double sl = std::sin(lat), cl = std::cos(lat);
  const double n_m = a / std::sqrt(1.0 - e2 * sl * sl);
  // Height along the normal; the two forms are each well conditioned away from pole / equator.
  out.height_m = std::abs(cl) > 0.5 ? p / cl - n_m : z / sl - n_m * (1.0 - e2);
  out.lat_deg = lat * kRadToDeg;
  return out;
}

Eigen::Matrix3d EnuToEcefRotation(double lat_deg, double lon_deg) {
  const double lat = lat_deg * kDegToRad, lon = lon_deg * kDegToRad;
  const double sl = std::sin(lat), cl = std::cos(lat);
  const double so = std::sin(lon), co = std::cos(lon);
  Eigen::Matrix3d r;
  r.col(0) << -so, co, 0.0;            // east
  r.col(1) << -sl * co, -sl * so, cl;  // north
  r.col(2) << cl * co, cl * so, sl;    // up: the ellipsoid normal
  return r;
}

StationFrame MakeStationFrame(const GeodeticPosition& position) {
  StationFrame s;
  s.ecef_m = GeodeticToEcef(position);
  s.enu_to_ecef = EnuToEcefRotation(position.lat_deg, position.lon_deg);
  return s;
}

Eigen::Vector3d RayEnu(double az_rad, double el_rad) {
  const double ce = std::cos(el_rad);
  return {ce * std::sin(az_rad), ce * std::cos(az_rad), std::sin(el_rad)};
}

Eigen::Vector3d RayEcef(const StationFrame& station, double az_rad, double el_rad) {
  return station.enu_to_ecef * RayEnu(az_rad, el_rad);
}

AzEl AzElFromEnu(const Eigen::Vector3d& v_enu) {
  return {std::atan2(v_enu.x(), v_enu.y()),
          std::atan2(v_enu.z(), std::hypot(v_enu.x(), v_enu.y()))};
}

AzEl AzElOfPoint(const StationFrame& station, const Eigen::Vector3d& target_ecef_m) {
  const Eigen::Vector3d v_enu = station.enu_to_ecef.transpose() * (target_ecef_m - station.ecef_m);
  return AzElFromEnu(v_enu);
}

double AngleBetweenVerticalsRad(const GeodeticPosition& a, const GeodeticPosition& b) {
  const Eigen::Vector3d ua = EnuToEcefRotation(a.lat_deg, a.lon_deg).col(2);
  const Eigen::Vector3d ub = EnuToEcefRotation(b.lat_deg, b.lon_deg).col(2);
  return std::atan2(ua.cross(ub).norm(), ua.dot(ub));
}

}  // namespace goniobias::core
