// napose/so3.hpp: the rotation helpers the solvers share: the cross-product matrix, the closest
// rotation to a matrix (Lemma 1 with det = +1), the closed-form rotation nearest alpha I + hat(w)
// (Theorem 6, step 6), and the rotation vector (OpenCV's Rodrigues convention).
#pragma once

#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "napose/detail/eigen_instances.hpp"

namespace napose {

// hat(w) x = w cross x.
inline Eigen::Matrix3d hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d W;
  W << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  return W;
}

// The rotation closest to A in the Frobenius norm (Lemma 1 for l = m = 3, restricted to SO(3)):
// R = U V^T from the SVD A = U S V^T; when det(U V^T) < 0 the last column of U is negated
// (the column of the smallest singular value), which keeps R the closest matrix of det +1.
inline Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& A) {
  // NaN for a non-finite A: Eigen's SVD would leave U and V uninitialized.
  if (!A.allFinite()) return Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0.0) U.col(2) = -U.col(2);
  return U * V.transpose();
}

// The rotation closest to alpha I + hat(w) for alpha > 0: the rotation about w / |w| by the angle
// atan2(|w|, alpha). (alpha I + hat(w) = sqrt(alpha^2 + |w|^2) times that rotation restricted to
// the plane orthogonal to w, and alpha along w, so its polar factor is this rotation; no SVD
// needed.)
inline Eigen::Matrix3d rotation_from_alpha_w(double alpha, const Eigen::Vector3d& w) {
  const double norm_w = w.norm();
  if (norm_w == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(std::atan2(norm_w, alpha), w / norm_w).toRotationMatrix();
}

// R = exp(hat(r)): the rotation by the angle |r| (radians) about r / |r|; the identity for r = 0.
inline Eigen::Matrix3d rotation_from_vector(const Eigen::Vector3d& r) {
  const double angle = r.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
}

// The rotation vector r of R (R = exp(hat(r)), |r| in [0, pi] radians), OpenCV's Rodrigues
// convention. Precondition: R a rotation (finite, orthonormal, det +1).
inline Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(Eigen::Quaterniond(R).normalized());
  return aa.angle() * aa.axis();
}

}  // namespace napose
