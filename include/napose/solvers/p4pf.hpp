// napose/solvers/p4pf.hpp: the minimal pose problem with an unknown focal length (P4Pf): four
// 2D-3D correspondences, square pixels, the principal point known (image points centred on it),
// the focal length f and the pose cam_from_world (R, t) unknown. The formulation is the one of
// Z. Kukelova, J. Heller and A. Fitzgibbon, "Efficient Intersection of Three Quadrics and
// Applications in Computer Vision", CVPR 2016 (also in PoseLib's p4pf), derived and
// written here from its equations (docs/math.md#sec-13).
//
// The camera matrix P = diag(f, f, 1) [R t] (rows p1, p2, p3, each of 4 entries, up to scale)
// projects X~_i = (X_i, 1) onto (u_i, v_i): u_i p3.X~_i = p1.X~_i, v_i p3.X~_i = p2.X~_i.
//   (13.1) v_i p1.X~_i - u_i p2.X~_i = 0 (no f, no p3): 4 linear equations in (p1, p2), whose
//          null space is 4-dimensional: (p1; p2) = N alpha, alpha in R^4 (homogeneous).
//   (13.2) one of the two equations of each point (the one of the larger of |u_i|, |v_i|):
//          X~_i . p3 = X~_i . p1 / u_i (or . p2 / v_i): 4 equations whose matrix [X~_i^T] is
//          invertible exactly when the points are not coplanar, so p3 = G alpha.
//   (13.3) the rows of the rotation are orthogonal: p1' . p2' = p1' . p3' = p2' . p3' = 0 (' the
//          first 3 entries): three homogeneous quadrics alpha^T Q_k alpha = 0 in P^3, at most
//          8 = 2^3 common points (Bezout).
// The fourth constraint |p1'| = |p2'| (square pixels) is left out: the 8 points solve the
// problem with two focal lengths fx = |p1'| / |p3'|, fy = |p2'| / |p3'|, which noise-free data
// meet with fx = fy; each solution reports focal = sqrt(fx fy) and aspect = fx / fy.
// The quadrics are intersected by hiding one coordinate (x) after setting another to 1: the
// coefficients of y^2, yz, z^2 form a constant 3 x 3 matrix, whose inverse writes these three
// monomials as linear forms in (y, z, 1) with coefficients polynomial in x; the two ways of
// reducing y^2 z and y z^2, and z times the first of them, give three linear forms
// M(x) (y, z, 1)^T = 0 of degrees (2, 2, 3), (2, 2, 3), (3, 3, 4): det M(x) has degree 8, its
// real roots (Newton's method between the roots of its derivatives, detail/polynomial.hpp) give
// x, the null vector of M(x) gives (y, z), and Newton's method on (13.3) in homogeneous
// coordinates polishes each alpha.
//
// Coplanar points (12.6; the smallest eigenvalue of their scatter below kP4PfPlanarSpread of the
// largest): (13.2) loses its rank, and the pose and f come instead in closed form from the
// homography of the plane (one solution, aspect 1); a plane seen frontally leaves f undetermined.
//
// Preconditions: none (non-finite inputs give kDegenerate). Input scale is normalized inside:
// world points centred and scaled by their largest coordinate, pixels by their largest.
// Status::kDegenerate (no solutions) for non-finite inputs, collinear or coincident world points,
// a rank-deficient (13.1), a degenerate homography or a frontal plane. Solutions have f > 0, every
// depth positive, R a rotation (the nearest to the normalized rows); sorted by |log aspect|.
// No heap allocation, no exceptions.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>

#include "napose/detail/eigen_instances.hpp"
#include "napose/detail/polynomial.hpp"
#include "napose/so3.hpp"
#include "napose/status.hpp"

namespace napose {

constexpr int kMaxP4PfSolutions = 8;
// Below this ratio of the smallest to the largest eigenvalue of the object points' scatter the
// points are taken as coplanar (docs/math.md#sec-13-6).
constexpr double kP4PfPlanarSpread = 1e-12;

struct P4PfSolutions {
  std::array<Eigen::Matrix3d, kMaxP4PfSolutions> R;
  std::array<Eigen::Vector3d, kMaxP4PfSolutions> t;
  std::array<double, kMaxP4PfSolutions> focal{};   // pixels, sqrt(fx fy)
  std::array<double, kMaxP4PfSolutions> aspect{};  // fx / fy: 1 on noise-free data
  int num_solutions = 0;
  Status status =
      Status::kDegenerate;  // kOk when the sample is not degenerate (even with 0 solutions)
};

namespace detail {

// A polynomial of degree <= 8 in the hidden coordinate x: c[0] + c[1] x + ... .
struct HiddenPolynomial {
  std::array<double, 9> c{};
  int degree = 0;

