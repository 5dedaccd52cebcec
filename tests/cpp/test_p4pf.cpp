// P4Pf (solvers/p4pf.hpp): on noise-free data the true focal length and pose are among the
// solutions, for focal lengths of 200 to 5000 px, general and coplanar points; collinear points,
// a frontal plane and corrupt samples give a status and no solution; nothing is allocated.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "heap_counter.hpp"
#include "napose/solvers/p4pf.hpp"
#include "scene.hpp"

namespace napose_test::test_p4pf {

namespace {

using Sample = FocalSample;

// The sample's points moved onto a random plane through its first point (to rounding), and
// reprojected.
void flatten(Rng& rng, Sample* s) {
  const Eigen::Vector3d normal = gauss3(rng).normalized();
  for (int i = 1; i < 4; ++i) {
    const Eigen::Vector3d d = s->X[i] - s->X[0];
    s->X[i] = s->X[0] + d - normal * normal.dot(d);
  }
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d Xc = s->R * s->X[i] + s->t;
    s->x[i] = s->focal * Xc.head<2>() / Xc.z();
  }
}

// max(relative focal error, rotation error) of the best solution; +inf if none.
double best_error(const napose::P4PfSolutions& sol, const Sample& s) {
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < sol.num_solutions; ++k)
    best = std::min(
        best, std::max(std::fabs(sol.focal[k] / s.focal - 1.0), rotation_error(sol.R[k], s.R)));
  return best;
}

void check_solutions_valid(const napose::P4PfSolutions& sol, const Sample& s) {
  CHECK(sol.num_solutions <= napose::kMaxP4PfSolutions);
  for (int k = 0; k < sol.num_solutions; ++k) {
    CHECK((sol.R[k].transpose() * sol.R[k] - Eigen::Matrix3d::Identity()).norm() < 1e-12);
    CHECK(sol.R[k].determinant() > 0.0);
    CHECK(sol.t[k].allFinite());
    CHECK(std::isfinite(sol.focal[k]));
    CHECK(sol.focal[k] > 0.0);
    for (int i = 0; i < 4; ++i) CHECK((sol.R[k] * s.X[i] + sol.t[k]).z() > 0.0);
  }
}

}  // namespace

TEST_CASE("p4pf: the true focal length and pose are among the solutions (noise-free)") {
  Rng rng(16);
  for (double world_scale : {1.0, 1e-3, 1e4}) {
    std::vector<double> errors;
    int max_solutions = 0;
    for (int trial = 0; trial < 2000; ++trial) {
      const Sample s = random_focal_sample(rng, world_scale);
      const napose::P4PfSolutions sol = napose::p4pf(s.X, s.x);
      REQUIRE(sol.status == napose::Status::kOk);
      check_solutions_valid(sol, s);
      max_solutions = std::max(max_solutions, sol.num_solutions);
      errors.push_back(best_error(sol, s));
      // The square-pixel solution is the first (sorted by |log aspect|) when found.
      if (errors.back() < 1e-9) CHECK(std::fabs(std::log(sol.aspect[0])) < 1e-8);
    }
    std::sort(errors.begin(), errors.end());
    const int failures =
        static_cast<int>(errors.end() - std::upper_bound(errors.begin(), errors.end(), 1e-9));
    CAPTURE(world_scale);
    CAPTURE(errors[errors.size() / 2]);
    CAPTURE(errors[errors.size() * 99 / 100]);
    CAPTURE(errors.back());
    // The bound allows 1 draw in 1000 above 1e-9: the true solution at a nearly double root of
    // det M(x) (docs/math.md#sec-13-4), which rounding can move off the real axis (then it is
    // lost) or which Newton's method reaches only linearly. napose_bench_p4pf (same sampler)
    // measures the distribution.
    CHECK(errors[errors.size() * 99 / 100] < 1e-10);
    CHECK(failures <= 2);
    CHECK(max_solutions >= 4);
  }
}

TEST_CASE("p4pf: coplanar points, through the homography") {
  Rng rng(61);
  std::vector<double> errors;
  for (int trial = 0; trial < 2000; ++trial) {
    Sample s = random_focal_sample(rng);
    flatten(rng, &s);
    const napose::P4PfSolutions sol = napose::p4pf(s.X, s.x);
    REQUIRE(sol.status == napose::Status::kOk);
    check_solutions_valid(sol, s);
    CHECK(sol.num_solutions <= 1);
    errors.push_back(best_error(sol, s));
  }
  std::sort(errors.begin(), errors.end());
  const int failures =
      static_cast<int>(errors.end() - std::upper_bound(errors.begin(), errors.end(), 1e-9));
  CAPTURE(errors[errors.size() / 2]);
  CAPTURE(errors[errors.size() * 99 / 100]);
  CAPTURE(errors.back());
  // Measured (seed 61, -O1): median 1.1e-13, 99th percentile 7.3e-11, 4 draws of 2000 above 1e-9
  // (the worst 1.5e-8): the four points give the homography without redundancy, and its
  // conditioning (not analysed further) limits the focal length's digits.
  CHECK(errors[errors.size() * 99 / 100] < 1e-10);
  CHECK(failures <= 8);
}

