// napose/solvers/theorem5_perspective.hpp: Theorem 5, the perspective closed form, through the 9x9
// Gram matrix Omega = F^T F accumulated in one pass (the 2n x 9 matrix F is never built).
//
// Cost (4) with f = 1, minimized over t for a fixed 3x3 matrix M in place of R:
//   min_t J(M, t) = vec(M)^T Omega vec(M),  t(M) = -beta T vec(M)            (13)
// where vec stacks the rows (v of (15)), N_i = I3 (x) p_i^T, beta = (sum Q_i)^-1, T = sum Q_i N_i,
//   Omega = sum N_i^T Q_i N_i - T^T beta T = sum_k E_k (x) S2[k] - T^T beta T,
// T = sum_k E_k (x) m1[k]^T (solvers/moments.hpp; p centred, which leaves Omega unchanged because
// beta sum Q_i = I). Theorem 5: v = the eigenvector of Omega's smallest eigenvalue, signed so that
// det(reshape(v)) > 0; R = the rotation closest to reshape(v) (Lemma 1); t from (13).
// The same holds for bearings (Q_i = w_i (I - b_i b_i^T), J = sum w_i ||(I - b_i b_i^T) X_i||^2),
// in the working frame of their moments: R and t are then the pose in that frame.
// Preconditions: sum Q_i invertible (the image points span more than one sight ray); for a unique
// v, n >= 6 non-coplanar points (rank(Omega) <= min(9, 2n - 3), docs/math.md#sec-4-4).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "napose/detail/eigen_instances.hpp"
#include "napose/so3.hpp"
#include "napose/solvers/moments.hpp"
#include "napose/types.hpp"

namespace napose {

// Row-stacked vec(M) (the paper's v) and its inverse.
inline Vector9d vec_rows(const Eigen::Matrix3d& M) {
  Vector9d v;
  v << M.row(0).transpose(), M.row(1).transpose(), M.row(2).transpose();
  return v;
}
inline Eigen::Matrix3d unvec_rows(const Vector9d& v) {
  Eigen::Matrix3d M;
  M << v.segment<3>(0).transpose(), v.segment<3>(3).transpose(), v.segment<3>(6).transpose();
  return M;
}

// The quadratic form of the cost after eliminating t, in the frame of the centred object points.
struct PerspectiveSystem {
  Matrix9d omega;
  Eigen::Matrix<double, 3, 9> T;
  Eigen::Matrix3d beta;      // (sum Q_i)^-1
  Eigen::Vector3d centroid;  // of the object points (world frame)