  static HiddenPolynomial constant(double a) {
    HiddenPolynomial p;
    p.c[0] = a;
    return p;
  }
  static HiddenPolynomial linear(double a, double b) {  // a + b x
    HiddenPolynomial p;
    p.c[0] = a;
    p.c[1] = b;
    p.degree = 1;
    return p;
  }
  double operator()(double x) const {
    double y = c[degree];
    for (int i = degree - 1; i >= 0; --i) y = y * x + c[i];
    return y;
  }
};

inline HiddenPolynomial operator+(const HiddenPolynomial& a, const HiddenPolynomial& b) {
  HiddenPolynomial s;
  s.degree = std::max(a.degree, b.degree);
  for (int i = 0; i <= s.degree; ++i) s.c[i] = a.c[i] + b.c[i];
  return s;
}

inline HiddenPolynomial operator-(const HiddenPolynomial& a, const HiddenPolynomial& b) {
  HiddenPolynomial s;
  s.degree = std::max(a.degree, b.degree);
  for (int i = 0; i <= s.degree; ++i) s.c[i] = a.c[i] - b.c[i];
  return s;
}

inline HiddenPolynomial operator*(double k, const HiddenPolynomial& a) {
  HiddenPolynomial s = a;
  for (int i = 0; i <= s.degree; ++i) s.c[i] *= k;
  return s;
}

// Products stay within degree 8 here: det M(x) is the largest.
inline HiddenPolynomial operator*(const HiddenPolynomial& a, const HiddenPolynomial& b) {
  HiddenPolynomial s;
  s.degree = a.degree + b.degree;
  for (int i = 0; i <= a.degree; ++i)
    for (int j = 0; j <= b.degree; ++j) s.c[i + j] += a.c[i] * b.c[j];
  return s;
}

// A linear form y_coef y + z_coef z + one with coefficients polynomial in x.
struct HiddenLinearForm {
  HiddenPolynomial y, z, one;
};

inline HiddenLinearForm operator-(const HiddenLinearForm& a, const HiddenLinearForm& b) {
  return {a.y - b.y, a.z - b.z, a.one - b.one};
}

inline HiddenLinearForm operator*(const HiddenPolynomial& k, const HiddenLinearForm& a) {
  return {k * a.y, k * a.z, k * a.one};
}

inline HiddenLinearForm operator+(const HiddenLinearForm& a, const HiddenLinearForm& b) {
  return {a.y + b.y, a.z + b.z, a.one + b.one};
}

// y^2, yz and z^2 as linear forms in (y, z, 1) (on the quadrics); multiplying a linear form by y
// or z and reducing the quadratic monomials gives a linear form again.
struct QuadraticRules {
  HiddenLinearForm yy, yz, zz;

