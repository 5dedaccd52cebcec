// napose/solvers/theorem6_iteration.hpp: Theorem 6, the iteration that reaches a stationary point
// of J (4).
//
// At the estimate R_k, look for A = alpha I + hat(w) with the cost of A R_k (t eliminated) least:
// vec(A R_k) = L(R_k) q, q = [w; alpha], L = [vec(hat(e1) R_k), vec(hat(e2) R_k), vec(hat(e3) R_k),
// vec(R_k)], so the cost is q^T Omega_k q with Omega_k = L^T Omega L (4x4). This is the paper's
// G^(k)T G^(k) with the corrected G of docs/math.md#sec-5-4 (row block i = B_i [-hat(p_i) + E,
// p_i + C]); it is the same minimization because t is free: rotating about the centroid or about
// the camera centre changes only t. q = the eigenvector of Omega_k's smallest eigenvalue with alpha
// > 0; R_{k+1} = (the rotation about w/|w| by atan2(|w|, alpha)) R_k (Lemma 1 without an SVD);
// t_{k+1} = t(R_{k+1}) of (13). Stop when |w| / alpha < tol; a run that stops after its first
// update counts 1 iteration. Each step is O(1) in n: the points enter only through Omega.
//
// Why it can fail, and the safeguard (`descent`, used by kAuto). Near R_k, with R(w) = exp(hat(w))
// R_k,
//   J(w) = J_k + 2 g^T w + w^T H w + O(|w|^3),  H = A + sym(Y R_k^T) - J_k I,
// where Omega_k = [A g; g^T J_k], y = Omega vec(R_k) and Y = unvec(y) (the second-order term of exp
// gives y^T vec(hat(w)^2 R_k) = w^T Y R_k^T w - J_k |w|^2). Theorem 6's q solves
// (A - lambda I) w = -alpha g, lambda the smallest eigenvalue of Omega_k: a Newton step with
// A - lambda I in place of H. Where J_k is small (data that fit), the two agree and Theorem 6
// converges fast; where J_k is large beside A's eigenvalues (few points, strong noise, wide fields
// of view), alpha can vanish (huge steps) or the iteration oscillates about the minimum without
// converging. With `descent`, a Theorem 6 step that raises J by more than the rounding error of J
// (kRiseTol trace(Omega)), that is no less than half the previous one while above 1e-6 (no
// convergence), or that is below 1e-6 and above tol without lowering J (an oscillation about the
// minimum, which as printed would end the iteration short of it), is replaced, from then on, by
// Newton's step on SO(3): -|H|^-1 g (|H|: H with its
// eigenvalues made positive, so the step descends also away from a minimum), halved up to
// kMaxHalvings times until J does not rise. Where Theorem 6 behaves, the result is the same; the
// paper's methods run Theorem 6 as printed.
#pragma once

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "napose/detail/eigen_instances.hpp"
#include "napose/so3.hpp"
#include "napose/solvers/theorem5_perspective.hpp"

namespace napose {

struct Theorem6Result {
  Eigen::Matrix3d R;
  int iterations = 0;
  bool converged = false;
  bool abandoned = false;  // stopped because its cost exceeded abandon_cost
  double cost = 0.0;       // vec(R)^T Omega vec(R) = min_t J(R, t)
};

// The eigenvector of the smallest eigenvalue of a symmetric positive semi-definite N x N matrix M
// by inverse iteration on M + mu I (mu = 1e-12 trace(M), so that M may be singular, as on
// noise-free data), from `start`. Accepted, with q of unit length, when the residual |M q - (q^T M
// q) q| is below tol trace(M); false (use a full eigen-decomposition) when it is not within
// kInverseIterations solves, as where the two smallest eigenvalues are close. The residual bounds
// the angle to the eigenvector by residual / gap, as for a full decomposition at its rounding
// error. Theorem 6 (4x4) starts from e4 with tol = kInverseIterationTol: near a fixed point the
// update is q ~ e4 and the ratio of the two smallest eigenvalues is tiny, so one or two solves
// suffice.
constexpr int kInverseIterations = 6;
constexpr double kInverseIterationTol = 1e-14;
template <int N>
bool smallest_eigenvector_by_inverse_iteration(const Eigen::Matrix<double, N, N>& M,
                                               const Eigen::Matrix<double, N, 1>& start, double tol,
                                               Eigen::Matrix<double, N, 1>* q) {
  using Vector = Eigen::Matrix<double, N, 1>;
  const double trace = M.trace();
  if (!(trace > 0.0) || !std::isfinite(trace)) return false;
  const Eigen::LLT<Eigen::Matrix<double, N, N>> llt(
      M + 1e-12 * trace * Eigen::Matrix<double, N, N>::Identity());
  if (llt.info() != Eigen::Success) return false;
  Vector v = start;
  for (int k = 0; k < kInverseIterations; ++k) {
    v = llt.solve(v);
    const double norm = v.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) return false;
    v /= norm;
    const Vector Mv = M * v;
    if ((Mv - v.dot(Mv) * v).norm() <= tol * trace) {
      *q = v;
      return true;
    }
  }
  return false;
}