  // (13) for the centred points: X_i = R (p_i - c) + t_centred.
  Eigen::Vector3d centred_translation(const Eigen::Matrix3d& R) const {
    return -beta * (T * vec_rows(R));
  }
  // cam_from_world translation: R p_i + t = R (p_i - c) + t_centred.
  Eigen::Vector3d translation(const Eigen::Matrix3d& R) const {
    return centred_translation(R) - R * centroid;
  }
  // min_t J(R, t) of (4).
  double cost(const Eigen::Matrix3d& R) const {
    const Vector9d v = vec_rows(R);
    return v.dot(omega * v);
  }
};

// beta = (sum Q_i)^-1 in closed form. With W = m0[0] and s = image_spread / W,
// sum Q_i = W [I2, -d_avg; -d_avg^T, s + |d_avg|^2], whose inverse by blocks (Schur complement s)
// is beta = [I2 + d_avg d_avg^T / s, d_avg / s; d_avg^T / s, 1 / s] / W. Inverting sum Q_i
// numerically instead loses the digits of s on distant scenes, where s is tiny beside |d_avg|^2.
// Returns false when s vanishes (all image points on one sight ray).
inline bool sum_q_inverse(const Moments& m, Eigen::Matrix3d* beta) {
  const double W = m.m0[0];
  const double s = m.image_spread / W;
  const Eigen::Vector2d& d = m.image_centroid;
  if (!(s > 1e-24 * (1.0 + d.squaredNorm())) || !std::isfinite(s)) return false;
  beta->topLeftCorner<2, 2>() = Eigen::Matrix2d::Identity() + d * d.transpose() / s;
  beta->topRightCorner<2, 1>() = d / s;
  beta->bottomLeftCorner<1, 2>() = d.transpose() / s;
  (*beta)(2, 2) = 1.0 / s;
  *beta /= W;
  return true;
}

// beta for bearings, in the working frame (solvers/moments.hpp): sum Q_i = [A, g; g^T, c] with A
// (2x2) of eigenvalues >= W / 3, g and c small when the field of view is narrow, all computed
// without cancellation. By blocks with the Schur complement S = c - g^T A^-1 g: beta = [A^-1 + h
// h^T / S, -h / S; -h^T / S, 1 / S], h = A^-1 g. Returns false when S vanishes (all bearings on one
// line through the camera centre).
inline bool sum_q_inverse(const BearingMoments& m, Eigen::Matrix3d* beta) {
  const Eigen::Matrix<double, 6, 1>& q = m.m0;
  Eigen::Matrix2d A;
  A << q(0), q(3), q(3), q(1);
  const Eigen::Vector2d g(q(4), q(5));
  const double det = A.determinant();
  if (!(det > 0.0)) return false;
  Eigen::Matrix2d A_inv;
  A_inv << A(1, 1), -A(0, 1), -A(1, 0), A(0, 0);
  A_inv /= det;
  const Eigen::Vector2d h = A_inv * g;
  const double S = q(2) - g.dot(h);
  if (!(S > 1e-24 * m.weight_sum) || !std::isfinite(S)) return false;
  beta->topLeftCorner<2, 2>() = A_inv + h * h.transpose() / S;
  beta->topRightCorner<2, 1>() = -h / S;
  beta->bottomLeftCorner<1, 2>() = -h.transpose() / S;
  (*beta)(2, 2) = 1.0 / S;
  return true;
}

// The Gram matrix of Theorem 5 with t eliminated, for points in D coordinates (D = 3, or 2 for the
// in-plane coordinates of a planar object) and the K-term basis E of a camera model: M (3 x D) maps
// them into the camera frame, vec(M) stacks its rows, and min_t J(M, t) = vec(M)^T omega vec(M)
// with
//   omega = sum_k E_k (x) S2[k] - T^T beta T,  T = sum_k E_k (x) m1[k]^T,  t(M) = -beta T vec(M).
template <int D, std::size_t K>
void reduced_gram(const std::array<Eigen::Matrix3d, K>& E,
                  const std::array<Eigen::Matrix<double, D, D>, K>& S2,
                  const std::array<Eigen::Matrix<double, D, 1>, K>& m1, const Eigen::Matrix3d& beta,
                  Eigen::Matrix<double, 3 * D, 3 * D>* omega, Eigen::Matrix<double, 3, 3 * D>* T) {
  omega->setZero();
  T->setZero();
  for (std::size_t k = 0; k < K; ++k)
    for (int r = 0; r < 3; ++r)
      for (int s = 0; s < 3; ++s) {
        if (E[k](r, s) == 0.0) continue;
        omega->template block<D, D>(D * r, D * s) += E[k](r, s) * S2[k];
        T->template block<1, D>(r, D * s) += E[k](r, s) * m1[k].transpose();
      }
  const Eigen::Matrix<double, 3 * D, 3> Tt_beta = T->transpose() * beta;
  *omega -= Tt_beta.lazyProduct(*T);  // coefficient-wise: no blocked product set-up for this size
  *omega = 0.5 * (*omega + omega->transpose()).eval();
}

// Returns false when sum Q_i is singular (all image points on one sight ray) or not finite.
// MomentsT: Moments or BearingMoments.
template <class MomentsT>
bool build_perspective_system(const MomentsT& m, PerspectiveSystem* sys) {
  if (!sum_q_inverse(m, &sys->beta)) return false;
  reduced_gram<3>(MomentsT::basis(), m.S2, m.m1, sys->beta, &sys->omega, &sys->T);
  sys->centroid = m.centroid;
  return sys->omega.allFinite();
}

// Theorem 5's projection of an eigenvector onto SO(3), as the paper prints it: sign so that
// det(reshape(v)) > 0, then the closest rotation.
inline Eigen::Matrix3d rotation_from_eigenvector(const Vector9d& v) {
  const Eigen::Matrix3d A = unvec_rows(v);
  return nearest_rotation(A.determinant() >= 0.0 ? A : Eigen::Matrix3d(-A));
}

// Theorem 5: the rotation from the eigenvector of Omega's smallest eigenvalue.
inline Eigen::Matrix3d perspective_rotation(const PerspectiveSystem& sys) {
  const Eigen::SelfAdjointEigenSolver<Matrix9d> eig(sys.omega);
  return rotation_from_eigenvector(eig.eigenvectors().col(0));
}

// Omega of Theorem 5 for c (normalized coordinates); equals F^T F of the paper. Zero when sum Q_i
// is singular.
inline Matrix9d perspective_omega(const Correspondences& c) {
  PerspectiveSystem sys;
  if (!build_perspective_system(accumulate_moments(c), &sys)) return Matrix9d::Zero();
  return sys.omega;
}

}  // namespace napose
