// Tests of the camera models (napose/camera.hpp): construction and its checks, the valid range,
// project() / unproject() round trips, the analytic Jacobian against central differences, the
// unprojection statuses, and that nothing allocates.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cameras.hpp"
#include "napose/camera.hpp"
#include "scene.hpp"

namespace napose_test::test_camera {

using napose::Camera;
using napose::UnprojectStatus;
using Model = Camera::Model;

namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix<double, 2, 3> numeric_jacobian(const Camera& c, const Eigen::Vector3d& X) {
  Eigen::Matrix<double, 2, 3> J;
  for (int j = 0; j < 3; ++j) {
    const double h = 1e-6 * std::fmax(1.0, X.norm());
    Eigen::Vector3d plus = X, minus = X;
    plus(j) += h;
    minus(j) -= h;
    J.col(j) = (napose::project(c, plus) - napose::project(c, minus)) / (2.0 * h);
  }
  return J;
}

// A random point in the camera's valid range, at a random depth.
Eigen::Vector3d random_point(Rng& rng, const Camera& c) {
  for (;;) {
    const double angle = uniform(rng, 0.0, 0.98 * std::fmin(napose::max_angle(c), 1.5));
    const double phi = uniform(rng, -kPi, kPi);
    const Eigen::Vector3d direction(std::sin(angle) * std::cos(phi),
                                    std::sin(angle) * std::sin(phi), std::cos(angle));
    const Eigen::Vector3d X = uniform(rng, 0.2, 20.0) * direction;
    if (napose::in_valid_range(c, X)) return X;
  }
}

}  // namespace

