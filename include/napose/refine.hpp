// napose/refine.hpp: maximum-likelihood refinement of a pose, with robust losses and the pose
// covariance.
//
// Equation solved. From a start (R, t) (cam_from_world: X_i = R p_i + t), Levenberg-Marquardt
// minimizes
//   F(R, t) = sum_i w_i rho(|r_i|^2),
//   pixels:   r_i = project(camera, R p_i + t) - u_i, in pixels (camera.hpp, distortion included);
//   bearings: r_i = E_i^T X_i / (b_i . X_i), E_i = [e1 e2] an orthonormal basis of the plane
//             orthogonal to b_i: tangent units (the tangents of the angle between b_i and X_i
//             along e1 and e2; radians to first order),
// the negative log-likelihood of Gaussian residuals of standard deviation sigma / sqrt(w_i) when
// rho(s) = s. The robust losses, with c = options.loss_scale (pixels, or tangent units):
//   squared   rho(s) = s
//   huber     rho(s) = s (s <= c^2),  2 c sqrt(s) - c^2 otherwise
//   cauchy    rho(s) = c^2 log(1 + s / c^2)
//   truncated rho(s) = min(s, c^2)
// are minimized by iteratively reweighted least squares: each step is a damped Gauss-Newton step
// on sum_i W_i |r_i|^2 with W_i = w_i rho'(|r_i|^2) at the current pose, accepted only when it
// lowers F itself (Triggs et al., "Bundle Adjustment - A Modern Synthesis", 2000, sec. 3.3, 4.3).
//
// Parametrization. The iteration works in a chart about the centroid c of the object points of
// positive weight (their plain mean): the pose is (R, t_c), t_c = R c + t the camera-frame position
// of the centroid, so that X_i = R (p_i - c) + t_c, and a step is the left perturbation
// y = (dw, dt_c) in R^6,
//   R <- exp(hat(dw)) R,  t_c <- t_c + dt_c,
// dw a rotation vector (radians) and dt_c a translation (unit of the object points), both in the
// camera frame. Then dX_i/dy = [-hat(R (p_i - c)), I]: the columns of dw scale with the object's
// size, not with |c|, so the conditioning of J^T W J (and the degeneracy test below) does not
// depend on where the world origin is (about R p_i itself, as |c| grows the rotation columns become
// combinations of the translation columns: world coordinates 1e5 from the origin made good data
// degenerate). At the end, t = t_c - R c.
//
// Covariance frame (documented, docs/refinement.md): the left perturbation x = (dw, dt) about the
// world origin, R <- exp(hat(dw)) R, t <- t + dt. Since t = t_c - R c, a step y moves t by
// dt = dt_c - hat(dw) R c = dt_c + hat(R c) dw to first order, so x = T y with
// T = [I 0; hat(R c) I], and Sigma = T Sigma_c T^T (docs/math.md#sec-9-5).
//
// Levenberg-Marquardt: (H + lambda diag(H)) x = -g, H = sum J_i^T W_i J_i, g = sum J_i^T W_i r_i
// (fixed-size 6x6, accumulated point by point: no heap allocation, O(n) per step). lambda starts at
// 1e-4 and follows Nielsen's rule (Madsen, Nielsen, Tingleff, "Methods for Non-Linear Least Squares
// Problems", 2004, sec. 3.2): after an accepted step it is multiplied by max(1/3, 1 - (2 q - 1)^3),
// q the gain ratio (the decrease of F over that of its Gauss-Newton model), after a rejected one by
// 2, 4, 8, ... in turn. Stops (kOk) when a
// step is small (|dw| <= step_tol and |dt_c| <= step_tol * scale, scale the RMS distance of the
// points from the camera at the start) or when an accepted step lowers F by at most cost_tol * F
// (or to F = 0); kNotConverged after max_iterations steps tried (accepted or not). After a stop
// with F > 0 and steps left, one undamped Gauss-Newton step (lambda = 0), kept unless it raises
// F by more than cost_tol * F, polishes the pose (it counts as a step tried).
//
// Covariance at the optimum: Sigma_c = sigma^2 (J^T W J)^-1 in the centroid chart, reported as
// Sigma = T Sigma_c T^T (6x6, order [dw; dt] in the documented frame above), W the final IRLS
// weights. sigma is options.sigma when > 0 (the residuals' standard deviation for
// w_i = 1), else estimated as sqrt(sum_i W_i |r_i|^2 / dof) with dof = m - 6, m = 2 * (number of
// points with W_i > 0) (NaN covariance when dof = 0). The camera centre C = -R^T t = c - R^T t_c
// moves by dC = -R^T hat(t) dw - R^T dt = -R^T hat(t_c) dw - R^T dt_c, so its covariance is
// G Sigma G^T = G_c Sigma_c G_c^T with G_c = [-R^T hat(t_c), -R^T] (world frame; computed in the
// chart, where no entry grows with |c|). For the robust losses this is the usual IRLS approximation
// (the weights held fixed at their values at the optimum).
//
// Parameterizations. The Levenberg-Marquardt loop, its stop rules, the polish, the conditioning
// test and the covariance sigma^2 (J^T W J)^-1 are written once (detail::levenberg_marquardt())
// for any parameter block of fixed dimension D: a parameterization gives the state, the residuals
// and their Jacobian with respect to a step y in R^D, applies a step and tells a small one
// (detail::PoseParameterization, D = 6, is the pose above; refine_focal.hpp adds the focal length
// and a radial coefficient; detail::UprightPoseParameterization, D = 4, holds a known vertical,
// refine_residuals_upright()). Counts and dof then read D for 6.
//
// Preconditions: a valid view (validate.hpp), R a rotation (validate_rotation(); the start is its
// nearest rotation), t finite, the options valid (RefineOptions::validate()).
// Statuses: kTooFewPoints (fewer than 3 points of positive weight), kBehindCamera (at the start, a
// point of positive weight is behind the camera or outside the camera model's valid range,
// in_valid_range(); bearings: b_i . X_i <= 0; steps that would move one there are rejected),
// kDegenerate (J^T W J singular, see well_conditioned(): the points do not determine the pose, or
// every IRLS weight is zero), kNotConverged (see above). No exceptions, no heap allocation.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "napose/camera.hpp"
#include "napose/correspondences.hpp"
#include "napose/detail/eigen_instances.hpp"
#include "napose/so3.hpp"
#include "napose/status.hpp"
#include "napose/types.hpp"
#include "napose/validate.hpp"

