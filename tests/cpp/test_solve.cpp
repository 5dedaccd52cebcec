// Tests of the core through napose::solve(): exactness of every method, the stationarity of
// Theorem 6's fixed point, weights, intrinsics, the reported cost, and the statuses of bad
// geometry.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "napose/solve.hpp"
#include "scene.hpp"

namespace napose_test::test_solve {

using napose::Method;
using napose::Status;

namespace {

constexpr std::array<Method, 6> kAllMethods = {
    Method::kAuto,       Method::kAffine,          Method::kPerspective,
    Method::kAffineIter, Method::kPerspectiveIter, Method::kLhm};

napose::PoseResult solve_with(const Scene& s, Method method) {
  napose::SolveOptions options;
  options.method = method;
  return napose::solve(s.view(), options);
}

// Central differences of J (4) on SE(3): rotations exp(hat(h e_k)) R, translations t + h s e_k,
// with s the mean depth of the points (so both halves have the units of J per radian).
Eigen::Matrix<double, 6, 1> cost_gradient(const Scene& s, const Eigen::Matrix3d& R,
                                          const Eigen::Vector3d& t) {
  double depth = 0.0;
  for (int i = 0; i < s.n(); ++i) depth += std::abs((R * s.p(i) + t).z());
  depth /= s.n();
  const double h = 1e-6;
  Eigen::Matrix<double, 6, 1> g;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Matrix3d Rp = exp_so3(h * Eigen::Vector3d::Unit(k)) * R;
    const Eigen::Matrix3d Rm = exp_so3(-h * Eigen::Vector3d::Unit(k)) * R;
    g(k) = (cost_j(s, Rp, t) - cost_j(s, Rm, t)) / (2.0 * h);
    const Eigen::Vector3d dt = h * depth * Eigen::Vector3d::Unit(k);
    g(3 + k) = (cost_j(s, R, t + dt) - cost_j(s, R, t - dt)) / (2.0 * h);
  }
  return g;
}

// |grad J| at the pose against |grad J| a step of 1e-5 (radians, depths) away in a fixed direction:
// near zero at a stationary point, of order one elsewhere.
double stationarity_ratio(const Scene& s, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  double depth = 0.0;
  for (int i = 0; i < s.n(); ++i) depth += std::abs((R * s.p(i) + t).z());
  depth /= s.n();
  const double step = 1e-5;
  const Eigen::Matrix3d R_off = exp_so3(step * Eigen::Vector3d(0.6, -0.48, 0.64)) * R;
  const Eigen::Vector3d t_off = t + step * depth * Eigen::Vector3d(-0.36, 0.8, 0.48);
  return cost_gradient(s, R, t).norm() / cost_gradient(s, R_off, t_off).norm();
}

Scene affine_scene(Rng& rng, int n, double depth) {
  Scene s = random_front_scene(rng, n, depth);
  s.project_affine();
  return s;
}

// Theorem 5 alone takes the eigenvector of Omega's smallest eigenvalue, so in floating point its
// error is about eps / g, with g = lambda_2 / lambda_max the relative gap above the null
// eigenvalue; on distant scenes g falls far below 1e-8 (the weakness Theorem 6 and kAuto remove).
// Exactness is claimed up to that conditioning.
double theorem5_tolerance(const Scene& s) {
  const Eigen::SelfAdjointEigenSolver<napose::Matrix9d> eig(napose::perspective_omega(s.view()),
                                                            Eigen::EigenvaluesOnly);
  const double gap = eig.eigenvalues()(1) / eig.eigenvalues()(8);
  return std::max(1e-8, 1e-15 / gap);
}

void check_exact(const napose::PoseResult& r, const Scene& s, double tol) {
  CHECK(r.success());
  CHECK(rotation_error(r.R, s.R) < tol);
  CHECK(relative_error(r.t, s.t) < tol);
}

}  // namespace

