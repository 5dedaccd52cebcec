// LO-MSAC (estimate.hpp): the pose through 50 % outliers (general and planar objects, pixels and
// bearings), the inlier mask, the maximum-likelihood final refinement, determinism, failure on pure
// outliers and degenerate objects, option checks, and no heap allocation once the workspace is
// sized; PROSAC (detail/prosac.hpp): its order of samples, and the pose in far fewer trials from
// match scores; with a gravity prior (2-point samples): the pose through 50-90 % outliers with the
// prior held, fewer trials, PROSAC's samples of 2, determinism, checks, no heap allocation.
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "heap_counter.hpp"
#include "napose/detail/prosac.hpp"
#include "napose/estimate.hpp"
#include "napose/solve_upright.hpp"
#include "napose/validate.hpp"
#include "scene.hpp"

namespace napose_test::test_estimate {

namespace {

// A scene in pixels (f = 800, 640 x 480) with 1 px noise, a fraction of whose points are replaced
// by uniform random pixels; is_outlier marks them.
struct PixelScene {
  Scene scene;
  std::vector<std::uint8_t> is_outlier;
};

PixelScene pixel_scene(Rng& rng, int n, double outlier_ratio, bool planar) {
  PixelScene s;
  for (;;) {
    s.scene = random_front_scene(rng, n, 8.0, 0.1);
    if (!planar) break;
    for (int i = 0; i < n; ++i) s.scene.object[3 * i + 2] = 0.0;
    if (s.scene.min_depth() > 2.0) break;
  }
  s.scene.project_perspective();
  Eigen::Matrix3d K;
  K << 800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0;
  s.scene.normalization = napose::CameraNormalization::from_intrinsics(K);
  s.is_outlier.assign(static_cast<std::size_t>(n), 0);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector2d pixel = 800.0 * s.scene.d(i) + Eigen::Vector2d(320.0, 240.0);
    pixel += Eigen::Vector2d(gauss(rng), gauss(rng));
    if (uniform(rng, 0.0, 1.0) < outlier_ratio) {
      pixel = Eigen::Vector2d(uniform(rng, 0.0, 640.0), uniform(rng, 0.0, 480.0));
      s.is_outlier[i] = 1;
    }
    s.scene.set_d(i, pixel);
  }
  return s;
}

double degrees(double radians) { return radians * 180.0 / 3.14159265358979323846; }

// The exact prior of a scene's pose: gravity_cam = -R up_world (any lengths).
napose::GravityPrior exact_prior(const Eigen::Matrix3d& R, const Eigen::Vector3d& up_world) {
  napose::GravityPrior prior;
  prior.up_world = up_world;
  prior.gravity_cam = -3.0 * (R * up_world.normalized());
  return prior;
}

// |R u - (-g)| for the unit u and g of the prior.
double prior_error(const Eigen::Matrix3d& R, const napose::GravityPrior& prior) {
  return (R * prior.up_world.normalized() + prior.gravity_cam.normalized()).norm();
}

// sum |u_i - project(K, R p_i + t)|^2 in pixels over the points with mask_i set.
double pixel_cost(const Scene& s, const std::vector<std::uint8_t>& mask, const Eigen::Matrix3d& R,
                  const Eigen::Vector3d& t) {
  const napose::Correspondences c = s.view();
  const Eigen::Matrix2d K2 = c.normalization.K2;
  double sum = 0.0;
  for (int i = 0; i < c.n; ++i) {
    if (!mask[i]) continue;
    const Eigen::Vector3d X = R * c.p(i) + t;
    sum += (K2 * (X.head<2>() / X.z() - c.d(i))).squaredNorm();
  }
  return sum;
}

// sum |E_i^T X_i / (b_i . X_i)|^2 (refine.hpp's tangent-plane residuals) over the points of
// positive weight.
double tangent_cost(const napose::BearingCorrespondences& c, const Eigen::Matrix3d& R,
                    const Eigen::Vector3d& t) {
  const napose::detail::BearingResidual residual{c};
  double sum = 0.0;
  for (int i = 0; i < c.n; ++i) {
    if (c.w(i) == 0.0) continue;
    Eigen::Vector2d r = Eigen::Vector2d::Zero();
    REQUIRE(residual(i, R * c.p(i) + t, &r, nullptr));
    sum += r.squaredNorm();
  }
  return sum;
}

}  // namespace

TEST_CASE("estimate: the pose through 50 % outliers, with the right inliers") {
  Rng rng(5);
  for (bool planar : {false, true}) {
    for (int trial = 0; trial < 10; ++trial) {
      const PixelScene s = pixel_scene(rng, 200, 0.5, planar);
      napose::RobustWorkspace ws;
      std::vector<std::uint8_t> mask(200);
      const napose::RobustResult r = napose::estimate(s.scene.view(), {}, &ws, mask.data());
      CAPTURE(planar);
      CAPTURE(trial);
      REQUIRE(r.success());
      CHECK(degrees(rotation_error(r.pose.R, s.scene.R)) < 0.5);
      CHECK(relative_error(r.pose.t, s.scene.t) < 0.02);
      int true_inliers = 0, found = 0, wrong = 0;
      for (int i = 0; i < 200; ++i) {
        true_inliers += !s.is_outlier[i];
        found += !s.is_outlier[i] && mask[i];
        wrong += s.is_outlier[i] && mask[i];
      }
      // 1 px noise: |e| < 4 px for all but ~3e-4 of the inliers; an outlier lands within 4 px of
      // its true pixel by chance with probability ~2e-4.
      CHECK(found >= true_inliers - 2);
      CHECK(wrong <= 2);
      int counted = 0;
      for (std::uint8_t m : mask) counted += m;
      CHECK(counted == r.num_inliers);
      CHECK(r.num_trials >= 20);
      CHECK(r.num_trials < 10000);
      CHECK(r.pose.reprojection_rms < 2.0);
    }
  }
}

