// Tests of the maximum-likelihood refinement (napose/refine.hpp): the analytic residual Jacobian
// against central differences in the left-perturbation chart (the cameras of cameras.hpp: pinhole,
// radtan with 4, 5 and 8 coefficients, fisheye; and bearings), exactness on noise-free data from a
// perturbed start, the camera-centre covariance against its numerical Jacobian, the robust losses
// and the statuses.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cameras.hpp"
#include "napose/camera.hpp"
#include "napose/refine.hpp"
#include "scene.hpp"

namespace napose_test::test_ml_refine {

using napose::Camera;
using napose::Loss;
using napose::RefineOptions;
using napose::RefineResult;
using napose::Status;

namespace {

using Vector6 = napose::Vector6d;

// A scene of n points in a camera-frame box in front of the camera (depth 4..8, up to ~35 degrees
// off the axis, inside the camera's valid range), its pose, and the pixels of `camera`
// (noise-free).
struct PixelScene {
  Scene s;  // s.image holds pixels
  napose::Correspondences view() const { return s.view(); }
};

PixelScene make_pixel_scene(Rng& rng, const Camera& camera, int n) {
  PixelScene scene;
  scene.s.R = random_rotation(rng);
  scene.s.t = Eigen::Vector3d(uniform(rng, -1, 1), uniform(rng, -1, 1), 6.0);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d X;
    do {
      X << uniform(rng, -2, 2), uniform(rng, -2, 2), uniform(rng, 4, 8);
    } while (!napose::in_valid_range(camera, X));
    scene.s.add_point(scene.s.R.transpose() * (X - scene.s.t));
    scene.s.set_d(i, napose::project(camera, X));
  }
  return scene;
}

// Bearings of n points all around the camera (also behind the image plane).
struct BearingScene {
  Scene s;
  std::vector<double> bearings;
  napose::BearingCorrespondences view() const {
    napose::BearingCorrespondences c;
    c.object_points = s.object.data();
    c.bearings = bearings.data();
    c.weights = s.weights.empty() ? nullptr : s.weights.data();
    c.n = s.n();
    return c;
  }
};

BearingScene make_bearing_scene(Rng& rng, int n) {
  BearingScene scene;
  scene.s.R = random_rotation(rng);
  scene.s.t = gauss3(rng);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d X = gauss3(rng).normalized() * uniform(rng, 2.0, 10.0);
    scene.s.add_point(scene.s.R.transpose() * (X - scene.s.t));
    const Eigen::Vector3d b = X * uniform(rng, 0.5, 2.0);  // any length
    scene.bearings.insert(scene.bearings.end(), {b.x(), b.y(), b.z()});
  }
  return scene;
}

// Central differences of the residual in the chart R <- exp(hat(dw)) R, t <- t + dt.
template <class Residual>
Eigen::Matrix<double, 2, 6> numeric_jacobian(const Residual& residual, int i,
                                             const Eigen::Vector3d& p, const Eigen::Matrix3d& R,
                                             const Eigen::Vector3d& t) {
  Eigen::Matrix<double, 2, 6> J;
  for (int k = 0; k < 6; ++k) {
    const double h = 1e-6;
    Vector6 plus = Vector6::Zero();
    plus(k) = h;
    Eigen::Vector2d r_plus = Eigen::Vector2d::Zero(), r_minus = Eigen::Vector2d::Zero();
    REQUIRE(napose::detail::pose_residual(residual, i, p, exp_so3(plus.head<3>()) * R,
                                          t + plus.tail<3>(), &r_plus, nullptr));
    REQUIRE(napose::detail::pose_residual(residual, i, p, exp_so3(-plus.head<3>()) * R,
                                          t - plus.tail<3>(), &r_minus, nullptr));
    J.col(k) = (r_plus - r_minus) / (2.0 * h);
  }
  return J;
}

// A start near (R, t): rotated by ~0.05 rad, shifted by ~5 % of |t| + 0.1.
void perturbed_start(Rng& rng, const Scene& s, Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  *R = exp_so3(gauss3(rng, 0.03)) * s.R;
  *t = s.t + gauss3(rng, 0.03 * (s.t.norm() + 0.1));
}

}  // namespace