TEST_CASE("solve: every method is exact on noise-free data (n = 6..500, random weights)") {
  Rng rng(314159);
  for (Method method : kAllMethods) {
    if (method == Method::kLhm) continue;  // stops at objpose.m's accuracy: test_lhm.cpp
    const std::string method_name = napose::to_string(method);
    CAPTURE(method_name);
    int runs = 0;
    for (double depth : {3.0, 10.0, 30.0, 100.0, 1000.0}) {
      for (int k = 0; k < 12; ++k) {
        CAPTURE(depth);
        CAPTURE(k);
        const int n = k == 0 ? 6 : k == 1 ? 500 : uniform_int(rng, 6, 500);
        Scene s = method == Method::kAffine ? affine_scene(rng, n, depth)
                                            : random_front_scene(rng, n, depth);
        if (k % 3 != 2) s.random_weights(rng);
        const napose::PoseResult r = solve_with(s, method);
        CHECK(r.method == method);
        check_exact(r, s, method == Method::kPerspective ? theorem5_tolerance(s) : 1e-8);
        ++runs;
      }
    }
    CHECK(runs == 60);
  }
}

TEST_CASE("solve: kAuto is exact with 4 and 5 points, through the affine start") {
  Rng rng(4);
  for (int n : {4, 5}) {
    for (double depth : {3.0, 10.0, 100.0}) {
      for (int k = 0; k < 20; ++k) {
        CAPTURE(n);
        CAPTURE(depth);
        CAPTURE(k);
        Scene s = random_front_scene(rng, n, depth);
        if (k % 2) s.random_weights(rng);
        check_exact(solve_with(s, Method::kAuto), s, 1e-8);
      }
    }
  }
}

TEST_CASE("solve: the Theorem 6 result is a stationary point of J (4) on SE(3)") {
  Rng rng(6);
  for (Method method : {Method::kPerspectiveIter, Method::kAffineIter, Method::kAuto}) {
    for (int k = 0; k < 12; ++k) {
      const std::string method_name = napose::to_string(method);
      CAPTURE(method_name);
      CAPTURE(k);
      // Theorem 5 as printed mixes eigenvectors on distant noisy scenes (Table I), so Per+iter is
      // run on near ones only.
      const double far = method == Method::kPerspectiveIter ? 20.0 : 100.0;
      const double depth = k % 3 == 0 ? 5.0 : k % 3 == 1 ? 20.0 : far;
      Scene s = random_front_scene(rng, uniform_int(rng, 8, 200), depth);
      s.add_image_noise(rng, 2e-3);
      if (k % 2) s.random_weights(rng);
      const napose::PoseResult r = solve_with(s, method);
      const std::string status = napose::to_string(r.status);
      CAPTURE(status);
      REQUIRE(r.success());
      CHECK(r.iterations >= 1);
      CHECK(stationarity_ratio(s, r.R, r.t) < 1e-6);
    }
  }
}

TEST_CASE("solve: the stationarity check notices a pose that is not stationary") {
  Rng rng(8);
  Scene s = random_front_scene(rng, 50, 10.0);
  s.add_image_noise(rng, 2e-3);
  napose::SolveOptions options;
  options.method = Method::kPerspective;  // Theorem 5 alone: second order, not stationary
  const napose::PoseResult closed = napose::solve(s.view(), options);
  REQUIRE(closed.success());
  CHECK(stationarity_ratio(s, closed.R, closed.t) > 1e-2);
  options.method = Method::kPerspectiveIter;
  const napose::PoseResult refined = napose::solve(s.view(), options);
  CHECK(refined.cost <= closed.cost);
}

