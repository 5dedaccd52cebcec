// Tests of napose::lhm(), the Lu-Hager-Mjolsness orthogonal iteration (objpose.m).
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "napose/solvers/lhm.hpp"
#include "objpose_reference.hpp"
#include "scene.hpp"

namespace napose_test::test_lhm {

using napose::Status;

namespace {

std::vector<Eigen::Vector3d> object_of(const Scene& s) {
  std::vector<Eigen::Vector3d> v;
  for (int i = 0; i < s.n(); ++i) v.push_back(s.p(i));
  return v;
}

std::vector<Eigen::Vector2d> image_of(const Scene& s) {
  std::vector<Eigen::Vector2d> v;
  for (int i = 0; i < s.n(); ++i) v.push_back(s.view().d(i));
  return v;
}

// E(R, t) = sum w_i ||(I - V_i)(R p_i + t)||^2, LHM's object-space error, at a pose of the object.
double object_space_error(const Scene& s, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  const napose::Correspondences c = s.view();
  double E = 0.0;
  for (int i = 0; i < s.n(); ++i) {
    const Eigen::Vector3d v(c.d(i).x(), c.d(i).y(), 1.0);
    const Eigen::Vector3d x = R * s.p(i) + t;
    E += c.w(i) * (x - v * (v.dot(x) / v.squaredNorm())).squaredNorm();
  }
  return E;
}

// A scene of Section V: p ~ N(0, I), R = exp(hat(w)), w ~ N(0, I), t of Table I or II, image noise.
Scene paper_scene(Rng& rng, int n, int table, double sigma) {
  const Eigen::Vector3d t = table == 1 ? table1_translation(rng) : table2_translation(rng);
  Scene s = random_scene(rng, n, t);
  s.project_perspective();
  s.add_image_noise(rng, sigma);
  return s;
}

void check_same_pose(const napose::PoseResult& a, const napose::PoseResult& b, double tol) {
  CHECK(a.status == b.status);
  CHECK(a.iterations == b.iterations);
  CHECK(rotation_error(a.R, b.R) <= tol);
  CHECK((a.t - b.t).norm() <= tol * (1.0 + b.t.norm()));
}

}  // namespace

TEST_CASE("lhm agrees with a step-by-step statement of objpose.m (unit weights)") {
  Rng rng(20240601);
  int compared = 0;
  for (int table = 1; table <= 2; ++table) {
    for (double sigma : {0.0, 2e-5, 1e-3}) {
      for (int k = 0; k < 15; ++k) {
        const Scene s = paper_scene(rng, uniform_int(rng, 4, 60), table, sigma);
        const ReferenceLhm ref = reference_objpose(object_of(s), image_of(s));
        const napose::PoseResult r = napose::lhm(s.view());
        CAPTURE(table);
        CAPTURE(sigma);
        CAPTURE(k);
        CHECK(r.method == napose::Method::kLhm);
        CHECK(r.status == (ref.converged ? Status::kOk : Status::kNotConverged));
        CHECK(r.iterations == ref.iterations);
        CHECK(rotation_error(r.R, ref.R) < 1e-9);
        CHECK((r.t - ref.t).norm() < 1e-9 * (1.0 + ref.t.norm()));
        ++compared;
      }
    }
  }
  CHECK(compared == 90);
}

TEST_CASE("lhm: the stopping rule and the iteration count are objpose.m's") {
  Rng rng(7);
  const Scene s = paper_scene(rng, 30, 2, 1e-3);
  const napose::PoseResult full = napose::lhm(s.view());
  REQUIRE(full.success());
  REQUIRE(full.iterations > 3);
  // At the reported count the rule held for the first time: one step fewer is "not converged".
  const napose::PoseResult capped =
      napose::lhm(s.view(), napose::kDefaultLhmTol, full.iterations - 1);
  CHECK(capped.status == Status::kNotConverged);
  CHECK(capped.iterations == full.iterations - 1);
  const napose::PoseResult exact_cap =
      napose::lhm(s.view(), napose::kDefaultLhmTol, full.iterations);
  CHECK(exact_cap.status == Status::kOk);
  CHECK(exact_cap.iterations == full.iterations);
  // The start alone is iteration 1; the first comparison of two errors needs iteration 2.
  const napose::PoseResult one = napose::lhm(s.view(), napose::kDefaultLhmTol, 1);
  CHECK(one.status == Status::kNotConverged);
  CHECK(one.iterations == 1);
  const ReferenceLhm ref2 = reference_objpose(object_of(s), image_of(s), 1e-5, 1e-8, 2);
  const napose::PoseResult two = napose::lhm(s.view(), napose::kDefaultLhmTol, 2);
  CHECK(two.status == Status::kNotConverged);
  CHECK(two.iterations == 2);
  CHECK(rotation_error(two.R, ref2.R) < 1e-12);
  // A looser tolerance stops earlier, a tighter one later.
  CHECK(napose::lhm(s.view(), 1e-2).iterations < full.iterations);
  CHECK(napose::lhm(s.view(), 1e-9).iterations > full.iterations);
}

TEST_CASE("lhm: exact on noise-free non-coplanar scenes, near and far, with random weights") {
  // kLhmEpsilon = 1e-8 is absolute (object units squared), so the scenes are stated in millimetres
  // (object points ~ N(0, 1000^2 I)): E <= 1e-8 mm^2 is then far below the 1e-5 tolerances. LHM is
  // globally convergent but may end in a local minimum of E; a few such scenes are allowed, each
  // one a genuine local minimum (the iteration stopped with E far above that of the true pose).
  Rng rng(99);
  const double mm = 1000.0;
  int scenes = 0, exact = 0;
  double iterations = 0.0;
  for (double depth : {3.0, 10.0, 30.0, 100.0, 300.0}) {
    for (int k = 0; k < 40; ++k) {
      Scene s = random_front_scene(rng, uniform_int(rng, 6, 200), depth);
      for (double& x : s.object) x *= mm;
      s.t *= mm;
      if (k % 4 != 0) s.random_weights(rng);
      const napose::PoseResult r = napose::lhm(s.view());
      CAPTURE(depth);
      CAPTURE(k);
      CHECK(r.success());
      ++scenes;
      iterations += r.iterations;
      const double rot = rotation_error(r.R, s.R), rel = relative_error(r.t, s.t);
      if (rot < 1e-5 && rel < 1e-5) {
        ++exact;
        CHECK(object_space_error(s, r.R, r.t) <= napose::kLhmEpsilon);
      } else {
        CHECK(object_space_error(s, r.R, r.t) > 1e6 * napose::kLhmEpsilon);
      }
    }
  }
  MESSAGE("lhm noise-free: " << exact << " of " << scenes << " exact, mean iterations "
                             << iterations / scenes);
  CHECK(exact >= scenes - 5);
}

TEST_CASE("lhm: exact on a noise-free coplanar object (objpose.m handles planes)") {
  Rng rng(5);
  int exact = 0;
  for (int k = 0; k < 20; ++k) {
    Scene s;
    s.R = random_rotation(rng);
    s.t = Eigen::Vector3d(gauss(rng, 1.0), gauss(rng, 1.0), uniform(rng, 4000.0, 20000.0));
    const int n = uniform_int(rng, 4, 50);
    for (int i = 0; i < n; ++i) s.add_point({gauss(rng, 1000.0), gauss(rng, 1000.0), 0.0});
    s.project_perspective();
    // Planar poses have a mirrored local minimum, where LHM ends now and then (or crawls).
    const napose::PoseResult r = napose::lhm(s.view());
    CAPTURE(k);
    if (r.success() && object_space_error(s, r.R, r.t) <= napose::kLhmEpsilon) {
      ++exact;
      CHECK(rotation_error(r.R, s.R) < 1e-5);
      CHECK(relative_error(r.t, s.t) < 1e-5);
    }
  }
  MESSAGE("lhm coplanar noise-free: " << exact << " of 20 reached E <= kLhmEpsilon");
  CHECK(exact >= 15);
}

TEST_CASE("lhm: iteration counts on the paper's regimes") {
  // Section V: f = 1, p ~ N(0, I), t_x, t_y ~ N(0, 10^2), t_z = 1000 + N(0, 10^2) (Table I) or
  // |N(0, 10^2)| (Table II); the paper reports 32.7 and 42.2 iterations on average.
  Rng rng(2024);
  for (int table = 1; table <= 2; ++table) {
    for (double sigma : {2e-5, 1e-3}) {
      double sum = 0.0;
      int runs = 0, converged = 0;
      for (int k = 0; k < 200; ++k) {
        const napose::PoseResult r = napose::lhm(paper_scene(rng, 20, table, sigma).view());
        sum += r.iterations;
        ++runs;
        converged += r.status == Status::kOk;
      }
      const double mean = sum / runs;
      MESSAGE("lhm Table " << table << ", sigma " << sigma << ": mean iterations " << mean << ", "
                           << converged << " of " << runs << " converged");
      CHECK(mean > 5.0);
      CHECK(mean < 200.0);
      CHECK(converged >= runs * 95 / 100);
    }
  }
}

TEST_CASE("lhm: weights") {
  Rng rng(11);
  for (int k = 0; k < 10; ++k) {
    CAPTURE(k);
    Scene s = paper_scene(rng, uniform_int(rng, 6, 40), 1 + k % 2, 1e-3);
    const napose::PoseResult plain = napose::lhm(s.view());

    // Unit weights are the unweighted algorithm; a common factor changes nothing either.
    s.weights.assign(static_cast<size_t>(s.n()), 1.0);
    check_same_pose(napose::lhm(s.view()), plain, 1e-15);
    s.weights.assign(static_cast<size_t>(s.n()), 2.5);
    check_same_pose(napose::lhm(s.view()), plain, 1e-9);

    // An integer weight is the point repeated (objpose.m on the repeated points).
    Scene repeated;
    repeated.R = s.R;
    repeated.t = s.t;
    for (int i = 0; i < s.n(); ++i) {
      const int times = 1 + uniform_int(rng, 0, 3);
      s.weights[static_cast<size_t>(i)] = times;
      for (int j = 0; j < times; ++j) {
        repeated.add_point(s.p(i));
        repeated.set_d(repeated.n() - 1, s.d(i));
      }
    }
    const napose::PoseResult weighted = napose::lhm(s.view());
    const ReferenceLhm ref = reference_objpose(object_of(repeated), image_of(repeated));
    CHECK(weighted.iterations == ref.iterations);
    CHECK(rotation_error(weighted.R, ref.R) < 1e-9);
    CHECK((weighted.t - ref.t).norm() < 1e-9 * (1.0 + ref.t.norm()));

    // A zero weight removes the point, whatever its coordinates.
    Scene removed;
    removed.R = s.R;
    removed.t = s.t;
    for (int i = 0; i < s.n(); ++i) {
      if (i % 3 == 1) continue;
      removed.add_point(s.p(i));
      removed.set_d(removed.n() - 1, s.d(i));
      removed.weights.push_back(s.weights[static_cast<size_t>(i)]);
    }
    for (int i = 1; i < s.n(); i += 3) {
      s.weights[static_cast<size_t>(i)] = 0.0;
      s.object[3 * static_cast<size_t>(i)] = 1e6;
      s.set_d(i, {-40.0, 75.0});
    }
    check_same_pose(napose::lhm(s.view()), napose::lhm(removed.view()), 0.0);
  }
}

TEST_CASE("lhm: pixels with K give the pose of the normalized points") {
  Rng rng(3);
  Scene s = paper_scene(rng, 25, 2, 1e-3);
  Eigen::Matrix3d K;
  K << 800.0, 0.5, 320.0, 0.0, 780.0, 240.0, 0.0, 0.0, 1.0;
  const napose::PoseResult normalized = napose::lhm(s.view());
  Scene pixels = s;
  for (int i = 0; i < s.n(); ++i) {
    const Eigen::Vector3d h = K * Eigen::Vector3d(s.d(i).x(), s.d(i).y(), 1.0);
    pixels.set_d(i, h.head<2>());
  }
  pixels.normalization = napose::CameraNormalization::from_intrinsics(K);
  check_same_pose(napose::lhm(pixels.view()), normalized, 1e-9);
}

TEST_CASE("lhm: too few points and degenerate geometry") {
  Rng rng(17);
  Scene s = random_front_scene(rng, 8, 10.0);

  SUBCASE("fewer than three points") {
    Scene two;
    for (int i = 0; i < 2; ++i) {
      two.add_point(s.p(i));
      two.set_d(i, s.d(i));
    }
    const napose::PoseResult r = napose::lhm(two.view());
    CHECK(r.status == Status::kTooFewPoints);
    CHECK(r.method == napose::Method::kLhm);
    CHECK_FALSE(r.success());
    Scene none;
    CHECK(napose::lhm(none.view()).status == Status::kTooFewPoints);
  }
  SUBCASE("fewer than three points of non-zero weight") {
    s.weights.assign(8, 0.0);
    s.weights[2] = 1.0;
    s.weights[5] = 0.5;
    CHECK(napose::lhm(s.view()).status == Status::kTooFewPoints);
    s.weights[7] = 2.0;
    CHECK(napose::lhm(s.view()).status != Status::kTooFewPoints);
  }
  SUBCASE("three points are enough to run") {
    Scene three;
    for (int i = 0; i < 3; ++i) {
      three.add_point(s.p(i));
      three.set_d(i, s.d(i));
    }
    const napose::PoseResult r = napose::lhm(three.view());
    CHECK(r.status != Status::kTooFewPoints);
    CHECK(r.status != Status::kDegenerate);
    CHECK(r.iterations >= 2);
  }
  SUBCASE("identical object points") {
    for (int i = 0; i < s.n(); ++i)
      for (int j = 0; j < 3; ++j) s.object[3 * static_cast<size_t>(i) + j] = 1.0 + j;
    CHECK(napose::lhm(s.view()).status == Status::kDegenerate);
  }
  SUBCASE("collinear object points") {
    const Eigen::Vector3d a(3.0, -1.0, 2.0), dir(0.3, 0.5, -0.8);
    for (int i = 0; i < s.n(); ++i) {
      const Eigen::Vector3d p = a + gauss(rng) * dir;
      for (int j = 0; j < 3; ++j) s.object[3 * static_cast<size_t>(i) + j] = p(j);
    }
    s.project_perspective();
    CHECK(napose::lhm(s.view()).status == Status::kDegenerate);
  }
  SUBCASE("all image points on one sight ray") {
    for (int i = 0; i < s.n(); ++i) s.set_d(i, {0.25, -0.125});
    CHECK(napose::lhm(s.view()).status == Status::kDegenerate);
  }
}

}  // namespace napose_test::test_lhm