TEST_CASE("ml_refine: the analytic Jacobian matches central differences") {
  Rng rng(101);
  for (const TestCamera& named : test_cameras()) {
    CAPTURE(named.name);
    const PixelScene scene = make_pixel_scene(rng, named.camera, 30);
    const napose::Correspondences c = scene.view();
    const napose::detail::PixelResidual residual{c, named.camera};
    for (int i = 0; i < c.n; ++i) {
      Eigen::Vector2d r;
      Eigen::Matrix<double, 2, 6> J;
      REQUIRE(napose::detail::pose_residual(residual, i, c.p(i), scene.s.R, scene.s.t, &r, &J));
      CHECK(r.norm() < 1e-9);  // noise-free pixels
      const Eigen::Matrix<double, 2, 6> numeric =
          numeric_jacobian(residual, i, c.p(i), scene.s.R, scene.s.t);
      CHECK((J - numeric).norm() <= 1e-5 * J.norm());
    }
  }
  const BearingScene scene = make_bearing_scene(rng, 30);
  const napose::BearingCorrespondences c = scene.view();
  const napose::detail::BearingResidual residual{c};
  // Away from the truth, so that r != 0 and its own term of the Jacobian counts.
  const Eigen::Matrix3d R = exp_so3(Eigen::Vector3d(0.05, -0.02, 0.03)) * scene.s.R;
  const Eigen::Vector3d t = scene.s.t + Eigen::Vector3d(0.1, 0.05, -0.1);
  for (int i = 0; i < c.n; ++i) {
    Eigen::Vector2d r;
    Eigen::Matrix<double, 2, 6> J;
    if (!napose::detail::pose_residual(residual, i, c.p(i), R, t, &r, &J)) continue;
    const Eigen::Matrix<double, 2, 6> numeric = numeric_jacobian(residual, i, c.p(i), R, t);
    CHECK((J - numeric).norm() <= 1e-6 * J.norm());
  }
}

TEST_CASE("ml_refine: the tangent basis is orthonormal and orthogonal to b") {
  Rng rng(7);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d b = gauss3(rng).normalized();
    const Eigen::Matrix<double, 3, 2> E = napose::detail::tangent_basis(b);
    CHECK((E.transpose() * E - Eigen::Matrix2d::Identity()).norm() < 1e-14);
    CHECK((E.transpose() * b).norm() < 1e-14);
    CHECK(E.col(0).cross(E.col(1)).dot(b) == doctest::Approx(1.0));
  }
}

TEST_CASE("ml_refine: exact on noise-free data from a perturbed start, every camera and loss") {
  Rng rng(202);
  for (const TestCamera& named : test_cameras()) {
    for (Loss loss : {Loss::kSquared, Loss::kHuber, Loss::kCauchy, Loss::kTruncated}) {
      const std::string loss_name = napose::to_string(loss);
      CAPTURE(named.name);
      CAPTURE(loss_name);
      PixelScene scene = make_pixel_scene(rng, named.camera, 12);
      scene.s.random_weights(rng);
      Eigen::Matrix3d R0;
      Eigen::Vector3d t0;
      perturbed_start(rng, scene.s, &R0, &t0);
      RefineOptions options;
      options.loss = loss;
      options.loss_scale = 300.0;  // the start's residuals (< 100 px) are inliers of every loss
      const RefineResult r = napose::refine(scene.view(), named.camera, R0, t0, options);
      CHECK(r.status == Status::kOk);
      CHECK(rotation_error(r.R, scene.s.R) < 1e-10);
      CHECK((r.t - scene.s.t).norm() < 1e-9 * scene.s.t.norm());
      CHECK(r.reprojection_rms < 1e-7);
      CHECK(r.iterations < 30);
      CHECK(r.num_inliers == 12);
      CHECK(r.dof == 18);
      CHECK(r.sigma_estimated);
    }
  }
  for (int k = 0; k < 5; ++k) {
    const BearingScene scene = make_bearing_scene(rng, 20);
    Eigen::Matrix3d R0;
    Eigen::Vector3d t0;
    perturbed_start(rng, scene.s, &R0, &t0);
    const RefineResult r = napose::refine(scene.view(), R0, t0);
    CHECK(r.status == Status::kOk);
    CHECK(rotation_error(r.R, scene.s.R) < 1e-10);
    CHECK((r.t - scene.s.t).norm() < 1e-9 * (scene.s.t.norm() + 1.0));
  }
}

