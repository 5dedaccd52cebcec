// napose/solve_focal.hpp: the maximum-likelihood pose and focal length (and optionally k1) from
// outlier-free pixels of a camera with square pixels and a known principal point, without a
// start (docs/math.md#sec-11).
//
// The start is found by a search over log f of the reprojection error of solve()'s pose: for each
// focal length f_k of a geometric grid, the pixels are normalized by K(f_k, pp) and solved
// (solve(), a few microseconds), and the RMS reprojection error of that pose, in pixels, is the
// profile e(f_k). The grid spans f / s in [kFocalGridLow, kFocalGridHigh] (s the RMS distance of
// the pixels from the principal point: an RMS angle off the axis from 84 degrees down to 0.06
// degrees) in steps of the ratio kFocalGridRatio. From each of the (at most kFocalStarts) lowest
// local minima of e, refine_focal() runs with k1 held at 0; the result of least cost with status
// kOk wins (else the first); with refine_radial, refine_focal() then frees k1 from there.
//
// Statuses: those of refine_focal() (kTooFewPoints below 4 points of positive weight, 5 with k1;
// kDegenerate when every pixel is the principal point, when no focal length of the grid gives a
// pose in front of the camera, or when the data leave the focal length undetermined, e.g. a planar
// object seen frontally). iterations counts the last refinement's steps.
// Preconditions: validate(c), c.image_points pixels, principal_point finite, options.check().
// No heap allocation, no exceptions.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Core>

#include "napose/correspondences.hpp"
#include "napose/pose.hpp"
#include "napose/refine.hpp"
#include "napose/refine_focal.hpp"
#include "napose/solve.hpp"
#include "napose/status.hpp"

namespace napose {

inline constexpr double kFocalGridLow = 0.1;
inline constexpr double kFocalGridHigh = 1e3;
inline constexpr double kFocalGridRatio = 1.25;
inline constexpr int kFocalGridSize = 43;  // kFocalGridLow kFocalGridRatio^42 > kFocalGridHigh
inline constexpr int kFocalStarts = 3;

inline FocalRefineResult solve_focal(const Correspondences& c,
                                     const Eigen::Vector2d& principal_point, bool refine_radial,
                                     const RefineOptions& options = {}) {
  FocalRefineResult failed;
  int num_positive = 0;
  double sum_w = 0.0, sum_spread_sq = 0.0;
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    if (w == 0.0) continue;
    ++num_positive;
    sum_w += w;
    sum_spread_sq +=
        w *
        (Eigen::Map<const Eigen::Vector2d>(c.image_points + 2 * i) - principal_point).squaredNorm();
  }
  if (num_positive < (refine_radial ? 5 : 4)) {
    failed.status = Status::kTooFewPoints;
    return failed;
  }
  const double spread = std::sqrt(sum_spread_sq / sum_w);
  if (!(spread > 0.0 && std::isfinite(spread))) return failed;

  // The profile e(f_k) and solve()'s pose at each f_k.
  std::array<double, kFocalGridSize> focal, rms;
  std::array<Eigen::Matrix3d, kFocalGridSize> R;
  std::array<Eigen::Vector3d, kFocalGridSize> t;
  for (int k = 0; k < kFocalGridSize; ++k) {
    focal[k] = spread * kFocalGridLow * std::pow(kFocalGridRatio, k);
    Eigen::Matrix3d K;
    K << focal[k], 0.0, principal_point(0), 0.0, focal[k], principal_point(1), 0.0, 0.0, 1.0;
    Correspondences view = c;
    view.normalization = CameraNormalization::from_intrinsics(K);
    const PoseResult pose = solve(view);
    const bool usable = pose.status == Status::kOk || pose.status == Status::kNotConverged;
    rms[k] = usable && std::isfinite(pose.reprojection_rms)
                 ? pose.reprojection_rms
                 : std::numeric_limits<double>::infinity();
    R[k] = pose.R;
    t[k] = pose.t;
  }
  // Its local minima (a plateau counts each of its points), lowest first.
  std::array<std::pair<double, int>, kFocalGridSize> minima;
  int num_minima = 0;
  for (int k = 0; k < kFocalGridSize; ++k) {
    if (!std::isfinite(rms[k])) continue;
    if ((k > 0 && rms[k - 1] < rms[k]) || (k + 1 < kFocalGridSize && rms[k + 1] < rms[k])) continue;
    minima[num_minima++] = {rms[k], k};
  }
  if (num_minima == 0) return failed;
  std::sort(minima.begin(), minima.begin() + num_minima);

  FocalModel model;
  model.principal_point = principal_point;
  FocalRefineResult best;
  for (int j = 0; j < std::min(num_minima, kFocalStarts); ++j) {
    const int k = minima[j].second;
    model.focal_px = focal[k];
    const FocalRefineResult r = refine_focal(c, R[k], t[k], model, options);
    const bool better = j == 0 || (r.success() && (!best.success() || r.cost < best.cost));
    if (better) best = r;
  }
  if (!refine_radial || !best.success()) return best;
  model.focal_px = best.focal_px;
  model.refine_radial = true;
  return refine_focal(c, best.R, best.t, model, options);
}

}  // namespace napose