TEST_CASE("make_camera checks the parameters and names the argument") {
  Camera c;
  const double k5[5] = {0.1, 0.01, 0.0, 0.0, 0.001};
  const auto error_of = [&](Model model, double fx, double fy, const double* k, int n) {
    return napose::make_camera(model, fx, fy, 320.0, 240.0, 0.0, k, n, &c);
  };
  CHECK_FALSE(error_of(Model::kRadialTangential, 500, 500, k5, 5).has_value());
  CHECK_FALSE(error_of(Model::kRadialTangential, 500, 500, k5, 4).has_value());
  CHECK_FALSE(error_of(Model::kFisheye, 500, 500, k5, 4).has_value());
  CHECK_FALSE(error_of(Model::kPinhole, 500, 500, nullptr, 0).has_value());

  const auto check = [](const std::optional<napose::InputError>& e, const char* argument,
                        const char* words, int index) {
    REQUIRE(e.has_value());
    CHECK(std::string(e->argument) == argument);
    CHECK(std::string(e->problem).find(words) != std::string::npos);
    CHECK(e->index == index);
  };
  for (int n : {0, 1, 3, 6, 7, 9, 12, 14})
    check(error_of(Model::kRadialTangential, 500, 500, k5, n), "dist", "4, 5 or 8", -1);
  for (int n : {0, 3, 5, 8}) check(error_of(Model::kFisheye, 500, 500, k5, n), "dist", "4", -1);
  check(error_of(Model::kPinhole, 500, 500, k5, 4), "dist", "no distortion", -1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double bad[4] = {0.1, 0.0, nan, 0.0};
  check(error_of(Model::kRadialTangential, 500, 500, bad, 4), "dist", "NaN", 2);
  check(error_of(Model::kFisheye, 500, 500, bad, 4), "dist", "NaN", 2);
  check(error_of(Model::kPinhole, 0.0, 500, nullptr, 0), "fx", "> 0", -1);
  check(error_of(Model::kPinhole, 500, -2.0, nullptr, 0), "fy", "> 0", -1);
  check(error_of(Model::kPinhole, nan, 500, nullptr, 0), "fx", "NaN", -1);
  check(napose::make_camera(Model::kPinhole, 500, 500, 320, nan, 0, nullptr, 0, &c), "cy", "NaN",
        -1);
  check(napose::make_camera(Model::kPinhole, 500, 500, 320, 240, HUGE_VAL, nullptr, 0, &c), "skew",
        "NaN", -1);

  Eigen::Matrix3d K;
  K << 500, 2, 320, 0, 510, 240, 0, 0, 1;
  REQUIRE_FALSE(napose::make_camera(Model::kFisheye, K, k5, 4, &c).has_value());
  CHECK(c.skew == 2.0);
  CHECK(c.K() == K);
  K(1, 0) = 1.0;
  check(napose::make_camera(Model::kFisheye, K, k5, 4, &c), "K", "upper triangular", -1);
}

TEST_CASE("the valid range ends where the distortion stops increasing") {
  SUBCASE("radial: r (1 + k1 r^2) folds at r^2 = 1 / (3 |k1|)") {
    const Camera c = make(Model::kRadialTangential, 1, 1, 0, 0, 0, {-0.4, 0, 0, 0});
    CHECK(c.max_r2 == doctest::Approx(1.0 / 1.2).epsilon(1e-14));
  }
  SUBCASE("rational: the denominator 1 - 0.5 r^2 vanishes at r^2 = 2") {
    const Camera c = make(Model::kRadialTangential, 1, 1, 0, 0, 0, {0, 0, 0, 0, 0, -0.5, 0, 0});
    CHECK(c.max_r2 == doctest::Approx(2.0).epsilon(1e-14));
  }
  SUBCASE("pincushion never folds") {
    const Camera c = make(Model::kRadialTangential, 1, 1, 0, 0, 0, {0.2, 0.05, 0.001, 0, 0.01});
    CHECK(std::isinf(c.max_r2));
  }
  SUBCASE("fisheye: d theta_d / d theta = 1 + 5 k2 theta^4 vanishes at (1 / (5 |k2|))^(1/4)") {
    const Camera c = make(Model::kFisheye, 1, 1, 0, 0, 0, {0, -0.01, 0, 0});
    CHECK(c.max_theta == doctest::Approx(std::pow(20.0, 0.25)).epsilon(1e-14));
    CHECK(c.max_theta_d == doctest::Approx(c.max_theta * (1 - 0.01 * std::pow(c.max_theta, 4))));
  }
  SUBCASE("fisheye: monotonic up to pi") {
    const Camera c = make(Model::kFisheye, 1, 1, 0, 0, 0, {0.01, 0, 0, 0});
    CHECK(c.max_theta == kPi);
  }
  SUBCASE("the real roots of a polynomial in an interval") {
    // -(x - 0.5)(x - 1)(x - 2)(x - 3)(x - 4), given with a zero x^6 coefficient.
    const double p[7] = {12.0, -49.0, 67.5, -40.0, 10.5, -1.0, 0.0};
    double roots[napose::detail::kMaxPolynomialDegree];
    REQUIRE(napose::detail::real_roots(p, 6, -10.0, 3.5, roots) == 4);
    const double expected[4] = {0.5, 1.0, 2.0, 3.0};
    for (int i = 0; i < 4; ++i) CHECK(roots[i] == doctest::Approx(expected[i]).epsilon(1e-13));
    const double first = napose::detail::first_positive_root(p, 6, 1e300);
    CHECK(first == doctest::Approx(0.5).epsilon(1e-13));
    const double no_real_root[3] = {1.0, 0.0, 1.0};  // x^2 + 1
    CHECK(std::isinf(napose::detail::first_positive_root(no_real_root, 2, 1e300)));
  }
}

TEST_CASE("radtan: the valid disc ends where the tangential terms fold the plane") {
  // Radially monotonic (r g(r) flattens near r = 2.2), so the tangential terms fold it first.
  const Camera c = make(Model::kRadialTangential, 1756.9, 852.3, 161.4, 37.8, -1.9,
                        {-0.418067, 0.0970164, -0.00416148, -0.00213751, 0.0189047, -0.176133,
                         -0.0745126, 0.0517871});
  REQUIRE(std::isfinite(c.max_r2));
  const auto min_det_sampled = [&](double r2) {
    double smallest = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 3600; ++i) {
      const double phi = 2.0 * kPi * i / 3600.0;
      Eigen::Matrix2d J;
      const Eigen::Vector2d x = std::sqrt(r2) * Eigen::Vector2d(std::cos(phi), std::sin(phi));
      napose::detail::radtan_distort(c, x, &J);
      smallest = std::fmin(smallest, napose::detail::determinant(J));
      CHECK(J(0, 1) == J(1, 0));
    }
    return smallest;
  };
  // The closed-form minimum over the circle is the sampled one.
  for (double r2 : {0.01, 0.5, 1.0, 2.0, 0.999 * c.max_r2, 1.001 * c.max_r2, 6.0, 9.0}) {
    CAPTURE(r2);
    const double closed_form = napose::detail::min_jacobian_determinant(c, r2);
    const double sampled = min_det_sampled(r2);
    CHECK(sampled >= closed_form - 1e-12);
    CHECK(sampled - closed_form <= 1e-5 * std::fmax(1.0, std::fabs(closed_form)));
  }
  CHECK(min_det_sampled(0.999 * c.max_r2) > 0.0);
  CHECK(min_det_sampled(1.001 * c.max_r2) < 0.0);
  // Points just inside the disc come back; just outside they are refused.
  for (int i = 0; i < 360; ++i) {
    const double phi = 2.0 * kPi * i / 360.0;
    const Eigen::Vector3d X =
        Eigen::Vector3d(std::cos(phi), std::sin(phi), 0.0) * std::sqrt(0.9999 * c.max_r2) +
        Eigen::Vector3d::UnitZ();
    REQUIRE(napose::in_valid_range(c, X));
    Eigen::Vector3d bearing;
    REQUIRE(napose::unproject(c, napose::project(c, X), &bearing) == UnprojectStatus::kOk);
    CHECK((bearing - X.normalized()).norm() < 1e-7);
    CHECK_FALSE(napose::in_valid_range(c, Eigen::Vector3d(X(0) * 1.001, X(1) * 1.001, 1.0)));
  }
}