TEST_CASE("ml_refine: covariance, camera-centre covariance and sigma") {
  Rng rng(303);
  const Camera camera = test_cameras()[1].camera;
  PixelScene scene = make_pixel_scene(rng, camera, 40);
  for (double& x : scene.s.image) x += gauss(rng, 1.0);
  RefineOptions options;
  const RefineResult estimated =
      napose::refine(scene.view(), camera, scene.s.R, scene.s.t, options);
  REQUIRE(estimated.status == Status::kOk);
  CHECK(estimated.sigma_estimated);
  CHECK(estimated.dof == 74);
  // sigma^2 = sum |r_i|^2 / dof, and reprojection_rms^2 = sum |r_i|^2 / n.
  CHECK(estimated.sigma * estimated.sigma * 74 ==
        doctest::Approx(estimated.reprojection_rms * estimated.reprojection_rms * 40));
  CHECK(estimated.cost == doctest::Approx(estimated.sigma * estimated.sigma * 74));

  options.sigma = 2.0;
  const RefineResult given = napose::refine(scene.view(), camera, scene.s.R, scene.s.t, options);
  REQUIRE(given.status == Status::kOk);
  CHECK_FALSE(given.sigma_estimated);
  CHECK(given.sigma == 2.0);
  const double ratio = 4.0 / (estimated.sigma * estimated.sigma);
  CHECK((given.covariance - ratio * estimated.covariance).norm() <= 1e-9 * given.covariance.norm());

  // Sigma = sigma^2 (J^T J)^-1 with J from central differences.
  const napose::Correspondences c = scene.view();
  const napose::detail::PixelResidual residual{c, camera};
  napose::Matrix6d H = napose::Matrix6d::Zero();
  for (int i = 0; i < c.n; ++i) {
    const Eigen::Matrix<double, 2, 6> J = numeric_jacobian(residual, i, c.p(i), given.R, given.t);
    H += J.transpose() * J;
  }
  const napose::Matrix6d expected = 4.0 * H.inverse();
  CHECK((given.covariance - expected).norm() <= 1e-5 * expected.norm());

  // The camera centre C = -R^T t through the chart, differentiated numerically.
  Eigen::Matrix<double, 3, 6> G;
  for (int k = 0; k < 6; ++k) {
    Vector6 x = Vector6::Zero();
    x(k) = 1e-6;
    const auto centre = [&](const Vector6& y) {
      const Eigen::Matrix3d R = exp_so3(y.head<3>()) * given.R;
      return Eigen::Vector3d(-R.transpose() * (given.t + y.tail<3>()));
    };
    G.col(k) = (centre(x) - centre(-x)) / 2e-6;
  }
  const Eigen::Matrix3d expected_centre = G * given.covariance * G.transpose();
  CHECK((given.camera_center_covariance - expected_centre).norm() <= 1e-6 * expected_centre.norm());
}

TEST_CASE("ml_refine: huber and cauchy resist gross outliers, squared does not") {
  Rng rng(404);
  const Camera camera = test_cameras()[0].camera;
  PixelScene scene = make_pixel_scene(rng, camera, 50);
  for (double& x : scene.s.image) x += gauss(rng, 1.0);
  for (int i = 0; i < 10; ++i) {  // 20 % outliers, 50 to 150 px off
    const double angle = uniform(rng, 0.0, 6.283185307179586);
    const double length = uniform(rng, 50.0, 150.0);
    scene.s.image[2 * i] += length * std::cos(angle);
    scene.s.image[2 * i + 1] += length * std::sin(angle);
  }
  Eigen::Matrix3d R0;
  Eigen::Vector3d t0;
  perturbed_start(rng, scene.s, &R0, &t0);
  double error[3];
  RefineResult huber;
  for (Loss loss : {Loss::kSquared, Loss::kHuber, Loss::kCauchy}) {
    RefineOptions options;
    options.loss = loss;
    options.loss_scale = 3.0;
    const RefineResult r = napose::refine(scene.view(), camera, R0, t0, options);
    const std::string name = napose::to_string(loss);
    CAPTURE(name);
    CHECK(r.status == Status::kOk);
    CHECK(r.num_inliers == 50);
    error[static_cast<int>(loss)] = rotation_error(r.R, scene.s.R);
    if (loss == Loss::kHuber) huber = r;
  }
  CHECK(error[1] < 0.2 * error[0]);
  CHECK(error[2] < 0.2 * error[0]);

  // The truncated loss from the start, whose residuals (~20 px) all exceed its scale, has no
  // inlier left: degenerate. From the Huber pose it keeps exactly the 40 inliers.
  RefineOptions options;
  options.loss = Loss::kTruncated;
  options.loss_scale = 3.0;
  CHECK(napose::refine(scene.view(), camera, R0, t0, options).status == Status::kDegenerate);
  const RefineResult truncated = napose::refine(scene.view(), camera, huber.R, huber.t, options);
  CHECK(truncated.status == Status::kOk);
  CHECK(truncated.num_inliers == 40);
  CHECK(truncated.dof == 74);
  CHECK(rotation_error(truncated.R, scene.s.R) < 0.2 * error[0]);
}

