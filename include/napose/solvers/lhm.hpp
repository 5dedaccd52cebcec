// napose/solvers/lhm.hpp: the orthogonal iteration of Lu, Hager and Mjolsness, the paper's
// baseline.
//
// Reference: C.-P. Lu, G. D. Hager, E. Mjolsness, "Fast and globally convergent pose estimation
// from video images", IEEE Transactions on Pattern Analysis and Machine Intelligence 22(6),
// 610-622, 2000, as their objpose.m runs it with the SVD absolute-orientation kernel and no initial
// rotation. It is the baseline of the paper's Tables I and II, so it is kept faithful to objpose.m
// and not tuned.
//
// Equations (normalized image coordinates d_i, f = 1; weights w_i >= 0, W = sum w_i):
//   sight rays   v_i = (d_i,x, d_i,y, 1),  projectors V_i = v_i v_i^T / (v_i^T v_i);
//   centring     p_i <- p_i - p_mean,  p_mean = sum w_i p_i / W;
//   error        E(R, t) = sum w_i ||(I - V_i)(R p_i + t)||^2   (object space, absolute: object
//                units squared);
//   translation  t(R) = G sum w_i V_i R p_i,  G = (sum w_i (I - V_i))^-1, the minimizer of E over
//   t; one step     from (R, t): q_i = V_i (R p_i + t); absolute orientation of the p_i onto the
//   q_i:
//                q_avg = sum w_i q_i / W,  M = sum w_i p_i (q_i - q_avg)^T = U S V^T (SVD),
//                R' = V U^T, and if det(R') < 0 the third column of V is negated first;
//                t' = t(R'),  E' = E(R', t').
//   start        (objpose.m without initR) one step with q_i = v_i, the image points at depth 1;
//                it counts as iteration 1, the step after it as iteration 2, and so on.
//   stop         after a step, unless |E_old - E_new| / E_old > tol and E_new > kLhmEpsilon.
//   result       R and t - R p_mean (the translation of the un-centred object): cam_from_world,
//                X_cam = R p + t.
// With all w_i = 1 this is objpose.m itself: W = n and G = (1/n) (I - (1/n) sum V_i)^-1. A point
// with w_i = 0 is removed. kLhmEpsilon is absolute, like objpose.m's EPSILON: the accuracy it stops
// at depends on the unit of the object points.
//
// Preconditions: validate(c) holds (finite coordinates, weights >= 0); max_iterations >= 1.
// Status: kTooFewPoints when fewer than 3 points have w_i > 0. kDegenerate when sum w_i (I - V_i)
// is (nearly) singular (all sight rays alike), when an M has rank < 2 (identical or collinear
// object points) or when a value is not finite. kNotConverged when max_iterations steps (the start
// included) did not meet the stopping rule; the pose of the last step is returned. Otherwise kOk.
// Fills R, t, status, method = Method::kLhm and iterations (the count objpose.m returns as it);
// cost and reprojection_rms are left to the caller (solve() fills them).
// Allocates nothing: only sums over the points are kept, and the V_i are applied afresh in each
// pass.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "napose/correspondences.hpp"
#include "napose/detail/eigen_instances.hpp"
#include "napose/pose.hpp"
#include "napose/status.hpp"

namespace napose {

namespace detail {

// Relative rank threshold of the LHM kernels: sum w_i (I - V_i) counts as singular when its
// smallest eigenvalue is below this fraction of its largest (the sight rays then span less than
// about 1e-5 rad), M when its second singular value is below this fraction of its first.
constexpr double kLhmRankTol = 1e-10;

inline Eigen::Vector3d lhm_sight_ray(const Correspondences& c, int i) {
  const Eigen::Vector2d d = c.d(i);
  return Eigen::Vector3d(d.x(), d.y(), 1.0);
}

// V x for the projector V = v v^T / (v^T v) onto the sight ray v.
inline Eigen::Vector3d lhm_project(const Eigen::Vector3d& v, const Eigen::Vector3d& x) {
  return v * (v.dot(x) / v.squaredNorm());
}

// Sums of one pass: the absolute-orientation matrix M for the points q_i and, at a pose, E.
struct LhmPass {
  Eigen::Matrix3d M;
  double E;
};

// M = sum w_i p_i (q_i - q_avg)^T, accumulated as sum w_i p_i q_i^T - (sum w_i p_i) q_avg^T.
inline Eigen::Matrix3d lhm_centred_cross(const Eigen::Matrix3d& sum_wpq,
                                         const Eigen::Vector3d& sum_wp,
                                         const Eigen::Vector3d& sum_wq, double W) {
  return sum_wpq - sum_wp * (sum_wq / W).transpose();
}

// The starting step's M, with q_i = v_i.
inline Eigen::Matrix3d lhm_start_cross(const Correspondences& c, const Eigen::Vector3d& p_mean,
                                       double W) {
  Eigen::Matrix3d sum_wpq = Eigen::Matrix3d::Zero();
  Eigen::Vector3d sum_wp = Eigen::Vector3d::Zero(), sum_wq = Eigen::Vector3d::Zero();
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    if (!(w > 0.0)) continue;
    const Eigen::Vector3d p = c.p(i) - p_mean;
    const Eigen::Vector3d q = lhm_sight_ray(c, i);
    sum_wpq.noalias() += (w * p) * q.transpose();
    sum_wp += w * p;
    sum_wq += w * q;
  }
  return lhm_centred_cross(sum_wpq, sum_wp, sum_wq, W);
}

// At the pose (R, t) of the centred object: E(R, t), and the M of the next step for
// q_i = V_i (R p_i + t).
inline LhmPass lhm_pass(const Correspondences& c, const Eigen::Vector3d& p_mean, double W,
                        const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Matrix3d sum_wpq = Eigen::Matrix3d::Zero();
  Eigen::Vector3d sum_wp = Eigen::Vector3d::Zero(), sum_wq = Eigen::Vector3d::Zero();
  double E = 0.0;
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    if (!(w > 0.0)) continue;
    const Eigen::Vector3d p = c.p(i) - p_mean;
    const Eigen::Vector3d x = R * p + t;
    const Eigen::Vector3d q = lhm_project(lhm_sight_ray(c, i), x);
    E += w * (x - q).squaredNorm();
    sum_wpq.noalias() += (w * p) * q.transpose();
    sum_wp += w * p;
    sum_wq += w * q;
  }
  return {lhm_centred_cross(sum_wpq, sum_wp, sum_wq, W), E};
}