TEST_CASE("solve: cost and reprojection_rms are J (4) and the weighted RMS error at the pose") {
  Rng rng(9);
  Eigen::Matrix3d K;
  K << 900.0, 0.0, 330.0, 0.0, 880.0, 250.0, 0.0, 0.0, 1.0;
  for (Method method : kAllMethods) {
    const std::string method_name = napose::to_string(method);
    CAPTURE(method_name);
    Scene s = random_front_scene(rng, 40, 8.0);
    s.add_image_noise(rng, 1e-3);
    s.random_weights(rng);
    const napose::PoseResult r = solve_with(s, method);
    REQUIRE(r.success());
    const double J = cost_j(s, r.R, r.t);
    CHECK(r.cost == doctest::Approx(J).epsilon(1e-9));
    double sum_w = 0.0, sum_sq = 0.0;
    for (int i = 0; i < s.n(); ++i) {
      const Eigen::Vector3d X = r.R * s.p(i) + r.t;
      sum_w += s.weights[static_cast<size_t>(i)];
      sum_sq += s.weights[static_cast<size_t>(i)] * (X.head<2>() / X.z() - s.d(i)).squaredNorm();
    }
    const double rms = std::sqrt(sum_sq / sum_w);
    CHECK(r.reprojection_rms == doctest::Approx(rms).epsilon(1e-9));
    // In pixels when K is given: here fx ~ fy, so the pixel RMS is about 890 times the normalized.
    Scene pixels = s;
    for (int i = 0; i < s.n(); ++i)
      pixels.set_d(i, (K * Eigen::Vector3d(s.d(i).x(), s.d(i).y(), 1.0)).head<2>());
    pixels.normalization = napose::CameraNormalization::from_intrinsics(K);
    const napose::PoseResult rp = solve_with(pixels, method);
    REQUIRE(rp.success());
    CHECK(rp.cost == doctest::Approx(r.cost).epsilon(1e-6));
    CHECK(rp.reprojection_rms > 870.0 * rms);
    CHECK(rp.reprojection_rms < 910.0 * rms);
  }
}

TEST_CASE("solve: pixels with K give the pose of pre-normalized points") {
  Rng rng(10);
  Eigen::Matrix3d K;
  K << 1200.0, 2.0, 640.0, 0.0, 1150.0, 360.0, 0.0, 0.0, 1.0;
  for (Method method : kAllMethods) {
    for (int k = 0; k < 4; ++k) {
      const std::string method_name = napose::to_string(method);
      CAPTURE(method_name);
      CAPTURE(k);
      Scene s = random_front_scene(rng, uniform_int(rng, 8, 100), k % 2 ? 6.0 : 40.0);
      s.add_image_noise(rng, 1e-3);
      if (k >= 2) s.random_weights(rng);
      Scene pixels = s;
      for (int i = 0; i < s.n(); ++i)
        pixels.set_d(i, (K * Eigen::Vector3d(s.d(i).x(), s.d(i).y(), 1.0)).head<2>());
      pixels.normalization = napose::CameraNormalization::from_intrinsics(K);
      const napose::PoseResult a = solve_with(s, method), b = solve_with(pixels, method);
      CHECK(a.status == b.status);
      CHECK(rotation_error(a.R, b.R) < 1e-9);
      CHECK((a.t - b.t).norm() < 1e-9 * a.t.norm());
    }
  }
}

TEST_CASE("solve: weights (unit = none, common factor, zero = point removed)") {
  Rng rng(12);
  for (Method method : kAllMethods) {
    const std::string method_name = napose::to_string(method);
    CAPTURE(method_name);
    Scene s = random_front_scene(rng, 30, 12.0);
    s.add_image_noise(rng, 1e-3);
    const napose::PoseResult plain = solve_with(s, method);
    REQUIRE(plain.success());

    s.weights.assign(static_cast<size_t>(s.n()), 1.0);
    const napose::PoseResult unit = solve_with(s, method);
    CHECK(unit.status == plain.status);
    CHECK(rotation_error(unit.R, plain.R) < 1e-14);
    CHECK((unit.t - plain.t).norm() < 1e-14 * plain.t.norm());

    s.weights.assign(static_cast<size_t>(s.n()), 3.5);
    const napose::PoseResult scaled = solve_with(s, method);
    CHECK(scaled.status == plain.status);
    CHECK(rotation_error(scaled.R, plain.R) < 1e-9);
    CHECK((scaled.t - plain.t).norm() < 1e-9 * plain.t.norm());
    CHECK(scaled.cost == doctest::Approx(3.5 * plain.cost).epsilon(1e-8));

    // Zero weights: the pose of the remaining points, whatever the removed points hold.
    s.random_weights(rng);
    Scene kept;
    kept.R = s.R;
    kept.t = s.t;
    for (int i = 0; i < s.n(); ++i) {
      if (i % 4 == 3) continue;
      kept.add_point(s.p(i));
      kept.set_d(kept.n() - 1, s.d(i));
      kept.weights.push_back(s.weights[static_cast<size_t>(i)]);
    }
    for (int i = 3; i < s.n(); i += 4) {
      s.weights[static_cast<size_t>(i)] = 0.0;
      s.object[3 * static_cast<size_t>(i) + 2] = -1e5;  // far behind the camera
      s.set_d(i, {30.0, -20.0});
    }
    const napose::PoseResult removed = solve_with(s, method), reference = solve_with(kept, method);
    CHECK(removed.status == reference.status);
    CHECK(removed.iterations == reference.iterations);
    CHECK(rotation_error(removed.R, reference.R) < 1e-10);
    CHECK((removed.t - reference.t).norm() < 1e-10 * reference.t.norm());
    CHECK(removed.cost == doctest::Approx(reference.cost).epsilon(1e-8));
    CHECK(removed.reprojection_rms == doctest::Approx(reference.reprojection_rms).epsilon(1e-8));
  }
}

