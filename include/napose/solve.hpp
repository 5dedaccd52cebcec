// napose/solve.hpp: the entry point. Classifies the geometry, runs the chosen method, and reports
// the cost, the reprojection error and an honest status.
//
// Methods (pose.hpp): the paper's four columns exactly as printed (Theorem 4, Theorem 5 with a
// single eigenvector, each optionally followed by Theorem 6), Lu-Hager-Mjolsness, and kAuto.
// kAuto removes Theorem 5's weakness on distant, affine-like scenes, where Omega's smallest
// eigenvalues nearly coincide and the smallest eigenvector is a mixture (MATH.md): it projects the
// eigenvectors of the smallest eigenvalues of Omega with both signs, and the Theorem 4 start, refines
// each with Theorem 6, and keeps the best: a candidate with every point in front of the camera
// first (J is blind to the sign of depth), then the least J. When no candidate has every point in
// front (the data then fit no physical pinhole pose), the least J wins and the status says
// kBehindCamera. Refinement of a candidate stops early once it is clearly worse
// than the best found. With n = 4 or 5 points, Omega's null space is not unique (rank(Omega) <=
// 2n - 3), so more eigenvectors are tried; the Theorem 4 start is unique for n >= 4.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "napose/affine.hpp"
#include "napose/correspondences.hpp"
#include "napose/cost.hpp"
#include "napose/lhm.hpp"
#include "napose/moments.hpp"
#include "napose/perspective.hpp"
#include "napose/pose.hpp"
#include "napose/refine.hpp"
#include "napose/so3.hpp"

