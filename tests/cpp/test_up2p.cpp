// up2p (solvers/up2p.hpp): on noise-free data the true pose is among the solutions to 1e-9 for
// any up direction, near and far, bearings on any side; every solution holds the prior and fits
// both points exactly; degenerate samples give a status; no heap allocation.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Core>

#include "heap_counter.hpp"
#include "napose/solvers/up2p.hpp"
#include "scene.hpp"

namespace napose_test::test_up2p {

namespace {

struct Pair {
  std::array<Eigen::Vector3d, 2> x;
  std::array<Eigen::Vector3d, 2> y;
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  Eigen::Vector3d u, v;  // up in the world and in the camera: R u = v
};

// Two points in front of a random camera (any side when `in_front` is false) at `depth`, a random
// up direction.
Pair random_pair(Rng& rng, double depth, bool in_front) {
  Pair s;
  s.R = random_rotation(rng);
  s.u = gauss3(rng).normalized();
  s.v = s.R * s.u;
  for (;;) {
    s.t = Eigen::Vector3d(uniform(rng, -0.5, 0.5), uniform(rng, -0.5, 0.5), depth);
    bool ok = true;
    for (int i = 0; i < 2; ++i) {
      s.x[i] = gauss3(rng);
      const Eigen::Vector3d X = s.R * s.x[i] + s.t;
      ok = ok && (!in_front || X.z() > 0.1);
      s.y[i] = X.normalized();
    }
    if (ok) return s;
  }
}

}  // namespace

TEST_CASE("up2p: the true pose among the solutions to 1e-9, each holding the prior exactly") {
  Rng rng(17);
  for (double depth : {2.0, 6.0, 30.0, 0.0}) {
    int found = 0, max_solutions = 0;
    constexpr int kTrials = 2000;
    for (int trial = 0; trial < kTrials; ++trial) {
      const Pair s = random_pair(rng, depth, depth > 0.0);
      const napose::Up2pSolutions sol = napose::up2p(s.x, s.y, s.u, s.v);
      REQUIRE(sol.status == napose::Status::kOk);
      max_solutions = std::max(max_solutions, sol.num_solutions);
      bool true_pose = false;
      for (int k = 0; k < sol.num_solutions; ++k) {
        CHECK((sol.R[k].transpose() * sol.R[k] - Eigen::Matrix3d::Identity()).norm() < 1e-12);
        CHECK(sol.R[k].determinant() > 0.0);
        CHECK((sol.R[k] * s.u - s.v).norm() < 1e-12);
        for (int i = 0; i < 2; ++i) {
          const Eigen::Vector3d X = sol.R[k] * s.x[i] + sol.t[k];
          CHECK(X.dot(s.y[i]) > 0.0);
          CHECK(X.normalized().cross(s.y[i]).norm() < 1e-9);
        }
        true_pose |= rotation_error(sol.R[k], s.R) < 1e-9 &&
                     (sol.t[k] - s.t).norm() < 1e-9 * (1.0 + s.t.norm());
      }
      found += true_pose;
    }
    CAPTURE(depth);
    // A pair seen nearly edge-on to the vertical (both rays almost horizontal, or the points
    // almost on one vertical line) conditions the depths badly; measured: every draw found.
    CHECK(found == kTrials);
    CHECK(max_solutions == napose::kMaxUp2pSolutions);
  }
}

TEST_CASE("up2p: degenerate samples give kDegenerate and no solution") {
  Rng rng(3);
  const Pair s = random_pair(rng, 5.0, true);
  const auto degenerate = [](const napose::Up2pSolutions& sol) {
    return sol.status == napose::Status::kDegenerate && sol.num_solutions == 0;
  };
  SUBCASE("world points on one vertical line") {
    std::array<Eigen::Vector3d, 2> x = s.x;
    x[1] = x[0] + 0.7 * s.u;
    CHECK(degenerate(napose::up2p(x, s.y, s.u, s.v)));
  }
  SUBCASE("coincident world points") {
    std::array<Eigen::Vector3d, 2> x = s.x;
    x[1] = x[0];
    CHECK(degenerate(napose::up2p(x, s.y, s.u, s.v)));
  }
  SUBCASE("coincident and opposite bearings") {
    std::array<Eigen::Vector3d, 2> y = s.y;
    y[1] = y[0];
    CHECK(degenerate(napose::up2p(s.x, y, s.u, s.v)));
    y[1] = -y[0];
    CHECK(degenerate(napose::up2p(s.x, y, s.u, s.v)));
  }
  SUBCASE("both bearings horizontal") {
    std::array<Eigen::Vector3d, 2> y = s.y;
    for (Eigen::Vector3d& b : y) b = (b - s.v * s.v.dot(b)).normalized();
    CHECK(degenerate(napose::up2p(s.x, y, s.u, s.v)));
  }
}

TEST_CASE("up2p: no heap allocation") {
  Rng rng(5);
  const Pair s = random_pair(rng, 5.0, true);
  const long before = g_new_calls.load();
  const napose::Up2pSolutions sol = napose::up2p(s.x, s.y, s.u, s.v);
  CHECK(g_new_calls.load() == before);
  CHECK(sol.num_solutions >= 1);
}

}  // namespace napose_test::test_up2p