TEST_CASE("estimate: the default final refinement is the maximum-likelihood pose on the inliers") {
  Rng rng(7);
  for (bool planar : {false, true}) {
    for (int trial = 0; trial < 5; ++trial) {
      const PixelScene s = pixel_scene(rng, 200, 0.5, planar);
      napose::RobustWorkspace ws;
      std::vector<std::uint8_t> mask(200), mask_object_space(200), mask_none(200);
      napose::RobustOptions options;
      CHECK(options.final_refinement == napose::FinalRefinement::kMl);
      const napose::RobustResult ml = napose::estimate(s.scene.view(), options, &ws, mask.data());
      options.final_refinement = napose::FinalRefinement::kObjectSpace;
      const napose::RobustResult object_space =
          napose::estimate(s.scene.view(), options, &ws, mask_object_space.data());
      options.final_refinement = napose::FinalRefinement::kNone;
      const napose::RobustResult none =
          napose::estimate(s.scene.view(), options, &ws, mask_none.data());
      CAPTURE(planar);
      CAPTURE(trial);
      REQUIRE(ml.success());
      REQUIRE(object_space.success());
      REQUIRE(none.success());
      CHECK(degrees(rotation_error(ml.pose.R, s.scene.R)) < 0.5);
      CHECK(ml.pose.iterations > 0);
      // On its own inliers, the ML pose has a pixel cost no higher than the other poses'.
      const double cost = pixel_cost(s.scene, mask, ml.pose.R, ml.pose.t);
      CHECK(cost <=
            pixel_cost(s.scene, mask, object_space.pose.R, object_space.pose.t) * (1.0 + 1e-12));
      CHECK(cost <= pixel_cost(s.scene, mask, none.pose.R, none.pose.t) * (1.0 + 1e-12));
      // ... and it is a minimum there: refine() from it on those inliers does not move it.
      napose::Correspondences inliers = s.scene.view();
      std::vector<double> weights(mask.begin(), mask.end());
      inliers.weights = weights.data();
      napose::Camera camera;
      REQUIRE_FALSE(napose::make_camera(napose::Camera::Model::kPinhole, 800.0, 800.0, 320.0, 240.0,
                                        0.0, nullptr, 0, &camera));
      std::vector<double> pixels(400);
      for (int i = 0; i < 200; ++i)
        Eigen::Map<Eigen::Vector2d>(pixels.data() + 2 * i) =
            800.0 * inliers.d(i) + Eigen::Vector2d(320.0, 240.0);
      inliers.image_points = pixels.data();
      const napose::RefineResult again = napose::refine(inliers, camera, ml.pose.R, ml.pose.t);
      REQUIRE(again.success());
      CHECK(degrees(rotation_error(again.R, ml.pose.R)) < 1e-6);
      CHECK(relative_error(again.t, ml.pose.t) < 1e-8);
      // The mask is the inliers of the returned pose.
      int counted = 0;
      for (int i = 0; i < 200; ++i) {
        const Eigen::Vector3d X = ml.pose.R * inliers.p(i) + ml.pose.t;
        const double e = (800.0 * X.head<2>() / X.z() - 800.0 * inliers.d(i)).norm();
        CHECK(mask[i] == static_cast<std::uint8_t>(X.z() > 0.0 && e < 4.0));
        counted += mask[i];
      }
      CHECK(counted == ml.num_inliers);
    }
  }
}

TEST_CASE("estimate: for every final refinement, the mask and the score are the returned pose's") {
  // A threshold of 1 px on 1 px noise puts many inliers near it, so the inlier set changes from
  // round to round of the final refinement, up to its last (the widened local optimization leaves
  // the inlier set of the best hypothesis nearer a fixed point than it was: at 1.5 px the
  // object-space refinement changed it in 4 of 30 scenes).
  Rng rng(11);
  napose::RobustOptions options;
  options.max_error_px = 1.0;
  const double T2 = options.max_error_px * options.max_error_px;
  int moved =
      0;  // scenes whose object-space refinement changed the inlier set of the best hypothesis
  for (napose::FinalRefinement f :
       {napose::FinalRefinement::kNone, napose::FinalRefinement::kObjectSpace,
        napose::FinalRefinement::kMl}) {
    options.final_refinement = f;
    for (int trial = 0; trial < 60; ++trial) {
      const PixelScene s = pixel_scene(rng, 150, 0.3, trial % 3 == 0);
      napose::RobustWorkspace ws;
      std::vector<std::uint8_t> mask(150);
      const napose::Correspondences c = s.scene.view();
      const napose::RobustResult r = napose::estimate(c, options, &ws, mask.data());
      CAPTURE(static_cast<int>(f));
      CAPTURE(trial);
      REQUIRE(r.success());
      REQUIRE((r.pose.R.allFinite() && r.pose.t.allFinite()));
      const Eigen::Matrix2d K2 = c.normalization.K2;
      int counted = 0, mismatched = 0;
      double msac = 0.0;
      for (int i = 0; i < c.n; ++i) {
        const Eigen::Vector3d X = r.pose.R * c.p(i) + r.pose.t;
        const double e2 = X.z() > 0.0 ? (K2 * (X.head<2>() / X.z()) - K2 * c.d(i)).squaredNorm()
                                      : std::numeric_limits<double>::infinity();
        // A point within rounding of the threshold may fall either way.
        if (std::fabs(e2 - T2) > 1e-9 * T2)
          mismatched += mask[i] != static_cast<std::uint8_t>(e2 < T2);
        counted += mask[i];
        msac += std::fmin(e2, T2);
      }
      CHECK(mismatched == 0);
      CHECK(counted == r.num_inliers);
      CHECK(r.score == doctest::Approx(msac).epsilon(1e-9));
      if (f == napose::FinalRefinement::kObjectSpace) {
        std::vector<std::uint8_t> before(150);
        napose::RobustOptions none = options;
        none.final_refinement = napose::FinalRefinement::kNone;
        napose::estimate(c, none, &ws, before.data());
        moved += before != mask;
      }
    }
  }
  CHECK(moved > 10);  // the rounds that re-mark the inliers ran
}

