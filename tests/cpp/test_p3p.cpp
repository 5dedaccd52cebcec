// P3P (solvers/p3p.hpp): on noise-free data the true pose is among the solutions, for general and
// planar point triples seen from any side; degenerate samples give a status.
#include <doctest/doctest.h>

#include <array>
#include <cmath>

#include <Eigen/Core>

#include "napose/solvers/p3p.hpp"
#include "scene.hpp"

namespace napose_test::test_p3p {

namespace {

struct Triple {
  std::array<Eigen::Vector3d, 3> x;
  std::array<Eigen::Vector3d, 3> y;
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

// Three points in front of a random camera; planar: on the world plane z = 0.
Triple random_triple(Rng& rng, bool planar, double depth) {
  Triple s;
  s.R = random_rotation(rng);
  for (;;) {
    s.t = Eigen::Vector3d(uniform(rng, -0.5, 0.5), uniform(rng, -0.5, 0.5), depth);
    bool in_front = true;
    for (int i = 0; i < 3; ++i) {
      s.x[i] = gauss3(rng);
      if (planar) s.x[i].z() = 0.0;
      const Eigen::Vector3d X = s.R * s.x[i] + s.t;
      in_front = in_front && X.z() > 0.1;
      s.y[i] = X.normalized();
    }
    if (in_front) return s;
  }
}

// The smallest pose error over the solutions: rotation angle plus relative translation.
double best_error(const napose::P3PSolutions& sol, const Triple& s) {
  double best = INFINITY;
  for (int k = 0; k < sol.num_solutions; ++k)
    best = std::min(best, rotation_error(sol.R[k], s.R) + relative_error(sol.t[k], s.t));
  return best;
}

}  // namespace

TEST_CASE("p3p: the true pose is among the solutions (general and planar, near and far)") {
  Rng rng(7);
  for (bool planar : {false, true}) {
    for (double depth : {2.0, 6.0, 30.0}) {
      int found = 0, total = 0, max_solutions = 0;
      for (int trial = 0; trial < 2000; ++trial) {
        const Triple s = random_triple(rng, planar, depth);
        const napose::P3PSolutions sol = napose::p3p(s.x, s.y);
        REQUIRE(sol.status == napose::Status::kOk);
        ++total;
        found += best_error(sol, s) < 1e-6;
        max_solutions = std::max(max_solutions, sol.num_solutions);
        for (int k = 0; k < sol.num_solutions; ++k) {
          // Every solution is a rotation that maps each point onto its sight ray, in front.
          CHECK((sol.R[k].transpose() * sol.R[k] - Eigen::Matrix3d::Identity()).norm() < 1e-8);
          CHECK(sol.R[k].determinant() > 0.0);
          for (int i = 0; i < 3; ++i) {
            const Eigen::Vector3d X = sol.R[k] * s.x[i] + sol.t[k];
            CHECK(X.dot(s.y[i]) > 0.0);
            // Ill-conditioned triples keep a few more digits of error (measured up to 7e-6).
            CHECK(X.normalized().cross(s.y[i]).norm() < 1e-5);
          }
        }
      }
      CAPTURE(planar);
      CAPTURE(depth);
      // Ill-conditioned draws (a thin triangle, or two nearly parallel sight rays, far away) may
      // lose the pose to rounding: measured 0.1 % of the draws at depth 30, fewer nearer.
      CHECK(found >= total - 10);
      CHECK(max_solutions <= napose::kMaxP3PSolutions);
      CHECK(max_solutions >= 2);
    }
  }
}

TEST_CASE("p3p: bearings may point behind the image plane (any central camera)") {
  Rng rng(11);
  int found = 0;
  for (int trial = 0; trial < 500; ++trial) {
    Triple s;
    s.R = random_rotation(rng);
    s.t = gauss3(rng, 0.2);
    for (int i = 0; i < 3; ++i) {
      s.x[i] = gauss3(rng, 3.0);
      s.y[i] = (s.R * s.x[i] + s.t).normalized();
    }
    found += best_error(napose::p3p(s.x, s.y), s) < 1e-6;
  }
  CHECK(found >= 498);
}

TEST_CASE("p3p: degenerate samples give kDegenerate and no solution") {
  Rng rng(3);
  const Triple s = random_triple(rng, false, 5.0);
  SUBCASE("collinear world points") {
    std::array<Eigen::Vector3d, 3> x = s.x;
    x[2] = x[0] + 0.3 * (x[1] - x[0]);
    const napose::P3PSolutions sol = napose::p3p(x, s.y);
    CHECK(sol.status == napose::Status::kDegenerate);
    CHECK(sol.num_solutions == 0);
  }
  SUBCASE("coincident world points") {
    std::array<Eigen::Vector3d, 3> x = s.x;
    x[1] = x[0];
    CHECK(napose::p3p(x, s.y).status == napose::Status::kDegenerate);
  }
  SUBCASE("coincident bearings") {
    std::array<Eigen::Vector3d, 3> y = s.y;
    y[2] = y[0];
    const napose::P3PSolutions sol = napose::p3p(s.x, y);
    CHECK(sol.status == napose::Status::kDegenerate);
    CHECK(sol.num_solutions == 0);
  }
}

}  // namespace napose_test::test_p3p
