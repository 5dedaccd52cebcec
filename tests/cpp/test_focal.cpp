// Tests of the refinement with the focal length free (refine_focal.hpp) and of solve_focal()
// (solve_focal.hpp): the analytic Jacobian against central differences, exactness on noise-free
// data for f from 200 to 5000 px (general and tilted planar objects, with and without k1), the
// cost with 1 px of noise against that of the refinement started from the truth, the covariance
// of the focal length against its spread, the statuses (a frontal planar object, collinear
// points, too few points), the checks of FocalModel, and no heap allocation.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "heap_counter.hpp"
#include "napose/camera.hpp"
#include "napose/refine_focal.hpp"
#include "napose/so3.hpp"
#include "napose/solve_focal.hpp"
#include "scene.hpp"

namespace napose_test::test_focal {

using napose::FocalModel;
using napose::FocalRefineResult;
using napose::Status;

namespace {

enum class Shape { kGeneral, kTilted, kFrontal };

// n points seen by a 1000 x 1000 px camera of focal length f (principal point (480, 520)) and
// radial coefficient k1 (f / 1000)^2 (so that its pixels are as far from the pinhole's at every f):
// in a camera-frame box filling most of the image at depth 4..8 (general), or on a plane through
// (0, 0, 6) tilted by 40 degrees (tilted) or facing the camera (frontal); then a random pose. The
// pixels are noise-free.
struct FocalScene {
  Scene s;  // s.image holds pixels
  FocalModel model;
  napose::Correspondences view() const { return s.view(); }
};

FocalScene make_focal_scene(Rng& rng, double f, Shape shape, int n, double k1 = 0.0) {
  FocalScene scene;
  scene.model.principal_point = Eigen::Vector2d(480.0, 520.0);
  scene.model.focal_px = f;
  scene.model.k1 = k1 * (f / 1000.0) * (f / 1000.0);
  napose::Camera camera;
  REQUIRE(scene.model.camera(&camera));
  scene.s.R = random_rotation(rng);
  scene.s.t = gauss3(rng);
  const double half = 400.0 / f;  // tan of the half field of view used
  const Eigen::Matrix3d tilt = napose::rotation_from_vector(Eigen::Vector3d(0.7, 0.0, 0.0));
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d X;
    if (shape == Shape::kGeneral) {
      const double z = uniform(rng, 4.0, 8.0);
      X << uniform(rng, -half, half) * z, uniform(rng, -half, half) * z, z;
    } else {
      // On the plane: a point of the (tilted) plane whose sight ray is in the field of view.
      const Eigen::Matrix3d B = shape == Shape::kTilted ? tilt : Eigen::Matrix3d::Identity();
      // (Within 31 degrees of the axis, so that the tilted plane's horizon stays out of view.)
      const double h = std::min(half, 0.6);
      const Eigen::Vector3d ray(uniform(rng, -h, h), uniform(rng, -h, h), 1.0);
      const Eigen::Vector3d normal = B.col(2), centre(0.0, 0.0, 6.0);
      X = ray * (normal.dot(centre) / normal.dot(ray));
    }
    REQUIRE(napose::in_valid_range(camera, X));
    scene.s.add_point(scene.s.R.transpose() * (X - scene.s.t));
    scene.s.set_d(i, napose::project(camera, X));
  }
  return scene;
}

double relative(double a, double b) { return std::abs(a - b) / std::abs(b); }

constexpr double kFocals[] = {200.0, 500.0, 1000.0, 2000.0, 5000.0};

}  // namespace

TEST_CASE("focal: the analytic Jacobian matches central differences") {
  Rng rng(1);
  for (const bool radial : {false, true}) {
    const FocalScene scene = make_focal_scene(rng, 800.0, Shape::kGeneral, 12, -0.05);
    const napose::Correspondences c = scene.view();
    const napose::detail::FocalParameterization<true> param{
        c, napose::detail::centroid_chart(c, scene.s.R, scene.s.t)};
    napose::detail::FocalState s;
    s.pose = param.chart.at(scene.s.R, scene.s.t);
    s.model = scene.model;
    s.model.refine_radial = radial;
    REQUIRE(s.model.camera(&s.camera));
    for (int i = 0; i < c.n; ++i) {
      Eigen::Vector2d r;
      Eigen::Matrix<double, 2, 8> J;
      REQUIRE(param.residual(i, s, &r, &J));
      for (int k = 0; k < 8; ++k) {
        Eigen::Matrix<double, 8, 1> y = Eigen::Matrix<double, 8, 1>::Zero();
        const double h = k == 7 ? 1e-7 : 1e-6;
        y(k) = h;
        napose::detail::FocalState plus, minus;
        REQUIRE(param.plus(s, y, &plus));
        REQUIRE(param.plus(s, -y, &minus));
        Eigen::Vector2d r_plus, r_minus;
        Eigen::Matrix<double, 2, 8> unused;
        REQUIRE(param.residual(i, plus, &r_plus, &unused));
        REQUIRE(param.residual(i, minus, &r_minus, &unused));
        const Eigen::Vector2d numeric = (r_plus - r_minus) / (2.0 * h);
        CAPTURE(i);
        CAPTURE(k);
        CHECK((numeric - J.col(k)).norm() <= 1e-5 * (1.0 + J.col(k).norm()));
      }
    }
  }
}

