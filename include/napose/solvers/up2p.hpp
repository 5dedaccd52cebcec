// napose/solvers/up2p.hpp: the minimal pose problem with a known vertical direction (2 points),
// the problem of Z. Kukelova, M. Bujnak and T. Pajdla, "Closed-form solutions to minimal absolute
// pose problems with known vertical direction", ACCV 2010; derived here in the depths
// (docs/math.md#sec-10-5).
//
// Problem: world points x_1, x_2, unit bearings y_1, y_2 of their sight rays, the world's up u and
// the camera's up v (unit vectors); find every pose cam_from_world (R, t) with R u = v and
// lambda_i y_i = R x_i + t, lambda_i > 0 (4 unknowns, R's angle about u and t, for 4 equations).
// With d = x_1 - x_2 and e = lambda_1 y_1 - lambda_2 y_2 = R d, R preserves lengths and heights
// (v . R d = (R^T v) . d = u . d), so the depths satisfy
//   lambda_1 (v . y_1) - lambda_2 (v . y_2) = u . d          (a line in (lambda_1, lambda_2)),
//   |lambda_1 y_1 - lambda_2 y_2|^2 = |d|^2                  (a conic),
// and conversely every such pair gives one R with R u = v, R d = e (e and d have the same height
// and the same horizontal length): the one that takes the orthonormal frame (u, h_d, u x h_d) to
// (v, h_e, v x h_e), h_d and h_e the unit horizontal parts of d and e; t = lambda_i y_i - R x_i.
// On the line lambda = lambda_0 + s w (lambda_0 its point nearest the origin, w its unit
// direction), e = P + s D and the conic is the quadratic
//   |D|^2 s^2 + 2 (P . D) s + |P|^2 - |d|^2 = 0,
// so there are at most 2 poses (the paper's formulation in tan(theta / 2) reaches a quadratic
// too). The pose is exact up to rounding: R u = v holds to the last bits.
//
// Preconditions: finite inputs, unit bearings, unit u and v. Returns up to kMaxUp2pSolutions poses
// with both depths positive (none when the conic misses the line, kOk); Status::kDegenerate (no
// solutions) when the world points are (nearly) on one vertical line or coincide (the angle is
// free), both bearings are (nearly) horizontal (the line is undetermined), or the bearings
// (nearly) coincide or are opposite (only a combination of the depths is determined).
// No heap allocation, no exceptions.
#pragma once

#include <array>
#include <cmath>

#include <Eigen/Core>

#include "napose/status.hpp"

namespace napose {

constexpr int kMaxUp2pSolutions = 2;

struct Up2pSolutions {
  std::array<Eigen::Matrix3d, kMaxUp2pSolutions> R;
  std::array<Eigen::Vector3d, kMaxUp2pSolutions> t;
  int num_solutions = 0;
  Status status =
      Status::kDegenerate;  // kOk when the sample is not degenerate (even with 0 solutions)
};

namespace detail {

// The orthonormal frame (up, h, up x h), h the unit part of `a` orthogonal to `up`.
inline Eigen::Matrix3d upright_frame(const Eigen::Vector3d& up, const Eigen::Vector3d& a) {
  Eigen::Matrix3d F;
  F.col(0) = up;
  F.col(1) = (a - up * up.dot(a)).normalized();
  F.col(2) = up.cross(F.col(1));
  return F;
}

}  // namespace detail

// Every pose with R u = v and lambda_i y_i = R x_i + t (see the top of this file).
inline Up2pSolutions up2p(const std::array<Eigen::Vector3d, 2>& x,
                          const std::array<Eigen::Vector3d, 2>& y, const Eigen::Vector3d& u,
                          const Eigen::Vector3d& v) {
  Up2pSolutions out;
  const Eigen::Vector3d d = x[0] - x[1];
  const double height = u.dot(d);
  // Points on one vertical line (or coincident): no horizontal baseline fixes the angle.
  if (!((d - height * u).squaredNorm() > 1e-20 * d.squaredNorm())) return out;
  // Coincident or opposite bearings: e is along y_1 for every depth pair.
  if (!(std::fabs(y[0].dot(y[1])) < 1.0 - 1e-14)) return out;
  // The line n . lambda = height, n = (v . y_1, -v . y_2): undetermined when both rays are
  // horizontal.
  const Eigen::Vector2d n(v.dot(y[0]), -v.dot(y[1]));
  const double n_norm = n.norm();
  if (!(n_norm > 1e-12)) return out;
  out.status = Status::kOk;

  const Eigen::Vector2d lambda0 = n * (height / (n_norm * n_norm));
  const Eigen::Vector2d w(-n(1) / n_norm, n(0) / n_norm);
  const Eigen::Vector3d P = lambda0(0) * y[0] - lambda0(1) * y[1];
  const Eigen::Vector3d D = w(0) * y[0] - w(1) * y[1];
  // a s^2 + 2 b s + c = 0.
  const double a = D.squaredNorm(), b = P.dot(D), c = P.squaredNorm() - d.squaredNorm();
  const double disc = b * b - a * c;
  if (!(disc >= 0.0)) return out;
  std::array<double, 2> s{};
  int num_s = 1;
  if (disc == 0.0) {
    s[0] = -b / a;
  } else {
    const double q = -(b + std::copysign(std::sqrt(disc), b));
    s = {q / a, c / q};
    num_s = 2;
  }
  const Eigen::Matrix3d Fd_t = detail::upright_frame(u, d).transpose();
  for (int k = 0; k < num_s; ++k) {
    const Eigen::Vector2d lambda = lambda0 + s[k] * w;
    if (!(lambda.minCoeff() > 0.0)) continue;
    const Eigen::Vector3d X1 = lambda(0) * y[0], X2 = lambda(1) * y[1];
    const Eigen::Matrix3d R = detail::upright_frame(v, X1 - X2) * Fd_t;
    if (!R.allFinite()) continue;
    out.R[out.num_solutions] = R;
    out.t[out.num_solutions] = 0.5 * (X1 + X2 - R * (x[0] + x[1]));
    ++out.num_solutions;
  }
  return out;
}

}  // namespace napose