  HiddenLinearForm times_y(const HiddenLinearForm& a) const {
    HiddenLinearForm s = a.y * yy + a.z * yz;
    s.y = s.y + a.one;
    return s;
  }
  HiddenLinearForm times_z(const HiddenLinearForm& a) const {
    HiddenLinearForm s = a.y * yz + a.z * zz;
    s.z = s.z + a.one;
    return s;
  }
};

// The coordinates of alpha in the roles of the elimination: alpha_d = 1, x = alpha_h hidden,
// y = alpha_i, z = alpha_j.
struct HiddenRoles {
  int i, j, h, d;
};

// The pair (i, j) whose matrix of y^2, yz, z^2 coefficients is best conditioned (|det| over the
// product of its rows' norms); false when even that one is singular.
inline bool choose_roles(const std::array<Eigen::Matrix4d, 3>& Q, HiddenRoles* roles,
                         Eigen::Matrix3d* A) {
  constexpr int kPairs[6][4] = {{0, 1, 2, 3}, {0, 2, 1, 3}, {0, 3, 1, 2},
                                {1, 2, 0, 3}, {1, 3, 0, 2}, {2, 3, 0, 1}};
  double best = 0.0;
  for (const auto& pair : kPairs) {
    const int i = pair[0], j = pair[1];
    Eigen::Matrix3d B;
    for (int k = 0; k < 3; ++k) B.row(k) << Q[k](i, i), 2.0 * Q[k](i, j), Q[k](j, j);
    const double norms = B.row(0).norm() * B.row(1).norm() * B.row(2).norm();
    const double score = norms > 0.0 ? std::fabs(B.determinant()) / norms : 0.0;
    if (score > best) {
      best = score;
      *roles = {i, j, pair[2], pair[3]};
      *A = B;
    }
  }
  return best > 1e-12;
}

// The real alphas (unit, up to sign) with alpha^T Q_k alpha = 0, k = 0, 1, 2; returns how many.
inline int intersect_three_quadrics(const std::array<Eigen::Matrix4d, 3>& Q,
                                    std::array<Eigen::Vector4d, kMaxP4PfSolutions>* alphas) {
  HiddenRoles r{};
  Eigen::Matrix3d A;
  if (!choose_roles(Q, &r, &A)) return 0;
  // Quadric k: A_k . (y^2, yz, z^2) + lower_k, lower_k linear in (y, z, 1).
  std::array<HiddenLinearForm, 3> lower;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Matrix4d& q = Q[k];
    lower[k].y = HiddenPolynomial::linear(2.0 * q(r.i, r.d), 2.0 * q(r.i, r.h));
    lower[k].z = HiddenPolynomial::linear(2.0 * q(r.j, r.d), 2.0 * q(r.j, r.h));
    lower[k].one = HiddenPolynomial::linear(q(r.d, r.d), 2.0 * q(r.h, r.d));
    lower[k].one.c[2] = q(r.h, r.h);
    lower[k].one.degree = 2;
  }
  const Eigen::Matrix3d A_inv = A.inverse();
  std::array<HiddenLinearForm, 3> reduced;
  for (int m = 0; m < 3; ++m) {
    reduced[m] = HiddenPolynomial::constant(-A_inv(m, 0)) * lower[0];
    for (int k = 1; k < 3; ++k)
      reduced[m] = reduced[m] + HiddenPolynomial::constant(-A_inv(m, k)) * lower[k];
  }
  const QuadraticRules rules{reduced[0], reduced[1], reduced[2]};
  // y^2 z two ways, y z^2 two ways, and z times the first (y times it is a combination of the
  // two): M(x) (y, z, 1)^T = 0.
  const HiddenLinearForm l1 = rules.times_z(rules.yy) - rules.times_y(rules.yz);
  const HiddenLinearForm l2 = rules.times_y(rules.zz) - rules.times_z(rules.yz);
  const HiddenLinearForm l3 = rules.times_z(l1);
  const std::array<const HiddenLinearForm*, 3> rows = {&l1, &l2, &l3};
  const HiddenPolynomial det = l1.y * (l2.z * l3.one - l2.one * l3.z) -
                               l1.z * (l2.y * l3.one - l2.one * l3.y) +
                               l1.one * (l2.y * l3.z - l2.z * l3.y);

  // The real roots, in x = sigma xi with sigma the geometric mean of the roots' magnitudes
  // (balances the coefficients), within Fujiwara's bound 2 max_k |b_(n-k)|^(1/k) on the roots of
  // the monic xi^n + b_(n-1) xi^(n-1) + ... + b_0.
  int degree = det.degree;
  double max_coefficient = 0.0;
  for (int k = 0; k <= degree; ++k)
    max_coefficient = std::fmax(max_coefficient, std::fabs(det.c[k]));
  if (!(max_coefficient > 0.0) || !std::isfinite(max_coefficient)) return 0;
  while (degree > 0 && std::fabs(det.c[degree]) <= 1e-15 * max_coefficient) --degree;
  if (degree == 0) return 0;
  double sigma = 1.0;
  if (det.c[0] != 0.0) sigma = std::pow(std::fabs(det.c[0] / det.c[degree]), 1.0 / degree);
  if (!(sigma > 0.0) || !std::isfinite(sigma)) sigma = 1.0;
  double monic[kMaxPolynomialDegree + 1];
  double bound = 0.0;
  for (int k = 0; k <= degree; ++k) {
    monic[k] = det.c[k] / det.c[degree] * std::pow(sigma, k - degree);
    if (k < degree)
      bound = std::fmax(bound, 2.0 * std::pow(std::fabs(monic[k]), 1.0 / (degree - k)));
  }
  if (!(bound > 0.0) || !std::isfinite(bound)) return 0;
  double xi_roots[kMaxPolynomialDegree];
  const int num_roots = real_roots(monic, degree, -bound, bound, xi_roots, RootRefinement::kNewton);