namespace napose {

enum class Loss : std::uint8_t { kSquared = 0, kHuber, kCauchy, kTruncated };

constexpr const char* to_string(Loss loss) {
  switch (loss) {
    case Loss::kSquared: return "squared";
    case Loss::kHuber: return "huber";
    case Loss::kCauchy: return "cauchy";
    case Loss::kTruncated: return "truncated";
  }
  return "unknown";
}

// Every Loss, in order (from_string(), names.hpp).
inline constexpr Loss kLosses[] = {Loss::kSquared, Loss::kHuber, Loss::kCauchy, Loss::kTruncated};

struct RefineOptions {
  Loss loss = Loss::kSquared;
  double loss_scale = 1.0;   // c of the robust losses, in the residual's unit (pixels / tangent)
  int max_iterations = 100;  // Levenberg-Marquardt steps tried
  double step_tol = 1e-10;   // radians, and relative to the points' distance for dt
  double cost_tol = 1e-12;   // relative decrease of F
  double sigma = 0.0;        // > 0: the residuals' standard deviation; 0: estimate it

  // The errors name "loss_scale", "max_iterations", "step_tol", "cost_tol" or "sigma".
  std::optional<InputError> check() const {
    if (!(std::isfinite(loss_scale) && loss_scale > 0.0))
      return InputError{"loss_scale", "must be a finite number > 0", -1};
    if (max_iterations < 1) return InputError{"max_iterations", "must be >= 1", -1};
    if (!(std::isfinite(step_tol) && step_tol > 0.0))
      return InputError{"step_tol", "must be a finite number > 0", -1};
    if (!(std::isfinite(cost_tol) && cost_tol > 0.0))
      return InputError{"cost_tol", "must be a finite number > 0", -1};
    if (!(std::isfinite(sigma) && sigma >= 0.0))
      return InputError{"sigma", "must be a finite number > 0 (or 0: estimated)", -1};
    if (loss != Loss::kSquared && loss != Loss::kHuber && loss != Loss::kCauchy &&
        loss != Loss::kTruncated)
      return InputError{"loss", "unknown loss", -1};
    return std::nullopt;
  }
};

struct RefineResult {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // cam_from_world
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Status status = Status::kDegenerate;
  int iterations = 0;  // Levenberg-Marquardt steps tried (accepted or not)
  // F = sum w_i rho(|r_i|^2) at (R, t); and sqrt(sum w_i |r_i|^2 / sum w_i) over the points of
  // positive weight (pixels / tangent units). NaN for kTooFewPoints, +inf for kBehindCamera.
  double cost = std::numeric_limits<double>::quiet_NaN();
  double reprojection_rms = std::numeric_limits<double>::quiet_NaN();
  int num_inliers = 0;                                      // points with final IRLS weight W_i > 0
  int dof = 0;                                              // 2 num_inliers - 6
  double sigma = std::numeric_limits<double>::quiet_NaN();  // the sigma of the covariance
  bool sigma_estimated = false;
  Matrix6d covariance = Matrix6d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Matrix3d camera_center_covariance =
      Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());

