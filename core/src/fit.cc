// Likelihood fit of (S_beta, plane) and the drifting-plane model; the math is in fit.h.
#include "goniobias/core/fit.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "goniobias/core/synthetic.h"
#include "internal/expects.h"
#include "internal/fit.h"
#include "internal/levenberg_marquardt.h"

namespace goniobias::core {

using internal::LmOptions;
using internal::LmOutcome;
using internal::MinimiseLevenbergMarquardt;
using internal::TangentBasis;

namespace {

using Row = FitWorkspace::Row;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec5 = Eigen::Matrix<double, 5, 1>;
using Mat5 = Eigen::Matrix<double, 5, 5>;

// Information of S relative to what the plane parameters leave of it: [(J^T J)^-1]_SS (J^T J)_SS
// = 1 / (1 - R^2). Above this S is unobservable (its signature is a combination of the plane's).
constexpr double kMaxVarianceInflation = 1e12;
// Information of S below this fraction of the largest diagonal term: S has no signature at all (a
// plane containing the pole axis makes dr/dS vanish identically, ~1e-16 from rounding).
constexpr double kMinRelativeInformation = 1e-20;
// Iterations of the drifting-plane fit (see FitDriftingPlane).
constexpr int kMaxDriftIterations = 12;
// Rounds of residual rejection (each drops samples and refits from the current solution).
constexpr int kMaxRejectionRounds = 3;

Row MakeRow(const Sample& s, double tau) {
  Row w;
  const double cb = std::cos(s.beta_rad), sb = std::sin(s.beta_rad);
  const double ca = std::cos(s.alpha_rad), sa = std::sin(s.alpha_rad);
  w.u[0] = cb * ca;
  w.u[1] = cb * sa;
  w.u[2] = sb;
  w.ub[0] = -sb * ca;
  w.ub[1] = -sb * sa;
  w.ub[2] = cb;
  w.ea[0] = -sa;
  w.ea[1] = ca;
  w.cb = cb;
  w.sb = sb;
  w.var_b = s.sigma_beta_rad * s.sigma_beta_rad;
  w.var_a = s.sigma_alpha_rad * s.sigma_alpha_rad;
  w.tau = tau;
  w.weight = 1.0;
  return w;
}

// Corrected geometry of one sample at bias S (cs = cos S, ss = sin S): u(b - S) is u(b) rotated
// by -S along the meridian, so no trig is evaluated here.
struct Corrected {
  Vec3 u, ub;
  double cb, sb;  // cos, sin of beta_hat - S
};
inline Corrected Correct(const Row& w, double cs, double ss) {
  Corrected c;
  c.u = Vec3(cs * w.u[0] - ss * w.ub[0], cs * w.u[1] - ss * w.ub[1], cs * w.u[2] - ss * w.ub[2]);
  c.ub = Vec3(cs * w.ub[0] + ss * w.u[0], cs * w.ub[1] + ss * w.u[1], cs * w.ub[2] + ss * w.u[2]);
  c.cb = cs * w.cb + ss * w.sb;
  c.sb = w.sb * cs - w.cb * ss;
  return c;
}

// Residual r = g / w and its exact derivatives with respect to S and to the normal moving along
// d1, d2 (dn/dc_k). Derivation: beta = beta_hat - S so d/dS = -d/dbeta; u_bb = -u;
// u_alpha = cos(b) (ea, 0), u_alpha_beta = -sin(b) (ea, 0); dr = (dg - r dw) / w,
// dw = (var_b g_b dg_b + var_a g_a dg_a) / w.
struct Residual {
  double r = 0.0;
  double dr_ds = 0.0;
  double dr_dc[2] = {0.0, 0.0};
};
inline Residual Evaluate(const Row& w, const Corrected& c, const Vec3& n, const Vec3& d1,
                         const Vec3& d2) {
  const double g = n.dot(c.u);
  const double gb = n.dot(c.ub);
  const double ne = n[0] * w.ea[0] + n[1] * w.ea[1];
  const double ga = c.cb * ne;
  const double ww = std::sqrt(w.var_b * gb * gb + w.var_a * ga * ga);
  Residual out;
  out.r = g / ww;
  {  // S
    const double dg = -gb, dgb = g, dga = c.sb * ne;
    const double dw = (w.var_b * gb * dgb + w.var_a * ga * dga) / ww;
    out.dr_ds = (dg - out.r * dw) / ww;
  }
  const Vec3* d[2] = {&d1, &d2};
  for (int k = 0; k < 2; ++k) {
    const double dg = d[k]->dot(c.u);
    const double dgb = d[k]->dot(c.ub);
    const double dga = c.cb * ((*d[k])[0] * w.ea[0] + (*d[k])[1] * w.ea[1]);
    const double dw = (w.var_b * gb * dgb + w.var_a * ga * dga) / ww;
    out.dr_dc[k] = (dg - out.r * dw) / ww;
  }
  return out;
}

double Loss(double r, const FitOptions& o) {
  if (o.loss == FitLoss::kHuber && std::abs(r) > o.huber_k)
    return o.huber_k * (2.0 * std::abs(r) - o.huber_k);
  return r * r;
}
double IrlsWeight(double r, const FitOptions& o) {
  if (o.loss == FitLoss::kHuber && std::abs(r) > o.huber_k) return o.huber_k / std::abs(r);
  return 1.0;
}

// Angle between two unit-ish vectors, accurate at every size.
double Angle(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

// Angular momentum direction of the track (first -> middle -> last). Precondition: rows not empty.
Vec3 MotionAxis(std::span<const Row> rows) {
  GONIOBIAS_EXPECTS(!rows.empty());
  const std::size_t n = rows.size();
  const Vec3 a(rows[0].u[0], rows[0].u[1], rows[0].u[2]);
  const Vec3 m(rows[n / 2].u[0], rows[n / 2].u[1], rows[n / 2].u[2]);
  const Vec3 b(rows[n - 1].u[0], rows[n - 1].u[1], rows[n - 1].u[2]);
  return a.cross(m) + m.cross(b);
}

struct PlanarState {
  double s = 0.0;
  Vec3 n = Vec3::Zero();
};
struct PlanarAccum {
  Mat3 h = Mat3::Zero();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  double cost = 0.0;
  double chi2 = 0.0;
  int n_used = 0;
};

PlanarAccum AccumulatePlanar(std::span<const Row> rows, const PlanarState& st,
                             const FitOptions& o) {
  Vec3 t1, t2;
  TangentBasis(st.n, &t1, &t2);
  const double cs = std::cos(st.s), ss = std::sin(st.s);
  PlanarAccum acc;
  for (const Row& w : rows) {
    if (w.weight == 0.0) continue;
    const Residual res = Evaluate(w, Correct(w, cs, ss), st.n, t1, t2);
    const Eigen::Vector3d j(res.dr_ds, res.dr_dc[0], res.dr_dc[1]);
    const double irls = IrlsWeight(res.r, o);
    acc.h.noalias() += irls * j * j.transpose();
    acc.g.noalias() += irls * res.r * j;
    acc.cost += Loss(res.r, o);
    acc.chi2 += res.r * res.r;
    ++acc.n_used;
  }
  return acc;
}

PlanarState StepPlanar(const PlanarState& st, const Eigen::Vector3d& delta) {
  Vec3 t1, t2;
  TangentBasis(st.n, &t1, &t2);
  PlanarState out;
  out.s = st.s + delta[0];
  out.n = (st.n + delta[1] * t1 + delta[2] * t2).normalized();
  return out;
}

LmOptions LmOptionsOf(const FitOptions& o) {
  return LmOptions{o.max_iterations, o.min_chi2_decrement};
}

LmOutcome RunPlanar(std::span<const Row> rows, const FitOptions& o, PlanarState* st,
                    PlanarAccum* acc, int* iterations) {
  return MinimiseLevenbergMarquardt(
      LmOptionsOf(o),
      [&](const PlanarState& x, PlanarAccum* at) {
        *at = AccumulatePlanar(rows, x, o);
        return true;
      },
      StepPlanar, [&](const PlanarState& x) { return std::abs(x.s) <= o.max_abs_bias_rad; }, st,
      acc, iterations);
}

}  // namespace

// Built from the coordinate axis least aligned with n, so never degenerate.
void internal::TangentBasis(const Eigen::Vector3d& n, Eigen::Vector3d* t1, Eigen::Vector3d* t2) {
  GONIOBIAS_EXPECTS(t1 != nullptr && t2 != nullptr);
  Eigen::Index i = 0;
  n.cwiseAbs().minCoeff(&i);
  const Vec3 axis = Vec3::Unit(i);
  *t1 = axis.cross(n).normalized();
  *t2 = n.cross(*t1);
}

internal::SampsonResidual internal::EvaluateSampsonResidual(const Sample& sample, double s_beta_rad,
                                                            const Eigen::Vector3d& normal) {
  GONIOBIAS_EXPECTS(sample.sigma_beta_rad > 0.0 && sample.sigma_alpha_rad > 0.0);
  const Vec3 n = normal.normalized();
  Vec3 t1, t2;
  TangentBasis(n, &t1, &t2);
  const Row w = MakeRow(sample, 0.0);
  const Residual res =
      Evaluate(w, Correct(w, std::cos(s_beta_rad), std::sin(s_beta_rad)), n, t1, t2);
  SampsonResidual out;
  out.r = res.r;
  out.gradient = Eigen::Vector3d(res.dr_ds, res.dr_dc[0], res.dr_dc[1]);
  return out;
}

void FitWorkspace::Prepare(std::span<const Sample> samples) {
  rows.resize(samples.size());
  if (samples.empty()) return;
  const double t0 = static_cast<double>(samples.front().t_ns);
  const double t1 = static_cast<double>(samples.back().t_ns);
  const bool by_time = t1 > t0;
  const double n_minus_1 = std::max<double>(1.0, static_cast<double>(samples.size() - 1));
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double f = by_time ? (static_cast<double>(samples[i].t_ns) - t0) / (t1 - t0)
                             : static_cast<double>(i) / n_minus_1;
    rows[i] = MakeRow(samples[i], 2.0 * f - 1.0);
  }
}

Eigen::Vector3d PlaneNormalFromAngles(double inclination_rad, double node_rad) {
  const double st = std::sin(inclination_rad);
  return {st * std::sin(node_rad), st * std::cos(node_rad), -std::cos(inclination_rad)};
}

void PlaneAnglesFromNormal(const Eigen::Vector3d& normal, double* inclination_rad,
                           double* node_rad) {
  GONIOBIAS_EXPECTS(inclination_rad != nullptr && node_rad != nullptr);
  const Vec3 n = normal.normalized();
  *inclination_rad = std::atan2(std::hypot(n[0], n[1]), -n[2]);
  *node_rad = std::atan2(n[0], n[1]);
}

Eigen::Vector3d AlgebraicPlaneNormal(std::span<const Sample> samples, double s_beta_rad) {
  Mat3 scatter = Mat3::Zero();
  Vec3 first = Vec3::Zero(), mid = Vec3::Zero(), last = Vec3::Zero();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double b = samples[i].beta_rad - s_beta_rad, a = samples[i].alpha_rad;
    const Vec3 u(std::cos(b) * std::cos(a), std::cos(b) * std::sin(a), std::sin(b));
    scatter.noalias() += u * u.transpose();
    if (i == 0) first = u;
    if (i == samples.size() / 2) mid = u;
    if (i + 1 == samples.size()) last = u;
  }
  Eigen::SelfAdjointEigenSolver<Mat3> eig;
  eig.computeDirect(scatter);
  Vec3 n = eig.eigenvectors().col(0);
  if (n.dot(first.cross(mid) + mid.cross(last)) < 0.0) n = -n;
  return n;
}