TEST_CASE("random cameras: every point in the valid range comes back from its pixel") {
  Rng rng(64);
  for (int trial = 0; trial < 300; ++trial) {
    const int kind = trial % 4;
    Camera c;
    std::vector<double> k;
    if (kind == 3) {
      k = {uniform(rng, -0.05, 0.1), uniform(rng, -0.03, 0.03), uniform(rng, -0.005, 0.005),
           uniform(rng, -0.001, 0.001)};
    } else {
      k = {uniform(rng, -0.5, 0.5), uniform(rng, -0.3, 0.3), uniform(rng, -0.005, 0.005),
           uniform(rng, -0.005, 0.005)};
      if (kind >= 1) k.push_back(uniform(rng, -0.1, 0.1));
      if (kind == 2)
        for (double bound : {0.5, 0.3, 0.1}) k.push_back(uniform(rng, -bound, bound));
    }
    c = make(kind == 3 ? Model::kFisheye : Model::kRadialTangential, uniform(rng, 200, 2000),
             uniform(rng, 200, 2000), uniform(rng, 0, 1000), uniform(rng, 0, 1000),
             uniform(rng, -3, 3), k);
    const double limit = std::fmin(napose::max_angle(c), (kind == 3 ? 170.0 : 80.0) * kPi / 180.0);
    for (int i = 0; i < 100; ++i) {
      const double angle = limit * std::sqrt(uniform(rng, 0.0, 1.0));
      const double phi = uniform(rng, -kPi, kPi);
      const Eigen::Vector3d X(std::sin(angle) * std::cos(phi), std::sin(angle) * std::sin(phi),
                              std::cos(angle));
      if (!napose::in_valid_range(c, X)) continue;
      CAPTURE(trial);
      CAPTURE(X.transpose());
      const Eigen::Vector2d pixel = napose::project(c, X);
      Eigen::Vector3d bearing;
      REQUIRE(napose::unproject(c, pixel, &bearing) == UnprojectStatus::kOk);
      // Far outside any image (the distortion's gain is large there) the pixel of the bearing
      // is as exact as its rounding allows, not 1e-9 px; the bearing is checked everywhere.
      if ((pixel - Eigen::Vector2d(c.cx, c.cy)).norm() < 1e4)
        CHECK((napose::project(c, bearing) - pixel).norm() < 1e-9);
      CHECK((bearing - X).norm() < 1e-6);
    }
  }
}