TEST_CASE("focal: noise-free data, exact from a perturbed start and from solve_focal") {
  Rng rng(2);
  for (const double f : kFocals) {
    for (const Shape shape : {Shape::kGeneral, Shape::kTilted}) {
      for (const bool radial : {false, true}) {
        const double k1 = radial ? -0.08 : 0.0;  // times (f / 1000)^2 in the scene
        const FocalScene scene = make_focal_scene(rng, f, shape, 20, k1);
        CAPTURE(f);
        CAPTURE(static_cast<int>(shape));
        CAPTURE(radial);
        FocalModel start = scene.model;
        start.focal_px = f * 1.1;
        start.k1 = 0.0;
        start.refine_radial = radial;
        const Eigen::Matrix3d R0 =
            napose::rotation_from_vector(Eigen::Vector3d(0.01, -0.02, 0.01)) * scene.s.R;
        const FocalRefineResult r =
            napose::refine_focal(scene.view(), R0, scene.s.t, start, napose::RefineOptions{});
        REQUIRE(r.success());
        CHECK(relative(r.focal_px, f) < 1e-9);
        CHECK(rotation_error(r.R, scene.s.R) < 1e-9);
        CHECK(std::abs(r.k1 - scene.model.k1) < 1e-8);
        const FocalRefineResult solved =
            napose::solve_focal(scene.view(), scene.model.principal_point, radial);
        REQUIRE(solved.success());
        CHECK(relative(solved.focal_px, f) < 1e-9);
        CHECK(rotation_error(solved.R, scene.s.R) < 1e-9);
        CHECK(relative_error(solved.t, scene.s.t) < 1e-8);
        CHECK(std::abs(solved.k1 - scene.model.k1) < 1e-8);
        CHECK(solved.reprojection_rms < 1e-6);
        CHECK(solved.camera.fx == solved.focal_px);
      }
    }
  }
}

TEST_CASE("focal: with 1 px noise, solve_focal's cost is that of the refinement from the truth") {
  Rng rng(3);
  for (const double f : kFocals) {
    for (const Shape shape : {Shape::kGeneral, Shape::kTilted}) {
      for (const bool radial : {false, true}) {
        FocalScene scene = make_focal_scene(rng, f, shape, 30, radial ? 0.05 : 0.0);
        scene.s.add_image_noise(rng, 1.0);
        FocalModel truth = scene.model;
        truth.refine_radial = radial;
        const FocalRefineResult from_truth =
            napose::refine_focal(scene.view(), scene.s.R, scene.s.t, truth);
        const FocalRefineResult solved =
            napose::solve_focal(scene.view(), scene.model.principal_point, radial);
        CAPTURE(f);
        CAPTURE(static_cast<int>(shape));
        CAPTURE(radial);
        REQUIRE(from_truth.success());
        REQUIRE(solved.success());
        CHECK(solved.cost <= from_truth.cost * (1.0 + 1e-9));
        CHECK(solved.dof == 60 - (radial ? 8 : 7));
      }
    }
  }
}

TEST_CASE("focal: the focal length's standard deviation matches its spread over noise") {
  Rng rng(4);
  const FocalScene clean = make_focal_scene(rng, 1000.0, Shape::kGeneral, 40);
  FocalModel truth = clean.model;
  double sum_sq = 0.0, sum_var = 0.0;
  const int trials = 200;
  for (int k = 0; k < trials; ++k) {
    FocalScene scene = clean;
    scene.s.add_image_noise(rng, 1.0);
    napose::RefineOptions options;
    options.sigma = 1.0;
    const FocalRefineResult r =
        napose::refine_focal(scene.view(), clean.s.R, clean.s.t, truth, options);
    REQUIRE(r.success());
    sum_sq += (r.focal_px - 1000.0) * (r.focal_px - 1000.0);
    sum_var += r.covariance(6, 6);
    CHECK(r.covariance.row(7).isZero(0.0));
  }
  // The spread of the estimates against the mean predicted variance: within 25 % (200 trials).
  const double ratio = sum_sq / sum_var;
  CAPTURE(ratio);
  CHECK(ratio > 0.75);
  CHECK(ratio < 1.25);
}

