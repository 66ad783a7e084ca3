// The model of the two-sensor fit (core/include/goniobias/core/two_sensor.h): the parameter layout,
// the problem built from the two tracks, the residuals and normal equations of both sensors'
// angles, the triangulated start and the geometric diagnostics. Internal to two_sensor.cc (the
// driver: fit, covariance, status) and two_sensor_model.cc; the derivation is in
// docs/two_sensor.md.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdint>
#include <span>

#include "goniobias/core/geodesy.h"
#include "goniobias/core/result.h"
#include "goniobias/core/two_sensor.h"
#include "goniobias/core/types.h"

namespace goniobias::core::internal::two_sensor {

// 4 biases + 9 trajectory parameters (quadratic) + the clock offset.
inline constexpr int kMaxParams = 14;
using VecP = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxParams, 1>;
using MatP = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxParams, kMaxParams>;

// Parameter layout: biases first (their covariance is the top-left 4x4 block), then p0, w, q.
inline constexpr int kSBeta[2] = {0, 2};
inline constexpr int kSAlpha[2] = {1, 3};
inline constexpr int kP0 = 4, kW = 7, kQ = 10;

// Start points: a line needs 2; one more makes a single bad pair visible. Epochs: the fixed
// capacity of the start and parallax scratch.
inline constexpr int kMinStartPoints = 3;
inline constexpr int kMaxStartEpochs = 64;

// The estimation problem: both tracks in sensor 0's ENU working frame, parameters as above.
struct Problem {
  std::array<std::span<const Sample>, 2> samples;
  // Station positions in the working frame (sensor 0's ENU), and working frame -> each ENU.
  std::array<Eigen::Vector3d, 2> station_w;
  std::array<Eigen::Matrix3d, 2> w_to_enu;
  StationFrame frame0;
  std::int64_t t_ref_ns = 0;
  double t_half_s = 1.0;
  bool quadratic = false;
  int clock_index = -1;  // -1: the offset is fixed at fixed_clock_s
  double fixed_clock_s = 0.0;
  int n_params = 0;
};

// The clock offset at x: the parameter when estimated, else the fixed value.
double ClockOffsetS(const Problem& pr, const VecP& x);
// A sample's true time (sensor 0's clock) in seconds from t_ref: sensor 1's stamps run ahead by
// the clock offset.
double TrueTimeS(const Problem& pr, int sensor, std::int64_t t_ns, double clock_s);
// The target in the working frame at normalised time tau.
Eigen::Vector3d TrajectoryW(const Problem& pr, const VecP& x, double tau);

// Normal equations and chi2 of both sensors at a state (the Normal of levenberg_marquardt.h).
struct Normal {
  MatP h;  // J^T J
  VecP g;  // J^T r
  std::array<double, 2> chi2{0.0, 0.0};
  double cost = 0.0;  // chi2[0] + chi2[1], what the fit minimises
};

// Residuals and normal equations at x. Returns false when a line of sight has zero length (the
// trajectory passes through a station) or a residual is not finite. Never allocates.
bool Evaluate(const Problem& pr, const VecP& x, Normal* out);

// Checks both tracks (the errors of EstimateTwoSensor, sample indices counting sensor 0's first)
// and builds the problem: the working frame, t_ref and T_half, the parameter count.
Result<Problem> BuildProblem(const SensorTrack& s0, const SensorTrack& s1,
                             const TwoSensorOptions& options);

struct Span {
  double lo_s, hi_s;  // overlap in true time relative to t_ref
  double union_s;
};
// The sensors' common span and the union of their spans at the given clock offset.
Span Overlap(const Problem& pr, double clock_s);

// Start trajectory: triangulated points at `epochs` common instants, a least-squares line through
// them, written into *x. Returns the number of points used (the start is valid when >=
// kMinStartPoints). Precondition: epochs <= kMaxStartEpochs.
int StartTrajectory(const Problem& pr, const std::array<double, 2>& s_beta_start, int epochs,
                    VecP* x);

// Median angle between the two lines of sight at the trajectory over the overlap (`epochs`
// instants, at most kMaxStartEpochs).
double MedianParallaxRad(const Problem& pr, const VecP& x, int epochs);
// Angle of the baseline from sensor 0's vertical.
double BaselineTiltRad(const Problem& pr);

inline int ClampEpochs(int epochs) { return std::clamp(epochs, kMinStartPoints, kMaxStartEpochs); }

}  // namespace goniobias::core::internal::two_sensor
