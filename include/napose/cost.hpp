// napose/cost.hpp: what a pose makes of the data, point by point: the algebraic cost J of (4), the
// reprojection error, and which points lie in front of the camera.
#pragma once

#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "napose/correspondences.hpp"

namespace napose {

struct PoseFit {
  double cost = 0.0;              // J = sum w_i || P2 X_i - z_i d_i ||^2 (normalized, f = 1)
  double reprojection_rms = 0.0;  // sqrt(sum w_i |K2 (P2 X_i / z_i - d_i)|^2 / sum w_i), pixels with K
  int num_behind = 0;             // points of positive weight with depth z_i <= 0
};

// One pass over the points at X_i = R p_i + t.
inline PoseFit evaluate_pose(const Correspondences& c, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  PoseFit fit;
  double sum_w = 0.0, sum_sq = 0.0;
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    if (w == 0.0) continue;
    const Eigen::Vector3d X = R * c.p(i) + t;
    const Eigen::Vector2d d = c.d(i);
    fit.cost += w * (X.head<2>() - X.z() * d).squaredNorm();
    if (X.z() > 0.0) {
      sum_sq += w * (c.normalization.K2 * (X.head<2>() / X.z() - d)).squaredNorm();
    } else {
      ++fit.num_behind;
    }
    sum_w += w;
  }
  fit.reprojection_rms = fit.num_behind ? std::numeric_limits<double>::infinity() : std::sqrt(sum_sq / sum_w);
  return fit;
}

}  // namespace napose
