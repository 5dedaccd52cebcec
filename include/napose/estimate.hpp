// napose/estimate.hpp: robust pose estimation from correspondences with outliers: LO-MSAC
// (Torr and Zisserman's MSAC score, Chum, Matas and Kittler's local optimization) with the P3P
// minimal solver (solvers/p3p.hpp) for the hypotheses, napose's own non-minimal solver on the
// inliers (Theorem 6 started from the hypothesis) for the local optimization, and a final
// refinement on the inliers: by default the maximum-likelihood pose (refine.hpp: least squares on
// the reprojection errors), or solve() (kAuto: Theorem 5 or its planar form, then Theorem 6, from
// every start).
//
// Score (MSAC): sum over the points of positive weight of min(e_i^2, T^2), T the threshold; the
// hypothesis of least score wins. A point is an inlier when e_i < T and it lies in front of the
// camera. Points behind the camera count as outliers (e_i = infinity). The error e_i is
//   - Correspondences (a pinhole K in c.normalization): the reprojection error in pixels, exactly,
//     |K2 (P2 X_i / z_i - d_i)|, X_i = R p_i + t; T = options.max_error_px;
//   - pixels of a radial-tangential camera (estimate_camera.hpp): the first-order pixel error in
//     the undistorted plane, sqrt(r_i^T M_i r_i), r_i = K2 (P2 X_i / z_i - m_i), m_i the pixel
//     undistorted once, M_i its metric (docs/math.md#sec-9-3-1: exact without distortion, within a
//     second-order band around T otherwise); T = options.max_error_px;
//   - BearingCorrespondences with pixel Jacobians J_i (2x3, d pixel / d X at X = b_i, for a camera
//     with distortion): the first-order reprojection error in pixels, |J_i X_i| / |X_i| (the
//     projection is constant along a ray, so J_i b_i = 0 and J_i (X_i / |X_i| - b_i) = J_i X_i /
//     |X_i|); T = options.max_error_px. Within a 4 px threshold the first-order error is within a
//     few per cent of the exact one;
//   - BearingCorrespondences without Jacobians: the chord |X_i / |X_i| - b_i| = 2 sin(angle_i / 2)
//     between the unit vectors, in radians to first order; T = options.max_error_rad.
// The errors are computed in blocks of 16 points from a structure of arrays (Eigen array
// expressions: vectorized, no allocation) over the points of positive weight, in a random order
// drawn from the seed.
//
// Loop: draw 3 distinct points of positive weight (a seeded xoshiro256** generator: deterministic),
// skip the sample at once when P3P calls it degenerate, score each P3P solution (the sum stops as
// soon as it exceeds the best score, or when Chum and Matas's SPRT rejects the hypothesis: after
// a block of points, once the likelihood ratio of "bad" to "good" passes its threshold A, with
// the inlier ratio and the consistency of bad hypotheses estimated as the search goes;
// docs/math.md#sec-9-3-2), and on every new best run the local optimization: Theorem 6
// on the best hypothesis's inliers (weights w_i times 0/1) from its pose, rescored, repeated while
// the score falls (at most kMaxLocalSteps times; one Theorem 6 run costs one pass over the points
// for the moments, and its start is already near the minimum), then widened steps: Theorem 6 on
// the points within 8, 6, 4, 3, 2 and 1.5 times the threshold in turn, each set taken from the
// pose the one before gave, kept when it lowers the score (and followed by the steps above), so
// that a hypothesis near the pose but fitted to few of its inliers reaches it (improve_widely()).
// The loop stops after
//   k = log(1 - confidence) / log(1 - eps^3 (1 - 1/A)) trials, eps = inliers / points of positive
// weight, 1/A the SPRT's bound on rejecting a good hypothesis (0 with options.sprt false), bounded
// by [min_trials, max_trials].
//
// Match scores (PROSAC; scores[i] finite, higher for a match more likely right, e.g. 1 - the
// ratio of the ratio test; nullptr: none): the points of positive weight are ordered by score,
// best first (ties by index), and sampled from progressively larger sets of the best, with
// PROSAC's stopping rule (the same bound, with the SPRT's 1/A, on each set of the best), which is
// never later than the bound above for the same best pose (detail/prosac.hpp). Without scores the
// sampling is uniform, as above. The final refinement (options.final_refinement), on the inliers
// of the best pose, repeated from the pose reached while the inlier set changes (at most
// kMaxRefineSteps times):
//   - kMl (default): Levenberg-Marquardt on sum_i w_i |r_i|^2 over the inliers (refine.hpp,
//     squared loss) from the best pose, r_i the residual whose norm is e_i: K2 (P2 X_i / z_i - d_i)
//     in pixels (pinhole, exact); project(camera, X_i) - u_i through the radial-tangential
//     camera (exact); J_i X_i / (b_i . X_i) in pixels to first order (bearings with
//     Jacobians); the tangent-plane residual E_i^T X_i / (b_i . X_i), radians to first order
//     (bearings without). With Gaussian image noise this is the maximum-likelihood pose on the
//     inliers it reports (ml_on_inliers());
//   - kObjectSpace: solve() on the inliers, then Theorem 6 from the pose reached: the pose of
//     least J (eq. 4 of the paper) on its inliers (refine_on_inliers());
//   - kNone: the best locally optimized pose.
//
// Success: at least options.min_inliers inliers, a pose more significant than chance (its number
// of false alarms at most options.max_nfa) and a pose that the final refinement accepted
// (solve()'s status; refine()'s kOk). Otherwise the status is kTooFewPoints (too few inliers),
// else kNotSignificant, else the refinement's status.
//
// Significance (significance.hpp, docs/math.md#sec-9-7): a hypothesis from 3 random matches
// gathers about (m - 3) pi T^2 / A chance inliers (A the area the image points spread over), and
// the best of thousands of hypotheses more, so no fixed count tells a pose from chance at every
// density (a count of 6 claimed a pose on pure outliers in 44 % of the scenes at m = 1000, 97 % at
// m = 2000 and all at m = 5000). The test asks instead how many of the poses tried would reach the
// returned pose's inliers, within its own errors, among random matches:
//   NFA = tests (m - 3) min_j P(Binomial(m - 3, p(e_(j))) >= j - 3),
// tests = 4 num_trials + num_local_optimizations, e_(j) the j-th smallest inlier error and p(r)
// the chance that a random match falls within r (RobustResult::log10_nfa = log10 NFA). Default
// max_nfa 0.01: no false success on 100 scenes of pure outliers at each of m = 20 ... 5000
// (docs/robust.md, "False successes").
//
// min_inliers (default 6) stays as a floor: the errors of 4 or 5 inliers after the local
// optimization and the final refinement (6 parameters fitted to 8 or 10 coordinates) can be far
// smaller than those of a hypothesis from 3 of them, which the test assumes; on pure outliers such
// sets reached log10 NFA -2.8 (4 inliers, m = 20) and -2.6 (5 inliers, m = 200).
//
// Gravity prior (options.gravity: the camera's vertical known, e.g. from an IMU): every pose holds
// R up_world = -gravity_cam (normalized; solve_upright.hpp). The samples have 2 points, solved by
// up2p (solvers/up2p.hpp: at most 2 poses each), so that the stopping rule, PROSAC's growth and
// its stopping rule take eps^2 for eps^3 (a sample is all inliers more often: at 80 % outliers
// 1/0.04 rather than 1/0.008 trials per good sample); the local optimization and the kObjectSpace
// refinement run solve_upright() (the pose of least J that holds the prior, in closed form) on
// the inliers in place of Theorem 6 and solve(), and kMl is the maximum-likelihood pose among
// those that hold the prior (refine_residuals_upright(), 4 DOF: the angle about the vertical and
// t, with the residuals above). The SPRT and the significance test are unchanged (tests counts 2
// poses per sample; the test's m - 3 and j - 3, written for samples of 3, leave out one more inlier
// than a sample of 2 fits, which only makes it stricter). The frame of gravity_cam is that of the
// image points' sight rays (of c.b(i) for bearings).
//
// Preconditions: validate(c), options.check() and, with scores, validate_scores() hold;
// inlier_mask has room for c.n entries.
// Memory: a RobustWorkspace holds every per-point buffer; it is sized once per call (no allocation
// at all when it is already large enough); nothing is allocated in the trial loop nor in the final
// refinement (refine() and solve() work in fixed-size sums). No exceptions.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "napose/camera.hpp"
#include "napose/correspondences.hpp"
#include "napose/cost.hpp"
#include "napose/detail/prosac.hpp"
#include "napose/detail/sampler.hpp"
#include "napose/pose.hpp"
#include "napose/refine.hpp"
#include "napose/significance.hpp"
#include "napose/solve.hpp"
#include "napose/solve_upright.hpp"
#include "napose/solvers/p3p.hpp"
#include "napose/solvers/up2p.hpp"
#include "napose/status.hpp"
#include "napose/validate.hpp"