  bool success() const { return status == Status::kOk; }
};

// R is a rotation: finite, |R^T R - I| <= tol entrywise and det(R) > 0. The error names "R".
inline std::optional<InputError> validate_rotation(const Eigen::Matrix3d& R, double tol = 1e-6) {
  if (!R.allFinite()) return InputError{"R", "contains NaN or Inf", -1};
  if (!((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= tol))
    return InputError{"R", "is not a rotation (R^T R differs from I by more than 1e-6)", -1};
  if (!(R.determinant() > 0.0)) return InputError{"R", "is not a rotation (det(R) < 0)", -1};
  return std::nullopt;
}

namespace detail {

// rho(s) and rho'(s) of the loss at s = |r|^2, scale c.
inline double loss_value(Loss loss, double c, double s, double* derivative) {
  const double c2 = c * c;
  switch (loss) {
    case Loss::kSquared: *derivative = 1.0; return s;
    case Loss::kHuber:
      if (s <= c2) {
        *derivative = 1.0;
        return s;
      } else {
        const double root = std::sqrt(s);
        *derivative = c / root;
        return 2.0 * c * root - c2;
      }
    case Loss::kCauchy: *derivative = 1.0 / (1.0 + s / c2); return c2 * std::log1p(s / c2);
    case Loss::kTruncated: *derivative = s < c2 ? 1.0 : 0.0; return s < c2 ? s : c2;
  }
  *derivative = 0.0;
  return 0.0;
}

// The residual of a pixel: project(camera, X) - u and its Jacobian d r / dX. False outside the
// camera model's valid range.
struct PixelResidual {
  const Correspondences& c;
  const Camera& camera;

  bool operator()(int i, const Eigen::Vector3d& X, Eigen::Vector2d* r,
                  Eigen::Matrix<double, 2, 3>* dr_dX) const {
    if (!in_valid_range(camera, X)) return false;
    *r = project_with_jacobian(camera, X, dr_dX) -
         Eigen::Map<const Eigen::Vector2d>(c.image_points + 2 * i);
    return r->allFinite();
  }
};

// An orthonormal basis E = [e1 e2] of the plane orthogonal to the unit vector b (a fixed choice:
// e1 orthogonal to b and to the axis along which b is smallest).
inline Eigen::Matrix<double, 3, 2> tangent_basis(const Eigen::Vector3d& b) {
  int axis = 0;
  b.cwiseAbs().minCoeff(&axis);
  const Eigen::Vector3d e1 = b.cross(Eigen::Vector3d::Unit(axis)).normalized();
  Eigen::Matrix<double, 3, 2> E;
  E.col(0) = e1;
  E.col(1) = b.cross(e1);
  return E;
}

// The tangent-plane residual of a bearing, E^T X / (b . X), and d r / dX = (E^T - r b^T) / (b . X).
// False when the point is not in front (b . X <= 0).
struct BearingResidual {
  const BearingCorrespondences& c;

  bool operator()(int i, const Eigen::Vector3d& X, Eigen::Vector2d* r,
                  Eigen::Matrix<double, 2, 3>* dr_dX) const {
    const Eigen::Vector3d b = c.b(i);
    const double along = b.dot(X);
    if (!(along > 0.0)) return false;
    const Eigen::Matrix<double, 3, 2> E = tangent_basis(b);
    *r = E.transpose() * X / along;
    if (dr_dX) *dr_dX = (E.transpose() - *r * b.transpose()) / along;
    return r->allFinite();
  }
};

// r_i at X_i = R p + t and, if asked, d r_i / dx (2x6) for the left perturbation x = (dw, dt):
// dX/dx = [-hat(R p), I]. refine() passes p = p_i - c and t = t_c (the centroid chart). False where
// the residual is undefined (see the Residual types).
template <class Residual>
bool pose_residual(const Residual& residual, int i, const Eigen::Vector3d& p,
                   const Eigen::Matrix3d& R, const Eigen::Vector3d& t, Eigen::Vector2d* r,
                   Eigen::Matrix<double, 2, 6>* J) {
  const Eigen::Vector3d Rp = R * p;
  Eigen::Matrix<double, 2, 3> dr_dX;
  if (!residual(i, Rp + t, r, J ? &dr_dX : nullptr)) return false;
  if (J) {
    J->leftCols<3>() = -dr_dX * hat(Rp);
    J->rightCols<3>() = dr_dX;
  }
  return true;
}

// A pose in the centroid chart about c: X_i = R (p_i - c) + t_c, and t = t_c - R c, the
// translation of the pose itself (kept with it, so that a pose that never moved is returned with
// the t it started from, to the bit).
struct ChartPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_c = Eigen::Vector3d::Zero();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

// The centroid c of the object points of positive weight (their plain mean), how many they are,
// and the scale of translation steps: the RMS distance of those points from the camera at the
// start (weighted). Every parameterization of levenberg_marquardt() below works in this chart.
struct CentroidChart {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  int num_positive = 0;
  double scale = std::numeric_limits<double>::quiet_NaN();

  // The pose (R, t) in the chart.
  ChartPose at(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) const {
    return ChartPose{R, R * centroid + t, t};
  }
  // The pose of rotation R and chart translation t_c.
  ChartPose moved(const Eigen::Matrix3d& R, const Eigen::Vector3d& t_c) const {
    return ChartPose{R, t_c, t_c - R * centroid};
  }
};

// The chart of the view c at the start pose (R, t).
template <class View>
CentroidChart centroid_chart(const View& c, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  CentroidChart chart;
  for (int i = 0; i < c.n; ++i) {
    if (c.w(i) == 0.0) continue;
    ++chart.num_positive;
    chart.centroid += c.p(i);
  }
  if (chart.num_positive == 0) return chart;
  chart.centroid /= chart.num_positive;
  const Eigen::Vector3d t_c = R * chart.centroid + t;
  double sum_w = 0.0, sum_distance_sq = 0.0;
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    if (w == 0.0) continue;
    sum_w += w;
    sum_distance_sq += w * (R * (c.p(i) - chart.centroid) + t_c).squaredNorm();
  }
  chart.scale = std::sqrt(sum_distance_sq / sum_w);
  return chart;
}

// The 6-DOF pose: the step y = (dw, dt_c), R <- exp(hat(dw)) R, t_c <- t_c + dt_c, and the
// residuals of any Residual model (see refine_residuals()).
//
// The interface levenberg_marquardt() asks of a parameterization P (the pose plus a focal length,
// refine_focal.hpp, is another):
//   P::kDim, P::kMinPoints   the dimension of a step; the fewest points of positive weight;
//   P::State                 what is refined;
//   residual(i, s, &r, &J)   r_i at s and J = d r_i / dy (2 x kDim); false where undefined;
//   plus(s, y, &s_new)       the state moved by the step y; false when y leaves the domain;
//   small_step(y, tol)       whether y is below the step tolerance (the stop rule).
template <class View, class Residual>
struct PoseParameterization {
  static constexpr int kDim = 6;
  static constexpr int kMinPoints = 3;
  using State = ChartPose;
  using Step = Eigen::Matrix<double, kDim, 1>;

  const View& c;
  const Residual& model;
  CentroidChart chart;

  bool residual(int i, const State& s, Eigen::Vector2d* r,
                Eigen::Matrix<double, 2, kDim>* J) const {
    return pose_residual(model, i, Eigen::Vector3d(c.p(i) - chart.centroid), s.R, s.t_c, r, J);
  }
  bool plus(const State& s, const Step& y, State* moved) const {
    *moved =
        chart.moved(rotation_from_vector(y.template head<3>()) * s.R, s.t_c + y.template tail<3>());
    return true;
  }
  bool small_step(const Step& y, double step_tol) const {
    return y.template head<3>().norm() <= step_tol &&
           y.template tail<3>().norm() <= step_tol * chart.scale;
  }
};

// The pose with a known vertical (4 DOF): the rotation keeps R up_world = v, v the camera's up
// (unit), and the step y = (dtheta, dt_c) turns it about v, R <- exp(dtheta hat(v)) R (which fixes
// v: the prior holds at every step, to rounding), t_c <- t_c + dt_c. The 6-DOF step it makes is
// (dw, dt_c) = E y, E = [v 0; 0 I] (6 x 4), so d r_i / dy = [J_w v, J_t] from the pose's
// [J_w, J_t].
template <class View, class Residual>
struct UprightPoseParameterization {
  static constexpr int kDim = 4;
  static constexpr int kMinPoints = 3;
  using State = ChartPose;
  using Step = Eigen::Matrix<double, kDim, 1>;

  const View& c;
  const Residual& model;
  CentroidChart chart;
  Eigen::Vector3d up;  // v

  bool residual(int i, const State& s, Eigen::Vector2d* r,
                Eigen::Matrix<double, 2, kDim>* J) const {
    Eigen::Matrix<double, 2, 6> pose_J;
    if (!pose_residual(model, i, Eigen::Vector3d(c.p(i) - chart.centroid), s.R, s.t_c, r,
                       J ? &pose_J : nullptr))
      return false;
    if (J) {
      J->col(0) = pose_J.leftCols<3>() * up;
      J->rightCols<3>() = pose_J.rightCols<3>();
    }
    return true;
  }
  bool plus(const State& s, const Step& y, State* moved) const {
    *moved = chart.moved(rotation_from_vector(y(0) * up) * s.R, s.t_c + y.template tail<3>());
    return true;
  }
  bool small_step(const Step& y, double step_tol) const {
    return std::fabs(y(0)) <= step_tol && y.template tail<3>().norm() <= step_tol * chart.scale;
  }
  // E (see above).
  Eigen::Matrix<double, 6, kDim> embedding() const {
    Eigen::Matrix<double, 6, kDim> E = Eigen::Matrix<double, 6, kDim>::Zero();
    E.template block<3, 1>(0, 0) = up;
    E.template block<3, 3>(3, 1).setIdentity();
    return E;
  }
};

// What one pass over the points makes of a state (D: the dimension of a step).
template <int D>
struct Accumulated {
  bool in_range = true;
  double cost = 0.0;      // F
  double sum_w_sq = 0.0;  // sum w_i |r_i|^2
  double sum_w = 0.0;
  double sum_W_sq = 0.0;  // sum W_i |r_i|^2
  int num_inliers = 0;    // W_i > 0
  Eigen::Matrix<double, D, D> H = Eigen::Matrix<double, D, D>::Zero();
  Eigen::Matrix<double, D, 1> g = Eigen::Matrix<double, D, 1>::Zero();
};

// One pass at the state s of the parameterization P.
template <class View, class P>
Accumulated<P::kDim> accumulate(const View& c, const P& param, const RefineOptions& options,
                                const typename P::State& s) {
  Accumulated<P::kDim> a;
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    if (w == 0.0) continue;
    Eigen::Vector2d r;
    Eigen::Matrix<double, 2, P::kDim> J;
    if (!param.residual(i, s, &r, &J)) {
      a.in_range = false;
      return a;
    }
    const double s2 = r.squaredNorm();
    double d_rho;
    a.cost += w * loss_value(options.loss, options.loss_scale, s2, &d_rho);
    a.sum_w_sq += w * s2;
    a.sum_w += w;
    const double W = w * d_rho;
    if (!(W > 0.0)) continue;
    ++a.num_inliers;
    a.sum_W_sq += W * s2;
    a.H.noalias() += W * J.transpose() * J;
    a.g.noalias() += W * J.transpose() * r;
  }
  return a;
}