Result<PlaneFit> FitPlane(std::span<const Sample> samples, double s_start_rad,
                          const Eigen::Vector3d& normal_start, const FitOptions& options,
                          FitWorkspace& ws) {
  GONIOBIAS_EXPECTS(internal::IsTimeOrdered(samples));
  GONIOBIAS_EXPECTS(internal::AreValidWithResolvedSigmas(samples));
  if (samples.size() < 4) return Error{ErrorCode::kTooFewSamples, -1};
  ws.Prepare(samples);
  const std::span<const Row> rows(ws.rows);
  PlanarState st{s_start_rad, normal_start.normalized()};
  PlanarAccum acc;
  PlaneFit out;
  const int max_drop =
      static_cast<int>(options.max_outlier_fraction * static_cast<double>(samples.size()));
  const PlanarState start = st;
  if (RunPlanar(rows, options, &st, &acc, &out.iterations) != LmOutcome::kConverged)
    return Error{ErrorCode::kFitDiverged, -1};
  // Residual rejection. Gross outliers pull a least-squares solution until good samples look bad
  // too, so the suspects are judged against a Huber solution (started where this fit started),
  // dropped within the cap, and the fit is redone on the rest. Clean windows skip all of this.
  const auto count_beyond = [&](const PlanarState& at, bool mark) {
    Vec3 t1, t2;
    TangentBasis(at.n, &t1, &t2);
    const double cs = std::cos(at.s), ss = std::sin(at.s);
    int count = 0;
    for (Row& w : ws.rows) {
      if (w.weight == 0.0) continue;
      if (std::abs(Evaluate(w, Correct(w, cs, ss), at.n, t1, t2).r) > options.outlier_threshold) {
        ++count;
        if (mark) w.weight = 0.0;
      }
    }
    return count;
  };
  if (options.outlier_threshold > 0.0 && options.loss == FitLoss::kSquared) {
    for (int round = 0; round < kMaxRejectionRounds; ++round) {
      if (count_beyond(st, false) == 0) break;
      FitOptions huber = options;
      huber.loss = FitLoss::kHuber;
      PlanarState robust = round == 0 ? start : st;
      PlanarAccum robust_acc;
      if (RunPlanar(rows, huber, &robust, &robust_acc, &out.iterations) != LmOutcome::kConverged)
        break;
      const int beyond = count_beyond(robust, false);
      if (beyond == 0 || out.n_outliers + beyond > max_drop) break;
      out.n_outliers += count_beyond(robust, true);
      st = robust;
      if (RunPlanar(rows, options, &st, &acc, &out.iterations) != LmOutcome::kConverged)
        return Error{ErrorCode::kFitDiverged, -1};
    }
  }
  if (acc.n_used < 4) return Error{ErrorCode::kTooFewSamples, -1};
  // Orient along the motion; the accumulation (and with it the tangent basis of the covariance)
  // is redone at the flipped normal so that (theta, mu) below use the same basis.
  if (st.n.dot(MotionAxis(rows)) < 0.0) {
    st.n = -st.n;
    acc = AccumulatePlanar(rows, st, options);
  }
  // Covariance: the inverse Fisher information at the solution (undamped). For the Huber loss, the
  // M-estimator sandwich A^-1 B A^-1 with A = sum over |r| <= k of j j^T, B = sum psi(r)^2 j j^T
  // (Huber 1981, ch. 6): on Gaussian data it is the 5 % larger variance of a k = 1.345 estimator.
  const Eigen::LDLT<Mat3> ldlt(acc.h);
  Mat3 cov = ldlt.solve(Mat3::Identity());
  if (options.loss == FitLoss::kHuber && ldlt.info() == Eigen::Success) {
    Vec3 t1h, t2h;
    TangentBasis(st.n, &t1h, &t2h);
    const double cs = std::cos(st.s), ss = std::sin(st.s);
    Mat3 a = Mat3::Zero(), b = Mat3::Zero();
    for (const Row& w : rows) {
      if (w.weight == 0.0) continue;
      const Residual res = Evaluate(w, Correct(w, cs, ss), st.n, t1h, t2h);
      const Eigen::Vector3d j(res.dr_ds, res.dr_dc[0], res.dr_dc[1]);
      const bool inside = std::abs(res.r) <= options.huber_k;
      const double psi = inside ? res.r : std::copysign(options.huber_k, res.r);
      if (inside) a.noalias() += j * j.transpose();
      b.noalias() += (psi * psi) * j * j.transpose();
    }
    const Eigen::LDLT<Mat3> a_ldlt(a);
    const Mat3 a_inv = a_ldlt.solve(Mat3::Identity());
    const Mat3 sandwich = a_inv * b * a_inv;
    if (a_ldlt.info() == Eigen::Success && sandwich.allFinite()) cov = sandwich;
  }
  if (ldlt.info() != Eigen::Success || !cov.allFinite() || !(cov(0, 0) > 0.0) ||
      cov(0, 0) * acc.h(0, 0) > kMaxVarianceInflation ||
      acc.h(0, 0) < kMinRelativeInformation * acc.h.diagonal().maxCoeff()) {
    return Error{ErrorCode::kDegenerateGeometry, -1};
  }
  out.s_beta_rad = st.s;
  out.sigma_s_beta_rad = std::sqrt(cov(0, 0));
  out.normal = st.n;
  PlaneAnglesFromNormal(st.n, &out.inclination_rad, &out.node_rad);
  // (theta, mu) sensitivities to the tangent steps: dtheta = dn_z / sin(theta) (n_z = -cos theta),
  // dmu = (n_y dn_x - n_x dn_y) / (n_x^2 + n_y^2).
  Vec3 t1, t2;
  TangentBasis(st.n, &t1, &t2);
  const double rho2 = st.n[0] * st.n[0] + st.n[1] * st.n[1];
  const double rho = std::sqrt(rho2);
  const Eigen::Vector3d j_theta(0.0, t1[2] / rho, t2[2] / rho);
  const Eigen::Vector3d j_mu(0.0, (st.n[1] * t1[0] - st.n[0] * t1[1]) / rho2,
                             (st.n[1] * t2[0] - st.n[0] * t2[1]) / rho2);
  out.sigma_inclination_rad = std::sqrt(j_theta.dot(cov * j_theta));
  out.sigma_node_rad = std::sqrt(j_mu.dot(cov * j_mu));
  const Eigen::Vector3d e_s(1.0, 0.0, 0.0);
  out.corr_s_inclination =
      e_s.dot(cov * j_theta) / (out.sigma_s_beta_rad * out.sigma_inclination_rad);
  out.chi2 = acc.chi2;
  out.n_used = acc.n_used;
  out.dof = acc.n_used - 3;
  {  // arc of the corrected directions projected on the fitted plane
    const double cs = std::cos(st.s), ss = std::sin(st.s);
    const auto on_plane = [&](const Row& w) {
      const Vec3 u = Correct(w, cs, ss).u;
      return Vec3(u - st.n * st.n.dot(u));
    };
    const Vec3 a = on_plane(rows.front()), m = on_plane(rows[rows.size() / 2]),
               b = on_plane(rows.back());
    out.arc_rad = Angle(a, m) + Angle(m, b);
  }
  return out;
}