namespace napose {

// The final refinement of estimate() (see the top of this file).
enum class FinalRefinement : std::uint8_t { kNone = 0, kObjectSpace, kMl };

constexpr const char* to_string(FinalRefinement refinement) {
  switch (refinement) {
    case FinalRefinement::kNone: return "none";
    case FinalRefinement::kObjectSpace: return "object_space";
    case FinalRefinement::kMl: return "ml";
  }
  return "unknown";
}

// Every FinalRefinement, in order (from_string(), names.hpp).
inline constexpr FinalRefinement kFinalRefinements[] = {
    FinalRefinement::kNone, FinalRefinement::kObjectSpace, FinalRefinement::kMl};

struct RobustOptions {
  double max_error_px = 4.0;  // inlier threshold in pixels (pinhole K, or bearings with Jacobians)
  double max_error_rad = 5e-3;  // inlier threshold in radians (bearings without Jacobians)
  double confidence = 0.9999;   // probability of drawing at least one all-inlier sample, in (0, 1)
  int min_trials = 20;          // samples drawn at least ...
  int max_trials = 10000;       // ... and at most (>= min_trials)
  int min_inliers = 6;          // fewer inliers: no success (see the top of this file)
  double max_nfa = 0.01;        // more false alarms: not significant (top of file; inf: no test)
  std::uint64_t seed = 0;       // of the sampler: the same seed gives the same answer
  FinalRefinement final_refinement = FinalRefinement::kMl;  // on the inliers of the best pose
  bool sprt = true;      // reject bad hypotheses early (the SPRT, see the top of this file); false:
                         // score every hypothesis in full (up to the MSAC bound), for comparison
  RefineOptions refine;  // of the final kMl refinement (residuals in pixels; tangent units for
                         // bearings without Jacobians)
  // A known vertical (gravity prior; see "Gravity prior" at the top of this file): every pose
  // tried and returned has R up_world = -gravity_cam (normalized); none: no constraint.
  std::optional<GravityPrior> gravity;

  // The threshold in use is named by `angular` (max_error_rad) or not (max_error_px); the other is
  // not checked. Errors name the option (those of `refine` as RefineOptions::check() does, those
  // of `gravity` as GravityPrior::check() does: gravity_cam, up_world).
  std::optional<InputError> check(bool angular = false) const {
    const double threshold = angular ? max_error_rad : max_error_px;
    if (!(std::isfinite(threshold) && threshold > 0.0))
      return InputError{angular ? "max_error_rad" : "max_error_px", "must be a finite number > 0",
                        -1};
    if (!(confidence > 0.0 && confidence < 1.0))
      return InputError{"confidence", "must lie in the open interval (0, 1)", -1};
    if (min_trials < 1) return InputError{"min_trials", "must be >= 1", -1};
    if (max_trials < min_trials) return InputError{"max_trials", "must be >= min_trials", -1};
    if (min_inliers < 3) return InputError{"min_inliers", "must be >= 3", -1};
    if (!(max_nfa > 0.0))
      return InputError{"max_nfa", "must be > 0 (inf: no significance test)", -1};
    if (final_refinement != FinalRefinement::kNone &&
        final_refinement != FinalRefinement::kObjectSpace &&
        final_refinement != FinalRefinement::kMl)
      return InputError{"final_refinement", "must be none, object_space or ml", -1};
    if (gravity) {
      if (const auto error = gravity->check()) return error;
    }
    return refine.check();
  }
};

// Local optimization: Theorem 6 on the inliers, at most this many times per new best hypothesis.
constexpr int kMaxLocalSteps = 4;
// Final refinement: again from the pose reached while the inlier set changes, at most this many
// times in all.
constexpr int kMaxRefineSteps = 4;

struct RobustResult {
  // The pose cam_from_world; status kOk only on success (see the top of this file). cost and
  // reprojection_rms are over the inliers (pixels for the pixel errors, radians for bearings);
  // iterations are the final refinement's (Theorem 6 updates for kObjectSpace, Levenberg-Marquardt
  // steps tried for kMl, 0 for kNone).
  PoseResult pose;
  int num_inliers = 0;
  int num_trials = 0;  // samples drawn, degenerate ones included
  int num_local_optimizations = 0;
  int num_unprojectable =
      0;  // pixels the camera could not unproject: outliers (estimate_camera.hpp)
  double score = std::numeric_limits<double>::infinity();  // MSAC score of the returned pose
  // log10 of the number of false alarms of the returned pose (significance.hpp): below
  // log10(max_nfa) it is significant; -inf for exact data, +inf when no pose was scored.
  double log10_nfa = std::numeric_limits<double>::infinity();

