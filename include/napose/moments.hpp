// napose/moments.hpp: the single pass over the points that every closed form and the iteration use.
//
// With B_i = sqrt(w_i) [P2 - d_i z^T] (Theorem 5, f = 1, d_i = (u_i, v_i)), Q_i = B_i^T B_i is
//   Q_i = w_i (E_0 + u_i E_u + v_i E_v + (u_i^2 + v_i^2) E_r),
//   E_0 = diag(1, 1, 0), E_u = -(e1 e3^T + e3 e1^T), E_v = -(e2 e3^T + e3 e2^T), E_r = e3 e3^T,
// so every sum the solvers need, sum Q_i, sum Q_i N_i and sum N_i^T Q_i N_i (Theorem 5),
// sum w_i p_i p_i^T and sum w_i d_i p_i^T (Theorem 4), is a linear combination of the moments
//   S2[k] = sum_i a_ik p~_i p~_i^T,  m1[k] = sum_i a_ik p~_i,  m0[k] = sum_i a_ik,
// with a_i = w_i (1, u_i, v_i, u_i^2 + v_i^2) and p~_i = p_i - c the points about their weighted
// centroid c (centring keeps the sums well conditioned and makes m1[0] = 0). The spread of the
// image points about their weighted centroid d_avg, s = sum w_i |d_i - d_avg|^2, is kept as well:
// sum Q_i is singular as s -> 0, and computing s from m0 would cancel (m0[3] - |m0[1..2]|^2 / m0[0]).
// Cost: one pass for the centroids, one pass of about 45 multiply-adds per point; nothing is
// allocated.
#pragma once

#include <array>

#include <Eigen/Core>

#include "napose/correspondences.hpp"

namespace napose {

struct Moments {
  std::array<Eigen::Matrix3d, 4> S2;
  std::array<Eigen::Vector3d, 4> m1;
  Eigen::Vector4d m0;
  Eigen::Vector3d centroid;        // c = sum w_i p_i / sum w_i, world frame
  Eigen::Vector2d image_centroid;  // d_avg = sum w_i d_i / sum w_i
  double image_spread = 0.0;       // s = sum w_i |d_i - d_avg|^2
  int num_effective = 0;     // points with w_i > 0
};

// The constant matrices E_k of Q_i = sum_k a_ik E_k (k = 0: 1, 1: u, 2: v, 3: u^2 + v^2).
inline const std::array<Eigen::Matrix3d, 4>& q_basis() {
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

// Precondition: validate(c) holds. A zero weight removes its point.
inline Moments accumulate_moments(const Correspondences& c) {
  Moments m;
  double sum_w = 0.0;
  Eigen::Vector3d sum_wp = Eigen::Vector3d::Zero();
  Eigen::Vector2d sum_wd = Eigen::Vector2d::Zero();
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    sum_w += w;
    sum_wp += w * c.p(i);
    sum_wd += w * c.d(i);
    m.num_effective += w > 0.0;
  }
  const double inv_w = sum_w > 0.0 ? 1.0 / sum_w : 0.0;
  m.centroid = inv_w * sum_wp;
  m.image_centroid = inv_w * sum_wd;

  // Row k of `acc` is sum_i a_ik [xx xy xz yy yz zz x y z 1] of p~_i.
  Eigen::Matrix<double, 4, 10> acc = Eigen::Matrix<double, 4, 10>::Zero();
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    const Eigen::Vector2d d = c.d(i);
    const Eigen::Vector3d p = c.p(i) - m.centroid;
    const Eigen::Vector4d a(w, w * d.x(), w * d.y(), w * d.squaredNorm());
    Eigen::Matrix<double, 10, 1> q;
    q << p.x() * p.x(), p.x() * p.y(), p.x() * p.z(), p.y() * p.y(), p.y() * p.z(), p.z() * p.z(),
        p.x(), p.y(), p.z(), 1.0;
    acc.noalias() += a * q.transpose();
    m.image_spread += w * (d - m.image_centroid).squaredNorm();
  }
  for (int k = 0; k < 4; ++k) {
    const auto r = acc.row(k);
    m.S2[k] << r(0), r(1), r(2), r(1), r(3), r(4), r(2), r(4), r(5);
    m.m1[k] = r.segment<3>(6).transpose();
    m.m0[k] = r(9);
  }
  return m;
}

}  // namespace napose