TEST_CASE("estimate: bearings with an angular threshold") {
  Rng rng(9);
  const PixelScene s = pixel_scene(rng, 300, 0.5, false);
  std::vector<double> bearings(3 * 300);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector2d d = s.scene.view().d(i);
    Eigen::Map<Eigen::Vector3d>(bearings.data() + 3 * i) = Eigen::Vector3d(d.x(), d.y(), 1.0) * 7.0;
  }
  napose::BearingCorrespondences c;
  c.object_points = s.scene.object.data();
  c.bearings = bearings.data();
  c.n = 300;
  napose::RobustOptions options;
  options.max_error_rad = 4.0 / 800.0;
  napose::RobustWorkspace ws;
  std::vector<std::uint8_t> mask(300);
  const napose::RobustResult r = napose::estimate(c, nullptr, options, &ws, mask.data());
  REQUIRE(r.success());
  CHECK(degrees(rotation_error(r.pose.R, s.scene.R)) < 0.5);
  int wrong = 0;
  for (int i = 0; i < 300; ++i) wrong += s.is_outlier[i] != 1 - mask[i];
  CHECK(wrong <= 4);
  // The default final refinement: the minimum of the tangent-plane residuals on the inliers.
  std::vector<double> weights(mask.begin(), mask.end());
  napose::BearingCorrespondences inliers = c;
  inliers.weights = weights.data();
  const napose::RefineResult again = napose::refine(inliers, r.pose.R, r.pose.t);
  REQUIRE(again.success());
  CHECK(degrees(rotation_error(again.R, r.pose.R)) < 1e-6);
  CHECK(relative_error(again.t, r.pose.t) < 1e-8);
  options.final_refinement = napose::FinalRefinement::kObjectSpace;
  std::vector<std::uint8_t> mask_object_space(300);
  const napose::RobustResult object_space =
      napose::estimate(c, nullptr, options, &ws, mask_object_space.data());
  REQUIRE(object_space.success());
  CHECK(tangent_cost(inliers, r.pose.R, r.pose.t) <=
        tangent_cost(inliers, object_space.pose.R, object_space.pose.t) * (1.0 + 1e-12));
}

TEST_CASE(
    "estimate: object points far from the world origin give the pose of the same view near it") {
  // Geo-referenced coordinates: the object points moved by 1e5 .. 1e7 (the same pixels and
  // bearings). The maximum-likelihood final refinement called such views degenerate.
  Rng rng(10);
  const PixelScene s = pixel_scene(rng, 100, 0.2, false);
  std::vector<double> bearings(3 * 100);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d d = s.scene.view().d(i);
    Eigen::Map<Eigen::Vector3d>(bearings.data() + 3 * i) = Eigen::Vector3d(d.x(), d.y(), 1.0);
  }
  napose::RobustOptions angular;
  angular.max_error_rad = 4.0 / 800.0;
  napose::RobustWorkspace ws;
  std::vector<std::uint8_t> near_mask(100), near_bearing_mask(100), mask(100);
  const napose::RobustResult near = napose::estimate(s.scene.view(), {}, &ws, near_mask.data());
  napose::BearingCorrespondences c;
  c.object_points = s.scene.object.data();
  c.bearings = bearings.data();
  c.n = 100;
  const napose::RobustResult near_bearings =
      napose::estimate(c, nullptr, angular, &ws, near_bearing_mask.data());
  REQUIRE(near.success());
  REQUIRE(near_bearings.success());
  const Eigen::Vector3d direction = Eigen::Vector3d(1.0, -0.6, 0.45).normalized();
  for (const Eigen::Vector3d& o :
       {Eigen::Vector3d(1e5 * direction), Eigen::Vector3d(1e6 * direction),
        Eigen::Vector3d(1e7 * direction), Eigen::Vector3d(5e5, 5e6, 120.0)}) {
    CAPTURE(o.norm());
    Scene far = s.scene;
    for (int i = 0; i < far.n(); ++i)
      for (int k = 0; k < 3; ++k) far.object[3 * i + k] += o(k);
    const napose::RobustResult r = napose::estimate(far.view(), {}, &ws, mask.data());
    CHECK(r.success());
    CHECK(mask == near_mask);
    CHECK(rotation_error(r.pose.R, near.pose.R) < 1e-8);
    CHECK((r.pose.t - (near.pose.t - near.pose.R * o)).norm() < 1e-9 * (1.0 + o.norm()));
    c.object_points = far.object.data();
    const napose::RobustResult rb = napose::estimate(c, nullptr, angular, &ws, mask.data());
    CHECK(rb.success());
    CHECK(mask == near_bearing_mask);
    CHECK(rotation_error(rb.pose.R, near_bearings.pose.R) < 1e-8);
    CHECK((rb.pose.t - (near_bearings.pose.t - near_bearings.pose.R * o)).norm() <
          1e-9 * (1.0 + o.norm()));
  }
}

TEST_CASE("estimate: the same seed gives the same answer") {
  Rng rng(13);
  const PixelScene s = pixel_scene(rng, 150, 0.6, false);
  napose::RobustOptions options;
  options.seed = 42;
  napose::RobustWorkspace ws;
  std::vector<std::uint8_t> mask_a(150), mask_b(150), mask_c(150);
  const napose::RobustResult a = napose::estimate(s.scene.view(), options, &ws, mask_a.data());
  const napose::RobustResult b = napose::estimate(s.scene.view(), options, &ws, mask_b.data());
  CHECK(a.pose.R == b.pose.R);
  CHECK(a.pose.t == b.pose.t);
  CHECK(a.num_trials == b.num_trials);
  CHECK(mask_a == mask_b);
  options.seed = 43;
  const napose::RobustResult c = napose::estimate(s.scene.view(), options, &ws, mask_c.data());
  CHECK(c.success());
  // Another seed draws other samples; the pose agrees to within the noise.
  CHECK(degrees(rotation_error(a.pose.R, c.pose.R)) < 0.05);
}

TEST_CASE("estimate: the SPRT keeps the pose and the inliers of the full scoring") {
  Rng rng(29);
  for (const double ratio : {0.0, 0.3, 0.6}) {
    for (int trial = 0; trial < 5; ++trial) {
      const PixelScene s = pixel_scene(rng, 300, ratio, false);
      napose::RobustWorkspace ws;
      std::vector<std::uint8_t> with(300), without(300);
      napose::RobustOptions options;
      const napose::RobustResult a = napose::estimate(s.scene.view(), options, &ws, with.data());
      options.sprt = false;
      const napose::RobustResult b = napose::estimate(s.scene.view(), options, &ws, without.data());
      CAPTURE(ratio);
      CAPTURE(trial);
      REQUIRE(a.success());
      REQUIRE(b.success());
      // The same maximum-likelihood pose on the same inliers (the refinement's tolerances apart).
      CHECK(with == without);
      CHECK(degrees(rotation_error(a.pose.R, b.pose.R)) < 1e-6);
      CHECK(relative_error(a.pose.t, b.pose.t) < 1e-6);
    }
  }
}