TEST_CASE("ml_refine: statuses and option checks") {
  Rng rng(505);
  const Camera camera = test_cameras()[0].camera;
  PixelScene scene = make_pixel_scene(rng, camera, 10);

  SUBCASE("fewer than 3 points of positive weight") {
    scene.s.weights.assign(10, 0.0);
    scene.s.weights[3] = scene.s.weights[7] = 1.0;
    const RefineResult r = napose::refine(scene.view(), camera, scene.s.R, scene.s.t);
    CHECK(r.status == Status::kTooFewPoints);
    CHECK_FALSE(r.success());
  }
  SUBCASE("a start with a point behind the camera") {
    const Eigen::Vector3d t = scene.s.t - Eigen::Vector3d(0, 0, 7.0);
    const RefineResult r = napose::refine(scene.view(), camera, scene.s.R, t);
    CHECK(r.status == Status::kBehindCamera);
    CHECK(std::isnan(r.covariance(0, 0)));
  }
  SUBCASE("collinear points do not determine the pose") {
    for (int i = 0; i < scene.s.n(); ++i) {
      const Eigen::Vector3d p(0.3 * i, 0.0, 0.0);
      scene.s.object[3 * i] = p.x();
      scene.s.object[3 * i + 1] = p.y();
      scene.s.object[3 * i + 2] = p.z();
      scene.s.set_d(i, napose::project(camera, scene.s.camera_point(i)));
    }
    const RefineResult r = napose::refine(scene.view(), camera, scene.s.R, scene.s.t);
    CHECK(r.status == Status::kDegenerate);
  }
  SUBCASE("max_iterations reached") {
    for (double& x : scene.s.image) x += gauss(rng, 1.0);
    RefineOptions options;
    options.max_iterations = 1;
    const Eigen::Matrix3d R0 = exp_so3(Eigen::Vector3d(0.1, 0.0, 0.0)) * scene.s.R;
    const RefineResult r = napose::refine(scene.view(), camera, R0, scene.s.t, options);
    CHECK(r.status == Status::kNotConverged);
    CHECK(r.iterations == 1);
    CHECK(std::isfinite(r.covariance(0, 0)));
  }
  SUBCASE("exactly determined: no degrees of freedom to estimate sigma") {
    scene.s.weights.assign(10, 0.0);
    scene.s.weights[1] = scene.s.weights[4] = scene.s.weights[8] = 1.0;
    const RefineResult r = napose::refine(scene.view(), camera, scene.s.R, scene.s.t);
    CHECK(r.status == Status::kOk);
    CHECK(r.dof == 0);
    CHECK(std::isnan(r.sigma));
    CHECK(std::isnan(r.covariance(0, 0)));
  }
  SUBCASE("options and rotations validate themselves") {
    RefineOptions options;
    CHECK_FALSE(options.check().has_value());
    options.loss_scale = 0.0;
    REQUIRE(options.check().has_value());
    CHECK(std::string(options.check()->argument) == "loss_scale");
    options = {};
    options.sigma = -1.0;
    CHECK(std::string(options.check()->argument) == "sigma");
    options = {};
    options.max_iterations = 0;
    CHECK(std::string(options.check()->argument) == "max_iterations");
    CHECK_FALSE(napose::validate_rotation(scene.s.R).has_value());
    CHECK(napose::validate_rotation(-scene.s.R).has_value());
    CHECK(napose::validate_rotation(1.001 * scene.s.R).has_value());
    Eigen::Matrix3d nan_R = scene.s.R;
    nan_R(1, 2) = std::numeric_limits<double>::quiet_NaN();
    CHECK(napose::validate_rotation(nan_R).has_value());
  }
}

namespace {

// The scene with every object point moved by o (the same camera-frame points and pixels): the pose
// is (R, t - R o).
Scene shifted(const Scene& s, const Eigen::Vector3d& o) {
  Scene moved = s;
  for (int i = 0; i < s.n(); ++i)
    for (int k = 0; k < 3; ++k) moved.object[3 * i + k] += o(k);
  moved.t = s.t - s.R * o;
  return moved;
}

// The largest |A_ij - B_ij| / sqrt(B_ii B_jj).
double normalized_difference(const napose::Matrix6d& A, const napose::Matrix6d& B) {
  double worst = 0.0;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j)
      worst = std::fmax(worst, std::abs(A(i, j) - B(i, j)) / std::sqrt(B(i, i) * B(j, j)));
  return worst;
}