// Whether J^T W J determines every direction of the parameters: the smallest eigenvalue of
// D^-1/2 H D^-1/2 (D = diag(H), which takes out the units of the parameters) exceeds
// kMinEigenvalue.
constexpr double kMinEigenvalue = 1e-10;
template <int D>
bool well_conditioned(const Eigen::Matrix<double, D, D>& H) {
  using Vector = Eigen::Matrix<double, D, 1>;
  using Matrix = Eigen::Matrix<double, D, D>;
  const Vector diagonal = H.diagonal();
  if (!(diagonal.minCoeff() > 0.0)) return false;
  const Vector inv_sqrt = diagonal.cwiseSqrt().cwiseInverse();
  const Matrix normalized = inv_sqrt.asDiagonal() * H * inv_sqrt.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Matrix> eig(normalized, Eigen::EigenvaluesOnly);
  return eig.info() == Eigen::Success && eig.eigenvalues()(0) > kMinEigenvalue;
}

// What levenberg_marquardt() returns: the state, the fit there (the fields of RefineResult) and
// the covariance sigma^2 (J^T W J)^-1 of a step y at the optimum (NaN unless the status is kOk or
// kNotConverged).
template <class P>
struct Solution {
  typename P::State state;
  Status status = Status::kDegenerate;
  int iterations = 0;
  double cost = std::numeric_limits<double>::quiet_NaN();
  double reprojection_rms = std::numeric_limits<double>::quiet_NaN();
  int num_inliers = 0;
  int dof = 0;  // 2 num_inliers - P::kDim
  double sigma = std::numeric_limits<double>::quiet_NaN();
  bool sigma_estimated = false;
  Eigen::Matrix<double, P::kDim, P::kDim> covariance =
      Eigen::Matrix<double, P::kDim, P::kDim>::Constant(std::numeric_limits<double>::quiet_NaN());
};