TEST_CASE("project and unproject are inverse over the image") {
  for (const TestCamera& t : test_cameras()) {
    CAPTURE(t.name);
    const Camera& c = t.camera;
    double worst_px = 0.0;
    int out_of_range = 0;
    for (int i = 0; i <= 64; ++i) {
      for (int j = 0; j <= 48; ++j) {
        const Eigen::Vector2d pixel(t.width * i / 64.0, t.height * j / 48.0);
        Eigen::Vector3d bearing;
        const UnprojectStatus status = napose::unproject(c, pixel, &bearing);
        if (status != UnprojectStatus::kOk) {
          ++out_of_range;
          continue;
        }
        CHECK(bearing.norm() == doctest::Approx(1.0).epsilon(1e-15));
        CHECK(napose::in_valid_range(c, bearing));
        worst_px = std::fmax(worst_px, (napose::project(c, bearing) - pixel).norm());
      }
    }
    CHECK(out_of_range == 0);
    CHECK(worst_px < 1e-9);  // the residual is 1e-10 px up to the rounding of project()
  }
}

TEST_CASE("unproject recovers the bearing of a projected point") {
  Rng rng(61);
  for (const TestCamera& t : test_cameras()) {
    CAPTURE(t.name);
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d X = random_point(rng, t.camera);
      Eigen::Vector3d bearing;
      CAPTURE(X.transpose());
      REQUIRE(napose::unproject(t.camera, napose::project(t.camera, X), &bearing) ==
              UnprojectStatus::kOk);
      CHECK((bearing - X.normalized()).norm() < 1e-9);
    }
  }
}

TEST_CASE("fisheye: bearings beyond 90 degrees project and unproject") {
  const Camera c =
      make(Model::kFisheye, 330.0, 331.0, 642.5, 511.2, 0.0, {0.03, -0.008, 0.0012, -0.0001});
  for (double degrees : {89.0, 90.0, 95.0, 120.0, 150.0, 158.0}) {
    CAPTURE(degrees);
    const double theta = degrees * kPi / 180.0;
    const Eigen::Vector3d X(std::sin(theta) * 0.6, std::sin(theta) * -0.8, std::cos(theta));
    REQUIRE(napose::in_valid_range(c, X));
    const double theta_d = napose::detail::fisheye_theta_d(c, theta);
    const Eigen::Vector2d expected(642.5 + 330.0 * theta_d * 0.6, 511.2 - 331.0 * theta_d * 0.8);
    CHECK((napose::project(c, X) - expected).norm() < 1e-9);
    Eigen::Vector3d bearing;
    REQUIRE(napose::unproject(c, expected, &bearing) == UnprojectStatus::kOk);
    CHECK((bearing - X).norm() < 1e-9);
  }
  // Straight behind (theta = pi) is beyond the range, which ends before pi here.
  CHECK_FALSE(napose::in_valid_range(c, Eigen::Vector3d(0.0, 0.0, -1.0)));
}

TEST_CASE("project_with_jacobian matches central differences") {
  Rng rng(62);
  for (const TestCamera& t : test_cameras()) {
    CAPTURE(t.name);
    std::vector<Eigen::Vector3d> points;
    for (int i = 0; i < 300; ++i) points.push_back(random_point(rng, t.camera));
    // On and near the optical axis (the fisheye's series branch and its switch-over).
    for (double r : {0.0, 1e-9, 1e-4, 0.999e-3, 1.001e-3, 1e-2})
      points.push_back(Eigen::Vector3d(0.6 * r, -0.8 * r, 1.0));
    if (t.camera.model == Model::kFisheye) {
      for (double degrees : {90.0, 120.0, 150.0}) {
        const double theta = degrees * kPi / 180.0;
        points.push_back(
            2.0 * Eigen::Vector3d(std::sin(theta) * 0.28, std::sin(theta) * 0.96, std::cos(theta)));
      }
    }
    for (const Eigen::Vector3d& X : points) {
      CAPTURE(X.transpose());
      Eigen::Matrix<double, 2, 3> J;
      const Eigen::Vector2d pixel = napose::project_with_jacobian(t.camera, X, &J);
      CHECK((pixel - napose::project(t.camera, X)).norm() == 0.0);
      const Eigen::Matrix<double, 2, 3> numeric = numeric_jacobian(t.camera, X);
      CHECK((J - numeric).norm() <= 1e-6 * std::fmax(1.0, numeric.norm()));
    }
  }
}