  int count = 0;
  for (int e = 0; e < num_roots; ++e) {
    const double x = sigma * xi_roots[e];
    // The null vector of M(x): the largest cross product of two of its rows.
    std::array<Eigen::Vector3d, 3> m;
    for (int k = 0; k < 3; ++k) m[k] = {rows[k]->y(x), rows[k]->z(x), rows[k]->one(x)};
    Eigen::Vector3d v = m[0].cross(m[1]);
    for (const auto& w : {m[0].cross(m[2]), m[1].cross(m[2])})
      if (w.squaredNorm() > v.squaredNorm()) v = w;
    Eigen::Vector4d alpha;
    alpha(r.h) = x * v(2);
    alpha(r.i) = v(0);
    alpha(r.j) = v(1);
    alpha(r.d) = v(2);
    const double norm = alpha.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) continue;
    alpha /= norm;
    // Newton's method on alpha^T Q_k alpha = 0, alpha0 . alpha = 1 (homogeneous: no coordinate
    // is privileged).
    const Eigen::Vector4d alpha0 = alpha;
    for (int it = 0; it < 30; ++it) {
      Eigen::Matrix4d J;
      Eigen::Vector4d F;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector4d Qa = Q[k] * alpha;
        J.row(k) = 2.0 * Qa.transpose();
        F(k) = alpha.dot(Qa);
      }
      J.row(3) = alpha0.transpose();
      F(3) = alpha0.dot(alpha) - 1.0;
      const Eigen::Vector4d step = J.partialPivLu().solve(F);
      if (!step.allFinite()) break;
      alpha -= step;
      if (step.norm() < 1e-12) break;  // quadratic convergence: the next step is ~1e-24
    }
    alpha.normalize();
    double residual = 0.0;
    for (int k = 0; k < 3; ++k)
      residual = std::fmax(residual, std::fabs(alpha.dot(Q[k] * alpha)) / Q[k].norm());
    if (!(residual < 1e-10)) continue;
    bool duplicate = false;
    for (int k = 0; k < count && !duplicate; ++k)
      duplicate = std::fabs((*alphas)[k].dot(alpha)) > 1.0 - 1e-12;
    if (duplicate || count == kMaxP4PfSolutions) continue;
    (*alphas)[count++] = alpha;
  }
  return count;
}

// The matrix B that takes e_1, e_2, e_3 and (1, 1, 1) to four homogeneous points p_i (up to
// scale): the first three points as columns, scaled by the lambda of
// [p_1 p_2 p_3] lambda = p_4; false when three of the points are (nearly) collinear. Two such
// matrices give the homography between two sets, B_image B_plane^{-1}.
inline bool projective_basis(const std::array<Eigen::Vector3d, 4>& p, Eigen::Matrix3d* B) {
  Eigen::Matrix3d P;
  P << p[0], p[1], p[2];
  const double scale = p[0].norm() * p[1].norm() * p[2].norm();
  if (!(std::fabs(P.determinant()) > 1e-10 * scale)) return false;
  const Eigen::Vector3d lambda = P.inverse() * p[3];
  // lambda_k = 0: the fourth point is collinear with two of the first three.
  if (!(lambda.cwiseAbs().minCoeff() > 1e-10 * lambda.cwiseAbs().maxCoeff())) return false;
  *B = P * lambda.asDiagonal();
  return true;
}