Result<DriftFit> FitDriftingPlane(std::span<const Sample> samples, const PlaneFit& planar,
                                  const FitOptions& options, FitWorkspace& ws, DriftFitMode mode) {
  if (ws.rows.size() != samples.size()) ws.Prepare(samples);
  if (planar.n_used < 6) return Error{ErrorCode::kTooFewSamples, -1};
  const Vec3 np = planar.normal;
  Vec3 t1, t2;
  TangentBasis(np, &t1, &t2);
  // Parameters x = (S, a1, a2, b1, b2); normal at tau: normalise(np + (a + b tau) . t).
  struct Acc {
    Mat5 h = Mat5::Zero();
    Vec5 g = Vec5::Zero();
    double cost = 0.0, chi2 = 0.0;
  };
  const auto accumulate = [&](const Vec5& x) {
    Acc acc;
    const double cs = std::cos(x[0]), ss = std::sin(x[0]);
    for (const Row& w : ws.rows) {
      if (w.weight == 0.0) continue;
      const Vec3 m = np + (x[1] + x[3] * w.tau) * t1 + (x[2] + x[4] * w.tau) * t2;
      const double inv_norm = 1.0 / m.norm();
      const Vec3 n = m * inv_norm;
      const Vec3 d1 = (t1 - n * n.dot(t1)) * inv_norm;
      const Vec3 d2 = (t2 - n * n.dot(t2)) * inv_norm;
      const Residual res = Evaluate(w, Correct(w, cs, ss), n, d1, d2);
      Vec5 j;
      j << res.dr_ds, res.dr_dc[0], res.dr_dc[1], res.dr_dc[0] * w.tau, res.dr_dc[1] * w.tau;
      const double irls = IrlsWeight(res.r, options);
      acc.h.noalias() += irls * j * j.transpose();
      acc.g.noalias() += irls * res.r * j;
      acc.cost += Loss(res.r, options);
      acc.chi2 += res.r * res.r;
    }
    return acc;
  };
  Vec5 x = Vec5::Zero();
  x[0] = planar.s_beta_rad;
  Acc acc = accumulate(x);
  DriftFit out;
  {
    const Eigen::Matrix<double, 3, 2> k =
        -acc.h.topLeftCorner<3, 3>().ldlt().solve(acc.h.topRightCorner<3, 2>());
    out.ds_db = k.row(0).transpose();
    // Rao score statistic at the planar solution: g^T H^-1 g (its planar components vanish there).
    const Eigen::LDLT<Mat5> ldlt0(acc.h);
    const Vec5 step0 = ldlt0.solve(acc.g);
    if (ldlt0.info() != Eigen::Success || !step0.allFinite())
      return Error{ErrorCode::kDegenerateGeometry, -1};
    out.score_chi2 = std::max(0.0, acc.g.dot(step0));
    out.one_step_b = -step0.tail<2>();
    out.one_step_b_cov = ldlt0.solve(Mat5::Identity()).bottomRightCorner<2, 2>();
    out.one_step_ds_rad = -step0[0];
    if (mode == DriftFitMode::kOneStep) {
      // One Gauss-Newton step from the planar solution: asymptotically efficient under the
      // planar model and local alternatives; its chi2 is the quadratic model's prediction.
      x -= step0;
      acc.chi2 -= out.score_chi2;
    }
  }
  if (mode == DriftFitMode::kIterate) {
    // The drift direction is often nearly confounded with S (docs/method.md, validity tests): the
    // likelihood is then flat and curved along it, and Gauss-Newton creeps. The best state after a
    // few iterations is kept (its likelihood ratio is a lower bound of the converged one; the score
    // statistic above does not depend on it).
    const LmOptions lm{std::min(options.max_iterations, kMaxDriftIterations),
                       options.min_chi2_decrement};
    out.converged = MinimiseLevenbergMarquardt(
                        lm,
                        [&](const Vec5& s, Acc* at) {
                          *at = accumulate(s);
                          return true;
                        },
                        [](const Vec5& s, const Vec5& d) { return Vec5(s + d); },
                        [&](const Vec5& s) { return std::abs(s[0]) <= options.max_abs_bias_rad; },
                        &x, &acc, &out.iterations) == LmOutcome::kConverged;
  }
  const Eigen::LDLT<Mat5> ldlt(acc.h);
  const Mat5 cov = ldlt.solve(Mat5::Identity());
  if (!cov.allFinite() || !(cov(0, 0) > 0.0) || cov(0, 0) * acc.h(0, 0) > kMaxVarianceInflation)
    return Error{ErrorCode::kDegenerateGeometry, -1};
  out.s_beta_rad = x[0];
  out.sigma_s_beta_rad = std::sqrt(cov(0, 0));
  out.normal_mid = (np + x[1] * t1 + x[2] * t2).normalized();
  const Vec3 n_first = (np + (x[1] - x[3]) * t1 + (x[2] - x[4]) * t2).normalized();
  const Vec3 n_last = (np + (x[1] + x[3]) * t1 + (x[2] + x[4]) * t2).normalized();
  out.turn_rad = Angle(n_first, n_last);
  const double b_norm = std::hypot(x[3], x[4]);
  if (b_norm > 0.0) {  // turn ~ 2 |b|: delta method along b
    Vec5 jb = Vec5::Zero();
    jb[3] = 2.0 * x[3] / b_norm;
    jb[4] = 2.0 * x[4] / b_norm;
    out.sigma_turn_rad = std::sqrt(jb.dot(cov * jb));
  } else {
    out.sigma_turn_rad = 2.0 * std::sqrt(0.5 * (cov(3, 3) + cov(4, 4)));
  }
  out.chi2 = acc.chi2;
  out.dof = planar.n_used - 5;
  return out;
}