TEST_CASE("solve: iterations and options") {
  Rng rng(13);
  Scene s = random_front_scene(rng, 60, 50.0);
  s.add_image_noise(rng, 1e-3);
  for (Method method : {Method::kAffine, Method::kPerspective}) {
    const napose::PoseResult r = solve_with(s, method);
    CHECK(r.iterations == 0);
  }
  for (Method method : {Method::kAffineIter, Method::kPerspectiveIter}) {
    const std::string method_name = napose::to_string(method);
    CAPTURE(method_name);
    napose::SolveOptions options;
    options.method = method;
    const napose::PoseResult full = napose::solve(s.view(), options);
    REQUIRE(full.success());
    CHECK(full.iterations >= 1);
    options.max_iterations = 1;
    const napose::PoseResult one = napose::solve(s.view(), options);
    CHECK(one.iterations == 1);
    if (full.iterations > 1) CHECK(one.status == Status::kNotConverged);
    options.max_iterations = 100;
    options.tol = 1e-2;
    CHECK(napose::solve(s.view(), options).iterations <= full.iterations);
  }
  napose::SolveOptions options;
  options.method = Method::kAuto;
  const napose::PoseResult a = napose::solve(s.view(), options);
  CHECK(a.total_iterations >= a.iterations);
}

TEST_CASE("solve: too few points") {
  Rng rng(14);
  const Scene full = random_front_scene(rng, 6, 10.0);
  auto first = [&](int m) {
    Scene s;
    for (int i = 0; i < m; ++i) {
      s.add_point(full.p(i));
      s.set_d(i, full.d(i));
    }
    return s;
  };
  CHECK(solve_with(first(5), Method::kPerspective).status == Status::kTooFewPoints);
  CHECK(solve_with(first(5), Method::kPerspectiveIter).status == Status::kTooFewPoints);
  CHECK(solve_with(first(6), Method::kPerspective).success());
  for (Method method : {Method::kAuto, Method::kAffine, Method::kAffineIter}) {
    const std::string method_name = napose::to_string(method);
    CAPTURE(method_name);
    CHECK(solve_with(first(3), method).status == Status::kTooFewPoints);
    CHECK(solve_with(first(4), method).status != Status::kTooFewPoints);
  }
  CHECK(solve_with(first(2), Method::kLhm).status == Status::kTooFewPoints);
  CHECK(solve_with(first(3), Method::kLhm).status != Status::kTooFewPoints);
  // Points of zero weight do not count.
  Scene s = first(6);
  s.weights = {1.0, 1.0, 1.0, 1.0, 1.0, 0.0};
  const napose::PoseResult r = solve_with(s, Method::kPerspective);
  CHECK(r.status == Status::kTooFewPoints);
  CHECK_FALSE(r.success());
  CHECK(r.method == Method::kPerspective);
}

