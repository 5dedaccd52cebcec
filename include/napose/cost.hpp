// napose/cost.hpp: what a pose makes of the data, point by point: the cost J that the solvers
// minimize, the reprojection error, and which points lie in front of the camera.
//
// Pinhole (Correspondences): J of (4), J = sum w_i || P2 X_i - z_i d_i ||^2 (normalized, f = 1);
// the reprojection error is that of the image points (pixels when a K was given); a point is in
// front when its depth z_i > 0. Bearings (BearingCorrespondences): J = sum w_i || (I - b_i b_i^T)
// X_i ||^2 = sum w_i |b_i x X_i|^2, the object-space error (units of the object points squared);
// the reprojection error of a point is the angle between b_i and X_i in radians; a point is in
// front when b_i . X_i > 0.
#pragma once

#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "napose/correspondences.hpp"

namespace napose {

struct PoseFit {
  double cost = 0.0;  // J (see above)
  // Pinhole: sqrt(sum w_i |K2 (P2 X_i / z_i - d_i)|^2 / sum w_i), pixels with K; infinite when a
  // point is behind. Bearings: sqrt(sum w_i angle_i^2 / sum w_i), radians, over every point.
  double reprojection_rms = 0.0;
  int num_behind = 0;  // points of positive weight not in front (see above)
};

// One pass over the points at X_i = R p_i + t, the weights scaled by weight_scale() while summed
// (correspondences.hpp): the cost is that of the weights given.
inline PoseFit evaluate_pose(const Correspondences& c, const Eigen::Matrix3d& R,
                             const Eigen::Vector3d& t) {
  const WeightScale scale = weight_scale(c);
  PoseFit fit;
  double sum_w = 0.0, sum_sq = 0.0;
  for (int i = 0; i < c.n; ++i) {
    const double w = scale(c.w(i));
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
  fit.cost = scale.unscale(fit.cost);
  fit.reprojection_rms =
      fit.num_behind ? std::numeric_limits<double>::infinity() : std::sqrt(sum_sq / sum_w);
  return fit;
}

inline PoseFit evaluate_pose(const BearingCorrespondences& c, const Eigen::Matrix3d& R,
                             const Eigen::Vector3d& t) {
  const WeightScale scale = weight_scale(c);
  PoseFit fit;
  double sum_w = 0.0, sum_sq = 0.0;
  for (int i = 0; i < c.n; ++i) {
    const double w = scale(c.w(i));
    if (w == 0.0) continue;
    const Eigen::Vector3d X = R * c.p(i) + t;
    const Eigen::Vector3d b = c.b(i);
    const Eigen::Vector3d cross = b.cross(X);
    const double along = b.dot(X);
    fit.cost += w * cross.squaredNorm();
    const double angle = std::atan2(cross.norm(), along);
    sum_sq += w * angle * angle;
    fit.num_behind += !(along > 0.0);
    sum_w += w;
  }
  fit.cost = scale.unscale(fit.cost);
  fit.reprojection_rms = std::sqrt(sum_sq / sum_w);
  return fit;
}

// The points of positive weight that are not in front at X_i = R p_i + t (num_behind of
// evaluate_pose(), without the rest).
inline int count_behind(const Correspondences& c, const Eigen::Matrix3d& R,
                        const Eigen::Vector3d& t) {
  int behind = 0;
  for (int i = 0; i < c.n; ++i)
    if (c.w(i) != 0.0) behind += !(Eigen::Vector3d(R * c.p(i) + t).z() > 0.0);
  return behind;
}

inline int count_behind(const BearingCorrespondences& c, const Eigen::Matrix3d& R,
                        const Eigen::Vector3d& t) {
  int behind = 0;
  for (int i = 0; i < c.n; ++i)
    if (c.w(i) != 0.0) behind += !(c.b(i).dot(R * c.p(i) + t) > 0.0);
  return behind;
}

}  // namespace napose