Eigen::Matrix3d internal::PlaneFisherInformation(std::span<const Sample> samples, double s_beta_rad,
                                                 const Eigen::Vector3d& normal) {
  GONIOBIAS_EXPECTS(internal::AreValidWithResolvedSigmas(samples));
  const Vec3 n = normal.normalized();
  Vec3 t1, t2;
  TangentBasis(n, &t1, &t2);
  const double cs = std::cos(s_beta_rad), ss = std::sin(s_beta_rad);
  Mat3 h = Mat3::Zero();
  for (const Sample& s : samples) {
    const Row w = MakeRow(s, 0.0);
    const Residual res = Evaluate(w, Correct(w, cs, ss), n, t1, t2);
    const Eigen::Vector3d j(res.dr_ds, res.dr_dc[0], res.dr_dc[1]);
    h.noalias() += j * j.transpose();
  }
  return h;
}

internal::AxisNoise internal::EstimateAxisNoise(std::span<const Sample> samples, double s_beta_rad,
                                                const Eigen::Vector3d& normal,
                                                std::vector<double>& scratch) {
  GONIOBIAS_EXPECTS(internal::AreValidWithResolvedSigmas(samples));
  const Vec3 n = normal.normalized();
  const double cs = std::cos(s_beta_rad), ss = std::sin(s_beta_rad);
  scratch.resize(3 * samples.size());
  const std::span<double> r2(scratch.data(), samples.size());
  const std::span<double> fb(scratch.data() + samples.size(), samples.size());
  const std::span<double> sorted(scratch.data() + 2 * samples.size(), samples.size());
  std::size_t m = 0;
  for (const Sample& s : samples) {
    const Row w = MakeRow(s, 0.0);
    const Corrected c = Correct(w, cs, ss);
    const double g = n.dot(c.u), gb = n.dot(c.ub);
    const double ga = c.cb * (n[0] * w.ea[0] + n[1] * w.ea[1]);
    const double vb = w.var_b * gb * gb, va = w.var_a * ga * ga;
    if (!(vb + va > 0.0)) continue;
    r2[m] = g * g / (vb + va);
    fb[m] = vb / (vb + va);
    ++m;
  }
  AxisNoise out;
  if (m < 4) return out;
  // Robust level first (the median of chi2(1) is 0.4549), so that outliers the fit rejected do
  // not inflate the noise they are judged against.
  std::copy(r2.begin(), r2.begin() + static_cast<std::ptrdiff_t>(m), sorted.begin());
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(m / 2),
                   sorted.begin() + static_cast<std::ptrdiff_t>(m));
  const double cut = 25.0 * std::max(sorted[m / 2] / 0.4549, std::numeric_limits<double>::min());
  double sum = 0.0;
  int used = 0;
  for (std::size_t i = 0; i < m; ++i) {
    if (r2[i] > cut) continue;
    sum += r2[i];
    ++used;
  }
  out.n_used = used;
  if (used < 4) return out;
  // Each residual took ~3/n of a degree of freedom for the three fitted parameters.
  const double dof_correction = static_cast<double>(used) / static_cast<double>(used - 3);
  const double common = sum / static_cast<double>(used) * dof_correction;
  out.scale_beta = out.scale_alpha = std::sqrt(common);
  if (used < kMinAxisNoiseSamples || !(common > 0.0)) return out;
  // Iteratively reweighted regression of r^2 on (f_beta, f_alpha), started at the common level.
  double kb = common, ka = common;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (int pass = 0; pass < 4; ++pass) {
    Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < m; ++i) {
      if (r2[i] > cut) continue;
      const Eigen::Vector2d x(fb[i], 1.0 - fb[i]);
      const double pred = std::max(kb * x[0] + ka * x[1], 1e-3 * common);
      const double wt = 1.0 / (pred * pred);
      a.noalias() += wt * x * x.transpose();
      b.noalias() += wt * r2[i] * x;
    }
    const Eigen::LDLT<Eigen::Matrix2d> ldlt(a);
    if (ldlt.info() != Eigen::Success) return out;
    const Eigen::Vector2d k = ldlt.solve(b) * dof_correction;
    cov = 2.0 * ldlt.solve(Eigen::Matrix2d::Identity()) * dof_correction * dof_correction;
    if (!k.allFinite() || !cov.allFinite()) return out;
    // An axis with no visible noise of its own keeps a floor of 1 % of the common variance
    // (10 % in sigma), so that its weight stays finite.
    kb = std::max(k[0], kAxisNoiseFloor * common);
    ka = std::max(k[1], kAxisNoiseFloor * common);
  }
  // Only where each variance is determined on its own: elsewhere the split's own error (and the
  // feedback between a wrong split and the plane it biases) does more harm to the drift tests
  // than the declared ratio, and the common scale is kept.
  const double level = std::max(common, 0.5 * (kb + ka));
  if (!(std::sqrt(cov(0, 0)) <= kMaxAxisNoiseRelativeError * level) ||
      !(std::sqrt(cov(1, 1)) <= kMaxAxisNoiseRelativeError * level)) {
    // The common scale, but with the uncertainty of the split it stands for (relative to the
    // common level), which the drift tests then allow for.
    if (cov.allFinite()) {
      out.relative_variance_cov = cov / (common * common);
      out.relative_variances = Eigen::Vector2d(kb, ka) / common;
    }
    return out;
  }
  out.scale_beta = std::sqrt(kb);
  out.scale_alpha = std::sqrt(ka);
  out.per_axis = true;
  out.relative_variance_cov =
      cov.cwiseQuotient(Eigen::Vector2d(kb, ka) * Eigen::Vector2d(kb, ka).transpose());
  return out;
}

