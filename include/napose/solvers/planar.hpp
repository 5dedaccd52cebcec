// napose/solvers/planar.hpp: planar objects (markers, chessboards), which the paper does not treat.
//
// When the centred object points are coplanar, p~_i = a_i e1 + b_i e2 in an orthonormal frame
// [e1 e2 e3] of their plane (e3 the normal, from the scatter S2[0]), and R p~_i = M (a_i, b_i)^T
// with M = R [e1 e2] (3x2, orthonormal columns). The elimination of Theorem 5 then gives a 6x6
// Omega' in vec(M) (reduced_gram<2> of the in-plane moments); rank(Omega') <= min(6, 2n - 3), so n
// >= 4 coplanar points fix M up to scale. The eigenvector of its smallest eigenvalue is projected
// on the nearest matrix with orthonormal columns (Lemma 1 transposed: U V^T of its SVD), completed
// by r3 = m1 x m2, with the sign that puts the centroid in front of the camera (z > 0; for
// bearings, in their working frame, whose z axis points towards the mean bearing).
//
// The affine case: A = D~ P~'^+ (2x2) = s P2 M. Completing its columns (a, b) to s times
// orthonormal 3-vectors needs s^2 = ((|a|^2 + |b|^2) + sqrt((|a|^2 - |b|^2)^2 + 4 (a.b)^2)) / 2 and
// depth components z1 = sqrt(s^2 - |a|^2) / s, z2 = -sign(a.b) sqrt(s^2 - |b|^2) / s, or both
// negated: the two-fold ambiguity of a planar target under weak perspective.
//
// The mirror of a pose: reflecting M through the plane orthogonal to the centroid's sight ray v,
// M' = (I - 2 v v^T) M, is exactly the other affine solution; under perspective it is a start from
// which Theorem 6 reaches the other local minimum of J.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "napose/detail/eigen_instances.hpp"
#include "napose/solvers/moments.hpp"
#include "napose/solvers/theorem4_affine.hpp"
#include "napose/solvers/theorem5_perspective.hpp"
#include "napose/types.hpp"

namespace napose {

// Columns e1, e2 span the plane of the centred points (largest spread first), e3 = e1 x e2.
template <int K>
Eigen::Matrix3d plane_basis(const QMoments<K>& m) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(m.scatter);
  Eigen::Matrix3d basis;
  basis.col(0) = eig.eigenvectors().col(2);
  basis.col(1) = eig.eigenvectors().col(1);
  basis.col(2) = basis.col(0).cross(basis.col(1));
  return basis;
}

// The rotation whose first two columns, in the plane frame, are closest to M: R = [C, c1 x c2] B^T,
// C = U V^T from the SVD of M.
inline Eigen::Matrix3d rotation_from_plane_columns(const Matrix32d& M,
                                                   const Eigen::Matrix3d& basis) {
  // NaN for a non-finite M: Eigen's SVD would leave U and V uninitialized.
  if (!M.allFinite()) return Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const Eigen::JacobiSVD<Matrix32d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Matrix32d C = svd.matrixU().leftCols<2>() * svd.matrixV().transpose();
  Eigen::Matrix3d R_plane;
  R_plane << C.col(0), C.col(1), C.col(0).cross(C.col(1));
  return R_plane * basis.transpose();
}

struct PlanarSystem {
  Matrix6d omega;
  Eigen::Matrix<double, 3, 6> T;
  Eigen::Matrix3d basis;
};

// MomentsT: Moments or BearingMoments.
template <class MomentsT>
PlanarSystem build_planar_system(const MomentsT& m, const PerspectiveSystem& sys) {
  constexpr std::size_t K = MomentsT::kTerms;
  PlanarSystem planar;
  planar.basis = plane_basis(m);
  const Eigen::Matrix<double, 3, 2> B2 = planar.basis.leftCols<2>();
  std::array<Eigen::Matrix2d, K> S2;
  std::array<Eigen::Vector2d, K> m1;
  for (std::size_t k = 0; k < K; ++k) {
    S2[k] = B2.transpose() * m.S2[k] * B2;
    m1[k] = B2.transpose() * m.m1[k];
  }
  reduced_gram<2>(MomentsT::basis(), S2, m1, sys.beta, &planar.omega, &planar.T);
  return planar;
}