TEST_CASE("estimate: the SPRT's threshold and the stopping rule that counts its rejections") {
  // Off unless delta < epsilon < 1.
  CHECK(std::isinf(napose::detail::design_sprt(0.01, 0.01, 1.0).log_threshold));
  CHECK(std::isinf(napose::detail::design_sprt(0.005, 0.01, 1.0).log_threshold));
  CHECK(napose::detail::design_sprt(0.005, 0.01, 1.0).rejection() == 0.0);
  for (const double epsilon : {0.03, 0.1, 0.5}) {
    for (const double delta : {1e-4, 1e-2}) {
      for (const double models : {1.0, 2.0}) {
        const napose::detail::Sprt test = napose::detail::design_sprt(epsilon, delta, models);
        CAPTURE(epsilon);
        CAPTURE(delta);
        CHECK(test.log_consistent == doctest::Approx(std::log(delta / epsilon)));
        CHECK(test.log_inconsistent == doctest::Approx(std::log((1.0 - delta) / (1.0 - epsilon))));
        // A = A0 + log A with A0 = t_M C / m_S + 1, and A >= 1 / kSprtMaxRejection.
        const double C = (1.0 - delta) * std::log((1.0 - delta) / (1.0 - epsilon)) +
                         delta * std::log(delta / epsilon);
        const double A0 = napose::detail::kSprtHypothesisCost * C / models + 1.0;
        double optimal = A0;
        for (int k = 0; k < 200; ++k) optimal = A0 + std::log(optimal);
        const double floor = 1.0 / napose::detail::kSprtMaxRejection;
        CHECK(std::exp(test.log_threshold) ==
              doctest::Approx(optimal > floor ? optimal : floor).epsilon(1e-6));
        CHECK(test.rejection() <= napose::detail::kSprtMaxRejection + 1e-12);
      }
    }
  }
  // k = log(1 - confidence) / log(1 - eps^3 (1 - rejection)).
  CHECK(napose::detail::needed_trials(0.2, 0.99, 100000, 0.0, 3) ==
        static_cast<int>(std::ceil(std::log(0.01) / std::log(1.0 - 0.008))));
  CHECK(napose::detail::needed_trials(0.2, 0.99, 100000, 0.5, 3) ==
        static_cast<int>(std::ceil(std::log(0.01) / std::log(1.0 - 0.004))));
  CHECK(napose::detail::needed_trials(0.2, 0.99, 100, 0.5, 3) == 100);
}

TEST_CASE("estimate: the SPRT finds the pose through 80 and 90 % outliers") {
  Rng rng(31);
  for (const double ratio : {0.8, 0.9}) {
    for (int trial = 0; trial < 5; ++trial) {
      const PixelScene s = pixel_scene(rng, 1000, ratio, false);
      napose::RobustWorkspace ws;
      std::vector<std::uint8_t> mask(1000);
      const napose::RobustResult r = napose::estimate(s.scene.view(), {}, &ws, mask.data());
      CAPTURE(ratio);
      CAPTURE(trial);
      REQUIRE(r.success());
      CHECK(degrees(rotation_error(r.pose.R, s.scene.R)) < 0.5);
      int found = 0, true_inliers = 0;
      for (int i = 0; i < 1000; ++i) {
        true_inliers += !s.is_outlier[i];
        found += !s.is_outlier[i] && mask[i];
      }
      CHECK(found >= true_inliers - 2);
    }
  }
}

TEST_CASE("estimate: pure outliers and degenerate objects give no success") {
  Rng rng(17);
  SUBCASE("every point an outlier") {
    const PixelScene s = pixel_scene(rng, 100, 1.0, false);
    napose::RobustWorkspace ws;
    std::vector<std::uint8_t> mask(100);
    const napose::RobustResult r = napose::estimate(s.scene.view(), {}, &ws, mask.data());
    CHECK_FALSE(r.success());
    CHECK(r.pose.status == napose::Status::kTooFewPoints);
    CHECK(r.num_inliers < 6);
    CHECK(r.num_trials == 10000);
  }
  SUBCASE("collinear object points") {
    PixelScene s = pixel_scene(rng, 50, 0.0, false);
    for (int i = 0; i < 50; ++i) {
      s.scene.object[3 * i + 1] = 0.0;
      s.scene.object[3 * i + 2] = 0.0;
    }
    napose::RobustWorkspace ws;
    std::vector<std::uint8_t> mask(50);
    const napose::RobustResult r = napose::estimate(s.scene.view(), {}, &ws, mask.data());
    CHECK_FALSE(r.success());
    CHECK(r.pose.status == napose::Status::kDegenerate);
  }
  SUBCASE("fewer than 3 points of positive weight") {
    PixelScene s = pixel_scene(rng, 10, 0.0, false);
    s.scene.weights.assign(10, 0.0);
    s.scene.weights[3] = s.scene.weights[7] = 1.0;
    napose::RobustWorkspace ws;
    std::vector<std::uint8_t> mask(10);
    const napose::RobustResult r = napose::estimate(s.scene.view(), {}, &ws, mask.data());
    CHECK(r.pose.status == napose::Status::kTooFewPoints);
    CHECK(r.num_trials == 0);
  }
}

TEST_CASE("estimate: points of zero weight are never inliers") {
  Rng rng(19);
  PixelScene s = pixel_scene(rng, 100, 0.3, false);
  s.scene.weights.assign(100, 1.0);
  for (int i = 0; i < 100; i += 4) s.scene.weights[i] = 0.0;
  napose::RobustWorkspace ws;
  std::vector<std::uint8_t> mask(100);
  const napose::RobustResult r = napose::estimate(s.scene.view(), {}, &ws, mask.data());
  REQUIRE(r.success());
  for (int i = 0; i < 100; i += 4) CHECK(mask[i] == 0);
}

