// napose/solve.hpp: the entry point. Classifies the geometry, runs the chosen method, and reports
// the cost, the reprojection error and an honest status.
//
// Methods (pose.hpp): the paper's four columns exactly as printed (Theorem 4, Theorem 5 with a
// single eigenvector, each optionally followed by Theorem 6), Lu-Hager-Mjolsness, and kAuto.
// kAuto removes Theorem 5's weakness on distant, affine-like scenes, where Omega's smallest
// eigenvalues nearly coincide and the smallest eigenvector is a mixture (docs/math.md#sec-7-1): it
// projects the eigenvectors of the smallest eigenvalues of Omega with both signs, and the Theorem 4
// start, refines each with Theorem 6, and keeps the best: a candidate with every point in front of
// the camera first (J is blind to the sign of depth), then the least J. When no candidate has every
// point in front (the data then fit no physical pinhole pose), the least J wins and the status says
// kBehindCamera, as it does when a candidate behind the camera fits far better than the best in
// front (far_below; the one in front is then the alternative). Nearly flat objects also get the
// planar starts and the flip and mirror of the best candidates (docs/math.md#sec-7-3).
// Refinement of a candidate stops early once it is clearly worse than the best found. With n = 4
// or 5 points, Omega's null space is not unique (rank(Omega) <= 2n - 3), so more eigenvectors are
// tried; the Theorem 4 start is unique for n >= 4.
// Planar objects take the planar variants (solvers/planar.hpp) and, with the iterating methods,
// report the other local minimum of their two-fold ambiguity in PoseResult::alternatives. LHM is
// not run on planar objects (kPlanarUnsupported). On a nearly flat object, once kAffineIter,
// kPerspectiveIter or kLhm has converged, the flip and the mirror of its pose are refined too
// (check_nearly_flat); when one of them in front is far below it, the status is kLocalMinimum, the
// method's pose is kept and the better one is the alternative (docs/math.md#sec-7-7).
//
// Bearings (any central camera): the same methods minimize J = sum w_i ||(I - b_i b_i^T) X_i||^2
// (cost.hpp), in the working frame of the bearing moments (solvers/moments.hpp), and the pose is
// rotated back into the camera frame of the view at the end. A point is in front when b_i . X_i >
// 0. The affine methods use Theorem 4 on the gnomonic image of the bearings
// (solvers/theorem4_affine.hpp). LHM is not available for bearings.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "napose/correspondences.hpp"
#include "napose/cost.hpp"
#include "napose/detail/eigen_instances.hpp"
#include "napose/pose.hpp"
#include "napose/so3.hpp"
#include "napose/solvers/certificate.hpp"
#include "napose/solvers/lhm.hpp"
#include "napose/solvers/moments.hpp"
#include "napose/solvers/planar.hpp"
#include "napose/solvers/theorem4_affine.hpp"
#include "napose/solvers/theorem5_perspective.hpp"
#include "napose/solvers/theorem6_iteration.hpp"