// Levenberg-Marquardt on the parameterization P of the view c from the state `start`
// (num_positive: the points of positive weight), as described at the top of this file.
template <class View, class P>
Solution<P> levenberg_marquardt(const View& c, const P& param, const typename P::State& start,
                                int num_positive, const RefineOptions& options) {
  constexpr int D = P::kDim;
  using Step = Eigen::Matrix<double, D, 1>;
  using Matrix = Eigen::Matrix<double, D, D>;
  Solution<P> result;
  result.state = start;
  if (num_positive < P::kMinPoints) {
    result.status = Status::kTooFewPoints;
    return result;
  }
  Accumulated<D> current = accumulate(c, param, options, result.state);
  if (!current.in_range) {
    result.status = Status::kBehindCamera;
    result.cost = result.reprojection_rms = std::numeric_limits<double>::infinity();
    return result;
  }
  if (!std::isfinite(current.cost)) {  // the residuals overflow (pixels near the double range)
    result.status = Status::kDegenerate;
    result.cost = result.reprojection_rms = std::numeric_limits<double>::infinity();
    return result;
  }
  const auto record_fit = [&result, &current]() {
    result.cost = current.cost;
    result.reprojection_rms = std::sqrt(current.sum_w_sq / current.sum_w);
    result.num_inliers = current.num_inliers;
    result.dof = 2 * current.num_inliers - D;
  };
  double lambda = 1e-4;
  double growth = 2.0;
  bool converged = current.cost == 0.0;
  while (!converged && result.iterations < options.max_iterations) {
    ++result.iterations;
    Matrix A = current.H;
    const double floor = 1e-12 * current.H.diagonal().maxCoeff();
    for (int k = 0; k < D; ++k) A(k, k) += lambda * std::fmax(current.H(k, k), floor);
    const Eigen::LLT<Matrix> llt(A);
    if (llt.info() != Eigen::Success || !(floor > 0.0)) {
      record_fit();
      result.status = Status::kDegenerate;
      return result;
    }
    const Step x = -llt.solve(current.g);
    typename P::State trial_state;
    const bool moved = param.plus(result.state, x, &trial_state);
    const bool small_step = param.small_step(x, options.step_tol);
    Accumulated<D> trial;
    if (moved) trial = accumulate(c, param, options, trial_state);
    if (moved && trial.in_range && trial.cost < current.cost) {
      converged = small_step || trial.cost == 0.0 ||
                  current.cost - trial.cost <= options.cost_tol * current.cost;
      // Nielsen's update from the gain ratio: the decrease of F over the decrease of its
      // Gauss-Newton model F + 2 g^T x + x^T H x.
      const double predicted = -(2.0 * current.g.dot(x) + x.dot(current.H * x));
      const double gain = predicted > 0.0 ? (current.cost - trial.cost) / predicted : 0.0;
      const double shrink = 1.0 - std::pow(2.0 * gain - 1.0, 3);
      lambda = std::fmax(lambda * std::fmax(1.0 / 3.0, shrink), 1e-12);
      growth = 2.0;
      result.state = trial_state;
      current = trial;
    } else {
      converged = small_step;
      lambda *= growth;
      growth *= 2.0;
    }
  }
  // The polish: the stop on a small decrease of F leaves the state where a damped step took it,
  // up to ~1e-9 rad from the minimum; one undamped Gauss-Newton step from there takes it to
  // g = 0 (so that refining the result again does not move it). Along a weakly determined
  // direction that step changes F by less than its rounding, so it is kept unless it raises F
  // by more than cost_tol F, the change the stop itself treats as none.
  if (converged && current.cost > 0.0 && result.iterations < options.max_iterations) {
    ++result.iterations;
    const Eigen::LLT<Matrix> llt(current.H);
    const Step x = llt.info() == Eigen::Success ? Step(-llt.solve(current.g)) : Step::Zero();
    typename P::State trial_state;
    if (llt.info() == Eigen::Success && x.allFinite() &&
        param.plus(result.state, x, &trial_state)) {
      const Accumulated<D> trial = accumulate(c, param, options, trial_state);
      if (trial.in_range && trial.cost <= current.cost * (1.0 + options.cost_tol)) {
        result.state = trial_state;
        current = trial;
      }
    }
  }

  record_fit();
  result.sigma_estimated = !(options.sigma > 0.0);
  result.sigma = result.sigma_estimated
                     ? (result.dof > 0 ? std::sqrt(current.sum_W_sq / result.dof)
                                       : std::numeric_limits<double>::quiet_NaN())
                     : options.sigma;
  const Eigen::LLT<Matrix> information(current.H);
  if (current.num_inliers < P::kMinPoints || information.info() != Eigen::Success ||
      !well_conditioned<D>(current.H)) {
    result.status = Status::kDegenerate;
    return result;
  }
  result.covariance = (result.sigma * result.sigma) * information.solve(Matrix::Identity());
  result.covariance = 0.5 * (result.covariance + result.covariance.transpose()).eval();
  result.status = converged ? Status::kOk : Status::kNotConverged;
  return result;
}