TEST_CASE("estimate: options are checked") {
  napose::RobustOptions o;
  CHECK_FALSE(o.check(false));
  CHECK_FALSE(o.check(true));
  o.confidence = 1.0;
  CHECK(std::string(o.check(false)->argument) == "confidence");
  o = {};
  o.max_error_px = -1.0;
  CHECK(std::string(o.check(false)->argument) == "max_error_px");
  CHECK_FALSE(o.check(true));  // the angular threshold is the one in use
  o = {};
  o.max_error_rad = 0.0;
  CHECK(std::string(o.check(true)->argument) == "max_error_rad");
  o = {};
  o.max_trials = 5;
  CHECK(std::string(o.check(false)->argument) == "max_trials");
  o = {};
  o.min_trials = 0;
  CHECK(std::string(o.check(false)->argument) == "min_trials");
  o = {};
  o.min_inliers = 2;
  CHECK(std::string(o.check(false)->argument) == "min_inliers");
  for (double bad : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN()}) {
    o = {};
    o.max_nfa = bad;
    CHECK(std::string(o.check(false)->argument) == "max_nfa");
  }
  o.max_nfa = std::numeric_limits<double>::infinity();  // no significance test
  CHECK_FALSE(o.check(false));
  o = {};
  o.final_refinement = static_cast<napose::FinalRefinement>(3);
  CHECK(std::string(o.check(false)->argument) == "final_refinement");
  for (napose::FinalRefinement f :
       {napose::FinalRefinement::kNone, napose::FinalRefinement::kObjectSpace,
        napose::FinalRefinement::kMl}) {
    o.final_refinement = f;
    CHECK_FALSE(o.check(false));
  }
  o = {};
  o.refine.loss_scale = 0.0;  // the nested options of the final refinement are checked too
  CHECK(std::string(o.check(false)->argument) == "loss_scale");
  CHECK(std::string(o.check(true)->argument) == "loss_scale");
}

TEST_CASE("estimate: the final refinement runs with RobustOptions::refine") {
  Rng rng(41);
  const PixelScene s = pixel_scene(rng, 200, 0.3, false);
  napose::RobustWorkspace ws;
  std::vector<std::uint8_t> mask(200);
  napose::RobustOptions options;
  const napose::RobustResult full = napose::estimate(s.scene.view(), options, &ws, mask.data());
  REQUIRE(full.pose.status == napose::Status::kOk);
  // One Levenberg-Marquardt step cannot reach the optimum from the object-space pose of 1 px
  // noise: the refinement stops unconverged, and says so.
  options.refine.max_iterations = 1;
  const napose::RobustResult one_step = napose::estimate(s.scene.view(), options, &ws, mask.data());
  CHECK(one_step.pose.status == napose::Status::kNotConverged);
}

TEST_CASE("estimate allocates nothing once its workspace is sized") {
  Rng rng(23);
  const PixelScene s = pixel_scene(rng, 400, 0.75, false);
  napose::RobustWorkspace ws;
  std::vector<std::uint8_t> mask(400);
  napose::RobustOptions options;
  napose::estimate(s.scene.view(), options, &ws, mask.data());  // sizes the workspace
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    options.seed = seed;
    options.final_refinement =
        seed == 2u ? napose::FinalRefinement::kObjectSpace : napose::FinalRefinement::kMl;
    const long before = g_new_calls.load();
    Eigen::internal::set_is_malloc_allowed(false);
    const napose::RobustResult r = napose::estimate(s.scene.view(), options, &ws, mask.data());
    Eigen::internal::set_is_malloc_allowed(true);
    CHECK(g_new_calls.load() - before == 0);
    CHECK(r.success());
    CHECK(r.num_trials > 100);  // many trials ran without allocating
  }
}

TEST_CASE("PROSAC: samples from the best first, as the growth function says, then uniformly") {
  constexpr int N = 50, T_N = 2000;
  // The paper's T_n = T_N C(n, 3) / C(N, 3) and T'_3 = 1, T'_{n+1} = T'_n + ceil(T_{n+1} - T_n).
  std::vector<double> T_prime(N + 1, 0.0);
  double T_n = T_N * 6.0 / (50.0 * 49.0 * 48.0);
  T_prime[3] = 1.0;
  for (int n = 3; n < N; ++n) {
    const double next = T_N * (n + 1.0) * n * (n - 1.0) / (50.0 * 49.0 * 48.0);
    T_prime[n + 1] = T_prime[n] + std::ceil(next - T_n);
    T_n = next;
  }
  CHECK(T_prime[N] >= T_N);
  CHECK(T_prime[N] <= T_N + N);
  std::vector<int> drawn(N, 0);
  napose::detail::Prosac prosac(N, 3, T_N, drawn.data());
  napose::detail::Sampler sampler(7);
  // Trial t (up to T'_N): the candidate at position n - 1 for n the least with T'_n >= t, with
  // two distinct better ones.
  bool as_the_paper = true;
  int n = 3, t = 1;
  for (; t <= static_cast<int>(T_prime[N]); ++t) {
    while (T_prime[n] < t) ++n;
    std::array<int, 3> s = prosac.draw(&sampler, t);
    std::sort(s.begin(), s.end());
    as_the_paper &= s[2] == n - 1 && s[1] < n - 1 && s[0] < s[1] && s[0] >= 0;
  }
  CHECK(as_the_paper);
  // Then uniform over all N.
  std::vector<int> uniform(N, 0);
  for (int k = 0; k < 3000; ++k, ++t)
    for (int j : prosac.draw(&sampler, t)) ++uniform[static_cast<std::size_t>(j)];
  // 9000 draws over 50 positions: 180 each on average, sd 13.
  CHECK(*std::min_element(uniform.begin(), uniform.end()) > 120);
  CHECK(*std::max_element(uniform.begin(), uniform.end()) < 240);
}

TEST_CASE("PROSAC: stops once the best-scored candidates had enough samples") {
  constexpr int N = 1000;
  std::vector<int> drawn(N, 0);
  napose::detail::Prosac prosac(N, 3, 10000, drawn.data());
  napose::detail::Sampler sampler(3);
  int t = 0;
  while (t < 30) prosac.draw(&sampler, ++t);
  // Before a best pose: no stop within the budget.
  CHECK(prosac.trials_needed(t) >= 10000);
  // The top 40 all inliers, 5 % of the rest: RANSAC's bound over all N at eps = 0.088 is about
  // 13000 (the budget, 10000), while U_32, all inliers and all of the 30 samples, needs none more.
  prosac.set_best([](int j) { return j < 40 || j % 20 == 0; }, 0.9999, 10000);
  CHECK(prosac.trials_needed(t) <= t);
  // A best pose whose inliers are not among the best-scored: RANSAC's bound.
  prosac.set_best([](int j) { return j >= 500; }, 0.9999, 10000);
  CHECK(prosac.trials_needed(t) == napose::detail::needed_trials(0.5, 0.9999, 10000, 0.0, 3));
}

