// Station geometry on the WGS-84 ellipsoid: geodetic <-> Earth-centred Earth-fixed (ECEF)
// coordinates, each station's local east-north-up (ENU) frame and the ray of an (azimuth,
// elevation) measurement. Exact ellipsoidal formulas, no flat-Earth shortcut: over an 8 km
// baseline the two local verticals differ by ~260 arcsec, fifty times a 5 arcsec sensor's noise.
//
// Conventions:
//   - geodetic latitude (angle of the ellipsoid normal to the equator) and longitude in degrees,
//     as surveyed positions are written; height above the ellipsoid in metres;
//   - ECEF (WGS-84): x to (lat 0, lon 0), z to the north pole, metres;
//   - ENU at a station: east, north, up = the ellipsoid normal (geodetic vertical);
//   - azimuth clockwise from north towards east, elevation from the local horizon, radians:
//     d_enu = (cos el sin az, cos el cos az, sin el).
// Formulas: NIMA TR8350.2 (WGS-84 constants, eq. 4-14 geodetic -> ECEF); the inverse is Bowring's
// iteration (Bowring 1976, Survey Review 23(181)), converged to well below a micrometre.
#pragma once

#include <Eigen/Core>

namespace goniobias::core {

// WGS-84 defining constants (NIMA TR8350.2 table 3.1) and the derived first eccentricity squared.
inline constexpr double kWgs84SemiMajorM = 6378137.0;
inline constexpr double kWgs84Flattening = 1.0 / 298.257223563;
inline constexpr double kWgs84EccentricitySq = kWgs84Flattening * (2.0 - kWgs84Flattening);

struct GeodeticPosition {
  double lat_deg = 0.0;   // geodetic latitude, [-90, 90]
  double lon_deg = 0.0;   // longitude, east positive
  double height_m = 0.0;  // above the ellipsoid
};

// Geodetic -> ECEF. Exact. Never allocates.
Eigen::Vector3d GeodeticToEcef(const GeodeticPosition& position);

// ECEF -> geodetic (Bowring's iteration; longitude in (-180, 180]). Round trip < 1e-6 m and
// < 1e-11 deg in latitude from 500 m below the ellipsoid to 40 000 km above it (tested); not for
// points near the Earth's centre. Never allocates.
GeodeticPosition EcefToGeodetic(const Eigen::Vector3d& ecef_m);

// Rotation whose columns are the station's east, north and up unit vectors in ECEF: ecef = R enu.
Eigen::Matrix3d EnuToEcefRotation(double lat_deg, double lon_deg);

// A station: its ECEF position and ENU frame, computed once.
struct StationFrame {
  Eigen::Vector3d ecef_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d enu_to_ecef = Eigen::Matrix3d::Identity();  // columns: east, north, up
};
StationFrame MakeStationFrame(const GeodeticPosition& position);

struct AzEl {
  double az_rad = 0.0;  // clockwise from north, (-pi, pi]
  double el_rad = 0.0;  // from the local horizon, [-pi/2, pi/2]
};

// Unit ray of (az, el) in the station's ENU frame, and in ECEF.
Eigen::Vector3d RayEnu(double az_rad, double el_rad);
Eigen::Vector3d RayEcef(const StationFrame& station, double az_rad, double el_rad);

// Direction of a vector given in ENU components (need not be unit; must not be zero).
AzEl AzElFromEnu(const Eigen::Vector3d& v_enu);
// Azimuth and elevation of an ECEF point seen from the station.
AzEl AzElOfPoint(const StationFrame& station, const Eigen::Vector3d& target_ecef_m);

// Angle between the geodetic verticals (up vectors) of two stations.
double AngleBetweenVerticalsRad(const GeodeticPosition& a, const GeodeticPosition& b);

}  // namespace goniobias::core
