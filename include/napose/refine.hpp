// napose/refine.hpp: Theorem 6, the iteration that reaches a stationary point of J (4).
//
// At the estimate R_k, look for A = alpha I + hat(w) with the cost of A R_k (t eliminated) least:
// vec(A R_k) = L(R_k) q, q = [w; alpha], L = [vec(hat(e1) R_k), vec(hat(e2) R_k), vec(hat(e3) R_k),
// vec(R_k)], so the cost is q^T Omega_k q with Omega_k = L^T Omega L (4x4). This is the paper's
// G^(k)T G^(k) with the corrected G of MATH.md (row block i = B_i [-hat(p_i) + E, p_i + C]); it is
// the same minimization because t is free: rotating about the centroid or about the camera centre
// changes only t. q = the eigenvector of Omega_k's smallest eigenvalue with alpha > 0;
// R_{k+1} = (the rotation about w/|w| by atan2(|w|, alpha)) R_k (Lemma 1 without an SVD);
// t_{k+1} = t(R_{k+1}) of (13). Stop when |w| / alpha < tol; a run that stops after its first update
// counts 1 iteration. Each step is O(1) in n: the points enter only through Omega.
#pragma once

#include <limits>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "napose/perspective.hpp"
#include "napose/so3.hpp"

namespace napose {

struct RefineResult {
  Eigen::Matrix3d R;
  int iterations = 0;
  bool converged = false;
  bool abandoned = false;  // stopped because its cost exceeded abandon_cost
  double cost = 0.0;       // vec(R)^T Omega vec(R) = min_t J(R, t)
};

// One Theorem 6 update from R. Returns |w| / alpha (infinity when alpha is not positive).
inline double theorem6_step(const Matrix9d& omega, Eigen::Matrix3d* R) {
  Eigen::Matrix<double, 9, 4> L;
  for (int j = 0; j < 3; ++j) L.col(j) = vec_rows(hat(Eigen::Vector3d::Unit(j)) * *R);
  L.col(3) = vec_rows(*R);
  const Eigen::Matrix4d omega_k = L.transpose() * omega * L;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(omega_k);
  Eigen::Vector4d q = eig.eigenvectors().col(0);
  if (q(3) < 0.0) q = -q;
  if (!(q(3) > 0.0) || !q.allFinite()) return std::numeric_limits<double>::infinity();
  *R = rotation_from_alpha_w(q(3), q.head<3>()) * *R;
  return q.head<3>().norm() / q(3);
}

// Theorem 6 from R0 until |w| / alpha < tol or max_iterations updates. The iteration has also
// converged when a step below 1e-6 no longer lowers J: the step is then rounding noise, as on
// distant scenes whose Omega is ill-conditioned. A caller comparing candidates passes abandon_cost,
// the cost to beat: the iteration converges linearly with a rate well below 1/2 (measured: about
// 0.01-0.1), so what J can still lose is less than its last decrease, and a candidate whose cost
// minus that decrease stays above abandon_cost cannot win and is given up.
inline RefineResult refine_theorem6(const PerspectiveSystem& sys, const Eigen::Matrix3d& R0, double tol,
                                    int max_iterations,
                                    double abandon_cost = std::numeric_limits<double>::infinity()) {
  RefineResult r;
  r.R = R0;
  r.cost = sys.cost(r.R);
  while (r.iterations < max_iterations) {
    const double step = theorem6_step(sys.omega, &r.R);
    ++r.iterations;
    const double previous_cost = r.cost;
    r.cost = sys.cost(r.R);
    if (!(step < std::numeric_limits<double>::infinity())) break;
    if (step < tol || (step < 1e-6 && !(r.cost < previous_cost))) {
      r.converged = true;
      break;
    }
    if (r.cost - (previous_cost - r.cost) > abandon_cost) {
      r.abandoned = true;
      break;
    }
  }
  return r;
}

}  // namespace napose