TEST_CASE("p4pf: degenerate samples give a status and no solution") {
  Rng rng(5);
  const Sample s = random_focal_sample(rng);
  const auto check_status = [](const std::array<Eigen::Vector3d, 4>& X,
                               const std::array<Eigen::Vector2d, 4>& x, napose::Status status) {
    const napose::P4PfSolutions sol = napose::p4pf(X, x);
    CHECK(sol.status == status);
    CHECK(sol.num_solutions == 0);
  };
  SUBCASE("a plane seen frontally (f unobservable)") {
    std::array<Eigen::Vector3d, 4> X;
    std::array<Eigen::Vector2d, 4> x;
    const double depth = (s.R * s.X[0] + s.t).z();
    for (int i = 0; i < 4; ++i) {
      Eigen::Vector3d Xc = s.R * s.X[i] + s.t;
      Xc.z() = depth;
      X[i] = s.R.transpose() * (Xc - s.t);
      x[i] = s.focal * Xc.head<2>() / Xc.z();
    }
    check_status(X, x, napose::Status::kDegenerate);
  }
  SUBCASE("collinear world points") {
    std::array<Eigen::Vector3d, 4> X = s.X;
    X[2] = X[0] + 0.3 * (X[1] - X[0]);
    X[3] = X[0] - 0.7 * (X[1] - X[0]);
    check_status(X, s.x, napose::Status::kDegenerate);
  }
  SUBCASE("coincident world points") {
    std::array<Eigen::Vector3d, 4> X;
    X.fill(s.X[0]);
    check_status(X, s.x, napose::Status::kDegenerate);
  }
  SUBCASE("every image point at the principal point") {
    std::array<Eigen::Vector2d, 4> x;
    x.fill(Eigen::Vector2d::Zero());
    check_status(s.X, x, napose::Status::kDegenerate);
  }
  SUBCASE("NaN and Inf") {
    for (double bad :
         {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
      std::array<Eigen::Vector3d, 4> X = s.X;
      X[1](2) = bad;
      check_status(X, s.x, napose::Status::kDegenerate);
      std::array<Eigen::Vector2d, 4> x = s.x;
      x[3](0) = bad;
      check_status(s.X, x, napose::Status::kDegenerate);
    }
  }
}

TEST_CASE("p4pf: corrupt samples never give a non-finite solution") {
  Rng rng(23);
  for (int trial = 0; trial < 3500; ++trial) {
    Sample s = random_focal_sample(rng);
    // One corruption per draw: duplicated points or pixels, huge or tiny scales, a pixel at the
    // principal point, random pixels unrelated to the points, coordinates of random magnitudes
    // (10^-300 to 10^300, either sign).
    switch (trial % 7) {
      case 0: s.X[1] = s.X[0]; break;
      case 1: s.x[2] = s.x[1]; break;
      case 2:
        for (auto& X : s.X) X *= 1e150;
        break;
      case 3:
        for (auto& x : s.x) x *= 1e-150;
        break;
      case 4: s.x[0].setZero(); break;
      case 5:
        for (auto& x : s.x) x = Eigen::Vector2d(gauss(rng, 1000.0), gauss(rng, 1000.0));
        break;
      case 6: {
        const auto wild = [&rng] {
          return (uniform(rng, 0.0, 1.0) < 0.5 ? -1.0 : 1.0) *
                 std::pow(10.0, uniform(rng, -300.0, 300.0));
        };
        for (auto& X : s.X) X = Eigen::Vector3d(wild(), wild(), wild());
        for (auto& x : s.x) x = Eigen::Vector2d(wild(), wild());
        break;
      }
    }
    const napose::P4PfSolutions sol = napose::p4pf(s.X, s.x);
    CHECK(sol.num_solutions <= napose::kMaxP4PfSolutions);
    if (sol.status != napose::Status::kOk) CHECK(sol.num_solutions == 0);
    for (int k = 0; k < sol.num_solutions; ++k) {
      CHECK(sol.R[k].allFinite());
      CHECK((sol.R[k].transpose() * sol.R[k] - Eigen::Matrix3d::Identity()).norm() < 1e-12);
      CHECK(sol.t[k].allFinite());
      CHECK(std::isfinite(sol.focal[k]));
      CHECK(sol.focal[k] > 0.0);
      CHECK(std::isfinite(sol.aspect[k]));
    }
  }
}

TEST_CASE("p4pf allocates nothing") {
  Rng rng(41);
  const Sample s = random_focal_sample(rng);
  napose::p4pf(s.X, s.x);
  const long before = g_new_calls.load();
  Eigen::internal::set_is_malloc_allowed(false);
  const napose::P4PfSolutions sol = napose::p4pf(s.X, s.x);
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(g_new_calls.load() - before == 0);
  CHECK(sol.num_solutions > 0);
}

}  // namespace napose_test::test_p4pf