  bool success() const { return pose.success(); }
};

namespace detail {
// Points scored per block: the errors of a block are computed together (Eigen array expressions
// over fixed-size blocks: vectorized), and the early exits (the MSAC bound, the SPRT) are tested
// between blocks.
constexpr int kScoreBlock = 16;
}  // namespace detail

// Per-point buffers of estimate(), reused across calls.
struct RobustWorkspace {
  std::vector<double> points2;    // n x 2: image points K2 d_i (pinhole)
  std::vector<double> bearings;   // n x 3: unit bearings (bearings)
  std::vector<double> weights;    // n: w_i times the current inlier mask
  std::vector<int> candidates;    // the points of positive weight, sampled from
  std::vector<int> prosac_draws;  // with scores: samples per worst position (detail::Prosac)
  std::vector<double> errors;     // the squared errors of the inliers (the significance test)
  std::vector<int> order;         // the candidates in the scoring order (detail::ScoringArrays)
  std::vector<double>
      scoring;  // 12 x (n + kScoreBlock): the scoring arrays (detail::ScoringArrays)

  void resize(int n, bool pinhole) {
    const auto size = static_cast<std::size_t>(n);
    (pinhole ? points2 : bearings).resize(size * (pinhole ? 2 : 3));
    weights.resize(size);
    candidates.resize(size);
    errors.resize(size);
    order.resize(size);
    scoring.resize(12 * (size + detail::kScoreBlock));
  }
};

namespace detail {

using ScoreBlock = Eigen::Array<double, kScoreBlock, 1>;

// What the score reads: the points of positive weight as a structure of arrays, in the scoring
// order (a permutation of them drawn from the seed, so that the points the SPRT sees first are a
// random subset, as it assumes), each array padded with zeros to whole blocks. Filled by run() from
// the problem's p(i) and observation(i).
struct ScoringArrays {
  const int* index = nullptr;  // scoring position -> point index
  int m = 0;                   // number of positions (before the padding)
  const double* p[3] = {};     // object points x, y, z
  const double* o[9] = {};     // the problem's observations (num_observations() arrays)

  Eigen::Map<const ScoreBlock> o_block(int j, int begin) const {
    return Eigen::Map<const ScoreBlock>(o[j] + begin);
  }
  // X = R p + t of the block from `begin`, by coordinate.
  void camera_points(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, int begin, ScoreBlock* X,
                     ScoreBlock* Y, ScoreBlock* Z) const {
    const Eigen::Map<const ScoreBlock> px(p[0] + begin), py(p[1] + begin), pz(p[2] + begin);
    *X = R(0, 0) * px + R(0, 1) * py + R(0, 2) * pz + t(0);
    *Y = R(1, 0) * px + R(1, 1) * py + R(1, 2) * pz + t(1);
    *Z = R(2, 0) * px + R(2, 1) * py + R(2, 2) * pz + t(2);
  }
};

// The maximum-likelihood pose of the residual model from (R, t) (refine.hpp): refine_residuals(),
// or, given the camera's up (a gravity prior, unit), refine_residuals_upright() (4 DOF).
template <class View, class Residual>
RefineResult refine_pose(const View& view, const Residual& residual, const Eigen::Matrix3d& R,
                         const Eigen::Vector3d& t, const RefineOptions& options,
                         const Eigen::Vector3d* up_camera) {
  if (up_camera) return refine_residuals_upright(view, residual, R, t, *up_camera, options);
  return refine_residuals(view, residual, R, t, options);
}

// The undistorted image plane, in pixels: the image points as q_i = K2 m_i, m_i the undistorted
// normalized point (pixels less the principal point for a pinhole camera; view.normalization maps
// them back to m_i). The error of X_i = R p_i + t is
//   e_i^2 = r_i^T M_i r_i,  r_i = K2 P2 X_i / z_i - q_i = (K2 P2 X_i - z_i q_i) / z_i,
// with M_i = I for a pinhole camera (e_i is then the pixel error, exactly) and, for a camera with
// distortion, M_i = G_i^T G_i, G_i = A_i K2^-1, A_i = d pixel / d m at m_i: the first-order pixel
// error (docs/math.md#sec-9-3-1). The maximum-likelihood refinement is refine() through the
// pinhole camera (K2, no principal point), or through the camera with distortion on its pixels.
struct PlaneProblem {
  Correspondences view;  // image points q_i (RobustWorkspace::points2), weights ws.weights
  const double* user_weights = nullptr;
  Camera camera;                    // pinhole, fx, fy, skew of K2, cx = cy = 0
  const double* metrics = nullptr;  // n x 3: (M_i(0,0), M_i(0,1), M_i(1,1)); nullptr: M_i = I
  // A camera with distortion: its pixels (weights ws.weights), refined through it; else nullptr.
  const Correspondences* pixels = nullptr;
  const Camera* distorted = nullptr;
  ScoringArrays arrays;

  Eigen::Vector3d p(int i) const { return view.p(i); }
  Eigen::Vector3d bearing(int i) const { return view.d(i).homogeneous().normalized(); }
  int num_observations() const { return metrics ? 5 : 2; }
  void observation(int i, double* o) const {
    o[0] = view.image_points[2 * i];
    o[1] = view.image_points[2 * i + 1];
    if (!metrics) return;
    for (int j = 0; j < 3; ++j) o[2 + j] = metrics[3 * i + j];
  }
  // e^2 of the kScoreBlock scoring positions from `begin` (infinite behind the camera).
  void errors(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, int begin, ScoreBlock* e2) const {
    ScoreBlock X, Y, Z;
    arrays.camera_points(R, t, begin, &X, &Y, &Z);
    const ScoreBlock ex = view.normalization.K2(0, 0) * X + view.normalization.K2(0, 1) * Y -
                          arrays.o_block(0, begin) * Z;
    const ScoreBlock ey = view.normalization.K2(1, 1) * Y - arrays.o_block(1, begin) * Z;
    const ScoreBlock in_front = Z.max(0.0);  // 0 behind the camera: e^2 = num / 0 = infinity
    if (metrics)
      *e2 = (arrays.o_block(2, begin) * ex.square() + 2.0 * arrays.o_block(3, begin) * ex * ey +
             arrays.o_block(4, begin) * ey.square()) /
            in_front.square();
    else
      *e2 = (ex.square() + ey.square()) / in_front.square();
  }
  // The pixel residuals K2 P2 X_i / z_i - q_i over the points of positive weight in the view; with
  // distortion, project(camera, X_i) - u_i over the pixels (refine.hpp); refine_pose().
  RefineResult refine(const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                      const RefineOptions& options, const Eigen::Vector3d* up_camera) const {
    if (distorted)
      return refine_pose(*pixels, PixelResidual{*pixels, *distorted}, R, t, options, up_camera);
    return refine_pose(view, PixelResidual{view, camera}, R, t, options, up_camera);
  }
};

// The first-order pixel residual of a bearing through the camera's Jacobian J_i (2x3) at b_i:
// r_i = J_i X_i / (b_i . X_i) (J_i b_i = 0, so this is J_i (X_i / (b_i . X_i) - b_i)), and
// d r_i / dX = (J_i - r_i b_i^T) / (b_i . X_i). False when the point is not in front (b_i . X_i <=
// 0). The Residual interface of refine.hpp.
struct JacobianPixelResidual {
  const BearingCorrespondences& view;  // unit bearings, identity frame
  const double* jacobians;             // n x 6 (2x3 row-major)

