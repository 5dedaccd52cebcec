// solve_pose: the pose of a camera from eight synthetic 2D-3D correspondences, with napose as an
// installed CMake package (find_package(napose), target napose::napose).
//
// The points are a fixed set in the world frame; their pixels are made in this program from a
// known pose cam_from_world (X_cam = R p + t) and intrinsics K. napose solves the pose back from
// the pixels; the program prints it and its error against the known pose, and exits with status 1
// when the error is not at the level of rounding (noise-free data: every method of napose but the
// closed forms on their own is exact).
#include <cmath>
#include <cstdio>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "napose/napose.hpp"

int main() {
  constexpr int n = 8;
  // Object points in the world frame (metres), not coplanar.
  const double object_points[n * 3] = {-0.5, -0.4, 0.1, 0.6,  -0.3, -0.2, 0.4, 0.5,
                                       0.3,  -0.3, 0.6, -0.1, 0.1,  0.0,  0.5, -0.6,
                                       0.1,  -0.4, 0.2, -0.6, -0.5, 0.5,  0.2, 0.0};

  // The known pose: a rotation of 0.4 rad about (1, 2, 3), the object 5 m in front of the camera.
  const Eigen::Matrix3d R_true =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1.0, 2.0, 3.0).normalized()).toRotationMatrix();
  const Eigen::Vector3d t_true(0.2, -0.1, 5.0);
  Eigen::Matrix3d K;
  K << 800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0;

  // Their pixels: u = K X_cam / z_cam.
  double pixels[n * 2];
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d X =
        R_true * Eigen::Map<const Eigen::Vector3d>(object_points + 3 * i) + t_true;
    const Eigen::Vector3d u = K * (X / X.z());
    pixels[2 * i] = u.x();
    pixels[2 * i + 1] = u.y();
  }

  napose::Correspondences c;  // a view of the arrays, no copy
  c.object_points = object_points;
  c.image_points = pixels;
  c.n = n;
  if (const auto error = napose::validate_intrinsics(K)) {
    std::printf("K: %s\n", error->problem);
    return 1;
  }
  c.normalization = napose::CameraNormalization::from_intrinsics(K);
  if (const auto error = napose::validate(c)) {
    std::printf("%s: %s (row %d)\n", error->argument, error->problem, error->index);
    return 1;
  }

  const napose::PoseResult pose = napose::solve(c, {napose::Method::kAuto});
  const Eigen::Vector3d rvec = napose::rotation_vector(pose.R);
  std::printf("status: %s, method: %s, iterations: %d\n", napose::to_string(pose.status),
              napose::to_string(pose.method), pose.iterations);
  std::printf("rvec: [%.9f, %.9f, %.9f] rad\n", rvec.x(), rvec.y(), rvec.z());
  std::printf("t:    [%.9f, %.9f, %.9f] m\n", pose.t.x(), pose.t.y(), pose.t.z());
  std::printf("reprojection_rms: %.3g px\n", pose.reprojection_rms);

  const double rotation_error = napose::rotation_vector(pose.R * R_true.transpose()).norm();
  const double translation_error = (pose.t - t_true).norm() / t_true.norm();
  std::printf("error vs the known pose: rotation %.3g rad, translation %.3g (relative)\n",
              rotation_error, translation_error);
  const bool exact = pose.success() && rotation_error < 1e-9 && translation_error < 1e-9;
  return exact ? 0 : 1;
}