TEST_CASE("solve: degenerate geometry fails for every method") {
  Rng rng(15);
  Scene identical = random_front_scene(rng, 10, 10.0);
  for (int i = 0; i < identical.n(); ++i) {
    identical.object[3 * static_cast<size_t>(i)] = 0.5;
    identical.object[3 * static_cast<size_t>(i) + 1] = -0.25;
    identical.object[3 * static_cast<size_t>(i) + 2] = 2.0;
  }
  Scene collinear = random_front_scene(rng, 10, 10.0);
  const Eigen::Vector3d a(0.2, 1.0, -0.5), dir(0.48, -0.6, 0.64);
  for (int i = 0; i < collinear.n(); ++i) {
    const Eigen::Vector3d p = a + gauss(rng) * dir;
    for (int j = 0; j < 3; ++j) collinear.object[3 * static_cast<size_t>(i) + j] = p(j);
  }
  collinear.project_perspective();
  Scene one_ray = random_front_scene(rng, 10, 10.0);
  for (int i = 0; i < one_ray.n(); ++i) one_ray.set_d(i, {0.1, 0.2});

  for (Method method : kAllMethods) {
    const std::string method_name = napose::to_string(method);
    CAPTURE(method_name);
    for (const Scene* s : {&identical, &collinear, &one_ray}) {
      const std::string geometry = s == &identical   ? "identical"
                                   : s == &collinear ? "collinear"
                                                     : "one sight ray";
      CAPTURE(geometry);
      const napose::PoseResult r = solve_with(*s, method);
      CHECK_FALSE(r.success());
      CHECK(r.status == Status::kDegenerate);
      CHECK(r.method == method);
    }
  }
}

namespace {

// A noise-free planar target: n Gaussian points on a random plane through a Gaussian origin, every
// point at least a quarter of the depth in front of the camera.
Scene planar_scene(Rng& rng, int n, double depth) {
  for (;;) {
    Scene s;
    s.R = random_rotation(rng);
    s.t = Eigen::Vector3d(uniform(rng, -0.3, 0.3) * depth, uniform(rng, -0.3, 0.3) * depth, depth);
    const Eigen::Vector3d e1 = gauss3(rng).normalized();
    Eigen::Vector3d e2 = gauss3(rng);
    e2 = (e2 - e2.dot(e1) * e1).normalized();
    const Eigen::Vector3d origin = gauss3(rng);
    for (int i = 0; i < n; ++i) s.add_point(origin + gauss(rng) * e1 + gauss(rng) * e2);
    if (s.min_depth() < 0.25 * depth) continue;
    s.project_perspective();
    return s;
  }
}

// As theorem5_tolerance, with the 6x6 Omega' of the planar variant (solvers/planar.hpp).
double planar_theorem5_tolerance(const Scene& s) {
  const napose::Moments m = napose::accumulate_moments(s.view());
  napose::PerspectiveSystem sys;
  REQUIRE(napose::build_perspective_system(m, &sys));
  const napose::PlanarSystem planar = napose::build_planar_system(m, sys);
  const Eigen::SelfAdjointEigenSolver<napose::Matrix6d> eig(planar.omega, Eigen::EigenvaluesOnly);
  const double gap = eig.eigenvalues()(1) / eig.eigenvalues()(5);
  return std::max(1e-8, 1e-15 / gap);
}

// The affine cost (3), f = 1.
double affine_cost(const Scene& s, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  const napose::Correspondences c = s.view();
  double J = 0.0;
  for (int i = 0; i < s.n(); ++i)
    J += c.w(i) * ((R * s.p(i) + t).head<2>() / t.z() - c.d(i)).squaredNorm();
  return J;
}

}  // namespace

TEST_CASE(
    "solve: planar targets, noise-free, are exact with the perspective and iterating methods") {
  Rng rng(17);
  for (Method method :
       {Method::kPerspective, Method::kAffineIter, Method::kPerspectiveIter, Method::kAuto}) {
    const std::string method_name = napose::to_string(method);
    CAPTURE(method_name);
    for (double depth : {3.0, 10.0, 100.0}) {
      for (int k = 0; k < 12; ++k) {
        CAPTURE(depth);
        CAPTURE(k);
        Scene s = planar_scene(rng, k == 0 ? 4 : uniform_int(rng, 4, 300), depth);
        if (k % 2) s.random_weights(rng);
        const napose::PoseResult r = solve_with(s, method);
        check_exact(r, s, method == Method::kPerspective ? planar_theorem5_tolerance(s) : 1e-8);
        if (method == Method::kPerspective) CHECK(r.num_alternatives == 0);
        if (r.num_alternatives == 1) {
          // The mirror pose of a noise-free target fits worse: no ambiguity.
          CHECK(r.alternatives[0].cost > r.cost);
          CHECK_FALSE(r.ambiguous);
        }
      }
    }
  }
}