  bool operator()(int i, const Eigen::Vector3d& X, Eigen::Vector2d* r,
                  Eigen::Matrix<double, 2, 3>* dr_dX) const {
    const Eigen::Map<const Eigen::Vector3d> b(view.bearings + 3 * i);
    const double along = b.dot(X);
    if (!(along > 0.0)) return false;
    const Eigen::Map<const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians + 6 * i);
    *r = J * X / along;
    if (dr_dX) *dr_dX = (J - *r * b.transpose()) / along;
    return r->allFinite();
  }
};

// Bearings: unit bearings, errors in pixels through J_i (e_i^2 = |J_i X_i|^2 / |X_i|^2) or as
// chords (e_i^2 = |X_i / |X_i| - b_i|^2 = 2 - 2 b_i . X_i / |X_i|); infinite when b_i . X_i <= 0.
struct BearingProblem {
  BearingCorrespondences view;  // bearings ws.bearings (unit), weights ws.weights
  const double* user_weights = nullptr;
  const double* jacobians = nullptr;  // n x 6 (2x3 row-major) or nullptr
  ScoringArrays arrays;

  Eigen::Vector3d p(int i) const { return view.p(i); }
  Eigen::Vector3d bearing(int i) const {
    return Eigen::Map<const Eigen::Vector3d>(view.bearings + 3 * i);
  }
  int num_observations() const { return jacobians ? 9 : 3; }
  void observation(int i, double* o) const {
    for (int j = 0; j < 3; ++j) o[j] = view.bearings[3 * i + j];
    if (!jacobians) return;
    for (int j = 0; j < 6; ++j) o[3 + j] = jacobians[6 * i + j];
  }
  // e^2 of the kScoreBlock scoring positions from `begin`, as num |a| / (den max(a, 0)), a = b_i .
  // X_i, which is num / den in front and infinite behind (or NaN, an outlier too, for a = 0).
  void errors(const Eigen::Matrix3d& R, const Eigen::Vector3d& t, int begin, ScoreBlock* e2) const {
    ScoreBlock X, Y, Z;
    arrays.camera_points(R, t, begin, &X, &Y, &Z);
    const ScoreBlock along =
        arrays.o_block(0, begin) * X + arrays.o_block(1, begin) * Y + arrays.o_block(2, begin) * Z;
    const ScoreBlock X2 = X.square() + Y.square() + Z.square();
    if (jacobians) {
      const ScoreBlock jx = arrays.o_block(3, begin) * X + arrays.o_block(4, begin) * Y +
                            arrays.o_block(5, begin) * Z;
      const ScoreBlock jy = arrays.o_block(6, begin) * X + arrays.o_block(7, begin) * Y +
                            arrays.o_block(8, begin) * Z;
      *e2 = (jx.square() + jy.square()) * along.abs() / (X2 * along.max(0.0));
    } else {
      const ScoreBlock norm = X2.sqrt();
      *e2 = 2.0 * (norm - along) * along.abs() / (norm * along.max(0.0));
    }
  }
  // The first-order pixel residuals (with Jacobians), else the tangent-plane residuals
  // (refine.hpp), over the points of positive weight in the view; refine_pose().
  RefineResult refine(const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                      const RefineOptions& options, const Eigen::Vector3d* up_camera) const {
    if (jacobians)
      return refine_pose(view, JacobianPixelResidual{view, jacobians}, R, t, options, up_camera);
    return refine_pose(view, BearingResidual{view}, R, t, options, up_camera);
  }
};

template <class Problem>
double user_weight(const Problem& problem, int i) {
  return problem.user_weights ? problem.user_weights[i] : 1.0;
}

// Chum and Matas's sequential probability ratio test ("Optimal randomized RANSAC", PAMI 2008;
// docs/math.md#sec-9-3-2) on the points in the scoring order: each point consistent with the
// hypothesis (e_i < T) multiplies the likelihood ratio lambda by delta / epsilon, each other by
// (1 - delta) / (1 - epsilon); the hypothesis is rejected once lambda > A. epsilon is the inlier
// ratio of a good hypothesis, delta the probability that a point is consistent with a bad one.
struct Sprt {
  double log_consistent = 0.0;    // log(delta / epsilon)
  double log_inconsistent = 0.0;  // log((1 - delta) / (1 - epsilon))
  double log_threshold = std::numeric_limits<double>::infinity();  // log A; infinite: off

