// Test-only: a plain, allocation-happy statement of objpose.m's algorithm (Lu, Hager, Mjolsness,
// PAMI 2000; SVD kernel, no initial rotation, unit weights), written step by step from the
// published description with every per-point matrix stored. napose::lhm() must agree with it.
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace napose_test {

struct ReferenceLhm {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  int iterations;
  bool converged;
};

// object: the p_i; image: the normalized image points (u_i, v_i).
inline ReferenceLhm reference_objpose(const std::vector<Eigen::Vector3d>& object,
                                      const std::vector<Eigen::Vector2d>& image, double tol = 1e-5,
                                      double epsilon = 1e-8, int max_iterations = 1000) {
  const int n = static_cast<int>(object.size());
  Eigen::Vector3d pbar = Eigen::Vector3d::Zero();
  for (const auto& p : object) pbar += p;
  pbar /= n;
  std::vector<Eigen::Vector3d> P(object.size());
  for (int i = 0; i < n; ++i) P[i] = object[i] - pbar;

  std::vector<Eigen::Vector3d> rays(object.size());
  std::vector<Eigen::Matrix3d> F(object.size());
  Eigen::Matrix3d sumF = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n; ++i) {
    rays[i] = Eigen::Vector3d(image[i].x(), image[i].y(), 1.0);
    F[i] = rays[i] * rays[i].transpose() / rays[i].dot(rays[i]);
    sumF += F[i];
  }
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d G = (I - sumF / n).inverse() / n;

  struct Step {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    std::vector<Eigen::Vector3d> Qout;
    double err2;
  };
  // One step: absolute orientation of P onto F_i Q_i, then the optimal t, the transformed points
  // and the object-space error.
  auto orthogonal_step = [&](const std::vector<Eigen::Vector3d>& Qin) {
    std::vector<Eigen::Vector3d> Q(Qin.size());
    for (int i = 0; i < n; ++i) Q[i] = F[i] * Qin[i];
    Eigen::Vector3d pc = Eigen::Vector3d::Zero(), qc = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      pc += P[i];
      qc += Q[i];
    }
    pc /= n;
    qc /= n;
    Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
    for (int i = 0; i < n; ++i) M += (P[i] - pc) * (Q[i] - qc).transpose();
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d V = svd.matrixV();
    Step k;
    k.R = V * svd.matrixU().transpose();
    if (k.R.determinant() < 0) {
      V.col(2) *= -1.0;
      k.R = V * svd.matrixU().transpose();
    }
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) s += F[i] * k.R * P[i];
    k.t = G * s;
    k.Qout.resize(Qin.size());
    k.err2 = 0.0;
    for (int i = 0; i < n; ++i) {
      k.Qout[i] = k.R * P[i] + k.t;
      k.err2 += ((I - F[i]) * k.Qout[i]).squaredNorm();
    }
    return k;
  };

  Step k = orthogonal_step(rays);
  int it = 1;
  double old_err = k.err2;
  k = orthogonal_step(k.Qout);
  it = it + 1;
  double new_err = k.err2;
  bool converged = true;
  while (std::abs((old_err - new_err) / old_err) > tol && new_err > epsilon) {
    if (it == max_iterations) {
      converged = false;
      break;
    }
    old_err = new_err;
    k = orthogonal_step(k.Qout);
    new_err = k.err2;
    it = it + 1;
  }
  return {k.R, k.t - k.R * pbar, it, converged};
}

}  // namespace napose_test