TEST_CASE("estimate: match scores (PROSAC) find the pose in far fewer trials") {
  Rng rng(29);
  constexpr int n = 300;
  const PixelScene s = pixel_scene(rng, n, 0.85, false);
  // Informative but imperfect scores: the inliers' mostly above the outliers'.
  std::vector<double> scores(n);
  for (int i = 0; i < n; ++i)
    scores[i] = s.is_outlier[i] ? uniform(rng, 0.0, 0.7) : uniform(rng, 0.4, 1.0);
  napose::RobustWorkspace ws;
  std::vector<std::uint8_t> mask_uniform(n), mask_a(n), mask_b(n);
  const napose::RobustOptions options;
  const napose::RobustResult uniform_result =
      napose::estimate(s.scene.view(), options, &ws, mask_uniform.data());
  const napose::RobustResult a =
      napose::estimate(s.scene.view(), options, &ws, mask_a.data(), scores.data());
  const napose::RobustResult b =
      napose::estimate(s.scene.view(), options, &ws, mask_b.data(), scores.data());
  REQUIRE(uniform_result.success());
  REQUIRE(a.success());
  CAPTURE(uniform_result.num_trials);
  CAPTURE(a.num_trials);
  CHECK(uniform_result.num_trials > 1000);
  CHECK(a.num_trials * 10 < uniform_result.num_trials);
  CHECK(degrees(rotation_error(a.pose.R, s.scene.R)) < 0.5);
  CHECK(degrees(rotation_error(a.pose.R, uniform_result.pose.R)) < 0.05);
  CHECK(std::abs(a.num_inliers - uniform_result.num_inliers) <= 2);
  // The same seed, the same answer.
  CHECK(a.pose.R == b.pose.R);
  CHECK(a.num_trials == b.num_trials);
  CHECK(mask_a == mask_b);
}

TEST_CASE("estimate with scores allocates nothing once its workspace is sized") {
  Rng rng(31);
  constexpr int n = 400;
  const PixelScene s = pixel_scene(rng, n, 0.75, false);
  std::vector<double> scores(n);
  for (int i = 0; i < n; ++i)
    scores[i] = s.is_outlier[i] ? uniform(rng, 0.0, 0.7) : uniform(rng, 0.4, 1.0);
  napose::RobustWorkspace ws;
  std::vector<std::uint8_t> mask(n);
  napose::RobustOptions options;
  napose::estimate(s.scene.view(), options, &ws, mask.data(), scores.data());  // sizes it
  for (std::uint64_t seed : {1u, 2u}) {
    options.seed = seed;
    const long before = g_new_calls.load();
    Eigen::internal::set_is_malloc_allowed(false);
    const napose::RobustResult r =
        napose::estimate(s.scene.view(), options, &ws, mask.data(), scores.data());
    Eigen::internal::set_is_malloc_allowed(true);
    CHECK(g_new_calls.load() - before == 0);
    CHECK(r.success());
  }
}

TEST_CASE("estimate: scores are checked by validate_scores()") {
  const std::vector<double> good = {0.5, 1.0, -2.0};
  CHECK_FALSE(napose::validate_scores(good.data(), 3));
  CHECK_FALSE(napose::validate_scores(nullptr, 3));
  for (double bad :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    const std::vector<double> scores = {0.5, bad, 1.0};
    const auto error = napose::validate_scores(scores.data(), 3);
    REQUIRE(error);
    CHECK(std::string(error->argument) == "scores");
    CHECK(error->index == 1);
  }
}

TEST_CASE("estimate: dense pure outliers are not significant, sparse true inliers are") {
  Rng rng(29);
  napose::RobustOptions options;
  options.max_trials = 2000;
  for (int n : {1000, 3000}) {
    CAPTURE(n);
    const PixelScene s = pixel_scene(rng, n, 1.0, false);
    napose::RobustWorkspace ws;
    std::vector<std::uint8_t> mask(static_cast<std::size_t>(n));
    const napose::RobustResult r = napose::estimate(s.scene.view(), options, &ws, mask.data());
    CHECK_FALSE(r.success());
    CHECK(r.log10_nfa > std::log10(options.max_nfa));
    // At this density chance gathers min_inliers (6) and more: the test is what refuses.
    CHECK(r.num_inliers >= options.min_inliers);
    CHECK(r.pose.status == napose::Status::kNotSignificant);
  }
  // 8 inliers among 80 matches: significant, and the same pose without the test.
  PixelScene s = pixel_scene(rng, 80, 0.0, false);
  for (int i = 8; i < 80; ++i)
    s.scene.set_d(i, Eigen::Vector2d(uniform(rng, 0.0, 640.0), uniform(rng, 0.0, 480.0)));
  napose::RobustWorkspace ws;
  std::vector<std::uint8_t> mask(80);
  const napose::RobustResult r = napose::estimate(s.scene.view(), {}, &ws, mask.data());
  REQUIRE(r.success());
  CHECK(degrees(rotation_error(r.pose.R, s.scene.R)) < 1.0);
  CHECK(r.log10_nfa < -3.0);
  options = {};
  options.max_nfa = std::numeric_limits<double>::infinity();
  const napose::RobustResult untested = napose::estimate(s.scene.view(), options, &ws, mask.data());
  CHECK(untested.success());
  CHECK(untested.log10_nfa == r.log10_nfa);
}

}  // namespace napose_test::test_estimate