TEST_CASE("unproject reports out of range and non-convergence, never a wrong bearing") {
  Eigen::Vector3d bearing;
  SUBCASE("fisheye beyond its largest theta_d") {
    const Camera c = make(Model::kFisheye, 300, 300, 640, 512, 0, {0, -0.01, 0, 0});
    const double r = 300.0 * c.max_theta_d;
    CHECK(napose::unproject(c, {640.0 + 0.999 * r, 512.0}, &bearing) == UnprojectStatus::kOk);
    CHECK(napose::unproject(c, {640.0 + 1.001 * r, 512.0}, &bearing) ==
          UnprojectStatus::kOutOfRange);
    CHECK(bearing.array().isNaN().all());
  }
  SUBCASE("radtan beyond the fold") {
    const Camera c = make(Model::kRadialTangential, 800, 800, 640, 480, 0, {-0.4, 0, 0, 0});
    const double r = std::sqrt(c.max_r2);
    const double rd_max = r * (1 - 0.4 * c.max_r2);
    CHECK(napose::unproject(c, {640.0 + 800.0 * 0.999 * rd_max, 480.0}, &bearing) ==
          UnprojectStatus::kOk);
    for (double factor : {1.001, 1.5, 10.0}) {
      CAPTURE(factor);
      CHECK(napose::unproject(c, {640.0 + 800.0 * factor * rd_max, 480.0 + 5.0}, &bearing) ==
            UnprojectStatus::kOutOfRange);
      CHECK(bearing.array().isNaN().all());
    }
  }
  SUBCASE("too few iterations") {
    const Camera c = make(Model::kRadialTangential, 1000, 1000, 641.3, 478.2, 0,
                          {-0.42, 0.18, 8e-4, -5e-4, -0.035});
    napose::UnprojectOptions options;
    options.max_iterations = 0;  // the radial start alone misses the tangential terms
    CHECK(napose::unproject(c, {0.0, 0.0}, &bearing, options) == UnprojectStatus::kNotConverged);
    CHECK(bearing.array().isNaN().all());
    options.max_iterations = 50;
    CHECK(napose::unproject(c, {0.0, 0.0}, &bearing, options) == UnprojectStatus::kOk);
  }
  SUBCASE("a non-finite pixel") {
    const Camera c = make(Model::kPinhole, 500, 500, 320, 240, 0, {});
    CHECK(napose::unproject(c, {std::nan(""), 0.0}, &bearing) == UnprojectStatus::kOutOfRange);
    CHECK(bearing.array().isNaN().all());
  }
  SUBCASE("a pixel whose bearing's pixel overflows") {
    // From the C++ fuzzer (tests/fuzz/regressions/fuzz_camera/overflowing-pixel): x = -DBL_MAX
    // unprojects to a bearing whose pixel rounds beyond it, to -inf.
    const double lowest = std::numeric_limits<double>::lowest();
    for (double f : {201836.63636815597, 1.0}) {
      const Camera c = make(Model::kPinhole, f, f, 0, 0, 0, {});
      CAPTURE(f);
      CHECK(napose::unproject(c, {lowest, 0.265106201171875}, &bearing) ==
            UnprojectStatus::kOverflow);
      CHECK(bearing.array().isNaN().all());
      CHECK(napose::unproject(c, {0.5 * lowest, 0.0}, &bearing) == UnprojectStatus::kOk);
      CHECK(napose::project(c, bearing).allFinite());
    }
  }
  SUBCASE("a pixel far beyond the range through a tiny fy and a skew") {
    // From the C++ fuzzer (tests/fuzz/regressions/fuzz_camera/skew-cancellation): with fy the
    // smallest normal double, the pixel's normalized y is 4.5e294, whose skew term cancelled in
    // the residual K2 (distorted - m): unproject() stopped at the edge of the valid range with
    // status ok, 581 px from the pixel. The residual is now measured on the pixel itself.
    const double tiny = std::numeric_limits<double>::min();
    const Camera c = make(Model::kRadialTangential, 327340694878.83862, tiny, tiny, 1e-12, -128,
                          {91.0, -0.56475830078125, -0.57257080078125, tiny, -0.56475830078125});
    CHECK(napose::unproject(c, {2.4475812443579217e-308, 1.1e-12}, &bearing) ==
          UnprojectStatus::kOutOfRange);
    CHECK(bearing.array().isNaN().all());
  }
  SUBCASE("a distortion so steep that det(J) overflows") {
    // From the C++ fuzzer (tests/fuzz/regressions/fuzz_camera/overflowing-jacobian-determinant):
    // k3 = 1.3e219; det(J) overflowed to inf, the Newton step became 0 and passed for converged,
    // with status ok 6e146 px from the pixel. The step now scales J first; the iteration (linear
    // on so steep a term) then runs out of steps, and says so.
    const Camera c =
        make(Model::kRadialTangential, 110, 110, 24, -8078.61328125, 0,
             {-0.2667236328125, 110, 1.9051513671875, 0.26666259765625, 1.2984926927785823e219});
    const Eigen::Vector2d pixel(-127976, -8071.35009765625);
    const UnprojectStatus status = napose::unproject(c, pixel, &bearing);
    if (status == UnprojectStatus::kOk) {
      CHECK((napose::project(c, bearing) - pixel).norm() < 1e-6);
    } else {
      CHECK(status == UnprojectStatus::kNotConverged);
      CHECK(bearing.array().isNaN().all());
    }
  }
}