TEST_CASE("solve: planar Theorem 4 on affine-camera data returns one of its two exact poses") {
  Rng rng(18);
  for (int k = 0; k < 20; ++k) {
    CAPTURE(k);
    Scene s = planar_scene(rng, uniform_int(rng, 4, 100), 50.0);
    s.project_affine();
    if (k % 2) s.random_weights(rng);
    const napose::PoseResult r = solve_with(s, Method::kAffine);
    CHECK(r.success());
    // A plane seen by an affine camera has two poses that reproduce the image exactly.
    double scale = 0.0;
    for (int i = 0; i < s.n(); ++i) scale += s.view().w(i) * s.d(i).squaredNorm();
    CHECK(affine_cost(s, r.R, r.t) <= 1e-20 * scale);
    CHECK(std::abs(r.t.z() - s.t.z()) <= 1e-9 * s.t.z());
  }
}

TEST_CASE("solve: planar targets report the mirror pose as an alternative that costs no less") {
  Rng rng(19);
  for (Method method : {Method::kAffineIter, Method::kPerspectiveIter, Method::kAuto}) {
    const std::string method_name = napose::to_string(method);
    CAPTURE(method_name);
    int with_alternative = 0;
    for (int k = 0; k < 30; ++k) {
      CAPTURE(k);
      Scene s = planar_scene(rng, uniform_int(rng, 4, 60), k % 2 ? 20.0 : 200.0);
      s.add_image_noise(rng, 2e-3);
      const napose::PoseResult r = solve_with(s, method);
      REQUIRE(r.num_alternatives <= 1);
      if (r.num_alternatives == 0) continue;
      ++with_alternative;
      const napose::AlternativePose& alt = r.alternatives[0];
      CHECK(rotation_error(alt.R, r.R) > 1e-6);
      CHECK(alt.cost == doctest::Approx(cost_j(s, alt.R, alt.t)).epsilon(1e-9));
      CHECK(stationarity_ratio(s, alt.R, alt.t) < 1e-6);
      if (alt.in_front && r.success()) CHECK(alt.cost >= r.cost);
      const double ratio =
          1.0 + 6.0 / (2.0 * s.n() - 6.0);  // the likelihood-ratio rule of pose.hpp
      CHECK(r.ambiguous == (alt.in_front && alt.cost < ratio * r.cost));
    }
    CHECK(with_alternative >= 10);
  }
}

TEST_CASE(
    "solve: affine+iter on a distant noise-free plane returns the exact pose, not its mirror") {
  // Found by the random planar tests: refined from the planar Theorem 4 start, Theorem 6 ends in
  // the mirror minimum (J = 3.5e-8) while the alternative it reports is the exact pose (J ~ 1e-25).
  Scene s;
  s.R = exp_so3({0.423741482528186, 0.18164870678513198, -0.58874996576871719});
  s.t = Eigen::Vector3d(52.197371212087504, -237.06867204390991, 1000.0);
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(0.0, 0.5, 0.0), Eigen::Vector3d(0.0, 1.0, 0.0),
        Eigen::Vector3d(1.0, 0.75, 0.0), Eigen::Vector3d(-2.5, -0.5, 0.0)})
    s.add_point(p);
  s.project_perspective();
  const napose::PoseResult r = solve_with(s, Method::kAffineIter);
  CHECK(r.success());
  CHECK(rotation_error(r.R, s.R) < 1e-8);
  CHECK(relative_error(r.t, s.t) < 1e-8);
  if (r.num_alternatives == 1 && r.alternatives[0].in_front)
    CHECK(r.alternatives[0].cost >= r.cost);
}

TEST_CASE("solve: LHM is not run on planar targets") {
  Rng rng(20);
  const Scene s = planar_scene(rng, 20, 8.0);
  const napose::PoseResult r = solve_with(s, Method::kLhm);
  CHECK(r.status == Status::kPlanarUnsupported);
  CHECK_FALSE(r.success());
}

}  // namespace napose_test::test_solve