namespace napose_test::test_estimate {

TEST_CASE("estimate with a gravity prior: the pose through 50-90 % outliers, the prior held") {
  Rng rng(41);
  for (const double ratio : {0.5, 0.7, 0.8, 0.9}) {
    for (int trial = 0; trial < 4; ++trial) {
      const PixelScene s = pixel_scene(rng, 300, ratio, trial % 2 == 1);
      napose::RobustOptions options;
      options.gravity = exact_prior(s.scene.R, trial % 2 ? Eigen::Vector3d::UnitZ() : gauss3(rng));
      for (const napose::FinalRefinement refinement :
           {napose::FinalRefinement::kMl, napose::FinalRefinement::kObjectSpace,
            napose::FinalRefinement::kNone}) {
        options.final_refinement = refinement;
        napose::RobustWorkspace ws;
        std::vector<std::uint8_t> mask(300);
        const napose::RobustResult r = napose::estimate(s.scene.view(), options, &ws, mask.data());
        CAPTURE(ratio);
        CAPTURE(trial);
        CAPTURE(to_string(refinement));
        REQUIRE(r.success());
        CHECK(r.pose.method == napose::Method::kUpright);
        CHECK(prior_error(r.pose.R, *options.gravity) < 1e-9);
        CHECK(degrees(rotation_error(r.pose.R, s.scene.R)) < 0.5);
        CHECK(relative_error(r.pose.t, s.scene.t) < 0.02);
        int found = 0, true_inliers = 0, wrong = 0;
        for (int i = 0; i < 300; ++i) {
          true_inliers += !s.is_outlier[i];
          found += !s.is_outlier[i] && mask[i];
          wrong += s.is_outlier[i] && mask[i];
        }
        CHECK(found >= true_inliers - 2);
        CHECK(wrong <= 2);
      }
    }
  }
}

TEST_CASE("estimate with a gravity prior: the closed form on the inliers, fewer trials") {
  Rng rng(43);
  long long with_prior = 0, without = 0;
  for (int trial = 0; trial < 6; ++trial) {
    const PixelScene s = pixel_scene(rng, 300, 0.8, false);
    napose::RobustOptions options;
    options.final_refinement = napose::FinalRefinement::kObjectSpace;
    napose::RobustWorkspace ws;
    std::vector<std::uint8_t> mask(300), mask_prior(300);
    const napose::RobustResult free = napose::estimate(s.scene.view(), options, &ws, mask.data());
    options.gravity = exact_prior(s.scene.R, gauss3(rng));
    const napose::RobustResult r =
        napose::estimate(s.scene.view(), options, &ws, mask_prior.data());
    REQUIRE(free.success());
    REQUIRE(r.success());
    without += free.num_trials;
    with_prior += r.num_trials;
    // kObjectSpace with the prior: solve_upright() on the inliers it reports.
    std::vector<double> weights(mask_prior.begin(), mask_prior.end());
    napose::Correspondences inliers = s.scene.view();
    inliers.weights = weights.data();
    const napose::PoseResult upright = napose::solve_upright(inliers, *options.gravity);
    CHECK(degrees(rotation_error(upright.R, r.pose.R)) < 1e-9);
    CHECK(relative_error(upright.t, r.pose.t) < 1e-9);
  }
  // The stopping rule at eps = 0.2: about 1 / 0.04 trials per good sample of 2 against 1 / 0.008
  // for samples of 3.
  CAPTURE(with_prior);
  CAPTURE(without);
  CHECK(2 * with_prior < without);
}

TEST_CASE("estimate with a gravity prior: bearings, scores (PROSAC's samples of 2), same seed") {
  Rng rng(47);
  const PixelScene s = pixel_scene(rng, 300, 0.8, false);
  std::vector<double> bearings(3 * 300), scores(300);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector2d d = s.scene.view().d(i);
    Eigen::Map<Eigen::Vector3d>(bearings.data() + 3 * i) = Eigen::Vector3d(d.x(), d.y(), 1.0);
    scores[i] = (s.is_outlier[i] ? 0.0 : 0.5) + uniform(rng, 0.0, 1.0);
  }
  napose::BearingCorrespondences c;
  c.object_points = s.scene.object.data();
  c.bearings = bearings.data();
  c.n = 300;
  napose::RobustOptions options;
  options.max_error_rad = 4.0 / 800.0;
  options.final_refinement = napose::FinalRefinement::kObjectSpace;
  options.gravity = exact_prior(s.scene.R, Eigen::Vector3d(0.2, -1.0, 0.3));
  napose::RobustWorkspace ws;
  std::vector<std::uint8_t> mask(300), again_mask(300), scored_mask(300);
  const napose::RobustResult r = napose::estimate(c, nullptr, options, &ws, mask.data());
  REQUIRE(r.success());
  CHECK(prior_error(r.pose.R, *options.gravity) < 1e-9);
  CHECK(degrees(rotation_error(r.pose.R, s.scene.R)) < 0.5);
  const napose::RobustResult again = napose::estimate(c, nullptr, options, &ws, again_mask.data());
  CHECK(again.pose.R == r.pose.R);
  CHECK(again.pose.t == r.pose.t);
  CHECK(again.num_trials == r.num_trials);
  CHECK(again_mask == mask);
  const napose::RobustResult scored =
      napose::estimate(c, nullptr, options, &ws, scored_mask.data(), scores.data());
  REQUIRE(scored.success());
  CHECK(prior_error(scored.pose.R, *options.gravity) < 1e-9);
  CHECK(scored.num_trials < r.num_trials);
  CHECK(degrees(rotation_error(scored.pose.R, s.scene.R)) < 0.5);
}

TEST_CASE("PROSAC with samples of 2: the growth function's order, then uniformly") {
  constexpr int N = 40, T_N = 1000;
  // T_n = T_N C(n, 2) / C(N, 2), T'_2 = 1, T'_{n+1} = T'_n + ceil(T_{n+1} - T_n).
  std::vector<double> T_prime(N + 1, 0.0);
  double T_n = T_N * 2.0 / (40.0 * 39.0);
  T_prime[2] = 1.0;
  for (int n = 2; n < N; ++n) {
    const double next = T_N * (n + 1.0) * n / (40.0 * 39.0);
    T_prime[n + 1] = T_prime[n] + std::ceil(next - T_n);
    T_n = next;
  }
  std::vector<int> drawn(N, 0);
  napose::detail::Prosac prosac(N, 2, T_N, drawn.data());
  napose::detail::Sampler sampler(5);
  bool as_the_paper = true;
  int n = 2, t = 1;
  for (; t <= static_cast<int>(T_prime[N]); ++t) {
    while (T_prime[n] < t) ++n;
    const std::array<int, 3> s = prosac.draw(&sampler, t);
    as_the_paper &= s[1] == n - 1 && s[0] >= 0 && s[0] < n - 1 && s[2] == -1;
  }
  CHECK(as_the_paper);
  std::vector<int> uniform(N, 0);
  for (int k = 0; k < 4000; ++k, ++t) {
    const std::array<int, 3> s = prosac.draw(&sampler, t);
    CHECK(s[0] != s[1]);
    ++uniform[static_cast<std::size_t>(s[0])];
    ++uniform[static_cast<std::size_t>(s[1])];
  }
  // 8000 draws over 40 positions: 200 each on average, sd 14.
  CHECK(*std::min_element(uniform.begin(), uniform.end()) > 130);
  CHECK(*std::max_element(uniform.begin(), uniform.end()) < 270);
  // k = log(1 - confidence) / log(1 - eps^2 (1 - rejection)).
  CHECK(napose::detail::needed_trials(0.2, 0.99, 100000, 0.5, 2) ==
        static_cast<int>(std::ceil(std::log(0.01) / std::log(1.0 - 0.02))));
}