// The RefineResult of a pose solution s of levenberg_marquardt() in the centroid chart, with the
// covariance of the 6-DOF chart step (dw, dt_c) (the pose's own; a parameterization of fewer
// degrees of freedom embeds its own), reported in the documented frame (see the top of this file).
template <class P>
RefineResult pose_refine_result(const Solution<P>& s, const CentroidChart& chart,
                                const Matrix6d& chart_covariance) {
  RefineResult result;
  result.R = s.state.R;
  result.t = s.state.t;
  result.status = s.status;
  result.iterations = s.iterations;
  result.cost = s.cost;
  result.reprojection_rms = s.reprojection_rms;
  result.num_inliers = s.num_inliers;
  result.dof = s.dof;
  result.sigma = s.sigma;
  result.sigma_estimated = s.sigma_estimated;
  if (s.status != Status::kOk && s.status != Status::kNotConverged) return result;
  // To the documented frame: x = T y, T = [I 0; hat(R c) I] (see the top of this file).
  Matrix6d T = Matrix6d::Identity();
  T.bottomLeftCorner<3, 3>() = hat(result.R * chart.centroid);
  result.covariance = T * chart_covariance * T.transpose();
  result.covariance = 0.5 * (result.covariance + result.covariance.transpose()).eval();
  Eigen::Matrix<double, 3, 6> G;
  G.leftCols<3>() = -result.R.transpose() * hat(s.state.t_c);
  G.rightCols<3>() = -result.R.transpose();
  result.camera_center_covariance = G * chart_covariance * G.transpose();
  return result;
}

}  // namespace detail