namespace napose {

enum class ObjectShape : std::uint8_t { kDegenerate, kPlanar, kGeneral };

// From the weighted scatter S2[0] of the object points about their centroid, with singular values
// sigma_1 >= sigma_2 >= sigma_3: all points (nearly) identical or collinear -> kDegenerate,
// sigma_3 < 1e-5 sigma_1 -> kPlanar.
inline ObjectShape classify_object(const Moments& m) {
  const Eigen::Vector3d lambda = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(m.S2[0], Eigen::EigenvaluesOnly)
                                     .eigenvalues()
                                     .cwiseMax(0.0);
  const double spread = std::sqrt(lambda(2) / m.m0[0]);
  const double scale = 1.0 + m.centroid.norm();
  if (!(spread > 1e-12 * scale) || !(lambda(1) > 1e-12 * lambda(2))) return ObjectShape::kDegenerate;
  if (!(lambda(0) > 1e-10 * lambda(2))) return ObjectShape::kPlanar;
  return ObjectShape::kGeneral;
}

// Minimum number of points of positive weight each method needs.
constexpr int min_points(Method method) {
  switch (method) {
    case Method::kPerspective:
    case Method::kPerspectiveIter: return 6;
    case Method::kLhm: return 3;
    default: return 4;
  }
}

namespace detail {

// Fills the parts of the result that every method shares, from R and t.
inline PoseResult finish(const Correspondences& c, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                         Method method, Status status, int iterations) {
  PoseResult r;
  r.R = R;
  r.t = t;
  r.method = method;
  r.iterations = iterations;
  r.total_iterations = iterations;
  const PoseFit fit = evaluate_pose(c, R, t);
  r.cost = fit.cost;
  r.reprojection_rms = fit.reprojection_rms;
  r.status = !(R.allFinite() && t.allFinite()) ? Status::kDegenerate
             : fit.num_behind > 0              ? Status::kBehindCamera
                                               : status;
  return r;
}

inline PoseResult solve_auto(const Correspondences& c, const Moments& m, const PerspectiveSystem& sys,
                             double tol, int max_iterations) {
  constexpr int kMaxStarts = 2 * 5 + 1;
  std::array<Eigen::Matrix3d, kMaxStarts> starts;
  std::array<double, kMaxStarts> start_cost;
  int num_starts = 0;
  const int num_eigenvectors = m.num_effective >= 5 ? 3 : 5;
  const Eigen::SelfAdjointEigenSolver<Matrix9d> eig(sys.omega);
  for (int j = 0; j < num_eigenvectors; ++j) {
    const Eigen::Matrix3d A = unvec_rows(eig.eigenvectors().col(j));
    starts[num_starts++] = nearest_rotation(A);
    starts[num_starts++] = nearest_rotation(-A);
  }
  AffinePose affine;
  if (affine_pose(m, &affine)) starts[num_starts++] = affine.R;
  std::array<int, kMaxStarts> order;
  for (int k = 0; k < num_starts; ++k) {
    order[k] = k;
    start_cost[k] = sys.cost(starts[k]);
  }
  std::sort(order.begin(), order.begin() + num_starts,
            [&](int a, int b) { return start_cost[a] < start_cost[b]; });

  struct Best {
    // NaN until a candidate is kept: finish() then reports kDegenerate.
    Eigen::Matrix3d R = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
    double cost = std::numeric_limits<double>::infinity();
    bool in_front = false;
    int iterations = 0;
    bool converged = false;
  } best;
  int total_iterations = 0;
  for (int k = 0; k < num_starts; ++k) {
    // A candidate clearly worse than one with every point in front is not refined to the end.
    const double abandon_cost = best.in_front ? 4.0 * best.cost : std::numeric_limits<double>::infinity();
    const RefineResult refined = refine_theorem6(sys, starts[order[k]], tol, max_iterations, abandon_cost);
    total_iterations += refined.iterations;
    if (refined.abandoned) continue;
    const Eigen::Matrix3d& R = refined.R;
    const double cost = refined.cost;
    if (best.in_front && !(cost < best.cost)) continue;  // cannot win: skip the O(n) check
    const bool in_front = evaluate_pose(c, R, sys.translation(R)).num_behind == 0;
    if ((in_front && !best.in_front) || (in_front == best.in_front && cost < best.cost)) {
      best.R = R;
      best.cost = cost;
      best.in_front = in_front;
      best.iterations = refined.iterations;
      best.converged = refined.converged;
    }
  }
  PoseResult r = finish(c, best.R, sys.translation(best.R), Method::kAuto,
                        best.converged ? Status::kOk : Status::kNotConverged, best.iterations);
  r.total_iterations = total_iterations;
  return r;
}

}  // namespace detail

// Preconditions: validate(c) holds (finite input, weights >= 0 and not all zero).
// Returns a pose cam_from_world (X_cam = R p + t) with a status; never throws.
inline PoseResult solve(const Correspondences& c, const SolveOptions& options = {}) {
  const Method method = options.method;
  const auto failed = [method](Status status) {
    PoseResult r;
    r.method = method;
    r.status = status;
    return r;
  };
  const Moments m = accumulate_moments(c);
  if (m.num_effective < min_points(method)) return failed(Status::kTooFewPoints);
  const ObjectShape shape = classify_object(m);
  if (shape == ObjectShape::kDegenerate) return failed(Status::kDegenerate);

  if (shape == ObjectShape::kPlanar) return failed(Status::kPlanarUnsupported);
  if (method == Method::kLhm) {
    const PoseResult r = lhm(c, options.tol > 0.0 ? options.tol : kDefaultLhmTol, options.max_iterations);
    if (!r.success() && r.status != Status::kNotConverged) return failed(r.status);
    return detail::finish(c, r.R, r.t, method, r.status, r.iterations);
  }

  PerspectiveSystem sys;
  if (!build_perspective_system(m, &sys)) return failed(Status::kDegenerate);
  const double tol = options.tol > 0.0 ? options.tol : kDefaultTheorem6Tol;
  if (method == Method::kAuto) return detail::solve_auto(c, m, sys, tol, options.max_iterations);

  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  if (method == Method::kAffine || method == Method::kAffineIter) {
    AffinePose affine;
    if (!affine_pose(m, &affine)) return failed(Status::kDegenerate);
    R = affine.R;
    t = affine.t;
  } else {
    R = perspective_rotation(sys);
    t = sys.translation(R);
  }
  if (method == Method::kAffine || method == Method::kPerspective)
    return detail::finish(c, R, t, method, Status::kOk, 0);
  const RefineResult refined = refine_theorem6(sys, R, tol, options.max_iterations);
  return detail::finish(c, refined.R, sys.translation(refined.R), method,
                        refined.converged ? Status::kOk : Status::kNotConverged, refined.iterations);
}

}  // namespace napose
