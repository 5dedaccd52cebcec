// napose/solvers/p3p.hpp: the minimal pose problem (P3P) on bearing vectors, after M. Persson and
// K. Nordberg, "Lambda Twist: An Accurate Fast Robust Perspective Three Point (P3P) Solver",
// ECCV 2018 (Algorithm 1), written here from the paper's equations.
//
// Problem: world points x_1, x_2, x_3 and unit bearings y_1, y_2, y_3 of their sight rays; find
// every pose cam_from_world (R, t) with lambda_i y_i = R x_i + t, lambda_i > 0.
// Since R preserves distances, the depths Lambda = (lambda_1, lambda_2, lambda_3) satisfy (3), (4):
//   Lambda^T M_ij Lambda = a_ij,   a_ij = |x_i - x_j|^2,   b_ij = y_i . y_j,
//   M_12 = [1 -b12 0; -b12 1 0; 0 0 0], M_13 = [1 0 -b13; 0 0 0; -b13 0 1], M_23 = [0 0 0; 0 1
//   -b23; 0 -b23 1].
// Eliminating the right-hand sides gives two homogeneous conics in Lambda,
//   D_1 = a_23 M_12 - a_12 M_23,   D_2 = a_23 M_13 - a_13 M_23,   Lambda^T D_k Lambda = 0,
// whose common points are the solutions. A degenerate member D_0 = D_1 + gamma D_2 of the pencil
// (det D_0 = 0: a cubic in gamma) is a pair of planes when its two non-zero eigenvalues s_1, s_2
// have opposite signs: D_0 = s_1 e_1 e_1^T + s_2 e_2 e_2^T, so Lambda^T D_0 Lambda = 0 gives
// (e_1 -+ sqrt(-s_2 / s_1) e_2)^T Lambda = 0. On each plane, Lambda^T D_2 Lambda = 0 is a quadratic
// form in two coordinates (two lines through the origin), and one equation of (4) fixes the scale.
// The depths are then polished by Gauss-Newton on the three equations (4) (Sec. 3.8), and the pose
// follows from the triangle in both frames: R [dx_12, dx_13, dx_12 x dx_13] =
// [dy_12, dy_13, dy_12 x dy_13] with dx_ij = x_i - x_j, dy_ij = lambda_i y_i - lambda_j y_j, and
// t = lambda_1 y_1 - R x_1 (here through orthonormal frames of the two triangles, so that R is a
// rotation also when the polished depths are not exact).
//
// Differences from the paper's presentation (same equations): every real root of the cubic is
// tried, in order, until one gives a real plane pair (the paper takes one root); each plane is
// parametrized by an orthonormal basis rather than by solving for lambda_1, so that no coordinate
// of the plane's normal needs to be non-zero; the scale is taken from the equation of (4) that is
// best conditioned on the line.
//
// Preconditions: finite inputs, unit bearings. Works for any three non-collinear world points
// (three points always span a plane, so planar targets are no special case). Returns up to
// kMaxP3PSolutions poses with every depth positive; Status::kDegenerate (no solutions) when the
// world points are (nearly) collinear or coincident, or two bearings (nearly) coincide.
// No heap allocation, no exceptions.
#pragma once

#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "napose/detail/eigen_instances.hpp"
#include "napose/status.hpp"

