// napose/solvers/certificate.hpp: a proof that a stationary point of J is its global minimum, from
// Lagrangian duality, so that kAuto may stop after one start.
//
// General objects. With v = vec(R) (rows r_i stacked), J(R) = v^T Omega v (13) and the rows are
// orthonormal, r_i . r_j = delta_ij, that is v^T (S (x) I3) v = trace(S) for every symmetric 3x3 S
// and every R in O(3). So, for every such R,
//   J(R) = v^T (Omega - S (x) I3) v + trace(S),
// and when A = Omega - S (x) I3 is positive semi-definite, J(R) >= trace(S) on all of O(3) (which
// contains SO(3)). At R_f, the choice S = sym(Y R_f^T), Y = unvec(Omega vec(R_f)), gives
// trace(S) = vec(R_f)^T Omega vec(R_f) = J(R_f) exactly (v_f^T A v_f = 0), and A v_f = 0 when R_f
// is stationary on SO(3) (Y R_f^T symmetric: the Lagrange condition Omega v = (S (x) I3) v). Then
// A >= 0 proves J(R_f) = min over O(3): no other start can reach a lower J. A is checked by a
// Cholesky factorization of A + (trace(Omega) / 3) v_f v_f^T, which lifts A's null vector v_f
// (|v_f|^2 = 3) and leaves the other directions as they are; it succeeds iff A >= 0 with v_f as
// its only null direction (up to rounding of the order of 1e-16 trace(Omega)). The proof may fail
// where the minimum is global but the relaxation to O(3) is not tight (a reflection fits nearly as
// well, as on distant, affine-like scenes): then the caller tries more starts.
//
// Planar objects (solvers/planar.hpp): M = R [e1 e2] (3x2, rows m_i stacked in c), J = c^T Omega' c
// and the columns are orthonormal, M^T M = I2: sum_i m_i^T T m_i = trace(T) for every symmetric 2x2
// T. The same argument with A = Omega' - I3 (x) T, T = sym(M^T Y), Y = unvec(Omega' c) (3x2),
// proves J(M_f) minimal over every M with orthonormal columns, which includes the mirror pose and
// -M (the point reflection through the camera centre, every point behind).
//
// Precondition: R_f stationary (a converged Theorem 6 result, as kAuto passes). The Cholesky test
// shows A >= 0 only when A v_f = 0; with a residual r = A v_f it shows, for every R in O(3) with
// vec(R) = alpha v_f + u (u orthogonal to v_f, |alpha| <= 1), J(R) - J(R_f) >= mu |u|^2 - 2 |u| |r|
// (mu the least eigenvalue of A on the complement of v_f): no rotation beyond |u| = 2 |r| / mu of
// R_f costs less, and none costs less than J(R_f) - |r|^2 / mu. A non-stationary R_f near the
// global minimum (the true pose of noisy data, say) may therefore pass: it lies in that minimum's
// basin.
//
// Nothing is allocated; the checks cost a 9x9 (6x6) Cholesky factorization.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "napose/solvers/theorem5_perspective.hpp"

namespace napose {

namespace detail {

// A + (trace(omega) / |v|^2) v v^T positive definite (see above).
template <int N>
bool positive_semidefinite_with_null_vector(const Eigen::Matrix<double, N, N>& A,
                                            const Eigen::Matrix<double, N, N>& omega,
                                            const Eigen::Matrix<double, N, 1>& v) {
  const double trace = omega.trace();
  if (!(trace > 0.0) || !A.allFinite()) return false;
  const Eigen::LLT<Eigen::Matrix<double, N, N>> llt(A +
                                                    (trace / v.squaredNorm()) * v * v.transpose());
  return llt.info() == Eigen::Success;
}

}  // namespace detail

// True when R, stationary, is proven to minimize J = vec(R)^T omega vec(R) over O(3) (see above).
inline bool certified_global_minimum(const Matrix9d& omega, const Eigen::Matrix3d& R) {
  const Vector9d v = vec_rows(R);
  const Eigen::Matrix3d Y = unvec_rows(omega * v);
  const Eigen::Matrix3d YRt = Y * R.transpose();
  const Eigen::Matrix3d S = 0.5 * (YRt + YRt.transpose());
  Matrix9d A = omega;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) A.block<3, 3>(3 * i, 3 * j).diagonal().array() -= S(i, j);
  return detail::positive_semidefinite_with_null_vector<9>(A, omega, v);
}

// Planar: true when M (3x2, the first two columns of R in the plane frame, M = R [e1 e2]) is proven
// to minimize J = c^T omega c (c: the rows of M stacked) over every M with orthonormal columns.
inline bool certified_global_minimum(const Eigen::Matrix<double, 6, 6>& omega,
                                     const Eigen::Matrix<double, 3, 2>& M) {
  Eigen::Matrix<double, 6, 1> c;
  c << M.row(0).transpose(), M.row(1).transpose(), M.row(2).transpose();
  const Eigen::Matrix<double, 6, 1> y = omega * c;
  Eigen::Matrix<double, 3, 2> Y;
  Y << y.segment<2>(0).transpose(), y.segment<2>(2).transpose(), y.segment<2>(4).transpose();
  const Eigen::Matrix2d MtY = M.transpose() * Y;
  const Eigen::Matrix2d T = 0.5 * (MtY + MtY.transpose());
  Eigen::Matrix<double, 6, 6> A = omega;
  for (int i = 0; i < 3; ++i) A.block<2, 2>(2 * i, 2 * i) -= T;
  return detail::positive_semidefinite_with_null_vector<6>(A, omega, c);
}

}  // namespace napose