// Coplanar points (docs/math.md#sec-13-6): H = mu diag(f, f, 1) [R a, R b, t] from the
// homography, 1 / f^2 by least squares from the two conditions on its first two columns (equal
// norms, orthogonal). The one solution (R, t, f) in the normalized frame; false when the plane is
// seen frontally (1 / f^2 undetermined), when 1 / f^2 <= 0, when a point is behind the camera or
// when the homography is degenerate.
inline bool planar_focal_pose(const std::array<Eigen::Vector3d, 4>& X, const Eigen::Matrix3d& axes,
                              const std::array<Eigen::Vector2d, 4>& x, Eigen::Matrix3d* R,
                              Eigen::Vector3d* t, double* f) {
  std::array<Eigen::Vector3d, 4> plane, image;
  for (int i = 0; i < 4; ++i) {
    plane[i] << axes.col(0).dot(X[i]), axes.col(1).dot(X[i]), 1.0;
    image[i] << x[i], 1.0;
  }
  Eigen::Matrix3d B_plane, B_image;
  if (!projective_basis(plane, &B_plane) || !projective_basis(image, &B_image)) return false;
  Eigen::Matrix3d H = B_image * B_plane.inverse();
  H /= H.norm();
  const Eigen::Vector3d h1 = H.col(0), h2 = H.col(1);
  // a_k w^2 + b_k = 0, w = 1 / f. Both a_k and b_k are products of the tilts (the z-components of
  // R a, R b): a plane seen frontally leaves w undetermined.
  const Eigen::Vector2d a(h1(0) * h2(0) + h1(1) * h2(1),
                          h1.head<2>().squaredNorm() - h2.head<2>().squaredNorm());
  const Eigen::Vector2d b(h1(2) * h2(2), h1(2) * h1(2) - h2(2) * h2(2));
  if (!(a.norm() > 1e-10)) return false;
  const double w2 = -a.dot(b) / a.squaredNorm();
  if (!(w2 > 0.0) || !std::isfinite(w2)) return false;
  const double w = std::sqrt(w2);
  Eigen::Matrix3d C = Eigen::Vector3d(w, w, 1.0).asDiagonal() * H;  // mu [R a, R b, t]
  // Every depth positive: C (z_i, 1) has z-component mu times the depth.
  if (C.row(2).dot(plane[0]) < 0.0) C = -C;
  for (int i = 1; i < 4; ++i)
    if (!(C.row(2).dot(plane[i]) > 0.0)) return false;
  const double mu = std::sqrt(C.col(0).norm() * C.col(1).norm());
  if (!(mu > 0.0)) return false;
  const Eigen::Vector3d ra = C.col(0) / mu, rb = C.col(1) / mu;
  Eigen::Matrix3d image_axes;
  image_axes << ra, rb, ra.cross(rb);
  *R = nearest_rotation(image_axes * axes.transpose());
  *t = C.col(2) / mu;
  *f = 1.0 / w;
  return R->allFinite() && t->allFinite();
}

}  // namespace detail