namespace napose {

constexpr int kMaxP3PSolutions = 4;

struct P3PSolutions {
  std::array<Eigen::Matrix3d, kMaxP3PSolutions> R;
  std::array<Eigen::Vector3d, kMaxP3PSolutions> t;
  int num_solutions = 0;
  Status status =
      Status::kDegenerate;  // kOk when the sample is not degenerate (even with 0 solutions)
};

namespace detail {

// The real roots of x^3 + b x^2 + c x + d, each polished by Newton's method; returns how many
// (1 or 3; a double root counts twice).
inline int monic_cubic_roots(double b, double c, double d, std::array<double, 3>* roots) {
  // x = y - b/3: y^3 + p y + q = 0.
  const double shift = b / 3.0;
  const double p = c - b * shift;
  const double q = d - shift * c + 2.0 * shift * shift * shift;
  int count;
  const double disc = 0.25 * q * q + p * p * p / 27.0;
  if (disc > 0.0) {
    const double s = std::sqrt(disc);
    (*roots)[0] = std::cbrt(-0.5 * q + s) + std::cbrt(-0.5 * q - s) - shift;
    count = 1;
  } else {
    // Three real roots (p <= 0): y = 2 sqrt(-p/3) cos(phi/3 - 2 pi k / 3).
    const double m = std::sqrt(std::fmax(-p / 3.0, 0.0));
    const double arg = m > 0.0 ? std::fmax(-1.0, std::fmin(1.0, -0.5 * q / (m * m * m))) : 0.0;
    const double phi = std::acos(arg);
    constexpr double kTwoPiThirds = 2.0943951023931954923;
    for (int k = 0; k < 3; ++k)
      (*roots)[k] = 2.0 * m * std::cos(phi / 3.0 - kTwoPiThirds * k) - shift;
    count = 3;
  }
  for (int k = 0; k < count; ++k) {
    double x = (*roots)[k];
    for (int it = 0; it < 3; ++it) {
      const double f = ((x + b) * x + c) * x + d;
      const double df = (3.0 * x + 2.0 * b) * x + c;
      if (df == 0.0) break;
      const double next = x - f / df;
      if (!std::isfinite(next)) break;
      x = next;
    }
    (*roots)[k] = x;
  }
  return count;
}

// Residuals of (4) at Lambda.
inline Eigen::Vector3d residuals(const Eigen::Vector3d& L, const Eigen::Vector3d& a,
                                 const Eigen::Vector3d& b) {
  return {L(0) * L(0) + L(1) * L(1) - 2.0 * b(0) * L(0) * L(1) - a(0),
          L(0) * L(0) + L(2) * L(2) - 2.0 * b(1) * L(0) * L(2) - a(1),
          L(1) * L(1) + L(2) * L(2) - 2.0 * b(2) * L(1) * L(2) - a(2)};
}

// Newton steps on the square system (4) (the paper's Gauss-Newton, Sec. 3.8), each step verified:
// halved until it lowers the residual, and the polish ends when no halving does. Near a double
// root Newton converges only linearly, hence the generous cap; well-separated roots take 1 or 2.
constexpr int kPolishSteps = 30;

inline Eigen::Vector3d polish(Eigen::Vector3d L, const Eigen::Vector3d& a,
                              const Eigen::Vector3d& b) {
  Eigen::Vector3d r = residuals(L, a, b);
  double r2 = r.squaredNorm();
  const double tiny = 1e-32 * a.squaredNorm();
  for (int it = 0; it < kPolishSteps && r2 > tiny; ++it) {
    Eigen::Matrix3d J;
    J << 2.0 * (L(0) - b(0) * L(1)), 2.0 * (L(1) - b(0) * L(0)), 0.0, 2.0 * (L(0) - b(1) * L(2)),
        0.0, 2.0 * (L(2) - b(1) * L(0)), 0.0, 2.0 * (L(1) - b(2) * L(2)),
        2.0 * (L(2) - b(2) * L(1));
    if (!(std::fabs(J.determinant()) > 0.0)) break;
    const Eigen::Vector3d step = J.inverse() * r;
    bool lowered = false;
    double scale = 1.0;
    for (int halving = 0; halving < 8 && !lowered; ++halving, scale *= 0.5) {
      const Eigen::Vector3d next = L - scale * step;
      const Eigen::Vector3d r_next = residuals(next, a, b);
      const double r2_next = r_next.squaredNorm();
      if (r2_next < r2) {
        L = next;
        r = r_next;
        r2 = r2_next;
        lowered = true;
      }
    }
    if (!lowered) break;
  }
  return L;
}

// adj(A), the transposed cofactor matrix (A adj(A) = det(A) I).
inline Eigen::Matrix3d adjugate(const Eigen::Matrix3d& A) {
  Eigen::Matrix3d adj;
  adj.row(0) = A.col(1).cross(A.col(2)).transpose();
  adj.row(1) = A.col(2).cross(A.col(0)).transpose();
  adj.row(2) = A.col(0).cross(A.col(1)).transpose();
  return adj;
}

// A degenerate conic D (one eigenvalue ~0, the others of opposite signs s1 > 0 > s2 or the
// reverse) is the pair of planes (e1 +- sqrt(-s2 / s1) e2)^T Lambda = 0.
struct PlanePair {
  Eigen::Vector3d e1, e2;
  double s1 = 0.0, s2 = 0.0;
};

inline bool plane_pair(const Eigen::Matrix3d& D, PlanePair* pair) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(D);
  // The eigenvalue nearest zero is the degenerate one; the other two must differ in sign.
  const Eigen::Vector3d ev = eig.eigenvalues();
  int zero = 0;
  for (int k = 1; k < 3; ++k)
    if (std::fabs(ev(k)) < std::fabs(ev(zero))) zero = k;
  const int i1 = zero == 0 ? 1 : 0, i2 = zero == 2 ? 1 : 2;
  if (!(ev(i1) * ev(i2) < 0.0)) return false;
  pair->s1 = ev(i1);
  pair->s2 = ev(i2);
  pair->e1 = eig.eigenvectors().col(i1);
  pair->e2 = eig.eigenvectors().col(i2);
  return true;
}

// A degenerate member D1 + g D2 of the pencil, g a real root of the cubic
// det(D1 + g D2) = det D1 + g tr(adj(D1) D2) + g^2 tr(D1 adj(D2)) + g^3 det D2 (D2 itself, g =
// infinity, when no root gives a plane pair), as its plane pair.
inline bool degenerate_member(const Eigen::Matrix3d& D1, const Eigen::Matrix3d& D2,
                              PlanePair* pair) {
  const double c0 = D1.determinant();
  const double c1 = (adjugate(D1) * D2).trace();
  const double c2 = (D1 * adjugate(D2)).trace();
  const double c3 = D2.determinant();
  std::array<double, 3> gammas{};
  int num_gammas = 0;  // D2 (nearly) degenerate: it is the pencil's degenerate member
  const double scale = std::fabs(c0) + std::fabs(c1) + std::fabs(c2) + std::fabs(c3);
  if (std::fabs(c3) > 1e-14 * scale)
    num_gammas = monic_cubic_roots(c2 / c3, c1 / c3, c0 / c3, &gammas);
  for (int k = 0; k < num_gammas; ++k)
    if (plane_pair(D1 + gammas[k] * D2, pair)) return true;
  return plane_pair(D2, pair);
}

// An orthonormal frame of a triangle (the first edge, the normal, their cross product); R maps
// the world triangle's frame onto the camera triangle's, so R is a rotation even on thin
// triangles.
inline Eigen::Matrix3d triangle_frame(const Eigen::Vector3d& d12, const Eigen::Vector3d& d13) {
  Eigen::Matrix3d F;
  F.col(0) = d12.normalized();
  F.col(2) = d12.cross(d13).normalized();
  F.col(1) = F.col(2).cross(F.col(0));
  return F;
}

// The data of one P3P problem that the steps below share.
struct P3PProblem {
  const std::array<Eigen::Vector3d, 3>& x;  // world points
  const std::array<Eigen::Vector3d, 3>& y;  // unit bearings
  Eigen::Vector3d a;                 // squared world distances |x1-x2|^2, |x1-x3|^2, |x2-x3|^2
  Eigen::Vector3d b;                 // bearing cosines y1.y2, y1.y3, y2.y3
  std::array<Eigen::Matrix3d, 3> M;  // Lambda^T M_ij Lambda = |L_i y_i - L_j y_j|^2
  Eigen::Matrix3d Fx_t;              // the world triangle's frame, transposed
};

// On one line Lambda = L of a plane of the pair: the depths L scaled onto the equation of
// (4) with the largest Lambda^T M Lambda (M_ij is positive definite on its two coordinates, so the
// largest is well away from 0), polished, and the pose they give added to *out when every depth
// is positive and the pose is new.
inline void add_pose_on_line(const P3PProblem& p, Eigen::Vector3d L, P3PSolutions* out) {
  int best = 0;
  double best_value = -1.0;
  for (int k = 0; k < 3; ++k) {
    const double value = L.dot(p.M[k] * L);
    if (value > best_value) {
      best_value = value;
      best = k;
    }
  }
  if (!(best_value > 0.0)) return;
  L *= std::sqrt(p.a(best) / best_value);
  if (L.sum() < 0.0) L = -L;
  if (!(L.minCoeff() > 0.0)) return;
  L = polish(L, p.a, p.b);
  if (!(L.minCoeff() > 0.0) || !L.allFinite()) return;
  const Eigen::Vector3d c1p = L(0) * p.y[0], c2p = L(1) * p.y[1], c3p = L(2) * p.y[2];
  const Eigen::Vector3d dy12 = c1p - c2p, dy13 = c1p - c3p;
  const Eigen::Matrix3d R = triangle_frame(dy12, dy13) * p.Fx_t;
  if (!R.allFinite()) return;
  // Two lines of the two planes can coincide (a double root): keep distinct poses only.
  for (int k = 0; k < out->num_solutions; ++k)
    if ((out->R[k] - R).norm() < 1e-9) return;
  if (out->num_solutions == kMaxP3PSolutions) return;
  out->R[out->num_solutions] = R;
  out->t[out->num_solutions] = c1p - R * p.x[0];
  ++out->num_solutions;
}

// On one plane n^T Lambda = 0 of the pair: its intersection with the conic
// Lambda^T D2 Lambda = 0 (two lines, one if double, none if complex), each line to
// add_pose_on_line().
inline void add_poses_on_plane(const P3PProblem& p, const Eigen::Matrix3d& D2,
                               const Eigen::Vector3d& n, P3PSolutions* out) {
  // Orthonormal basis (u, v) of the plane n^T Lambda = 0.
  const Eigen::Vector3d nn = n.normalized();
  Eigen::Vector3d u = std::fabs(nn(0)) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  u = (u - nn * nn.dot(u)).normalized();
  const Eigen::Vector3d v = nn.cross(u);
  // Lambda = alpha u + beta v on the plane: Lambda^T D2 Lambda = A alpha^2 + 2 B alpha beta + C
  // beta^2.
  const double A = u.dot(D2 * u), B = u.dot(D2 * v), C = v.dot(D2 * v);
  const double disc = B * B - A * C;
  if (disc < 0.0) return;
  const double q = -(B + std::copysign(std::sqrt(disc), B));
  // The two lines (alpha, beta) = (q, A) and (C, q); skip a zero vector.
  const std::array<Eigen::Vector2d, 2> lines = {Eigen::Vector2d(q, A), Eigen::Vector2d(C, q)};
  for (int l = 0; l < 2; ++l) {
    if (l == 1 && disc == 0.0) break;  // a double line
    const Eigen::Vector2d& ab = lines[l];
    if (!(ab.squaredNorm() > 0.0)) continue;
    add_pose_on_line(p, ab(0) * u + ab(1) * v, out);
  }
}

}  // namespace detail