  // The probability that the test rejects a good hypothesis: at most 1 / A (Wald), 0 when off.
  double rejection() const { return std::exp(-log_threshold); }
};

// The time of one hypothesis (a P3P call, degenerate samples included) in units of the time of
// one point's error in score(): t_M of Chum and Matas, of the order measured
// (docs/math.md#sec-9-3-2; docs/robust.md, "Where the time goes at 74-95 % outliers").
constexpr double kSprtHypothesisCost = 200.0;
// The inlier ratio the test assumes for a good hypothesis, as a share of the best one's: the
// hypothesis of an all-inlier sample is P3P's on 3 noisy points, not the locally optimized best,
// and is consistent with fewer points; the test is designed for half (docs/robust.md).
constexpr double kSprtEpsilonShare = 0.5;
// The largest probability of rejecting a good hypothesis that the test may have: A >= 1 / it. The
// optimal A (design_sprt()) saves time at the price of more samples, but the samples are bounded
// by max_trials: where that bound binds (90-95 % outliers), a small A loses poses.
constexpr double kSprtMaxRejection = 0.05;
// delta before any hypothesis was rejected, and the least delta the test assumes.
constexpr double kSprtInitialDelta = 0.01;
constexpr double kSprtMinDelta = 1e-4;

// The test for epsilon and delta, with their optimal threshold for models_per_sample hypotheses
// per sample (Chum and Matas, eq. 16): A = A0 + log A, A0 = t_M C / m_S + 1, C the
// Kullback-Leibler divergence of Bernoulli(delta) from Bernoulli(epsilon), and at least
// 1 / kSprtMaxRejection. Off unless delta < epsilon < 1.
inline Sprt design_sprt(double epsilon, double delta, double models_per_sample) {
  Sprt test;
  if (!(delta < epsilon && epsilon < 1.0)) return test;
  test.log_consistent = std::log(delta / epsilon);
  test.log_inconsistent = std::log1p(-delta) - std::log1p(-epsilon);
  const double C = (1.0 - delta) * test.log_inconsistent + delta * test.log_consistent;
  const double A0 = kSprtHypothesisCost * C / models_per_sample + 1.0;
  double A = A0;
  for (int k = 0; k < 20; ++k) A = A0 + std::log(A);  // a contraction for A > 1
  test.log_threshold = std::log(A > 1.0 / kSprtMaxRejection ? A : 1.0 / kSprtMaxRejection);
  return test;
}

// What the SPRT saw of the hypotheses it rejected: points tested and consistent (the estimate of
// delta).
struct SprtTally {
  double tested = 0.0;
  double consistent = 0.0;
};

// The MSAC score of (R, t), stopping once it reaches `bound` (then the returned value is >= bound)
// or, with a test, once the test rejects the hypothesis (then it is infinite and the tally counts
// the points seen). Both are checked after each block of kScoreBlock points.
template <class Problem>
double score(const Problem& problem, const Eigen::Matrix3d& R, const Eigen::Vector3d& t, double T2,
             double bound, const Sprt* test = nullptr, SprtTally* tally = nullptr) {
  ScoreBlock e2;
  double sum = 0.0, log_lambda = 0.0;
  int seen_consistent = 0;
  const int m = problem.arrays.m;
  for (int begin = 0; begin < m; begin += kScoreBlock) {
    const int len = m - begin < kScoreBlock ? m - begin : kScoreBlock;
    problem.errors(R, t, begin, &e2);
    // min(e^2, T^2), T^2 where e^2 is NaN (std::min's order)
    const ScoreBlock clamped = ScoreBlock::Constant(T2).min(e2);
    const int consistent = static_cast<int>((clamped.head(len) < T2).count());
    sum += clamped.head(len).sum();
    if (!(sum < bound)) return sum;
    if (!test) continue;
    seen_consistent += consistent;
    log_lambda += consistent * test->log_consistent + (len - consistent) * test->log_inconsistent;
    if (log_lambda > test->log_threshold) {
      tally->tested += begin + len;
      tally->consistent += seen_consistent;
      return std::numeric_limits<double>::infinity();
    }
  }
  return sum;
}

// Writes the inlier mask of (R, t) and the weights w_i mask_i into the problem's view for the
// points of positive weight (the others keep mask 0 and weight 0, as run() set them); returns the
// inlier count, and in *changed (if given) whether the mask differs from the one it overwrote.
template <class Problem>
int mark_inliers(const Problem& problem, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                 double T2, std::uint8_t* mask, double* weights, bool* changed = nullptr) {
  ScoreBlock e2;
  int count = 0;
  bool differs = false;
  const ScoringArrays& a = problem.arrays;
  for (int begin = 0; begin < a.m; begin += kScoreBlock) {
    const int len = a.m - begin < kScoreBlock ? a.m - begin : kScoreBlock;
    problem.errors(R, t, begin, &e2);
    for (int k = 0; k < len; ++k) {
      const int i = a.index[begin + k];
      const bool inlier = e2[k] < T2;
      differs |= mask[i] != static_cast<std::uint8_t>(inlier);
      mask[i] = inlier;
      weights[i] = inlier ? user_weight(problem, i) : 0.0;
      count += inlier;
    }
  }
  if (changed) *changed = differs;
  return count;
}

// The poses of one minimal sample (P3P's or up2p's).
struct MinimalPoses {
  std::array<Eigen::Matrix3d, kMaxP3PSolutions> R;
  std::array<Eigen::Vector3d, kMaxP3PSolutions> t;
  int count = 0;
  Status status = Status::kDegenerate;  // kOk when the sample is not degenerate
};

template <class Solutions>
MinimalPoses minimal_poses(const Solutions& solutions) {
  MinimalPoses poses;
  for (int k = 0; k < solutions.num_solutions; ++k) {
    poses.R[k] = solutions.R[k];
    poses.t[k] = solutions.t[k];
  }
  poses.count = solutions.num_solutions;
  poses.status = solutions.status;
  return poses;
}

// The minimal solver of the loop: P3P on samples of 3 points or, with a gravity prior, up2p on
// samples of 2 (with the prior's up directions, unit: R up_world = up_camera).
struct MinimalSolver {
  const GravityPrior* prior = nullptr;
  Eigen::Vector3d up_world = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d up_camera = Eigen::Vector3d::UnitZ();

  explicit MinimalSolver(const std::optional<GravityPrior>& gravity) {
    if (!gravity) return;
    prior = &*gravity;
    up_world = unit_vector(gravity->up_world);
    up_camera = -unit_vector(gravity->gravity_cam);
  }
  int sample_size() const { return prior ? 2 : 3; }
  // The most poses one sample gives.
  int max_poses() const { return prior ? kMaxUp2pSolutions : kMaxP3PSolutions; }

