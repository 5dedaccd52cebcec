// napose/affine.hpp: Theorem 4, the closed form for an affine (weak-perspective) camera.
//
// Minimizes (11) J = sum w_i || P2 (R p_i + t) / t_z - d_i ||^2 (f = 1) to second order:
//   A = D~ P~^+ = (sum w_i d~_i p~_i^T)(sum w_i p~_i p~_i^T)^-1   (2x3),  A = U [S0 0] V^T,
//   P2 R = U V1^T = [x^T; y^T],  R = [x^T; y^T; (x cross y)^T],  s = (s1 + s2) / 2,
//   t_z = 1 / s,  P2 t = d_avg / s - P2 R p_avg                                         (12)
// (as in (2), t_z is the depth of the object's origin, not of its centroid), with p~_i = p_i - p_avg, d~_i = d_i - d_avg (weighted centroids). Both sums come from the
// moments (moments.hpp): sum w p~ p~^T = S2[0], sum w d~ p~^T = [m1[1]^T; m1[2]^T] (p~ centred).
// Exact on data from the affine camera (2). Preconditions: rank(P~) = 3 (non-coplanar points) and
// A of rank 2.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "napose/moments.hpp"

namespace napose {

struct AffinePose {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;  // cam_from_world: X_i = R p_i + t
};

// Returns false when P~ P~^T or A is (numerically) rank deficient.
inline bool affine_pose(const Moments& m, AffinePose* out) {
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(m.S2[0]);
  if (lu.rank() < 3) return false;
  Eigen::Matrix<double, 2, 3> DP;
  DP << m.m1[1].transpose(), m.m1[2].transpose();
  const Eigen::Matrix<double, 2, 3> A = DP * lu.inverse();
  const Eigen::JacobiSVD<Eigen::Matrix<double, 2, 3>> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector2d sigma = svd.singularValues();
  if (!sigma.allFinite() || !(sigma(1) > 1e-12 * sigma(0))) return false;
  const Eigen::Matrix<double, 2, 3> P2R = svd.matrixU() * svd.matrixV().leftCols<2>().transpose();
  out->R.row(0) = P2R.row(0);
  out->R.row(1) = P2R.row(1);
  out->R.row(2) = P2R.row(0).cross(P2R.row(1));
  const double s = 0.5 * (sigma(0) + sigma(1));
  const Eigen::Vector2d d_avg(m.m0[1] / m.m0[0], m.m0[2] / m.m0[0]);
  out->t << d_avg / s - P2R * m.centroid, 1.0 / s;
  return true;
}

}  // namespace napose