namespace {
double SigmaFromInformation(const Mat3& h) {
  const Eigen::LDLT<Mat3> ldlt(h);
  const Mat3 cov = ldlt.solve(Mat3::Identity());
  if (ldlt.info() != Eigen::Success || !cov.allFinite() || !(cov(0, 0) > 0.0) ||
      cov(0, 0) * h(0, 0) > kMaxVarianceInflation ||
      h(0, 0) < kMinRelativeInformation * h.diagonal().maxCoeff()) {
    return std::numeric_limits<double>::infinity();
  }
  return std::sqrt(cov(0, 0));
}
}  // namespace

double CrlbSigmaSBetaRad(std::span<const Sample> samples, double s_beta_rad,
                         const Eigen::Vector3d& normal) {
  return SigmaFromInformation(internal::PlaneFisherInformation(samples, s_beta_rad, normal));
}

double CrlbSigmaSBetaRad(const PassGeometry& g) {
  if (g.n_samples < 4 || !(g.sigma_beta_rad > 0.0) || !(g.sigma_alpha_rad > 0.0) ||
      !std::isfinite(g.arc_rad) || !std::isfinite(g.inclination_rad)) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  const Vec3 n = PlaneNormalFromAngles(g.inclination_rad, g.node_rad);
  Vec3 t1, t2;
  TangentBasis(n, &t1, &t2);
  // Directions straight from the plane basis (synthetic.h): u = cos(phi) e1 + sin(phi) e2, and
  // the row's trig from u itself, so each sample costs two trig calls.
  const double sm = std::sin(g.node_rad), cm = std::cos(g.node_rad);
  const Vec3 e1(-cm, sm, 0.0);
  const Vec3 e2 = n.cross(e1);
  Mat3 h = Mat3::Zero();
  for (int i = 0; i < g.n_samples; ++i) {
    const double f = static_cast<double>(i) / (g.n_samples - 1);
    const double phi = g.phase_start_rad + f * g.arc_rad;
    const Vec3 u = std::cos(phi) * e1 + std::sin(phi) * e2;
    const double cb = std::sqrt(u[0] * u[0] + u[1] * u[1]);  // unit vector: no overflow
    if (!(cb > 0.0)) continue;  // the pole: no alpha, no information from this sample
    Row w;
    const double ca = u[0] / cb, sa = u[1] / cb, sb = u[2];
    w.u[0] = u[0];
    w.u[1] = u[1];
    w.u[2] = u[2];
    w.ub[0] = -sb * ca;
    w.ub[1] = -sb * sa;
    w.ub[2] = cb;
    w.ea[0] = -sa;
    w.ea[1] = ca;
    w.cb = cb;
    w.sb = sb;
    w.var_b = g.sigma_beta_rad * g.sigma_beta_rad;
    w.var_a = g.sigma_alpha_rad * g.sigma_alpha_rad;
    w.tau = 0.0;
    w.weight = 1.0;
    const Residual res = Evaluate(w, Correct(w, 1.0, 0.0), n, t1, t2);
    const Eigen::Vector3d j(res.dr_ds, res.dr_dc[0], res.dr_dc[1]);
    h.noalias() += j * j.transpose();
  }
  return SigmaFromInformation(h);
}

}  // namespace goniobias::core