  // The poses of the sample: the candidates at the first sample_size() positions of `drawn`.
  template <class Problem>
  MinimalPoses solve(const Problem& problem, const int* candidates,
                     const std::array<int, 3>& drawn) const {
    if (prior) {
      const int i = candidates[drawn[0]], j = candidates[drawn[1]];
      const std::array<Eigen::Vector3d, 2> x = {problem.p(i), problem.p(j)};
      const std::array<Eigen::Vector3d, 2> y = {problem.bearing(i), problem.bearing(j)};
      return minimal_poses(up2p(x, y, up_world, up_camera));
    }
    const std::array<int, 3> sample = {candidates[drawn[0]], candidates[drawn[1]],
                                       candidates[drawn[2]]};
    const std::array<Eigen::Vector3d, 3> x = {problem.p(sample[0]), problem.p(sample[1]),
                                              problem.p(sample[2])};
    const std::array<Eigen::Vector3d, 3> y = {
        problem.bearing(sample[0]), problem.bearing(sample[1]), problem.bearing(sample[2])};
    return minimal_poses(p3p(x, y));
  }
};

struct Best {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double score = std::numeric_limits<double>::infinity();
  int num_inliers = 0;
  Status status = Status::kOk;  // of the final refinement (kOk for the minimal solver and the
                                // local optimization)
  int iterations = 0;           // the final refinement's (RobustResult::pose)
  int total_iterations = 0;
};

// Theorem 6 on the current inliers (the weights in the view), started from the hypothesis (R0):
// the local optimization's step. Returns false when the inliers do not determine a pose (too few,
// degenerate) or the iteration gave no finite pose.
inline bool theorem6_from(const Correspondences& view, const Eigen::Matrix3d& R0,
                          Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  const Moments m = accumulate_moments(view);
  ObjectShape shape;
  PerspectiveSystem sys;
  if (check_geometry(m, Method::kAuto, &shape) != Status::kOk || !build_perspective_system(m, &sys))
    return false;
  *R = refine_theorem6(sys, R0, kDefaultTheorem6Tol, SolveOptions{}.max_iterations,
                       std::numeric_limits<double>::infinity(), true)
           .R;
  *t = sys.translation(*R);
  return R->allFinite() && t->allFinite();
}

// Bearings: in the working frame F of the bearing moments (b_work = F b), as solve() works, from
// R0_work = F R0, and back: R = F^T R_work, t = F^T t_work. Precondition: view.frame is the
// identity.
inline bool theorem6_from(const BearingCorrespondences& view, const Eigen::Matrix3d& R0,
                          Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  const BearingMoments m = accumulate_moments(view);
  ObjectShape shape;
  PerspectiveSystem sys;
  if (check_geometry(m, Method::kAuto, &shape) != Status::kOk || !build_perspective_system(m, &sys))
    return false;
  const Eigen::Matrix3d R_work =
      refine_theorem6(sys, m.frame * R0, kDefaultTheorem6Tol, SolveOptions{}.max_iterations,
                      std::numeric_limits<double>::infinity(), true)
          .R;
  *R = m.frame.transpose() * R_work;
  *t = m.frame.transpose() * sys.translation(R_work);
  return R->allFinite() && t->allFinite();
}

// The pose on the current inliers (the weights in the view) of the local optimization and of the
// kObjectSpace refinement's later steps: Theorem 6 from R0 or, with a prior, solve_upright() (its
// closed form: the pose of least J that holds the prior, no start). False as theorem6_from().
template <class View>
bool solve_on_inliers(const View& view, const Eigen::Matrix3d& R0, const GravityPrior* prior,
                      Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  if (!prior) return theorem6_from(view, R0, R, t);
  const PoseResult r = solve_upright(view, *prior);
  if (r.status == Status::kTooFewPoints || r.status == Status::kDegenerate) return false;
  *R = r.R;
  *t = r.t;
  return R->allFinite() && t->allFinite();
}

// Rescores (R, t) and makes it the best, with its mask and weights, when the score falls; returns
// whether it fell.
template <class Problem>
bool take_if_better(const Problem& problem, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                    double T2, std::uint8_t* mask, double* weights, Best* best) {
  const double s = score(problem, R, t, T2, best->score);
  if (!(s < best->score)) return false;
  best->R = R;
  best->t = t;
  best->score = s;
  best->num_inliers = mark_inliers(problem, R, t, T2, mask, weights);
  return true;
}

// One step of the local optimization: solve_on_inliers() on the best hypothesis's inliers from its
// pose, rescored; the best is updated and the mask rewritten when the score falls. Returns whether
// it fell.
template <class Problem>
bool improve_locally(const Problem& problem, const GravityPrior* prior, double T2,
                     std::uint8_t* mask, double* weights, Best* best) {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  if (!solve_on_inliers(problem.view, best->R, prior, &R, &t)) return false;
  return take_if_better(problem, R, t, T2, mask, weights, best);
}

// The widened step of the local optimization (after the shrinking threshold of Lebeda, Matas and
// Chum, "Fixing the locally optimized RANSAC", BMVC 2012): solve_on_inliers() on the points within
// kLocalWidening[k] times the threshold of the pose reached, k = 0, 1, ..., from the best
// hypothesis's pose; the pose reached is rescored at the threshold and taken as the best when the
// score falls, else the best hypothesis's mask and weights are written back. A hypothesis from two
// inliers and an outlier fits a few inliers near the two; the wider sets pull in more of them.
constexpr std::array<double, 6> kLocalWidening = {8.0, 6.0, 4.0, 3.0, 2.0, 1.5};
template <class Problem>
bool improve_widely(const Problem& problem, const GravityPrior* prior, double T2,
                    std::uint8_t* mask, double* weights, Best* best) {
  Eigen::Matrix3d R = best->R;
  Eigen::Vector3d t = best->t;
  bool finite = true;
  for (double widening : kLocalWidening) {
    mark_inliers(problem, R, t, widening * widening * T2, mask, weights);
    if (!solve_on_inliers(problem.view, R, prior, &R, &t)) {
      finite = false;
      break;
    }
  }
  if (finite && take_if_better(problem, R, t, T2, mask, weights, best)) return true;
  mark_inliers(problem, best->R, best->t, T2, mask, weights);
  return false;
}

// The local optimization of a new best hypothesis: solve_on_inliers() on its inliers while the
// score falls (at most kMaxLocalSteps times), then, while a widened step lowers the score (at most
// kMaxLocalSteps times; after the first, only while the one before raised the inlier count by
// kWideningGain or more: a pose already at the inliers' optimum only gains or loses a few at the
// threshold), the same again from the pose it reached. Counts the poses tried in *tried.
constexpr double kWideningGain = 1.1;
template <class Problem>
void optimize_locally(const Problem& problem, const GravityPrior* prior, double T2,
                      std::uint8_t* mask, double* weights, Best* best, int* tried) {
  int inliers_before = 0;
  for (int widened = 0; widened <= kMaxLocalSteps; ++widened) {
    if (widened > 0) {
      if (widened > 1 && best->num_inliers < kWideningGain * inliers_before) return;
      inliers_before = best->num_inliers;
      ++*tried;
      if (!improve_widely(problem, prior, T2, mask, weights, best)) return;
    }
    for (int step = 0; step < kMaxLocalSteps; ++step) {
      ++*tried;
      if (!improve_locally(problem, prior, T2, mask, weights, best)) break;
    }
  }
}

// The kObjectSpace final refinement: solve() (kAuto: every start, so no local minimum near the
// hypothesis is taken for the best) on the inliers of the best pose, then, while the inlier set
// changes, Theorem 6 on the new inliers from the pose reached, at most kMaxRefineSteps times; with
// a prior, solve_upright() in both places. A step that gives no finite pose ends it with the pose
// before; the mask and the score are always those of the pose returned.
template <class Problem>
void refine_on_inliers(const Problem& problem, const GravityPrior* prior, double T2,
                       std::uint8_t* mask, double* weights, Best* best) {
  const PoseResult r =
      prior ? solve_upright(problem.view, *prior) : napose::solve(problem.view, SolveOptions{});
  if (!(r.R.allFinite() && r.t.allFinite()) || r.status == Status::kTooFewPoints ||
      r.status == Status::kDegenerate)
    return;
  best->R = r.R;
  best->t = r.t;
  best->status = r.status;
  best->iterations = r.iterations;
  best->total_iterations = r.total_iterations;
  for (int step = 0;; ++step) {
    bool changed = false;
    best->num_inliers = mark_inliers(problem, best->R, best->t, T2, mask, weights, &changed);
    best->score = score(problem, best->R, best->t, T2, std::numeric_limits<double>::infinity());
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    if (!changed || step == kMaxRefineSteps ||
        !solve_on_inliers(problem.view, best->R, prior, &R, &t))
      return;
    best->R = R;
    best->t = t;
  }
}

// The kMl final refinement: the maximum-likelihood pose on the inliers of the best pose
// (problem.refine() from it, with options.refine; with the camera's up, up_camera, among the poses
// that hold the prior), then the inliers of that pose; again from the
// pose reached while the inlier set changes, at most kMaxRefineSteps times (after the last one the
// pose is the optimum on the inlier set before). A refinement that ends in another status than kOk
// ends it with that status (kNotConverged: its pose is kept; kDegenerate: the inliers do not
// determine the pose).
template <class Problem>
void ml_on_inliers(const Problem& problem, const RefineOptions& options,
                   const Eigen::Vector3d* up_camera, double T2, std::uint8_t* mask, double* weights,
                   Best* best) {
  for (int step = 0; step < kMaxRefineSteps; ++step) {
    const RefineResult r = problem.refine(best->R, best->t, options, up_camera);
    best->iterations += r.iterations;
    best->total_iterations = best->iterations;
    best->status = r.status;
    if (r.status != Status::kOk && r.status != Status::kNotConverged) return;
    best->R = r.R;
    best->t = r.t;
    bool changed = false;
    best->num_inliers = mark_inliers(problem, best->R, best->t, T2, mask, weights, &changed);
    best->score = score(problem, best->R, best->t, T2, std::numeric_limits<double>::infinity());
    if (!changed || r.status != Status::kOk) return;
  }
}

// c of the chance p(r) = min(1, c r^2) that a random match falls within r (significance.hpp).
inline double chance_per_squared_error(const PlaneProblem& problem) {
  return napose::chance_per_squared_error(problem.view.image_points, problem.user_weights,
                                          problem.view.n);
}
inline double chance_per_squared_error(const BearingProblem& problem) {
  return napose::chance_per_squared_error(problem.view.bearings, problem.user_weights,
                                          problem.view.n, problem.jacobians);
}

// The squared errors e_i^2 of the inliers of (R, t) that `mask` marks, in scoring order, into
// `errors`; returns how many.
template <class Problem>
int inlier_squared_errors(const Problem& problem, const Eigen::Matrix3d& R,
                          const Eigen::Vector3d& t, const std::uint8_t* mask, double* errors) {
  const ScoringArrays& a = problem.arrays;
  int count = 0;
  for (int begin = 0; begin < a.m; begin += kScoreBlock) {
    ScoreBlock e2;
    problem.errors(R, t, begin, &e2);
    for (int k = begin; k < a.m && k < begin + kScoreBlock; ++k)
      if (mask[a.index[k]]) errors[count++] = e2(k - begin);
  }
  return count;
}

// The scoring arrays of the problem (ScoringArrays) over the m points of positive weight
// (candidates), in an order drawn from `seed` (Fisher-Yates), in the workspace.
template <class Problem>
void gather_scoring_arrays(Problem* problem, const int* candidates, int m, std::uint64_t seed,
                           RobustWorkspace* ws) {
  int* order = ws->order.data();
  for (int k = 0; k < m; ++k) order[k] = candidates[k];
  Sampler shuffler(~seed);
  for (int k = m - 1; k > 0; --k) {
    const int j = shuffler.below(k + 1);
    const int swapped = order[k];
    order[k] = order[j];
    order[j] = swapped;
  }
  const int arrays = 3 + problem->num_observations();
  const int padded = (m + kScoreBlock - 1) / kScoreBlock * kScoreBlock;
  double* columns[12];
  for (int j = 0; j < arrays; ++j) {
    columns[j] =
        ws->scoring.data() + static_cast<std::size_t>(j) * static_cast<std::size_t>(padded);
    for (int k = m; k < padded; ++k) columns[j][k] = 0.0;
  }
  double o[9];
  for (int k = 0; k < m; ++k) {
    const Eigen::Vector3d p = problem->p(order[k]);
    for (int j = 0; j < 3; ++j) columns[j][k] = p(j);
    problem->observation(order[k], o);
    for (int j = 3; j < arrays; ++j) columns[j][k] = o[j - 3];
  }
  ScoringArrays& a = problem->arrays;
  a.index = order;
  a.m = m;
  for (int j = 0; j < 3; ++j) a.p[j] = columns[j];
  for (int j = 3; j < arrays; ++j) a.o[j - 3] = columns[j];
}

// scores: nullptr (uniform sampling) or n finite match scores (PROSAC; see the top of this file).
template <class Problem>
RobustResult run(Problem problem, const RobustOptions& options, double threshold,
                 const double* scores, RobustWorkspace* ws, std::uint8_t* inlier_mask) {
  RobustResult result;
  const int n = problem.view.n;
  double* weights = ws->weights.data();
  int* candidates = ws->candidates.data();
  int m = 0;
  for (int i = 0; i < n; ++i) {
    inlier_mask[i] = 0;
    weights[i] = 0.0;
    if (user_weight(problem, i) > 0.0) candidates[m++] = i;
  }
  result.pose.status = Status::kTooFewPoints;
  if (m < 3) return result;
  gather_scoring_arrays(&problem, candidates, m, options.seed, ws);
  const MinimalSolver solver(options.gravity);
  const int sample_size = solver.sample_size();

  std::optional<Prosac> prosac;  // with scores: the candidates best first
  if (scores) {
    std::sort(candidates, candidates + m, [scores](int i, int j) {
      return scores[i] > scores[j] || (scores[i] == scores[j] && i < j);
    });
    ws->prosac_draws.assign(static_cast<std::size_t>(m), 0);
    prosac.emplace(m, sample_size, options.max_trials, ws->prosac_draws.data());
  }

  const double T2 = threshold * threshold;
  Sampler sampler(options.seed);
  Best best;
  long long needed = options.max_trials;
  int trials = 0;
  // The SPRT (docs/math.md#sec-9-3-2): epsilon is kSprtEpsilonShare times the best hypothesis's
  // inlier ratio (the test is off while that is not above delta: until a pose with enough inliers
  // is found, every hypothesis is scored, so that the local optimization can start from one that
  // is only near the pose); delta the share of consistent points among the points the rejected
  // hypotheses were tested on; redesigned when either changes (delta by more than 5 %), and the
  // stopping rule with it.
  double delta = kSprtInitialDelta;
  SprtTally tally;
  double models = 0.0, samples = 0.0;
  Sprt test;
  const auto redesign = [&] {
    const double ratio = static_cast<double>(best.num_inliers) / m;
    const double epsilon = kSprtEpsilonShare * ratio;
    if (options.sprt) test = design_sprt(epsilon, delta, models > samples ? models / samples : 1.0);
    if (!prosac) {
      needed = needed_trials(ratio, options.confidence, options.max_trials, test.rejection(),
                             sample_size);
      return;
    }
    if (best.num_inliers > 0)
      prosac->set_best([&](int j) { return inlier_mask[candidates[j]] != 0; }, options.confidence,
                       options.max_trials, test.rejection());
    needed = prosac->trials_needed(trials);
  };
  redesign();
  while (trials < options.max_trials && (trials < options.min_trials || trials < needed)) {
    ++trials;
    const std::array<int, 3> drawn =
        prosac ? prosac->draw(&sampler, trials) : sampler.distinct_below(m, sample_size);
    if (prosac) needed = prosac->trials_needed(trials);
    const MinimalPoses poses = solver.solve(problem, candidates, drawn);
    if (poses.status != Status::kOk) continue;  // degenerate sample
    samples += 1.0;
    models += poses.count;
    for (int k = 0; k < poses.count; ++k) {
      const double s = score(problem, poses.R[k], poses.t[k], T2, best.score,
                             options.sprt ? &test : nullptr, &tally);
      if (std::isinf(s)) {  // rejected by the test
        const double estimate = tally.consistent / tally.tested;
        const double next = estimate > kSprtMinDelta ? estimate : kSprtMinDelta;
        if (std::fabs(next - delta) > 0.05 * delta) {
          delta = next;
          redesign();
        }
      }
      if (!(s < best.score)) continue;
      best.R = poses.R[k];
      best.t = poses.t[k];
      best.score = s;
      best.num_inliers = mark_inliers(problem, best.R, best.t, T2, inlier_mask, weights);
      optimize_locally(problem, solver.prior, T2, inlier_mask, weights, &best,
                       &result.num_local_optimizations);
      redesign();
    }
  }
  result.num_trials = trials;
  if (!std::isfinite(best.score) || best.num_inliers < 3) {
    result.pose.status = Status::kDegenerate;
    result.num_inliers = best.num_inliers;  // as the mask marks them
    return result;
  }
  if (options.final_refinement == FinalRefinement::kObjectSpace)
    refine_on_inliers(problem, solver.prior, T2, inlier_mask, weights, &best);
  else if (options.final_refinement == FinalRefinement::kMl)
    ml_on_inliers(problem, options.refine, solver.prior ? &solver.up_camera : nullptr, T2,
                  inlier_mask, weights, &best);

  // The pose with its cost and reprojection error over the inliers (the weights in the view).
  result.pose = make_pose_result(problem.view, best.R, best.t,
                                 solver.prior ? Method::kUpright : Method::kAuto, best.status,
                                 best.iterations);
  result.pose.total_iterations = best.total_iterations;
  result.num_inliers = best.num_inliers;
  result.score = best.score;
  const int k = inlier_squared_errors(problem, best.R, best.t, inlier_mask, ws->errors.data());
  // The poses tried: up to 4 per sample (P3P; up2p: 2) and one per local optimization step.
  const double tests =
      solver.max_poses() * static_cast<double>(trials) + result.num_local_optimizations;
  result.log10_nfa = log10_nfa(ws->errors.data(), k, m, chance_per_squared_error(problem), tests);
  if (best.num_inliers < options.min_inliers)
    result.pose.status = Status::kTooFewPoints;
  else if (result.log10_nfa > std::log10(options.max_nfa))
    result.pose.status = Status::kNotSignificant;
  return result;
}

}  // namespace detail