TEST_CASE("validate_points and validate_pixels name the problem and the row") {
  const Camera radtan = make(Model::kRadialTangential, 800, 800, 640, 480, 0, {-0.4, 0, 0, 0});
  const Camera fisheye = make(Model::kFisheye, 300, 300, 640, 512, 0, {0, -0.01, 0, 0});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto problem = [](const Camera& c, const std::vector<double>& points) -> std::string {
    const auto e = napose::validate_points(c, points.data(), static_cast<int>(points.size() / 3));
    if (!e) return "";
    CHECK(std::string(e->argument) == "points_cam");
    return std::string(e->problem) + " @" + std::to_string(e->index);
  };
  CHECK(problem(radtan, {0.1, 0.2, 1.0, 0.0, 0.0, 2.0}).empty());
  CHECK(problem(radtan, {0.1, 0.2, 1.0, 0.0, 0.0, 0.0}) == "has zero length @1");
  CHECK(problem(radtan, {0.1, nan, 1.0}) == "contains NaN or Inf @0");
  CHECK(problem(radtan, {0.1, 0.2, 1.0, 0.1, 0.2, -1.0}) == "is behind the camera (z <= 0) @1");
  const std::string folded = problem(radtan, {0.1, 0.2, 1.0, 0.0, 0.0, 1.0, 2.0, 0.0, 1.0});
  CHECK(folded.find("radial-tangential model's valid range") != std::string::npos);
  CHECK(folded.find("@2") != std::string::npos);
  CHECK(problem(fisheye, {0.0, 1.0, -0.5}).empty());  // 117 degrees, inside the range (121)
  CHECK(problem(fisheye, {0.0, 0.1, -1.0}).find("fisheye model's valid range") !=
        std::string::npos);

  const double pixels[6] = {1.0, 2.0, 3.0, 4.0, HUGE_VAL, 0.0};
  CHECK_FALSE(napose::validate_pixels(pixels, 2).has_value());
  const auto e = napose::validate_pixels(pixels, 3);
  REQUIRE(e.has_value());
  CHECK(std::string(e->argument) == "pixels");
  CHECK(e->index == 2);
}

TEST_CASE("the camera functions allocate nothing") {
  Rng rng(63);
  const std::vector<TestCamera> cameras = test_cameras();
  std::vector<Eigen::Vector3d> points;
  for (const TestCamera& t : cameras) points.push_back(random_point(rng, t.camera));
  const double k[8] = {2.9, -0.45, 2e-4, -1e-4, -0.01, 3.3, 0.4, -0.07};
  Eigen::internal::set_is_malloc_allowed(false);
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const Camera& c = cameras[i].camera;
    Eigen::Matrix<double, 2, 3> J;
    Eigen::Vector3d bearing;
    const Eigen::Vector2d pixel = napose::project_with_jacobian(c, points[i], &J);
    CHECK(napose::unproject(c, pixel, &bearing) == UnprojectStatus::kOk);
    CHECK_FALSE(napose::validate_points(c, points[i].data(), 1).has_value());
  }
  Camera c;
  CHECK_FALSE(napose::make_camera(Model::kRadialTangential, 1, 1, 0, 0, 0, k, 8, &c).has_value());
  Eigen::internal::set_is_malloc_allowed(true);
}

}  // namespace napose_test::test_camera
