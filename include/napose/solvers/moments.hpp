// napose/solvers/moments.hpp: the single pass over the points that every closed form and the
// iteration use.
//
// Every sum the solvers need, sum Q_i, sum Q_i N_i and sum N_i^T Q_i N_i (Theorem 5),
// sum w_i p_i p_i^T and sum w_i d_i p_i^T (Theorem 4), is a linear combination of the moments
//   S2[k] = sum_i a_ik p~_i p~_i^T,  m1[k] = sum_i a_ik p~_i,  m0[k] = sum_i a_ik,
// where Q_i = B_i^T B_i = sum_k a_ik E_k in a basis of constant matrices E_k of the camera model,
// and p~_i = p_i - c are the points about their weighted centroid c (centring keeps the sums well
// conditioned and leaves Omega unchanged).
//
// Pinhole (Moments, 4 terms): with B_i = sqrt(w_i) [P2 - d_i z^T] (Theorem 5, f = 1, d_i = (u_i,
// v_i)),
//   Q_i = w_i (E_0 + u_i E_u + v_i E_v + (u_i^2 + v_i^2) E_r),
//   E_0 = diag(1, 1, 0), E_u = -(e1 e3^T + e3 e1^T), E_v = -(e2 e3^T + e3 e2^T), E_r = e3 e3^T,
// so a_i = w_i (1, u_i, v_i, u_i^2 + v_i^2), and m1[0] = 0. The spread of the image points about
// their weighted centroid d_avg, s = sum w_i |d_i - d_avg|^2, is kept as well: sum Q_i is singular
// as s -> 0, and computing s from m0 would cancel (m0[3] - |m0[1..2]|^2 / m0[0]).
// Cost: one pass for the centroids, one pass of about 45 multiply-adds per point.
//
// Bearings (BearingMoments, 6 terms): with B_i = sqrt(w_i) times a 2x3 orthonormal basis of the
// plane orthogonal to the unit bearing b_i, Q_i = w_i (I - b_i b_i^T), in the basis E = e1 e1^T, e2
// e2^T, e3 e3^T, e1 e2^T + e2 e1^T, e1 e3^T + e3 e1^T, e2 e3^T + e3 e2^T with
//   a_i = w_i (by^2 + bz^2, bx^2 + bz^2, bx^2 + by^2, -bx by, -bx bz, -by bz)
// (the diagonal so, not as 1 - b^2, which would cancel). The bearings are read in a working frame
// whose z axis is the principal axis of sum w_i b_i b_i^T, signed towards the mean bearing
// (`frame`, the rotation from the view's camera frame into it). When the field of view is narrow,
// sum Q_i is nearly singular along that axis; in this frame its small eigenvalue is the entry
// sum w_i (bx^2 + by^2) of small, accurately computed terms, its off-diagonal entries towards z are
// smaller still, and beta = (sum Q_i)^-1 by blocks (solvers/theorem5_perspective.hpp) keeps every
// digit, the way the pinhole path keeps them with s. Cost: one pass for the centroid and the axis,
// one pass of about 70 multiply-adds per point.
//
// Nothing is allocated.
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "napose/correspondences.hpp"
#include "napose/detail/eigen_instances.hpp"

namespace napose {

// What both camera models share: the moments of K terms and the plain weighted statistics.
template <int K>
struct QMoments {
  static constexpr int kTerms = K;
  std::array<Eigen::Matrix3d, K> S2;
  std::array<Eigen::Vector3d, K> m1;
  Eigen::Matrix<double, K, 1> m0;
  Eigen::Vector3d centroid;  // c = sum w_i p_i / sum w_i, world frame
  Eigen::Matrix3d scatter;   // sum w_i p~_i p~_i^T
  double weight_sum = 0.0;   // sum w_i
  int num_effective = 0;     // points with w_i > 0
};

// Pinhole moments (k = 0: 1, 1: u, 2: v, 3: u^2 + v^2).
struct Moments : QMoments<4> {
  Eigen::Vector2d image_centroid;  // d_avg = sum w_i d_i / sum w_i
  double image_spread = 0.0;       // s = sum w_i |d_i - d_avg|^2

  // The constant matrices E_k of Q_i = sum_k a_ik E_k.
  static const std::array<Eigen::Matrix3d, 4>& basis() {
    static const std::array<Eigen::Matrix3d, 4> E = [] {
      std::array<Eigen::Matrix3d, 4> b;
      b[0] << 1, 0, 0, 0, 1, 0, 0, 0, 0;
      b[1] << 0, 0, -1, 0, 0, 0, -1, 0, 0;
      b[2] << 0, 0, 0, 0, 0, -1, 0, -1, 0;
      b[3] << 0, 0, 0, 0, 0, 0, 0, 0, 1;
      return b;
    }();
    return E;
  }
};

// Bearing moments, in the working frame (see above).
struct BearingMoments : QMoments<6> {
  // Rotation from the camera frame of the view the moments came from into the working frame: the
  // moments describe the view whose frame is `frame * c.frame` (working_view()).
  Eigen::Matrix3d frame = Eigen::Matrix3d::Identity();