TEST_CASE("estimate with a gravity prior: checked, and allocates nothing once sized") {
  napose::RobustOptions o;
  o.final_refinement = napose::FinalRefinement::kObjectSpace;
  o.gravity = napose::GravityPrior{};  // gravity_cam zero
  const auto name = [&] { return std::string(o.check()->argument); };
  REQUIRE(o.check());
  CHECK(name() == "gravity_cam");
  o.gravity->gravity_cam = Eigen::Vector3d(0.0, NAN, 1.0);
  CHECK(name() == "gravity_cam");
  o.gravity->gravity_cam = Eigen::Vector3d(0.0, 1.0, 0.0);
  o.gravity->up_world = Eigen::Vector3d::Zero();
  CHECK(name() == "up_world");
  o.gravity->up_world = Eigen::Vector3d(INFINITY, 0.0, 0.0);
  CHECK(name() == "up_world");
  o.gravity->up_world = Eigen::Vector3d::UnitZ();
  CHECK_FALSE(o.check());
  o.final_refinement = napose::FinalRefinement::kMl;
  CHECK_FALSE(o.check());

  Rng rng(53);
  const PixelScene s = pixel_scene(rng, 300, 0.7, false);
  napose::RobustWorkspace ws;
  std::vector<std::uint8_t> mask(300);
  napose::RobustOptions options;
  options.final_refinement = napose::FinalRefinement::kObjectSpace;
  options.gravity = exact_prior(s.scene.R, Eigen::Vector3d::UnitY());
  napose::estimate(s.scene.view(), options, &ws, mask.data());  // sizes the workspace
  for (const napose::FinalRefinement refinement :
       {napose::FinalRefinement::kObjectSpace, napose::FinalRefinement::kMl}) {
    options.seed = 9;
    options.final_refinement = refinement;
    const long before = g_new_calls.load();
    Eigen::internal::set_is_malloc_allowed(false);
    const napose::RobustResult r = napose::estimate(s.scene.view(), options, &ws, mask.data());
    Eigen::internal::set_is_malloc_allowed(true);
    CHECK(g_new_calls.load() - before == 0);
    CHECK(r.success());
  }
}

TEST_CASE("estimate with a gravity prior: ml is the maximum-likelihood pose that holds the prior") {
  Rng rng(59);
  for (int trial = 0; trial < 6; ++trial) {
    const PixelScene s = pixel_scene(rng, 300, 0.6, trial % 2 == 1);
    napose::RobustOptions options;
    options.gravity = exact_prior(s.scene.R, gauss3(rng));
    napose::RobustWorkspace ws;
    std::vector<std::uint8_t> mask(300), mask_object_space(300);
    const napose::RobustResult r = napose::estimate(s.scene.view(), options, &ws, mask.data());
    REQUIRE(r.success());
    CHECK(prior_error(r.pose.R, *options.gravity) < 1e-9);
    // Stationary on the 4-DOF family: no turn about the camera's up nor shift of t lowers the
    // pixel cost on its inliers.
    const double cost = pixel_cost(s.scene, mask, r.pose.R, r.pose.t);
    const Eigen::Vector3d up = -options.gravity->gravity_cam.normalized();
    for (const double step : {-1e-5, 1e-5}) {
      CHECK(cost <= pixel_cost(s.scene, mask, exp_so3(step * up) * r.pose.R, r.pose.t));
      for (int k = 0; k < 3; ++k)
        CHECK(cost <= pixel_cost(s.scene, mask, r.pose.R,
                                 r.pose.t + step * r.pose.t.norm() * Eigen::Vector3d::Unit(k)));
    }
    // ... and no higher than object_space's pose (least J under the prior) on the same inliers.
    options.final_refinement = napose::FinalRefinement::kObjectSpace;
    const napose::RobustResult object_space =
        napose::estimate(s.scene.view(), options, &ws, mask_object_space.data());
    REQUIRE(object_space.success());
    CHECK(cost <=
          pixel_cost(s.scene, mask, object_space.pose.R, object_space.pose.t) * (1.0 + 1e-12));
    CHECK(degrees(rotation_error(r.pose.R, s.scene.R)) < 0.5);
  }
}

TEST_CASE("refine_residuals_upright: converges within the prior, covariance of rank 4") {
  Rng rng(61);
  const PixelScene s = pixel_scene(rng, 100, 0.0, false);
  napose::Camera camera;
  camera.fx = camera.fy = 800.0;
  camera.cx = 320.0;
  camera.cy = 240.0;
  const napose::Correspondences c = s.scene.view();
  const Eigen::Vector3d up = (s.scene.R * Eigen::Vector3d(0.3, 0.1, 1.0)).normalized();
  // A start that holds the prior: 2 degrees about the camera's up, t off by 5 %.
  const Eigen::Matrix3d R0 = exp_so3(0.035 * up) * s.scene.R;
  const Eigen::Vector3d t0 = 1.05 * s.scene.t;
  const napose::RefineResult r =
      napose::refine_residuals_upright(c, napose::detail::PixelResidual{c, camera}, R0, t0, up, {});
  REQUIRE(r.success());
  CHECK((r.R * s.scene.R.transpose() * up - up).norm() < 1e-9);
  CHECK(degrees(rotation_error(r.R, s.scene.R)) < 0.2);
  CHECK(r.dof == 2 * 100 - 4);
  // Rotations about axes orthogonal to the camera's up have no variance.
  const Eigen::Vector3d across = up.cross(Eigen::Vector3d::UnitX()).normalized();
  const Eigen::Matrix3d rotation_covariance = r.covariance.topLeftCorner<3, 3>();
  CHECK(across.dot(rotation_covariance * across) < 1e-12 * up.dot(rotation_covariance * up));
  CHECK(up.dot(rotation_covariance * up) > 0.0);
  // The unconstrained refinement from the result (two more angles free) lowers the cost and moves
  // the rotation only by the noise (1 px).
  const napose::RefineResult free = napose::refine(c, camera, r.R, r.t);
  REQUIRE(free.success());
  CHECK(free.cost <= r.cost);
  CHECK(degrees(rotation_error(free.R, r.R)) < 0.2);
}

}  // namespace napose_test::test_estimate