namespace detail {

// The undistorted image plane of pinhole correspondences (c.normalization maps the image points to
// m_i): q_i = K2 m_i in ws.points2, the weights in ws.weights; M_i = I.
inline PlaneProblem plane_problem(const Correspondences& c, RobustWorkspace* ws) {
  ws->resize(c.n, true);
  const Eigen::Matrix2d& K2 = c.normalization.K2;
  for (int i = 0; i < c.n; ++i)
    Eigen::Map<Eigen::Vector2d>(ws->points2.data() + 2 * i) = K2 * c.d(i);
  PlaneProblem problem;
  problem.view = c;
  problem.view.image_points = ws->points2.data();
  problem.view.weights = ws->weights.data();
  problem.view.normalization.A = K2.inverse();
  problem.view.normalization.b.setZero();
  problem.user_weights = c.weights;
  problem.camera.fx = K2(0, 0);
  problem.camera.skew = K2(0, 1);
  problem.camera.fy = K2(1, 1);
  return problem;
}

}  // namespace detail

// Pinhole correspondences: c.normalization maps pixels to normalized coordinates (K), the
// threshold is options.max_error_px (in the units of c.image_points: pixels with a K). scores:
// nullptr or c.n match scores, higher for better matches (PROSAC; validate_scores()).
inline RobustResult estimate(const Correspondences& c, const RobustOptions& options,
                             RobustWorkspace* ws, std::uint8_t* inlier_mask,
                             const double* scores = nullptr) {
  return detail::run(detail::plane_problem(c, ws), options, options.max_error_px, scores, ws,
                     inlier_mask);
}

// Bearings: with pixel_jacobians (n x 6, the 2x3 d pixel / d X of the camera at each unit bearing,
// row-major), the threshold is options.max_error_px; without (nullptr), options.max_error_rad.
// c.frame is applied (the pose is in the frame of c.b(i)). scores: as above.
inline RobustResult estimate(const BearingCorrespondences& c, const double* pixel_jacobians,
                             const RobustOptions& options, RobustWorkspace* ws,
                             std::uint8_t* inlier_mask, const double* scores = nullptr) {
  ws->resize(c.n, false);
  for (int i = 0; i < c.n; ++i) Eigen::Map<Eigen::Vector3d>(ws->bearings.data() + 3 * i) = c.b(i);
  detail::BearingProblem problem;
  problem.view = c;
  problem.view.bearings = ws->bearings.data();
  problem.view.weights = ws->weights.data();
  problem.view.frame.setIdentity();
  problem.user_weights = c.weights;
  problem.jacobians = pixel_jacobians;
  return detail::run(problem, options,
                     pixel_jacobians ? options.max_error_px : options.max_error_rad, scores, ws,
                     inlier_mask);
}

}  // namespace napose