  static const std::array<Eigen::Matrix3d, 6>& basis() {
    static const std::array<Eigen::Matrix3d, 6> E = [] {
      std::array<Eigen::Matrix3d, 6> b;
      b[0] << 1, 0, 0, 0, 0, 0, 0, 0, 0;
      b[1] << 0, 0, 0, 0, 1, 0, 0, 0, 0;
      b[2] << 0, 0, 0, 0, 0, 0, 0, 0, 1;
      b[3] << 0, 1, 0, 1, 0, 0, 0, 0, 0;
      b[4] << 0, 0, 1, 0, 0, 0, 1, 0, 0;
      b[5] << 0, 0, 0, 0, 0, 1, 0, 1, 0;
      return b;
    }();
    return E;
  }
};

namespace detail {

// Row k of acc is sum_i a_ik [xx xy xz yy yz zz x y z 1] of p~_i.
template <int K>
void unpack_moments(const Eigen::Matrix<double, K, 10>& acc, QMoments<K>* m) {
  for (int k = 0; k < K; ++k) {
    const auto r = acc.row(k);
    m->S2[k] << r(0), r(1), r(2), r(1), r(3), r(4), r(2), r(4), r(5);
    m->m1[k] = r.template segment<3>(6).transpose();
    m->m0[k] = r(9);
  }
}

inline Eigen::Matrix<double, 10, 1> point_monomials(const Eigen::Vector3d& p) {
  Eigen::Matrix<double, 10, 1> q;
  q << p.x() * p.x(), p.x() * p.y(), p.x() * p.z(), p.y() * p.y(), p.y() * p.z(), p.z() * p.z(),
      p.x(), p.y(), p.z(), 1.0;
  return q;
}

// The working frame of the bearings: rows e_x, e_y, e_z, with e_z the eigenvector of the largest
// eigenvalue of sum_wbb = sum w_i b_i b_i^T (sign: towards sum_wb = sum w_i b_i).
inline Eigen::Matrix3d bearing_frame(const Eigen::Matrix3d& sum_wbb,
                                     const Eigen::Vector3d& sum_wb) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(sum_wbb);
  Eigen::Vector3d z = eig.eigenvectors().col(2);
  if (z.dot(sum_wb) < 0.0) z = -z;
  const Eigen::Vector3d x = eig.eigenvectors().col(1);
  Eigen::Matrix3d frame;
  frame << x.transpose(), z.cross(x).transpose(), z.transpose();
  return frame;
}

}  // namespace detail

// Precondition: validate(c) holds. A zero weight removes its point.
// The weights are summed as weight_scale() scales them (correspondences.hpp).
inline Moments accumulate_moments(const Correspondences& c) {
  const WeightScale scale = weight_scale(c);
  Moments m;
  double sum_w = 0.0;
  Eigen::Vector3d sum_wp = Eigen::Vector3d::Zero();
  Eigen::Vector2d sum_wd = Eigen::Vector2d::Zero();
  for (int i = 0; i < c.n; ++i) {
    const double w = scale(c.w(i));
    sum_w += w;
    sum_wp += w * c.p(i);
    sum_wd += w * c.d(i);
    m.num_effective += w > 0.0;
  }
  const double inv_w = sum_w > 0.0 ? 1.0 / sum_w : 0.0;
  m.centroid = inv_w * sum_wp;
  m.image_centroid = inv_w * sum_wd;

  Eigen::Matrix<double, 4, 10> acc = Eigen::Matrix<double, 4, 10>::Zero();
  for (int i = 0; i < c.n; ++i) {
    const double w = scale(c.w(i));
    const Eigen::Vector2d d = c.d(i);
    const Eigen::Vector3d p = c.p(i) - m.centroid;
    const Eigen::Vector4d a(w, w * d.x(), w * d.y(), w * d.squaredNorm());
    acc.noalias() += a * detail::point_monomials(p).transpose();
    m.image_spread += w * (d - m.image_centroid).squaredNorm();
  }
  detail::unpack_moments(acc, &m);
  m.scatter = m.S2[0];
  m.weight_sum = m.m0[0];
  return m;
}

// Precondition: validate(c) holds. A zero weight removes its point.
// The weights are summed as weight_scale() scales them (correspondences.hpp).
inline BearingMoments accumulate_moments(const BearingCorrespondences& c) {
  const WeightScale scale = weight_scale(c);
  BearingMoments m;
  double sum_w = 0.0;
  Eigen::Vector3d sum_wp = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_wb = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_wbb = Eigen::Matrix3d::Zero();
  for (int i = 0; i < c.n; ++i) {
    const double w = scale(c.w(i));
    const Eigen::Vector3d b = c.b(i);
    sum_w += w;
    sum_wp += w * c.p(i);
    sum_wb += w * b;
    sum_wbb.noalias() += (w * b) * b.transpose();
    m.num_effective += w > 0.0;
  }
  m.centroid = (sum_w > 0.0 ? 1.0 / sum_w : 0.0) * sum_wp;
  m.weight_sum = sum_w;
  m.frame = detail::bearing_frame(sum_wbb, sum_wb);

  BearingCorrespondences working = c;
  working.frame = m.frame * c.frame;
  Eigen::Matrix<double, 6, 10> acc = Eigen::Matrix<double, 6, 10>::Zero();
  for (int i = 0; i < c.n; ++i) {
    const double w = scale(working.w(i));
    const Eigen::Vector3d b = working.b(i);
    const Eigen::Vector3d wb = w * b;
    Eigen::Matrix<double, 6, 1> a;
    a << w * (b.y() * b.y() + b.z() * b.z()), w * (b.x() * b.x() + b.z() * b.z()),
        w * (b.x() * b.x() + b.y() * b.y()), -wb.x() * b.y(), -wb.x() * b.z(), -wb.y() * b.z();
    acc.noalias() += a * detail::point_monomials(working.p(i) - m.centroid).transpose();
  }
  detail::unpack_moments(acc, &m);
  m.scatter = 0.5 * (m.S2[0] + m.S2[1] + m.S2[2]);
  return m;
}

// The view the bearing moments describe: c with its bearings in the working frame.
inline BearingCorrespondences working_view(const BearingCorrespondences& c,
                                           const BearingMoments& m) {
  BearingCorrespondences working = c;
  working.frame = m.frame * c.frame;
  return working;
}

}  // namespace napose