// Absolute orientation: the rotation R maximizing trace(R M), i.e. minimizing
// sum w_i ||R p_i - (q_i - q_avg)||^2. False when M is not finite or has rank < 2.
inline bool lhm_absolute_orientation(const Eigen::Matrix3d& M, Eigen::Matrix3d& R) {
  if (!M.allFinite()) return false;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d& s = svd.singularValues();
  if (!(s(1) > kLhmRankTol * s(0))) return false;
  Eigen::Matrix3d V = svd.matrixV();
  R = V * svd.matrixU().transpose();
  if (R.determinant() < 0.0) {
    V.col(2) = -V.col(2);
    R = V * svd.matrixU().transpose();
  }
  return true;
}

// t(R) = G sum w_i V_i R p_i over the centred object points.
inline Eigen::Vector3d lhm_translation(const Correspondences& c, const Eigen::Vector3d& p_mean,
                                       const Eigen::Matrix3d& G, const Eigen::Matrix3d& R) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    if (!(w > 0.0)) continue;
    sum += w * lhm_project(lhm_sight_ray(c, i), R * (c.p(i) - p_mean));
  }
  return G * sum;
}

// G = (sum w_i (I - V_i))^-1. False when that symmetric positive semi-definite matrix is not finite
// or (nearly) singular.
inline bool lhm_translation_factor(const Correspondences& c, double W, Eigen::Matrix3d& G) {
  Eigen::Matrix3d A = W * Eigen::Matrix3d::Identity();
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    if (!(w > 0.0)) continue;
    const Eigen::Vector3d v = lhm_sight_ray(c, i);
    A.noalias() -= (w / v.squaredNorm()) * v * v.transpose();
  }
  if (!A.allFinite()) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
  if (eig.info() != Eigen::Success) return false;
  const Eigen::Vector3d& lambda = eig.eigenvalues();  // ascending
  if (!(lambda(0) > kLhmRankTol * lambda(2))) return false;
  G = eig.eigenvectors() * lambda.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  return true;
}

}  // namespace detail

inline PoseResult lhm(const Correspondences& c, double tol = kDefaultLhmTol,
                      int max_iterations = 1000) {
  PoseResult result;
  result.method = Method::kLhm;

  int effective = 0;
  double W = 0.0;
  Eigen::Vector3d sum_wp = Eigen::Vector3d::Zero();
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    if (!(w > 0.0)) continue;
    ++effective;
    W += w;
    sum_wp += w * c.p(i);
  }
  if (effective < 3) {
    result.status = Status::kTooFewPoints;
    return result;
  }
  const Eigen::Vector3d p_mean = sum_wp / W;

  result.status = Status::kDegenerate;
  Eigen::Matrix3d G;
  if (!detail::lhm_translation_factor(c, W, G)) return result;

  // Start: the image points at depth 1.
  Eigen::Matrix3d R;
  if (!detail::lhm_absolute_orientation(detail::lhm_start_cross(c, p_mean, W), R)) return result;
  Eigen::Vector3d t = detail::lhm_translation(c, p_mean, G, R);
  detail::LhmPass pass = detail::lhm_pass(c, p_mean, W, R, t);
  int it = 1;
  result.R = R;
  result.t = t - R * p_mean;
  result.iterations = it;
  if (!std::isfinite(pass.E)) return result;

  double old_err = pass.E;
  result.status = Status::kNotConverged;
  while (it < max_iterations) {
    if (!detail::lhm_absolute_orientation(pass.M, R)) {
      result.status = Status::kDegenerate;
      return result;
    }
    t = detail::lhm_translation(c, p_mean, G, R);
    pass = detail::lhm_pass(c, p_mean, W, R, t);
    ++it;
    result.R = R;
    result.t = t - R * p_mean;
    result.iterations = it;
    const double new_err = pass.E;
    if (!std::isfinite(new_err)) {
      result.status = Status::kDegenerate;
      return result;
    }
    if (!(std::abs((old_err - new_err) / old_err) > tol && new_err > kLhmEpsilon)) {
      result.status = Status::kOk;
      return result;
    }
    old_err = new_err;
  }
  return result;
}

}  // namespace napose