// Every pose with lambda_i y_i = R x_i + t (see the top of this file). y: unit bearings.
inline P3PSolutions p3p(const std::array<Eigen::Vector3d, 3>& x,
                        const std::array<Eigen::Vector3d, 3>& y) {
  P3PSolutions out;
  const Eigen::Vector3d dx12 = x[0] - x[1], dx13 = x[0] - x[2], dx23 = x[1] - x[2];
  const Eigen::Vector3d a(dx12.squaredNorm(), dx13.squaredNorm(), dx23.squaredNorm());
  const Eigen::Vector3d normal = dx12.cross(dx13);
  // Collinear or coincident world points: the triangle has no area relative to its sides.
  const double a_max = a.maxCoeff();
  if (!(normal.squaredNorm() > 1e-20 * a_max * a_max)) return out;
  const Eigen::Vector3d b(y[0].dot(y[1]), y[0].dot(y[2]), y[1].dot(y[2]));
  // Coincident bearings (|b_ij| = 1): no depth ratio is determined.
  if (!(b.cwiseAbs().maxCoeff() < 1.0 - 1e-14)) return out;
  out.status = Status::kOk;

  detail::P3PProblem p{x, y, a, b, {}, detail::triangle_frame(dx12, dx13).transpose()};
  p.M[0] << 1.0, -b(0), 0.0, -b(0), 1.0, 0.0, 0.0, 0.0, 0.0;
  p.M[1] << 1.0, 0.0, -b(1), 0.0, 0.0, 0.0, -b(1), 0.0, 1.0;
  p.M[2] << 0.0, 0.0, 0.0, 0.0, 1.0, -b(2), 0.0, -b(2), 1.0;
  const Eigen::Matrix3d D1 = a(2) * p.M[0] - a(0) * p.M[2];
  const Eigen::Matrix3d D2 = a(2) * p.M[1] - a(1) * p.M[2];

  detail::PlanePair pair;
  if (!detail::degenerate_member(D1, D2, &pair)) return out;
  const double ratio = std::sqrt(-pair.s2 / pair.s1);
  for (int sign = -1; sign <= 1; sign += 2)
    detail::add_poses_on_plane(p, D2, pair.e1 + sign * ratio * pair.e2, &out);
  return out;
}

}  // namespace napose
