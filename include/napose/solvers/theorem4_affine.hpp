// napose/solvers/theorem4_affine.hpp: Theorem 4, the closed form for an affine (weak-perspective)
// camera.
//
// Minimizes (11) J = sum w_i || P2 (R p_i + t) / t_z - d_i ||^2 (f = 1) to second order:
//   A = D~ P~^+ = (sum w_i d~_i p~_i^T)(sum w_i p~_i p~_i^T)^-1   (2x3),  A = U [S0 0] V^T,
//   P2 R = U V1^T = [x^T; y^T],  R = [x^T; y^T; (x cross y)^T],  s = (s1 + s2) / 2,
//   t_z = 1 / s,  P2 t = d_avg / s - P2 R p_avg                                         (12)
// (as in (2), t_z is the depth of the object's origin, not of its centroid), with p~_i = p_i -
// p_avg, d~_i = d_i - d_avg (weighted centroids). Both sums come from the moments
// (solvers/moments.hpp): sum w p~ p~^T = S2[0], sum w d~ p~^T = [m1[1]^T; m1[2]^T] (p~ centred).
// Exact on data from the affine camera (2). Preconditions: rank(P~) = 3 (non-coplanar points) and A
// of rank 2.
//
// Bearings: Theorem 4 on their gnomonic image d_i = (bx / bz, by / bz) in the working frame of the
// moments (z along the principal axis of the bearings), with the weights w_i bz^2, so that every
// sum is one of the bearing moments: sum w bz^2 = (m0[0] + m0[1] - m0[2]) / 2, likewise for S2 and
// m1, and sum w bz^2 d p~^T = -[m1[4]^T; m1[5]^T]. A start for Theorem 6, like the pinhole one;
// points far from the axis weigh little, and a point behind the image plane (bz < 0) enters at its
// antipode.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "napose/detail/eigen_instances.hpp"
#include "napose/solvers/moments.hpp"

namespace napose {

struct AffinePose {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;  // cam_from_world: X_i = R p_i + t
};

// The sums of Theorem 4, about the weighted centroids of its own weights.
struct AffineMoments {
  Eigen::Matrix3d P;               // sum w p~ p~^T
  Eigen::Matrix<double, 2, 3> DP;  // sum w d~ p~^T
  Eigen::Vector3d centroid;        // p_avg, world frame
  Eigen::Vector2d d_avg;
};

inline AffineMoments affine_moments(const Moments& m) {
  AffineMoments a;
  a.P = m.S2[0];
  a.DP << m.m1[1].transpose(), m.m1[2].transpose();
  a.centroid = m.centroid;
  a.d_avg << m.m0[1] / m.m0[0], m.m0[2] / m.m0[0];
  return a;
}

// The weights w bz^2, re-centred at their own centroid (parallel axes).
inline AffineMoments affine_moments(const BearingMoments& m) {
  const double W = 0.5 * (m.m0[0] + m.m0[1] - m.m0[2]);
  const Eigen::Vector3d sum_p = 0.5 * (m.m1[0] + m.m1[1] - m.m1[2]);
  AffineMoments a;
  a.d_avg << -m.m0[4] / W, -m.m0[5] / W;
  a.P = 0.5 * (m.S2[0] + m.S2[1] - m.S2[2]) - sum_p * (sum_p / W).transpose();
  a.DP << -m.m1[4].transpose(), -m.m1[5].transpose();
  a.DP -= a.d_avg * sum_p.transpose();
  a.centroid = m.centroid + sum_p / W;
  return a;
}

// Returns false when P~ P~^T or A is (numerically) rank deficient or not finite.
inline bool affine_pose(const AffineMoments& m, AffinePose* out) {
  if (!(m.P.allFinite() && m.DP.allFinite() && m.d_avg.allFinite())) return false;
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(m.P);
  if (lu.rank() < 3) return false;
  const Eigen::Matrix<double, 2, 3> A = m.DP * lu.inverse();
  if (!A.allFinite()) return false;  // Eigen's SVD leaves its results uninitialized on such input
  const Eigen::JacobiSVD<Eigen::Matrix<double, 2, 3>> svd(
      A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector2d sigma = svd.singularValues();
  if (!sigma.allFinite() || !(sigma(1) > 1e-12 * sigma(0))) return false;
  const Eigen::Matrix<double, 2, 3> P2R = svd.matrixU() * svd.matrixV().leftCols<2>().transpose();
  out->R.row(0) = P2R.row(0);
  out->R.row(1) = P2R.row(1);
  out->R.row(2) = P2R.row(0).cross(P2R.row(1));
  const double s = 0.5 * (sigma(0) + sigma(1));
  out->t << m.d_avg / s - P2R * m.centroid, 1.0 / s;
  return true;
}

}  // namespace napose