namespace napose {

enum class ObjectShape : std::uint8_t { kDegenerate, kPlanar, kGeneral };

// From the weighted scatter of the object points about their centroid, with singular values
// sigma_1 >= sigma_2 >= sigma_3: all points (nearly) identical or collinear -> kDegenerate,
// sigma_3 < 1e-5 sigma_1 -> kPlanar. "Identical" is relative to the points' own magnitude (their
// spread below 1e-12 of the centroid's distance from the origin, the rounding of their
// coordinates), so that the test does not depend on the unit of the object points.
template <int K>
ObjectShape classify_object(const QMoments<K>& m) {
  const Eigen::Vector3d lambda =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(m.scatter, Eigen::EigenvaluesOnly)
          .eigenvalues()
          .cwiseMax(0.0);
  const double spread = std::sqrt(lambda(2) / m.weight_sum);
  const double scale = m.centroid.norm();
  if (!(spread > 1e-12 * scale) || !(lambda(1) > 1e-12 * lambda(2)))
    return ObjectShape::kDegenerate;
  if (!(lambda(0) > 1e-10 * lambda(2))) return ObjectShape::kPlanar;
  return ObjectShape::kGeneral;
}

// Minimum number of points of positive weight each method needs: Theorem 5 needs rank(Omega) = 8,
// so 2n - 3 >= 8 (n >= 6), or 2n - 3 >= 5 (n >= 4) for the 6 unknowns of a planar object.
constexpr int min_points(Method method, ObjectShape shape) {
  switch (method) {
    case Method::kPerspective:
    case Method::kPerspectiveIter: return shape == ObjectShape::kPlanar ? 4 : 6;
    case Method::kLhm: return 3;
    default: return 4;
  }
}

// A result with no pose: the method and why.
inline PoseResult failed_result(Method method, Status status) {
  PoseResult r;
  r.method = method;
  r.status = status;
  return r;
}

// kOk when the points of positive weight are enough for the method and the object is not
// degenerate; its shape in *shape.
template <int K>
Status check_geometry(const QMoments<K>& m, Method method, ObjectShape* shape) {
  if (m.num_effective < min_points(method, ObjectShape::kPlanar)) return Status::kTooFewPoints;
  *shape = classify_object(m);
  if (*shape == ObjectShape::kDegenerate) return Status::kDegenerate;
  if (m.num_effective < min_points(method, *shape)) return Status::kTooFewPoints;
  return Status::kOk;
}

// Fills the parts of the result that every method shares, from R and t. View: Correspondences or
// BearingCorrespondences (so are the View parameters below).
template <class View>
PoseResult make_pose_result(const View& c, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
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

namespace detail {

// A local minimum of J reached by Theorem 6 from one start.
struct Candidate {
  // NaN until a candidate is kept: make_pose_result() then reports kDegenerate.
  Eigen::Matrix3d R = Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
  double cost = std::numeric_limits<double>::infinity();
  bool in_front = false;
  int iterations = 0;
  bool converged = false;

  // Every point in front first (J is blind to the sign of depth), then the least J (by more than
  // `margin`).
  bool better_than(const Candidate& other, double margin = 0.0) const {
    return (in_front && !other.in_front) ||
           (in_front == other.in_front && cost < other.cost - margin);
  }
};

template <class View>
Candidate make_candidate(const View& c, const PerspectiveSystem& sys, const Theorem6Result& r) {
  Candidate k;
  k.R = r.R;
  k.cost = r.cost;
  k.in_front = count_behind(c, r.R, sys.translation(r.R)) == 0;
  k.iterations = r.iterations;
  k.converged = r.converged;
  return k;
}

inline bool same_rotation(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return rotation_vector(a * b.transpose()).norm() < 1e-6;
}

// What a search over starts has found: the best candidate, the candidate of least J among those
// with a point behind the camera that cost less than the best (for far_below), and where the
// refined starts ended.
constexpr int kMaxSearchStarts = 2 * 5 + 1 + 4 + 2;  // solve_auto's starts (nearly flat objects)
struct Search {
  Candidate best;
  Candidate behind;
  std::array<Eigen::Matrix3d, kMaxSearchStarts> minima;
  int num_minima = 0;
  int total_iterations = 0;
};

// Refines one start with Theorem 6 (with `descent`, solvers/theorem6_iteration.hpp) and keeps it if
// it is the best. A start within kSameBasinRad of a minimum already reached is skipped (it would
// reach it again). With `may_abandon`, a start clearly worse than a candidate with every point in
// front is abandoned (solvers/theorem6_iteration.hpp).
constexpr double kSameBasinRad = 0.1;
template <class View>
void refine_start(const View& c, const PerspectiveSystem& sys, const Eigen::Matrix3d& start,
                  double tol, int max_iterations, bool descent, bool may_abandon, Search* search) {
  for (int j = 0; j < search->num_minima; ++j)
    if (rotation_vector(start * search->minima[j].transpose()).norm() < kSameBasinRad) return;
  Candidate& best = search->best;
  const double abandon_cost =
      may_abandon && best.in_front ? best.cost : std::numeric_limits<double>::infinity();
  const Theorem6Result refined =
      refine_theorem6(sys, start, tol, max_iterations, abandon_cost, descent);
  search->total_iterations += refined.iterations;
  search->minima[search->num_minima++] = refined.R;
  if (refined.abandoned) return;
  if (best.in_front && !(refined.cost < best.cost)) return;  // cannot win: skip the O(n) check
  const Candidate candidate = make_candidate(c, sys, refined);
  if (!candidate.in_front && candidate.cost < search->behind.cost) search->behind = candidate;
  if (candidate.better_than(best)) best = candidate;
}

// Refines the starts (refine_start), the one of least cost first.
template <class View, std::size_t N>
void best_refined(const View& c, const PerspectiveSystem& sys,
                  const std::array<Eigen::Matrix3d, N>& starts, int num_starts, double tol,
                  int max_iterations, bool descent, Search* search) {
  std::array<int, N> order;
  std::array<double, N> start_cost;
  for (int k = 0; k < num_starts; ++k) {
    order[k] = k;
    start_cost[k] = sys.cost(starts[k]);
  }
  for (int k = 1; k < num_starts; ++k)  // insertion sort: at most 11 starts
    for (int j = k; j > 0 && start_cost[order[j]] < start_cost[order[j - 1]]; --j)
      std::swap(order[j], order[j - 1]);
  for (int k = 0; k < num_starts; ++k)
    refine_start(c, sys, starts[order[k]], tol, max_iterations, descent, true, search);
}

template <class View>
PoseResult finish_candidate(const View& c, const PerspectiveSystem& sys, const Candidate& best,
                            Method method, int total_iterations) {
  PoseResult r =
      make_pose_result(c, best.R, sys.translation(best.R), method,
                       best.converged ? Status::kOk : Status::kNotConverged, best.iterations);
  r.total_iterations = total_iterations;
  return r;
}

// Adds `other` to r's alternatives.
template <class View>
void add_alternative(const View& c, const PerspectiveSystem& sys, const Candidate& other,
                     PoseResult* r) {
  AlternativePose& alt = r->alternatives[r->num_alternatives++];
  alt.R = other.R;
  alt.t = sys.translation(other.R);
  const PoseFit fit = evaluate_pose(c, alt.R, alt.t);
  alt.cost = fit.cost;
  alt.reprojection_rms = fit.reprojection_rms;
  alt.in_front = fit.num_behind == 0;
}

// The 1 - 1e-6 quantile of Fisher's F(1, k), k = 2n - 6 >= 2 (even): a table to k = 40, then
// 23.93 + 300 / k + 2800 / k^2 (within 0.3 %; 23.93 is the limit, 4.89^2).
inline double far_below_statistic(int k) {
  static constexpr double kQuantile[] = {1e6,   2446,  401.9, 175.8, 110.6, 82.53, 67.54,
                                         58.39, 52.3,  47.98, 44.77, 42.3,  40.34, 38.76,
                                         37.44, 36.34, 35.4,  34.59, 33.89, 33.28};
  if (k <= 40) return kQuantile[(std::max(k, 2) - 2) / 2];
  return 23.93 + 300.0 / k + 2800.0 / (static_cast<double>(k) * k);
}

// A candidate `low` is far below a candidate `high` when the data tell them apart beyond doubt:
// (J_high - J_low) / sigma^2 above far_below_statistic(2n - 6), sigma^2 = J_low / (2n - 6) as in
// kAmbiguityStatistic (pose.hpp), and by more than the rounding of J. If `high` were the right
// pose, it would lose by that much with a probability of about 1e-6 (docs/math.md#sec-7-2). kAuto:
// `low` behind the camera, `high` in front (the search has then missed the minimum in front that
// fits as well, or the data fit no pose in front); check_nearly_flat: both in front.
inline bool far_below(const Candidate& low, const Candidate& high, int num_points,
                      double rounding) {
  const int k = 2 * num_points - 6;
  return high.cost - low.cost > std::max(far_below_statistic(k) * low.cost / k, rounding);
}

// A single-start method's converged result r on a nearly flat object (docs/math.md#sec-7-7):
// refines the flip and the mirror of its pose, and the flip of the best pose behind the camera they
// reach (the twins kAuto refines). When one of them, with every point in front, is far below r's J
// (the same rule as kAuto's), r is a local minimum and no success: status kLocalMinimum, r's pose
// kept (the method's), and the better pose as alternatives[0]. Otherwise r is unchanged.
template <class View, class MomentsT>
void check_nearly_flat(const View& c, const MomentsT& m, double tol, int max_iterations,
                       PoseResult* r) {
  if (r->status != Status::kOk || !nearly_flat(m)) return;
  PerspectiveSystem sys;
  if (!build_perspective_system(m, &sys)) return;
  const Eigen::Matrix3d basis = plane_basis(m);
  Search search;
  search.best.R = r->R;
  search.best.cost = sys.cost(r->R);
  search.best.in_front = true;
  search.best.converged = true;
  const Candidate method_result = search.best;
  refine_start(c, sys, flipped_rotation(r->R, basis), tol, max_iterations, true, true, &search);
  refine_start(c, sys, mirrored_rotation(r->R, sys.centred_translation(r->R), basis), tol,
               max_iterations, true, true, &search);
  if (search.behind.R.allFinite())
    refine_start(c, sys, flipped_rotation(search.behind.R, basis), tol, max_iterations, true, true,
                 &search);
  r->total_iterations += search.total_iterations;
  if (search.best.in_front &&
      far_below(search.best, method_result, m.num_effective, kRiseTol * sys.omega.trace())) {
    r->status = Status::kLocalMinimum;
    add_alternative(c, sys, search.best, r);
  }
}

// The best candidate is a converged stationary point with every point in front, proven to be the
// global minimum of J (solvers/certificate.hpp): no other start can do better.
inline bool certified(const Candidate& best, const PerspectiveSystem& sys) {
  return best.in_front && best.converged && certified_global_minimum(sys.omega, best.R);
}

// Theorem 5's eigenvector only starts Theorem 6, whose result the certificate checks: an angle of
// residual / gap is harmless, and a residual of 1e-8 trace(Omega) is reached in two or three
// solves.
constexpr double kStartEigenTol = 1e-8;

// kAuto on a non-planar object. With n >= 6 points (Omega's null space unique on exact data), first
// Theorem 5's start (the eigenvector by inverse iteration), then Theorem 4's, both refined to the
// end: the search stops at the first certified minimum (the usual case on near scenes). Otherwise
// the full search, as without those two: the eigenvectors of Omega's smallest eigenvalues with both
// signs (more of them when n = 4, 5 leave Omega a larger null space) and the Theorem 4 start, the
// one of least cost first, abandoning those that cannot win (solvers/theorem6_iteration.hpp); a
// candidate of the first two replaces its result only when better beyond the rounding of J (the
// abandoning is a heuristic: seeded with those candidates, it gave up starts that would have won).
// MomentsT: Moments or BearingMoments (so are the MomentsT parameters below).
template <class View, class MomentsT>
PoseResult solve_auto(const View& c, const MomentsT& m, const PerspectiveSystem& sys, double tol,
                      int max_iterations) {
  Search first;
  auto done = [&](const Search& s) {
    return finish_candidate(c, sys, s.best, Method::kAuto, s.total_iterations);
  };
  const bool two_starts = m.num_effective >= 6;
  Vector9d v;
  if (two_starts && smallest_eigenvector_by_inverse_iteration<9>(
                        sys.omega, Vector9d::Constant(1.0 / 3.0), kStartEigenTol, &v)) {
    refine_start(c, sys, rotation_from_eigenvector(v), tol, max_iterations, true, false, &first);
    if (certified(first.best, sys)) return done(first);
  }
  AffinePose affine;
  const bool have_affine = affine_pose(affine_moments(m), &affine);
  if (two_starts && have_affine) {
    refine_start(c, sys, affine.R, tol, max_iterations, true, false, &first);
    if (certified(first.best, sys)) return done(first);
  }

  std::array<Eigen::Matrix3d, kMaxSearchStarts> starts;
  int num_starts = 0;
  const int num_eigenvectors = m.num_effective >= 5 ? 3 : 5;
  const Eigen::SelfAdjointEigenSolver<Matrix9d> eig(sys.omega);
  for (int j = 0; j < num_eigenvectors; ++j) {
    const Eigen::Matrix3d A = unvec_rows(eig.eigenvectors().col(j));
    starts[num_starts++] = nearest_rotation(A);
    starts[num_starts++] = nearest_rotation(-A);
  }
  if (have_affine) starts[num_starts++] = affine.R;
  // A nearly flat object: also the planar starts of its best-fitting plane (docs/math.md#sec-7-3).
  const bool flat = nearly_flat(m);
  PlanarSystem planar;
  if (flat) {
    planar = build_planar_system(m, sys);
    for (const Eigen::Matrix3d& R : planar_perspective_rotations(planar, sys))
      starts[num_starts++] = R;
    std::array<Eigen::Matrix3d, 2> R_affine;
    std::array<Eigen::Vector3d, 2> t_affine;
    if (planar_affine_poses(affine_moments(m), planar.basis, &R_affine, &t_affine))
      for (const Eigen::Matrix3d& R : R_affine) starts[num_starts++] = R;
  }
  Search search;
  best_refined(c, sys, starts, num_starts, tol, max_iterations, true, &search);
  search.total_iterations += first.total_iterations;
  if (first.best.better_than(search.best, kRiseTol * sys.omega.trace())) search.best = first.best;
  if (first.behind.cost < search.behind.cost) search.behind = first.behind;
  if (flat) {
    // The twins of the best candidates: the flip of the best one behind the camera (its image is
    // nearly the same, every point in front) and the mirror of the best one.
    if (search.behind.R.allFinite())
      refine_start(c, sys, flipped_rotation(search.behind.R, planar.basis), tol, max_iterations,
                   true, true, &search);
    if (search.best.R.allFinite())
      refine_start(
          c, sys,
          mirrored_rotation(search.best.R, sys.centred_translation(search.best.R), planar.basis),
          tol, max_iterations, true, true, &search);
  }
  if (search.best.in_front && search.behind.R.allFinite() &&
      far_below(search.behind, search.best, m.num_effective, kRiseTol * sys.omega.trace())) {
    // No success: the pose of least J, behind the camera, and the best one in front as its
    // alternative.
    PoseResult r = finish_candidate(c, sys, search.behind, Method::kAuto, search.total_iterations);
    add_alternative(c, sys, search.best, &r);
    return r;
  }
  return done(search);
}

// A planar object (solvers/planar.hpp). The closed forms alone return their pose. The iterating
// methods refine their starts (both planar Theorem 4 poses for kAffineIter, the planar Theorem 5
// pose for kPerspectiveIter, both signs of planar Theorem 5 and both planar Theorem 4 poses for
// kAuto), then refine the mirror of the best pose, and report the other local minimum as the
// alternative.
template <class View, class MomentsT>
PoseResult solve_planar(const View& c, const MomentsT& m, const PerspectiveSystem& sys,
                        Method method, double tol, int max_iterations) {
  const PlanarSystem planar = build_planar_system(m, sys);
  const bool affine_start = method == Method::kAffine || method == Method::kAffineIter;
  std::array<Eigen::Matrix3d, 4> starts;
  int num_starts = 0;
  std::array<Eigen::Matrix3d, 2> R_affine;
  std::array<Eigen::Vector3d, 2> t_affine;
  if (affine_start || method == Method::kAuto) {
    if (planar_affine_poses(affine_moments(m), planar.basis, &R_affine, &t_affine)) {
      // Both have the same affine cost (11); the one of least J (4) first.
      if (sys.cost(R_affine[1]) < sys.cost(R_affine[0])) {
        std::swap(R_affine[0], R_affine[1]);
        std::swap(t_affine[0], t_affine[1]);
      }
      starts[num_starts++] = R_affine[0];
      if (method != Method::kAffine) starts[num_starts++] = R_affine[1];
    } else if (affine_start) {
      PoseResult r;
      r.method = method;
      r.status = Status::kDegenerate;
      return r;
    }
  }
  if (!affine_start) {
    const std::array<Eigen::Matrix3d, 2> R_persp = planar_perspective_rotations(planar, sys);
    starts[num_starts++] = R_persp[0];
    if (method == Method::kAuto) starts[num_starts++] = R_persp[1];
  }
  if (method == Method::kAffine)
    return make_pose_result(c, R_affine[0], t_affine[0], method, Status::kOk, 0);
  if (method == Method::kPerspective)
    return make_pose_result(c, starts[0], sys.translation(starts[0]), method, Status::kOk, 0);

  // kAuto refines with `descent` (solvers/theorem6_iteration.hpp); the paper's iterations run as
  // printed. kAuto first refines the planar Theorem 5 start with the centroid in front, and keeps
  // it alone when its minimum is certified (solvers/certificate.hpp: no M with orthonormal columns
  // does better); otherwise the full search, as in solve_auto.
  const bool descent = method == Method::kAuto;
  Search first;
  if (method == Method::kAuto) {
    refine_start(c, sys, starts[num_starts - 2], tol, max_iterations, true, false, &first);
    const Candidate& k = first.best;
    if (!(k.in_front && k.converged &&
          certified_global_minimum(planar.omega, Matrix32d(k.R * planar.basis.leftCols<2>())))) {
      Search search;
      best_refined(c, sys, starts, num_starts, tol, max_iterations, descent, &search);
      search.total_iterations += first.total_iterations;
      if (!first.best.better_than(search.best, kRiseTol * sys.omega.trace()))
        first.best = search.best;
      first.total_iterations = search.total_iterations;
    }
  } else {
    best_refined(c, sys, starts, num_starts, tol, max_iterations, descent, &first);
  }
  const Candidate& best = first.best;
  PoseResult r = finish_candidate(c, sys, best, method, first.total_iterations);
  if (!r.R.allFinite()) return r;
  const Theorem6Result mirror =
      refine_theorem6(sys, mirrored_rotation(best.R, sys.centred_translation(best.R), planar.basis),
                      tol, max_iterations, std::numeric_limits<double>::infinity(), descent);
  r.total_iterations += mirror.iterations;
  if (mirror.converged && !same_rotation(mirror.R, best.R)) {
    // The mirror may be the better of the two minima: then it is the result.
    Candidate other = make_candidate(c, sys, mirror);
    if (other.better_than(best)) {
      other.iterations = best.iterations + mirror.iterations;
      const int total = r.total_iterations;
      r = finish_candidate(c, sys, other, method, total);
      other = best;
    }
    add_alternative(c, sys, other, &r);
    const AlternativePose& alt = r.alternatives[0];
    r.ambiguous = alt.in_front && alt.cost < ambiguous_cost_ratio(m.num_effective) * r.cost;
  }
  return r;
}

// Theorems 4 to 6 (every method but LHM) once the geometry has passed check_geometry().
template <class View, class MomentsT>
PoseResult solve_theorems(const View& c, const MomentsT& m, ObjectShape shape,
                          const SolveOptions& options) {
  const Method method = options.method;
  PerspectiveSystem sys;
  if (!build_perspective_system(m, &sys)) return failed_result(method, Status::kDegenerate);
  const double tol = options.tol > 0.0 ? options.tol : kDefaultTheorem6Tol;
  if (shape == ObjectShape::kPlanar)
    return solve_planar(c, m, sys, method, tol, options.max_iterations);
  if (method == Method::kAuto) return solve_auto(c, m, sys, tol, options.max_iterations);

  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  if (method == Method::kAffine || method == Method::kAffineIter) {
    AffinePose affine;
    if (!affine_pose(affine_moments(m), &affine)) return failed_result(method, Status::kDegenerate);
    R = affine.R;
    t = affine.t;
  } else {
    R = perspective_rotation(sys);
    t = sys.translation(R);
  }
  if (method == Method::kAffine || method == Method::kPerspective)
    return make_pose_result(c, R, t, method, Status::kOk, 0);
  const Theorem6Result refined = refine_theorem6(sys, R, tol, options.max_iterations);
  PoseResult r =
      make_pose_result(c, refined.R, sys.translation(refined.R), method,
                       refined.converged ? Status::kOk : Status::kNotConverged, refined.iterations);
  check_nearly_flat(c, m, tol, options.max_iterations, &r);
  return r;
}

}  // namespace detail

// Preconditions: validate(c) holds (finite input, weights >= 0 and not all zero).
// Returns a pose cam_from_world (X_cam = R p + t) with a status; never throws.
inline PoseResult solve(const Correspondences& c, const SolveOptions& options = {}) {
  const Method method = options.method;
  const Moments m = accumulate_moments(c);
  ObjectShape shape = ObjectShape::kDegenerate;
  const Status geometry = check_geometry(m, method, &shape);
  if (geometry != Status::kOk) return failed_result(method, geometry);

  if (method == Method::kLhm) {
    if (shape == ObjectShape::kPlanar) return failed_result(method, Status::kPlanarUnsupported);
    const PoseResult r =
        lhm(c, options.tol > 0.0 ? options.tol : kDefaultLhmTol, options.max_iterations);
    if (!r.success() && r.status != Status::kNotConverged) return failed_result(method, r.status);
    PoseResult result = make_pose_result(c, r.R, r.t, method, r.status, r.iterations);
    detail::check_nearly_flat(c, m, kDefaultTheorem6Tol, options.max_iterations, &result);
    return result;
  }
  return detail::solve_theorems(c, m, shape, options);
}

// Bearings (BearingCorrespondences): the pose cam_from_world in the camera frame of the view
// (X_cam = R p + t, b_i along X_i), minimizing J = sum w_i ||(I - b_i b_i^T) X_i||^2; cost and
// reprojection_rms as in cost.hpp (object units squared; radians). Preconditions: validate(c)
// holds; options.method is not Method::kLhm (LHM is not available for bearings: the result is then
// kDegenerate without a pose). Never throws.
inline PoseResult solve(const BearingCorrespondences& c, const SolveOptions& options = {}) {
  const Method method = options.method;
  if (method == Method::kLhm) return failed_result(method, Status::kDegenerate);
  const BearingMoments m = accumulate_moments(c);
  ObjectShape shape = ObjectShape::kDegenerate;
  const Status geometry = check_geometry(m, method, &shape);
  if (geometry != Status::kOk) return failed_result(method, geometry);

  PoseResult r = detail::solve_theorems(working_view(c, m), m, shape, options);
  // kTooFewPoints and kDegenerate come without a pose (or a non-finite one).
  if (r.status == Status::kTooFewPoints || r.status == Status::kDegenerate) return r;
  // From the working frame (b_work = F b) back to the view's: X = F^T X_work.
  const Eigen::Matrix3d Ft = m.frame.transpose();
  r.R = Ft * r.R;
  r.t = Ft * r.t;
  for (int k = 0; k < r.num_alternatives; ++k) {
    r.alternatives[k].R = Ft * r.alternatives[k].R;
    r.alternatives[k].t = Ft * r.alternatives[k].t;
  }
  return r;
}

}  // namespace napose