// Planar Theorem 5: both signs of the eigenvector of Omega's smallest eigenvalue, the one with the
// centroid in front of the camera (t_centred z > 0) first.
inline std::array<Eigen::Matrix3d, 2> planar_perspective_rotations(const PlanarSystem& planar,
                                                                   const PerspectiveSystem& sys) {
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(planar.omega);
  const Vector6d c = eig.eigenvectors().col(0);
  const Matrix32d M = Eigen::Map<const Eigen::Matrix<double, 3, 2, Eigen::RowMajor>>(c.data());
  std::array<Eigen::Matrix3d, 2> R = {rotation_from_plane_columns(M, planar.basis),
                                      rotation_from_plane_columns(-M, planar.basis)};
  if (sys.centred_translation(R[0]).z() < 0.0) std::swap(R[0], R[1]);
  return R;
}

// Planar Theorem 4 (solvers/theorem4_affine.hpp's sums): the two weak-perspective poses. Returns
// false when A is (numerically) zero or not finite.
inline bool planar_affine_poses(const AffineMoments& m, const Eigen::Matrix3d& basis,
                                std::array<Eigen::Matrix3d, 2>* R,
                                std::array<Eigen::Vector3d, 2>* t) {
  const Eigen::Matrix<double, 3, 2> B2 = basis.leftCols<2>();
  const Eigen::Matrix2d P = B2.transpose() * m.P * B2;
  const Eigen::Matrix2d DP = m.DP * B2;
  const Eigen::Matrix2d A = DP * P.inverse();
  const double a = A.col(0).squaredNorm(), b = A.col(1).squaredNorm(), ab = A.col(0).dot(A.col(1));
  const double s2 = 0.5 * ((a + b) + std::sqrt((a - b) * (a - b) + 4.0 * ab * ab));
  if (!(s2 > 0.0) || !std::isfinite(s2)) return false;
  const double s = std::sqrt(s2);
  const double z1 = std::sqrt(std::max(0.0, s2 - a)) / s;
  const double z2 = (ab > 0.0 ? -1.0 : 1.0) * std::sqrt(std::max(0.0, s2 - b)) / s;
  const Eigen::Vector2d& d_avg = m.d_avg;
  for (int k = 0; k < 2; ++k) {
    const double sign = k == 0 ? 1.0 : -1.0;
    Matrix32d M;
    M << A / s, sign * z1, sign * z2;
    (*R)[k] = rotation_from_plane_columns(M, basis);
    (*t)[k] << d_avg / s - (*R)[k].topRows<2>() * m.centroid, 1.0 / s;
  }
  return true;
}

// sigma_3 < kNearlyFlat sigma_1 (the singular values of the centred object points, as in
// classify_object): thin enough for kAuto to add the planar starts (docs/math.md#sec-7-3). First a
// test without the eigenvalues l1 <= l2 <= l3 of the scatter: l1 = det / (l2 l3) >= 4 det / tr^2
// and l3 <= tr, so 4 det >= kNearlyFlat^2 tr^3 proves l1 >= kNearlyFlat^2 l3 (most solid objects).
constexpr double kNearlyFlat = 0.1;
template <int K>
bool nearly_flat(const QMoments<K>& m) {
  const double trace = m.scatter.trace();
  if (4.0 * m.scatter.determinant() >= kNearlyFlat * kNearlyFlat * trace * trace * trace)
    return false;
  const Eigen::Vector3d lambda =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(m.scatter, Eigen::EigenvaluesOnly)
          .eigenvalues();
  return lambda(0) < kNearlyFlat * kNearlyFlat * lambda(2);
}

// The flip of a pose: R B diag(-1, -1, 1) B^T maps a centred point a e1 + b e2 + c e3 to
// -(a R e1 + b R e2) + c R e3. With t_centred negated, a nearly flat object is reflected through
// the camera centre (the images of its points change only by their offsets c from the plane), and
// every depth changes sign.
inline Eigen::Matrix3d flipped_rotation(const Eigen::Matrix3d& R, const Eigen::Matrix3d& basis) {
  return R * basis * Eigen::Vector3d(-1.0, -1.0, 1.0).asDiagonal() * basis.transpose();
}

// The start of the other local minimum: M reflected through the plane orthogonal to the sight ray
// of the centroid (camera frame, t_centred).
inline Eigen::Matrix3d mirrored_rotation(const Eigen::Matrix3d& R, const Eigen::Vector3d& t_centred,
                                         const Eigen::Matrix3d& basis) {
  const Eigen::Vector3d v = t_centred.normalized();
  const Matrix32d M = R * basis.leftCols<2>();
  return rotation_from_plane_columns(M - 2.0 * v * (v.transpose() * M), basis);
}

}  // namespace napose
