// Tests of the input checks: validate() and validate_intrinsics().
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "napose/camera.hpp"
#include "napose/pose.hpp"
#include "napose/validate.hpp"
#include "scene.hpp"

namespace napose_test::test_validate {

TEST_CASE("validate accepts good input and names the argument, the problem and the row") {
  Rng rng(31);
  Scene s = random_front_scene(rng, 8, 10.0);
  CHECK_FALSE(napose::validate(s.view()).has_value());
  s.random_weights(rng);
  CHECK_FALSE(napose::validate(s.view()).has_value());
  s.weights[2] = 0.0;  // a zero weight is allowed
  CHECK_FALSE(napose::validate(s.view()).has_value());

  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();

  SUBCASE("NaN in the object points") {
    s.object[3 * 5 + 1] = nan;
    const auto e = napose::validate(s.view());
    REQUIRE(e.has_value());
    CHECK(std::string(e->argument) == "object_points");
    CHECK(e->index == 5);
    CHECK(std::string(e->problem).find("NaN") != std::string::npos);
  }
  SUBCASE("Inf in the image points") {
    s.image[2 * 3] = -inf;
    const auto e = napose::validate(s.view());
    REQUIRE(e.has_value());
    CHECK(std::string(e->argument) == "image_points");
    CHECK(e->index == 3);
  }
  SUBCASE("NaN weight") {
    s.weights[6] = nan;
    const auto e = napose::validate(s.view());
    REQUIRE(e.has_value());
    CHECK(std::string(e->argument) == "weights");
    CHECK(e->index == 6);
  }
  SUBCASE("negative weight") {
    s.weights[4] = -1e-3;
    const auto e = napose::validate(s.view());
    REQUIRE(e.has_value());
    CHECK(std::string(e->argument) == "weights");
    CHECK(e->index == 4);
  }
  SUBCASE("all weights zero") {
    s.weights.assign(8, 0.0);
    const auto e = napose::validate(s.view());
    REQUIRE(e.has_value());
    CHECK(std::string(e->argument) == "weights");
    CHECK(e->index == -1);
  }
}

TEST_CASE("validate_intrinsics catches a singular or malformed K") {
  Eigen::Matrix3d K;
  K << 800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0;
  CHECK_FALSE(napose::validate_intrinsics(K).has_value());
  const auto rejected = [](const Eigen::Matrix3d& bad) {
    const auto e = napose::validate_intrinsics(bad);
    return e.has_value() && std::string(e->argument) == "K";
  };
  Eigen::Matrix3d bad = K;
  bad(0, 0) = 0.0;  // singular
  CHECK(rejected(bad));
  bad = K;
  bad(1, 1) = 0.0;  // singular
  CHECK(rejected(bad));
  bad = Eigen::Matrix3d::Zero();
  bad(2, 2) = 1.0;  // singular
  CHECK(rejected(bad));
  bad = K;
  bad(1, 1) = -800.0;
  CHECK(rejected(bad));
  bad = K;
  bad(1, 0) = 1.0;  // not upper triangular
  CHECK(rejected(bad));
  bad = K;
  bad(2, 2) = 2.0;  // last row not [0, 0, 1]
  CHECK(rejected(bad));
  bad = K;
  bad(2, 0) = 0.5;
  CHECK(rejected(bad));
  bad = K;
  bad(0, 2) = std::numeric_limits<double>::quiet_NaN();
  CHECK(rejected(bad));
}

TEST_CASE("options check themselves and name the option") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  napose::SolveOptions solve;
  CHECK_FALSE(solve.check());
  solve.tol = 0.0;  // <= 0: the method's default
  CHECK_FALSE(solve.check());
  solve.tol = nan;
  CHECK(std::string(solve.check()->argument) == "tol");
  solve = {};
  solve.max_iterations = 0;
  CHECK(std::string(solve.check()->argument) == "max_iterations");
  solve = {};
  solve.method = static_cast<napose::Method>(17);
  CHECK(std::string(solve.check()->argument) == "method");

  napose::UnprojectOptions unproject;
  CHECK_FALSE(unproject.check());
  unproject.tol_px = -1.0;
  CHECK(std::string(unproject.check()->argument) == "tol_px");
  unproject = {};
  unproject.max_iterations = 0;
  CHECK(std::string(unproject.check()->argument) == "max_iterations");
}

}  // namespace napose_test::test_validate