// Every (R, t, f) with (u_i, v_i) the projection of R X_i + t by diag(f, f, 1), as far as the
// relaxation fx != fy allows (see the top of this file). x_centred: pixels minus the principal
// point.
inline P4PfSolutions p4pf(const std::array<Eigen::Vector3d, 4>& X_world,
                          const std::array<Eigen::Vector2d, 4>& x_centred) {
  P4PfSolutions out;
  for (int i = 0; i < 4; ++i)
    if (!X_world[i].allFinite() || !x_centred[i].allFinite()) return out;
  // Normalization: pixels by their largest coordinate, world points centred and scaled by their
  // largest coordinate.
  double pixel_scale = 0.0, world_scale = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int i = 0; i < 4; ++i) {
    pixel_scale = std::fmax(pixel_scale, x_centred[i].cwiseAbs().maxCoeff());
    centroid += 0.25 * X_world[i];
  }
  for (int i = 0; i < 4; ++i)
    world_scale = std::fmax(world_scale, (X_world[i] - centroid).cwiseAbs().maxCoeff());
  if (!(pixel_scale > 0.0) || !(world_scale > 0.0) || !std::isfinite(world_scale) ||
      !centroid.allFinite())
    return out;
  std::array<Eigen::Vector4d, 4> Xh;
  std::array<Eigen::Vector2d, 4> x;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d X = (X_world[i] - centroid) / world_scale;
    Xh[i] << X, 1.0;
    x[i] = x_centred[i] / pixel_scale;
    scatter += X * X.transpose();
  }
  // Collinear or coincident points: a second eigenvalue of the scatter ~0; coplanar: a first.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> shape;
  shape.computeDirect(scatter);
  const Eigen::Vector3d spread = shape.eigenvalues();
  if (!(spread(1) > 1e-16 * spread(2))) return out;
  if (!(spread(0) > kP4PfPlanarSpread * spread(2))) {
    // The plane's axes: the two largest directions of the scatter, right-handed with the normal.
    Eigen::Matrix3d axes;
    axes << shape.eigenvectors().col(2), shape.eigenvectors().col(1),
        shape.eigenvectors().col(2).cross(shape.eigenvectors().col(1));
    std::array<Eigen::Vector3d, 4> X;
    for (int i = 0; i < 4; ++i) X[i] = Xh[i].head<3>();
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    double f;
    if (!detail::planar_focal_pose(X, axes, x, &R, &t, &f)) return out;
    out.status = Status::kOk;
    out.R[0] = R;
    out.t[0] = world_scale * t - R * centroid;
    out.focal[0] = pixel_scale * f;
    out.aspect[0] = 1.0;
    out.num_solutions = std::isfinite(out.focal[0]) && out.t[0].allFinite() ? 1 : 0;
    return out;
  }

  // (13.1): rows (v_i X~_i, -u_i X~_i) of the unknowns (p1; p2); N spans their null space.
  Eigen::Matrix<double, 8, 4> M;
  for (int i = 0; i < 4; ++i) M.col(i) << x[i](1) * Xh[i], -x[i](0) * Xh[i];
  const Eigen::HouseholderQR<Eigen::Matrix<double, 8, 4>> qr(M);
  const Eigen::Vector4d diagonal = qr.matrixQR().diagonal().cwiseAbs();
  if (!(diagonal.minCoeff() > 1e-10 * diagonal.maxCoeff())) return out;
  const Eigen::Matrix<double, 8, 8> Qfull = qr.householderQ();
  const Eigen::Matrix4d N1 = Qfull.block<4, 4>(0, 4), N2 = Qfull.block<4, 4>(4, 4);
  // (13.2): X~_i . p3 = X~_i . p1 / u_i or X~_i . p2 / v_i, so p3 = G alpha.
  Eigen::Matrix4d W, B;
  for (int i = 0; i < 4; ++i) {
    W.row(i) = Xh[i].transpose();
    const bool use_u = std::fabs(x[i](0)) >= std::fabs(x[i](1));
    B.row(i) = Xh[i].transpose() * (use_u ? N1 : N2) / (use_u ? x[i](0) : x[i](1));
  }
  const Eigen::Matrix4d G = W.partialPivLu().solve(B);
  if (!G.allFinite()) return out;
  out.status = Status::kOk;
  // (13.3): the orthogonality of the rows' first three entries.
  const auto orthogonality = [](const Eigen::Matrix4d& Na, const Eigen::Matrix4d& Nb) {
    const Eigen::Matrix4d S = Na.topRows<3>().transpose() * Nb.topRows<3>();
    return Eigen::Matrix4d(0.5 * (S + S.transpose()));
  };
  const std::array<Eigen::Matrix4d, 3> Q = {orthogonality(N1, N2), orthogonality(N1, G),
                                            orthogonality(N2, G)};
  std::array<Eigen::Vector4d, kMaxP4PfSolutions> alphas;
  const int num_alphas = detail::intersect_three_quadrics(Q, &alphas);

  for (int s = 0; s < num_alphas; ++s) {
    Eigen::Matrix<double, 3, 4> P;
    P.row(0) = (N1 * alphas[s]).transpose();
    P.row(1) = (N2 * alphas[s]).transpose();
    P.row(2) = (G * alphas[s]).transpose();
    if (P.leftCols<3>().determinant() < 0.0) P = -P;
    P /= P.block<1, 3>(2, 0).norm();
    const double fx = P.block<1, 3>(0, 0).norm(), fy = P.block<1, 3>(1, 0).norm();
    if (!(fx > 0.0) || !(fy > 0.0) || !P.allFinite() || !std::isfinite(fx / fy)) continue;
    P.row(0) /= fx;
    P.row(1) /= fy;
    const Eigen::Matrix3d R0 = P.leftCols<3>();
    if (!((R0 * R0.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-6)) continue;
    bool in_front = true;
    for (int i = 0; i < 4; ++i) in_front = in_front && P.row(2).dot(Xh[i]) > 0.0;
    if (!in_front) continue;
    const Eigen::Matrix3d R = nearest_rotation(R0);
    const Eigen::Vector3d t = world_scale * P.col(3) - R * centroid;
    const double focal = pixel_scale * std::sqrt(fx * fy);
    if (!R.allFinite() || !t.allFinite() || !(focal > 0.0) || !std::isfinite(focal)) continue;
    const int k = out.num_solutions++;
    out.R[k] = R;
    out.t[k] = t;
    out.focal[k] = focal;
    out.aspect[k] = fx / fy;
  }
  // Sorted by |log aspect|: the square-pixel solutions first.
  for (int a = 1; a < out.num_solutions; ++a)
    for (int b = a;
         b > 0 && std::fabs(std::log(out.aspect[b])) < std::fabs(std::log(out.aspect[b - 1]));
         --b) {
      std::swap(out.R[b], out.R[b - 1]);
      std::swap(out.t[b], out.t[b - 1]);
      std::swap(out.focal[b], out.focal[b - 1]);
      std::swap(out.aspect[b], out.aspect[b - 1]);
    }
  return out;
}

}  // namespace napose
