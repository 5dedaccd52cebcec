// Robust estimation from the pixels of a distorting camera (estimate_camera.hpp): a pixel the
// camera cannot unproject is an outlier, counted in num_unprojectable, and the pose is the one
// found without it.
#include <doctest/doctest.h>

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "cameras.hpp"
#include "napose/estimate_camera.hpp"
#include "scene.hpp"

namespace napose_test::test_estimate_camera {

TEST_CASE("estimate from camera pixels: pixels the camera cannot unproject are outliers") {
  const napose::Camera camera = make(napose::Camera::Model::kFisheye, 300.0, 300.0, 640.0, 512.0,
                                     0.0, {0.03, -0.008, 0.0012, -0.0001});
  Rng rng(11);
  Scene s = random_front_scene(rng, 60, 4.0);
  std::vector<double> pixels(2 * 60);
  for (int i = 0; i < 60; ++i) {
    Eigen::Map<Eigen::Vector2d>(pixels.data() + 2 * i) =
        napose::project(camera, s.camera_point(i)) + 0.5 * Eigen::Vector2d(gauss(rng), gauss(rng));
  }
  for (int i = 0; i < 8; ++i)  // wrong matches inside the image
    Eigen::Map<Eigen::Vector2d>(pixels.data() + 2 * i) =
        Eigen::Vector2d(uniform(rng, 0.0, 1280.0), uniform(rng, 0.0, 1024.0));
  const std::vector<int> absurd = {9, 30, 51};
  for (int i : absurd) {
    Eigen::Map<Eigen::Vector2d>(pixels.data() + 2 * i) = Eigen::Vector2d(1e12, -1e12);
    Eigen::Vector3d bearing;
    REQUIRE(napose::unproject(camera, Eigen::Vector2d(1e12, -1e12), &bearing) !=
            napose::UnprojectStatus::kOk);
  }
  napose::Correspondences c = s.view();
  c.image_points = pixels.data();
  napose::CameraRobustWorkspace ws;
  std::vector<std::uint8_t> mask(60);
  const napose::RobustResult r =
      napose::estimate(c, camera, napose::RobustOptions{}, &ws, mask.data());
  REQUIRE(r.success());
  CHECK(r.num_unprojectable == 3);
  for (int i : absurd) CHECK(mask[static_cast<std::size_t>(i)] == 0);
  CHECK(r.num_inliers >= 49);
  CHECK(rotation_error(r.pose.R, s.R) < 1e-2);
  CHECK(relative_error(r.pose.t, s.t) < 1e-2);
  CHECK(r.pose.reprojection_rms < 2.0);
}

}  // namespace napose_test::test_estimate_camera