// Maximum-likelihood refinement of (R, t) over the points of positive weight of the view `c`,
// with any residual model of the interface of detail::PixelResidual (pixels through a camera),
// detail::BearingResidual (tangent planes of bearings) or estimate.hpp's first-order pixel
// residuals: residual(i, X_cam, &r, &dr_dX) sets the 2-vector r of point i and dr/dX_cam, false
// where point i has no residual (outside the camera's valid range).
template <class View, class Residual>
RefineResult refine_residuals(const View& c, const Residual& residual,
                              const Eigen::Matrix3d& R_start, const Eigen::Vector3d& t_start,
                              const RefineOptions& options) {
  using Parameterization = detail::PoseParameterization<View, Residual>;
  const Eigen::Matrix3d R0 = nearest_rotation(R_start);
  const Parameterization param{c, residual, detail::centroid_chart(c, R0, t_start)};
  const detail::Solution<Parameterization> s = detail::levenberg_marquardt(
      c, param, param.chart.at(R0, t_start), param.chart.num_positive, options);
  return detail::pose_refine_result(s, param.chart, s.covariance);
}

// refine_residuals() with a known vertical: over the poses with R up_world = up_camera (4 DOF: the
// angle about the camera's up and t; detail::UprightPoseParameterization), from a start that holds
// it (R_start up_world = up_camera; its nearest rotation is taken). up_camera: unit. dof = 2
// num_inliers - 4; the covariance, in the frame of refine_residuals(), has rank 4 (no rotation
// about axes orthogonal to up_camera).
template <class View, class Residual>
RefineResult refine_residuals_upright(const View& c, const Residual& residual,
                                      const Eigen::Matrix3d& R_start,
                                      const Eigen::Vector3d& t_start,
                                      const Eigen::Vector3d& up_camera,
                                      const RefineOptions& options) {
  using Parameterization = detail::UprightPoseParameterization<View, Residual>;
  const Eigen::Matrix3d R0 = nearest_rotation(R_start);
  const Parameterization param{c, residual, detail::centroid_chart(c, R0, t_start), up_camera};
  const detail::Solution<Parameterization> s = detail::levenberg_marquardt(
      c, param, param.chart.at(R0, t_start), param.chart.num_positive, options);
  const Eigen::Matrix<double, 6, 4> E = param.embedding();
  return detail::pose_refine_result(s, param.chart, Matrix6d(E * s.covariance * E.transpose()));
}

// Pixels: c.image_points are pixels of `camera` (c.normalization is not used).
inline RefineResult refine(const Correspondences& c, const Camera& camera, const Eigen::Matrix3d& R,
                           const Eigen::Vector3d& t, const RefineOptions& options = {}) {
  return refine_residuals(c, detail::PixelResidual{c, camera}, R, t, options);
}

// Bearings: tangent-plane residuals (tangent units; loss_scale and sigma in the same units).
inline RefineResult refine(const BearingCorrespondences& c, const Eigen::Matrix3d& R,
                           const Eigen::Vector3d& t, const RefineOptions& options = {}) {
  return refine_residuals(c, detail::BearingResidual{c}, R, t, options);
}

}  // namespace napose
