// napose/refine_focal.hpp: maximum-likelihood pose and focal length (and optionally one radial
// coefficient) from pixels of a camera with square pixels and a known principal point.
//
// Model (COLMAP's SIMPLE_PINHOLE, and SIMPLE_RADIAL with k1): X_i = R p_i + t,
// m_i = (X_x, X_y) / X_z, u_i = f (1 + k1 |m_i|^2) m_i + pp; the residuals r_i = u_i - u_obs,i are
// pixels, and F = sum_i w_i rho(|r_i|^2) is minimized by refine.hpp's Levenberg-Marquardt (the
// same damping, stop rules, polish, IRLS losses and degeneracy test) over the step
// y = (dw, dt_c, dlog f[, dk1]) of dimension 7 (8 with k1): the pose in refine.hpp's centroid
// chart, f <- f exp(dlog f) (f stays positive, and the step is relative: the stop rule takes
// |dlog f| <= step_tol), k1 <- k1 + dk1 (|dk1| <= step_tol). With k1 held (refine_radial false)
// it keeps the value it is given (0: the pinhole). The Jacobian (docs/math.md#sec-11-1):
//   d r_i / d(dw, dt_c) = (d u_i / d X_i) [-hat(R (p_i - c)), I]   (detail::PixelResidual),
//   d r_i / d log f     = f (1 + k1 |m_i|^2) m_i = u_i - pp,
//   d r_i / d k1        = f |m_i|^2 m_i.
// A point must be in front (X_z > 0) and, for k1 < 0, inside the radius where the radial map folds
// (|m|^2 < 1 / (3 |k1|); camera.hpp's valid range); steps that would take one out are rejected.
//
// Covariance: sigma^2 (J^T W J)^-1 in the step's chart, reported (8x8) for
// x = (dw, dt, df, dk1): the pose as refine() reports it (the left perturbation about the world
// origin), df = f dlog f in pixels, dk1; the row and column of k1 are zero when k1 is held (a
// held parameter has no variance). The camera centre's covariance as for refine().
//
// Statuses: kTooFewPoints (fewer than 4 points of positive weight, 5 with k1), kBehindCamera (at
// the start), kDegenerate (J^T W J singular, detail::well_conditioned(): e.g. a planar object
// seen frontally, whose focal length trades exactly against its depth; collinear points),
// kNotConverged. solve_focal() (solve_focal.hpp) finds the start itself.
//
// Preconditions: validate(c), c.image_points pixels (c.normalization unused), R a rotation, t
// finite, FocalModel::check() and RefineOptions::check() hold. No exceptions, no heap allocation.
#pragma once

#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/Core>

#include "napose/camera.hpp"
#include "napose/correspondences.hpp"
#include "napose/refine.hpp"
#include "napose/so3.hpp"
#include "napose/status.hpp"

namespace napose {

// The intrinsics: a square-pixel camera of focal length focal_px and principal point pp (pixels),
// with the radial coefficient k1 (refined when refine_radial, else held at its value).
struct FocalModel {
  Eigen::Vector2d principal_point = Eigen::Vector2d::Zero();
  double focal_px = 1.0;
  double k1 = 0.0;
  bool refine_radial = false;

  // The errors name "principal_point", "focal_px" or "k1".
  std::optional<InputError> check() const {
    if (!principal_point.allFinite())
      return InputError{"principal_point", "contains NaN or Inf", -1};
    if (!(std::isfinite(focal_px) && focal_px > 0.0))
      return InputError{"focal_px", "must be a finite number > 0", -1};
    if (!std::isfinite(k1)) return InputError{"k1", "must be finite", -1};
    return std::nullopt;
  }

  // The camera of these intrinsics (pinhole when k1 = 0 and held, else radtan with k1 alone);
  // false when make_camera() refuses them (a focal length that overflowed).
  bool camera(Camera* c) const {
    const bool radial = refine_radial || k1 != 0.0;
    const double k[4] = {k1, 0.0, 0.0, 0.0};
    return !make_camera(radial ? Camera::Model::kRadialTangential : Camera::Model::kPinhole,
                        focal_px, focal_px, principal_point(0), principal_point(1), 0.0,
                        radial ? k : nullptr, radial ? 4 : 0, c);
  }
};

struct FocalRefineResult {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // cam_from_world
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double focal_px = std::numeric_limits<double>::quiet_NaN();
  double k1 = 0.0;
  Camera camera;  // the camera of (focal_px, principal point, k1)
  Status status = Status::kDegenerate;
  int iterations = 0;  // Levenberg-Marquardt steps tried (solve_focal(): of the last refinement)
  // As RefineResult's: F, and the RMS reprojection error in pixels.
  double cost = std::numeric_limits<double>::quiet_NaN();
  double reprojection_rms = std::numeric_limits<double>::quiet_NaN();
  int num_inliers = 0;
  int dof = 0;  // 2 num_inliers - 7 (- 8 with k1)
  double sigma = std::numeric_limits<double>::quiet_NaN();
  bool sigma_estimated = false;
  // Order [dw; dt; df; dk1] (see the top of this file).
  Eigen::Matrix<double, 8, 8> covariance =
      Eigen::Matrix<double, 8, 8>::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Matrix3d camera_center_covariance =
      Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());

  bool success() const { return status == Status::kOk; }
};