TEST_CASE("focal: statuses (frontal plane, collinear points, too few points)") {
  Rng rng(5);
  for (const double f : {300.0, 3000.0}) {
    const FocalScene frontal = make_focal_scene(rng, f, Shape::kFrontal, 20);
    FocalModel start = frontal.model;
    start.focal_px = f * 1.2;
    CHECK(napose::refine_focal(frontal.view(), frontal.s.R, frontal.s.t, start).status ==
          Status::kDegenerate);
    CHECK(napose::solve_focal(frontal.view(), frontal.model.principal_point, false).status ==
          Status::kDegenerate);
    CHECK(napose::solve_focal(frontal.view(), frontal.model.principal_point, true).status ==
          Status::kDegenerate);
  }
  FocalScene collinear = make_focal_scene(rng, 800.0, Shape::kGeneral, 10);
  for (int i = 0; i < collinear.s.n(); ++i) {
    const Eigen::Vector3d p = Eigen::Vector3d(1.0, 2.0, 3.0) * (0.3 * i - 1.0);
    const Eigen::Vector3d X = collinear.s.R * p + collinear.s.t + Eigen::Vector3d(0.0, 0.0, 10.0);
    for (int k = 0; k < 3; ++k) collinear.s.object[3 * i + k] = p(k);
    napose::Camera camera;
    REQUIRE(collinear.model.camera(&camera));
    collinear.s.set_d(i, napose::project(camera, X));
  }
  const Eigen::Vector3d t_far = collinear.s.t + Eigen::Vector3d(0.0, 0.0, 10.0);
  CHECK(napose::refine_focal(collinear.view(), collinear.s.R, t_far, collinear.model).status ==
        Status::kDegenerate);
  CHECK(napose::solve_focal(collinear.view(), collinear.model.principal_point, false).status ==
        Status::kDegenerate);

  FocalScene few = make_focal_scene(rng, 800.0, Shape::kGeneral, 4);
  FocalModel radial = few.model;
  radial.refine_radial = true;
  CHECK(napose::refine_focal(few.view(), few.s.R, few.s.t, few.model).success());
  CHECK(napose::refine_focal(few.view(), few.s.R, few.s.t, radial).status == Status::kTooFewPoints);
  CHECK(napose::solve_focal(few.view(), few.model.principal_point, true).status ==
        Status::kTooFewPoints);
  few.s.weights = {1.0, 1.0, 0.0, 1.0};
  CHECK(napose::refine_focal(few.view(), few.s.R, few.s.t, few.model).status ==
        Status::kTooFewPoints);
  CHECK(napose::solve_focal(few.view(), few.model.principal_point, false).status ==
        Status::kTooFewPoints);

  // A start with a point behind the camera.
  const FocalScene scene = make_focal_scene(rng, 800.0, Shape::kGeneral, 10);
  CHECK(napose::refine_focal(scene.view(), scene.s.R, scene.s.t - Eigen::Vector3d(0, 0, 20),
                             scene.model)
            .status == Status::kBehindCamera);
}

TEST_CASE("focal: FocalModel::check() names the argument") {
  const auto argument = [](const FocalModel& m) {
    const auto error = m.check();
    return error ? std::string(error->argument) : std::string();
  };
  FocalModel m;
  CHECK(argument(m).empty());
  m.focal_px = 0.0;
  CHECK(argument(m) == "focal_px");
  m.focal_px = -5.0;
  CHECK(argument(m) == "focal_px");
  m.focal_px = INFINITY;
  CHECK(argument(m) == "focal_px");
  m.focal_px = NAN;
  CHECK(argument(m) == "focal_px");
  m.focal_px = 500.0;
  m.principal_point.x() = NAN;
  CHECK(argument(m) == "principal_point");
  m.principal_point.x() = 0.0;
  m.k1 = INFINITY;
  CHECK(argument(m) == "k1");
}

TEST_CASE("focal: refine_focal and solve_focal allocate nothing") {
  Rng rng(6);
  FocalScene scene = make_focal_scene(rng, 900.0, Shape::kGeneral, 50, -0.02);
  scene.s.add_image_noise(rng, 0.5);
  for (const bool radial : {false, true}) {
    FocalModel model = scene.model;
    model.refine_radial = radial;
    const long before = g_new_calls.load();
    Eigen::internal::set_is_malloc_allowed(false);
    const FocalRefineResult r = napose::refine_focal(scene.view(), scene.s.R, scene.s.t, model);
    const FocalRefineResult s =
        napose::solve_focal(scene.view(), scene.model.principal_point, radial);
    Eigen::internal::set_is_malloc_allowed(true);
    CHECK(r.success());
    CHECK(s.success());
    CHECK(g_new_calls.load() - before == 0);
  }
}

}  // namespace napose_test::test_focal