// The Theorem 6 update at R: q = [w; alpha], the eigenvector of the smallest eigenvalue of
// Omega_k = L^T Omega L, signed so that alpha >= 0. Usable when alpha > 0 and q is finite.
inline Eigen::Vector4d theorem6_update(const Matrix9d& omega, const Eigen::Matrix3d& R) {
  Eigen::Matrix<double, 9, 4> L;
  for (int j = 0; j < 3; ++j) L.col(j) = vec_rows(hat(Eigen::Vector3d::Unit(j)) * R);
  L.col(3) = vec_rows(R);
  // lazyProduct: coefficient-wise products of these small fixed sizes (Eigen would otherwise take
  // its blocked matrix-matrix path, whose set-up costs more than the products).
  const Eigen::Matrix<double, 9, 4> omega_L = omega.lazyProduct(L);
  const Eigen::Matrix4d omega_k = L.transpose().lazyProduct(omega_L);
  Eigen::Vector4d q;
  if (!smallest_eigenvector_by_inverse_iteration<4>(omega_k, Eigen::Vector4d::UnitW(),
                                                    kInverseIterationTol, &q)) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(omega_k);
    q = eig.eigenvectors().col(0);
  }
  if (q(3) < 0.0) q = -q;
  return q;
}

inline bool usable_update(const Eigen::Vector4d& q) { return q(3) > 0.0 && q.allFinite(); }

constexpr int kMaxHalvings = 40;
constexpr double kRiseTol = 1e-12;

// Newton's step on SO(3) at R (see above): w with R(w) = exp(hat(w)) R.
inline Eigen::Vector3d newton_step(const Matrix9d& omega, const Eigen::Matrix3d& R) {
  Eigen::Matrix<double, 9, 3> L;
  for (int j = 0; j < 3; ++j) L.col(j) = vec_rows(hat(Eigen::Vector3d::Unit(j)) * R);
  const Vector9d v = vec_rows(R);
  const Vector9d y = omega * v;
  const Eigen::Vector3d g = L.transpose() * y;
  const Eigen::Matrix3d M = unvec_rows(y) * R.transpose();
  const Eigen::Matrix3d H =
      L.transpose().lazyProduct(Eigen::Matrix<double, 9, 3>(omega.lazyProduct(L))) +
      0.5 * (M + M.transpose()) - v.dot(y) * Eigen::Matrix3d::Identity();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(H);
  const Eigen::Vector3d lambda = eig.eigenvalues().cwiseAbs();
  const double floor = 1e-12 * lambda.maxCoeff();
  if (!(floor > 0.0)) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d h = eig.eigenvectors().transpose() * g;
  return -(eig.eigenvectors() * h.cwiseQuotient(lambda.cwiseMax(floor)));
}

// Theorem 6 from R0 until |w| / alpha < tol or max_iterations updates. The iteration has also
// converged when a step below 1e-6 no longer lowers J: the step is then rounding noise, as on
// distant scenes whose Omega is ill-conditioned. A caller comparing candidates passes abandon_cost,
// the cost to beat: the iteration converges linearly with a rate well below 1/2 (measured: about
// 0.01-0.1), so what J can still lose is less than its last decrease, and a candidate whose cost
// minus that decrease stays above abandon_cost cannot win and is given up (not after a switch to
// Newton's steps, whose decrease may be cut by halving). `descent`: the safeguard above; each
// update, Theorem 6's or Newton's, counts one iteration, and steps are |w| / alpha or |w| (radians,
// the tangent of the angle or the angle).
inline Theorem6Result refine_theorem6(const PerspectiveSystem& sys, const Eigen::Matrix3d& R0,
                                      double tol, int max_iterations,
                                      double abandon_cost = std::numeric_limits<double>::infinity(),
                                      bool descent = false) {
  Theorem6Result r;
  r.R = R0;
  r.cost = sys.cost(r.R);
  const double rise_tol = descent ? kRiseTol * sys.omega.trace() : 0.0;
  bool newton = false;
  double last_step = std::numeric_limits<double>::infinity();
  while (r.iterations < max_iterations) {
    ++r.iterations;
    const Eigen::Matrix3d R_previous = r.R;
    const double previous_cost = r.cost;
    double step = 0.0;
    if (!newton) {
      const Eigen::Vector4d q = theorem6_update(sys.omega, r.R);
      if (!usable_update(q)) {
        if (!descent) break;
        newton = true;
      } else {
        step = q.head<3>().norm() / q(3);
        r.R = rotation_from_alpha_w(q(3), q.head<3>()) * R_previous;
        r.cost = sys.cost(r.R);
        if (descent &&
            (r.cost > previous_cost + rise_tol || (step > 1e-6 && step >= 0.5 * last_step))) {
          newton = true;
          r.R = R_previous;
          r.cost = previous_cost;
        }
      }
    }
    if (newton) {
      Eigen::Vector3d w = newton_step(sys.omega, R_previous);
      r.R = rotation_from_vector(w) * R_previous;
      r.cost = sys.cost(r.R);
      for (int h = 0; h < kMaxHalvings && !(r.cost <= previous_cost + rise_tol); ++h) {
        w *= 0.5;
        r.R = rotation_from_vector(w) * R_previous;
        r.cost = sys.cost(r.R);
      }
      if (!(r.cost <= previous_cost + rise_tol)) {  // no step helped: stay
        r.R = R_previous;
        r.cost = previous_cost;
        w.setZero();
      }
      step = w.norm();
    }
    if (step < 1e-6 && step >= tol && !(r.cost < previous_cost) && descent && !newton) {
      newton = true;  // a small Theorem 6 step that does not lower J may be an oscillation
      r.R = R_previous;
      r.cost = previous_cost;
      continue;
    }
    if (step < tol || (step < 1e-6 && !(r.cost < previous_cost))) {
      r.converged = true;
      break;
    }
    if (!newton && r.cost - (previous_cost - r.cost) > abandon_cost) {
      r.abandoned = true;
      break;
    }
    last_step = step;
  }
  return r;
}

}  // namespace napose