// Offsets of the world origin: 1e5 to 1e7 along a skew direction, and UTM-like coordinates.
std::vector<Eigen::Vector3d> far_origins() {
  const Eigen::Vector3d direction = Eigen::Vector3d(1.0, -0.6, 0.45).normalized();
  return {1e5 * direction, 1e6 * direction, 1e7 * direction, Eigen::Vector3d(5e5, 5e6, 120.0)};
}

}  // namespace

TEST_CASE("ml_refine: a far world origin changes neither the pose nor its covariance") {
  // Object points 1e5..1e7 from the world origin: the same view must give the same camera-frame
  // pose, and the covariance in the documented frame x = (dw, dt) is the one of the scene about the
  // origin moved by dt = hat(R o) dw (x' = T_o x, T_o = [I 0; hat(R o) I]). The camera-centre
  // covariance does not depend on the origin.
  Rng rng(606);
  for (const TestCamera& named : test_cameras()) {
    CAPTURE(named.name);
    PixelScene scene = make_pixel_scene(rng, named.camera, 40);
    for (double& x : scene.s.image) x += gauss(rng, 0.5);
    Eigen::Matrix3d R0;
    Eigen::Vector3d t0;
    perturbed_start(rng, scene.s, &R0, &t0);
    RefineOptions options;
    options.sigma = 0.5;
    const RefineResult near = napose::refine(scene.view(), named.camera, R0, t0, options);
    REQUIRE(near.status == Status::kOk);
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int i = 0; i < scene.s.n(); ++i) centroid += scene.s.p(i) / scene.s.n();
    double spread_sq = 0.0;
    for (int i = 0; i < scene.s.n(); ++i)
      spread_sq += (scene.s.p(i) - centroid).squaredNorm() / scene.s.n();
    for (const Eigen::Vector3d& o : far_origins()) {
      CAPTURE(o.norm());
      const Scene far = shifted(scene.s, o);
      const RefineResult r =
          napose::refine(far.view(), named.camera, R0, Eigen::Vector3d(t0 - R0 * o), options);
      CHECK(r.status == Status::kOk);
      CHECK(r.num_inliers == 40);
      CHECK(rotation_error(r.R, near.R) < 1e-9);
      // t = t_c - R c with |R c| = |o|: t is known to a few ulps of |o| at best.
      CHECK((r.t - (near.t - near.R * o)).norm() < 1e-9 * (1.0 + o.norm()));
      CHECK(r.reprojection_rms == doctest::Approx(near.reprojection_rms).epsilon(1e-6));
      napose::Matrix6d T = napose::Matrix6d::Identity();
      T.bottomLeftCorner<3, 3>() = napose::hat(near.R * o);
      const napose::Matrix6d expected = T * near.covariance * T.transpose();
      CHECK(normalized_difference(r.covariance, expected) < 1e-6);
      // Back to the scene about its own origin: the translation block too (which the rotation's
      // hat(R o) terms dominate above). It comes out of a cancellation of terms (|o| / s)^2 times
      // larger, s the RMS distance of the points from their centroid: rounding of relative size
      // eps (|o| / s)^2 (measured: up to 0.006 at 1e7 with s ~ 2).
      napose::Matrix6d T_inverse = napose::Matrix6d::Identity();
      T_inverse.bottomLeftCorner<3, 3>() = -napose::hat(r.R * o);
      const double cancellation =
          std::numeric_limits<double>::epsilon() * o.squaredNorm() / spread_sq;
      CHECK(normalized_difference(T_inverse * r.covariance * T_inverse.transpose(),
                                  near.covariance) < 1e-6 + 10.0 * cancellation);
      CHECK((r.camera_center_covariance - near.camera_center_covariance).norm() <=
            1e-6 * near.camera_center_covariance.norm());
    }
  }
  // Bearings.
  const BearingScene scene = make_bearing_scene(rng, 30);
  BearingScene noisy = scene;
  for (double& b : noisy.bearings) b += gauss(rng, 1e-3);
  const RefineResult near = napose::refine(noisy.view(), scene.s.R, scene.s.t);
  REQUIRE(near.status == Status::kOk);
  for (const Eigen::Vector3d& o : far_origins()) {
    CAPTURE(o.norm());
    BearingScene far = noisy;
    far.s = shifted(noisy.s, o);
    const RefineResult r = napose::refine(far.view(), far.s.R, far.s.t);
    CHECK(r.status == Status::kOk);
    CHECK(rotation_error(r.R, near.R) < 1e-9);
    CHECK((r.t - (near.t - near.R * o)).norm() < 1e-9 * (1.0 + o.norm()));
    CHECK((r.camera_center_covariance - near.camera_center_covariance).norm() <=
          1e-6 * near.camera_center_covariance.norm());
  }
}

}  // namespace napose_test::test_ml_refine