namespace detail {

// The pose and the intrinsics of refine_focal().
struct FocalState {
  ChartPose pose;
  FocalModel model;
  Camera camera;  // model.camera()
};

// The parameterization of refine.hpp's levenberg_marquardt(): the pose, log f and (kRadial) k1.
template <bool kRadial>
struct FocalParameterization {
  static constexpr int kDim = kRadial ? 8 : 7;
  static constexpr int kMinPoints = kRadial ? 5 : 4;
  using State = FocalState;
  using Step = Eigen::Matrix<double, kDim, 1>;

  const Correspondences& c;
  CentroidChart chart;

  bool residual(int i, const State& s, Eigen::Vector2d* r,
                Eigen::Matrix<double, 2, kDim>* J) const {
    const Eigen::Vector3d p = c.p(i) - chart.centroid;
    Eigen::Matrix<double, 2, 6> J_pose;
    if (!pose_residual(PixelResidual{c, s.camera}, i, p, s.pose.R, s.pose.t_c, r, &J_pose))
      return false;
    const Eigen::Vector3d X = s.pose.R * p + s.pose.t_c;
    const Eigen::Vector2d m = X.head<2>() / X(2);
    const double m2 = m.squaredNorm();
    J->template leftCols<6>() = J_pose;
    J->col(6) = (s.model.focal_px * (1.0 + s.model.k1 * m2)) * m;
    if constexpr (kRadial) J->col(7) = (s.model.focal_px * m2) * m;
    return true;
  }
  bool plus(const State& s, const Step& y, State* moved) const {
    moved->pose = chart.moved(rotation_from_vector(y.template head<3>()) * s.pose.R,
                              s.pose.t_c + y.template segment<3>(3));
    moved->model = s.model;
    moved->model.focal_px = s.model.focal_px * std::exp(y(6));
    if constexpr (kRadial) moved->model.k1 = s.model.k1 + y(7);
    return moved->model.camera(&moved->camera);
  }
  bool small_step(const Step& y, double step_tol) const {
    bool small = y.template head<3>().norm() <= step_tol &&
                 y.template segment<3>(3).norm() <= step_tol * chart.scale &&
                 std::abs(y(6)) <= step_tol;
    if constexpr (kRadial) small = small && std::abs(y(7)) <= step_tol;
    return small;
  }
};

template <bool kRadial>
FocalRefineResult refine_focal_with(const Correspondences& c, const Eigen::Matrix3d& R_start,
                                    const Eigen::Vector3d& t_start, const FocalModel& model,
                                    const RefineOptions& options) {
  using Parameterization = FocalParameterization<kRadial>;
  constexpr int D = Parameterization::kDim;
  FocalState start;
  start.model = model;
  start.model.refine_radial = kRadial;
  const Eigen::Matrix3d R0 = nearest_rotation(R_start);
  const Parameterization param{c, centroid_chart(c, R0, t_start)};
  start.pose = param.chart.at(R0, t_start);
  FocalRefineResult result;
  result.R = start.pose.R;
  result.t = start.pose.t;
  result.focal_px = model.focal_px;
  result.k1 = model.k1;
  // After model.check(), make_camera() takes these intrinsics; kDegenerate if it does not.
  if (!start.model.camera(&start.camera)) return result;
  result.camera = start.camera;
  const Solution<Parameterization> s =
      levenberg_marquardt(c, param, start, param.chart.num_positive, options);
  result.R = s.state.pose.R;
  result.t = s.state.pose.t;
  result.focal_px = s.state.model.focal_px;
  result.k1 = s.state.model.k1;
  result.camera = s.state.camera;
  result.status = s.status;
  result.iterations = s.iterations;
  result.cost = s.cost;
  result.reprojection_rms = s.reprojection_rms;
  result.num_inliers = s.num_inliers;
  result.dof = s.dof;
  result.sigma = s.sigma;
  result.sigma_estimated = s.sigma_estimated;
  if (s.status != Status::kOk && s.status != Status::kNotConverged) return result;
  // x = T y: the pose as in refine_residuals(), df = f dlog f, dk1 = dk1.
  Eigen::Matrix<double, 8, D> T = Eigen::Matrix<double, 8, D>::Zero();
  T.template topLeftCorner<6, 6>().setIdentity();
  T.template block<3, 3>(3, 0) = hat(result.R * param.chart.centroid);
  T(6, 6) = result.focal_px;
  if constexpr (kRadial) T(7, 7) = 1.0;
  result.covariance = T * s.covariance * T.transpose();
  result.covariance = 0.5 * (result.covariance + result.covariance.transpose()).eval();
  Eigen::Matrix<double, 3, D> G = Eigen::Matrix<double, 3, D>::Zero();
  G.template leftCols<3>() = -result.R.transpose() * hat(s.state.pose.t_c);
  G.template middleCols<3>(3) = -result.R.transpose();
  result.camera_center_covariance = G * s.covariance * G.transpose();
  return result;
}

}  // namespace detail

// From the start (R, t) and the intrinsics `model` (its focal_px and k1 the start).
inline FocalRefineResult refine_focal(const Correspondences& c, const Eigen::Matrix3d& R,
                                      const Eigen::Vector3d& t, const FocalModel& model,
                                      const RefineOptions& options = {}) {
  return model.refine_radial ? detail::refine_focal_with<true>(c, R, t, model, options)
                             : detail::refine_focal_with<false>(c, R, t, model, options);
}

}  // namespace napose
