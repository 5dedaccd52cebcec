// Tests of the Theorem 5 machinery against the paper's own construction: Omega = F^T F with the
// 2n x 9 matrix F of step 2 built explicitly here.
#include <doctest/doctest.h>

#include <cmath>

#include <Eigen/Core>

#include "napose/solvers/theorem5_perspective.hpp"
#include "scene.hpp"

namespace napose_test::test_theorems {

namespace {

// F of Theorem 5 (f = 1): row block i = B_i (N_i - M), B_i = sqrt(w_i) [P2 - d_i z^T],
// N_i = I3 (x) p_i^T, M = beta sum B_j^T B_j N_j, beta = (sum B_j^T B_j)^-1.
Eigen::MatrixXd paper_F(const Scene& s) {
  const napose::Correspondences c = s.view();
  const int n = s.n();
  std::vector<Eigen::Matrix<double, 2, 3>> B(static_cast<size_t>(n));
  std::vector<Eigen::Matrix<double, 3, 9>> N(static_cast<size_t>(n));
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  Eigen::Matrix<double, 3, 9> T = Eigen::Matrix<double, 3, 9>::Zero();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d d = c.d(i);
    Eigen::Matrix<double, 2, 3> Bi;
    Bi << 1.0, 0.0, -d.x(), 0.0, 1.0, -d.y();
    B[i] = std::sqrt(c.w(i)) * Bi;
    N[i].setZero();
    for (int r = 0; r < 3; ++r) N[i].block<1, 3>(r, 3 * r) = s.p(i).transpose();
    S += B[i].transpose() * B[i];
    T += B[i].transpose() * B[i] * N[i];
  }
  const Eigen::Matrix<double, 3, 9> M = S.inverse() * T;
  Eigen::MatrixXd F(2 * n, 9);
  for (int i = 0; i < n; ++i) F.block<2, 9>(2 * i, 0) = B[i] * (N[i] - M);
  return F;
}

}  // namespace

TEST_CASE("perspective_omega is F^T F of Theorem 5") {
  Rng rng(21);
  for (int k = 0; k < 20; ++k) {
    CAPTURE(k);
    Scene s = random_front_scene(rng, uniform_int(rng, 6, 80), k % 2 ? 5.0 : 50.0);
    s.add_image_noise(rng, 1e-3);
    if (k % 3) s.random_weights(rng);
    // Far from the origin: Omega must not depend on where the object frame sits.
    for (int i = 0; i < s.n(); ++i) s.object[3 * static_cast<size_t>(i)] += 20.0;
    const Eigen::MatrixXd F = paper_F(s);
    const Eigen::MatrixXd expected = F.transpose() * F;
    const napose::Matrix9d omega = napose::perspective_omega(s.view());
    CHECK((omega - expected).norm() <= 1e-9 * expected.norm());
    CHECK((omega - omega.transpose()).norm() == 0.0);
  }
}

TEST_CASE("Omega annihilates the true rotation on noise-free data, and only it (n >= 6)") {
  Rng rng(22);
  for (int k = 0; k < 10; ++k) {
    CAPTURE(k);
    Scene s = random_front_scene(rng, uniform_int(rng, 6, 40), 6.0);
    s.random_weights(rng);
    const napose::Matrix9d omega = napose::perspective_omega(s.view());
    const napose::Vector9d v = napose::vec_rows(s.R);
    CHECK(v.dot(omega * v) <= 1e-12 * omega.norm());
    const Eigen::SelfAdjointEigenSolver<napose::Matrix9d> eig(omega);
    CHECK(eig.eigenvalues()(1) > 1e-8 * eig.eigenvalues()(8));
  }
}

}  // namespace napose_test::test_theorems
