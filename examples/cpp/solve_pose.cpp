// solve_pose: the pose of a camera from eight synthetic 2D-3D correspondences, with napose as an
// installed CMake package (find_package(napose), target napose::napose).
//
// The points are a fixed set in the world frame; their pixels are made in this program from a
// known pose cam_from_world (X_cam = R p + t) and intrinsics K. napose solves the pose back from
// the pixels; the program prints it and its error against the known pose. Then the same with a
// camera with radial-tangential distortion (solve and robust estimation through the camera
// model), and a batch of problems solved on two threads. It exits with status 1 when an error is
// not at the level of rounding (noise-free data: every method of napose but the closed forms on
// their own is exact).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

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
  bool exact = pose.success() && rotation_error < 1e-9 && translation_error < 1e-9;
  const auto check = [&](const char* what, const napose::PoseResult& r) {
    const double dR = napose::rotation_vector(r.R * R_true.transpose()).norm();
    const double dt = (r.t - t_true).norm() / t_true.norm();
    std::printf("%s: status %s, rotation error %.3g rad, translation %.3g, rms %.3g px\n", what,
                napose::to_string(r.status), dR, dt, r.reprojection_rms);
    exact = exact && r.success() && dR < 1e-8 && dt < 1e-8;
  };

  // A camera with OpenCV's radial-tangential distortion (k1 k2 p1 p2 k3): its pixels.
  const double dist[] = {-0.28, 0.07, 1e-3, -5e-4, 0.01};
  napose::Camera camera;
  if (const auto error =
          napose::make_camera(napose::Camera::Model::kRadialTangential, K, dist, 5, &camera)) {
    std::printf("%s: %s\n", error->argument, error->problem);
    return 1;
  }
  double distorted[n * 2];
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d X =
        R_true * Eigen::Map<const Eigen::Vector3d>(object_points + 3 * i) + t_true;
    Eigen::Map<Eigen::Vector2d>(distorted + 2 * i) = napose::project(camera, X);
  }
  napose::Correspondences cd = c;
  cd.image_points = distorted;
  napose::CameraSolveWorkspace solve_ws;
  napose::UnprojectFailure failure;
  check("radtan solve", napose::solve(cd, camera, {}, &solve_ws, &failure));
  if (failure.row >= 0) {
    std::printf("pixel %d cannot be unprojected (%s)\n", failure.row,
                napose::to_string(failure.status));
    return 1;
  }
  napose::CameraRobustWorkspace robust_ws;
  unsigned char inliers[n];
  const napose::RobustResult robust = napose::estimate(cd, camera, {}, &robust_ws, inliers);
  std::printf("radtan estimate: %d inliers of %d\n", robust.num_inliers, n);
  check("radtan estimate", robust.pose);

  // A batch: the pinhole problem three times over, solved on two threads.
  const int B = 3;
  std::vector<double> batch_points, batch_pixels;
  std::vector<std::int64_t> offsets = {0};
  for (int b = 0; b < B; ++b) {
    batch_points.insert(batch_points.end(), object_points, object_points + 3 * n);
    batch_pixels.insert(batch_pixels.end(), pixels, pixels + 2 * n);
    offsets.push_back(offsets.back() + n);
  }
  napose::Batch batch;
  batch.object_points = batch_points.data();
  batch.image_points = batch_pixels.data();
  batch.offsets = offsets.data();
  batch.num_problems = B;
  batch.normalizations = &c.normalization;
  batch.num_normalizations = 1;
  std::vector<napose::PoseResult> poses(B);
  const auto batch_error = napose::solve_batch(
      batch, {}, {2}, [&](std::int64_t b, const napose::PoseResult& r) { poses[b] = r; });
  if (batch_error) {
    std::printf("problem %lld: %s: %s\n", static_cast<long long>(batch_error->problem),
                batch_error->error.argument, batch_error->error.problem);
    return 1;
  }
  for (const napose::PoseResult& r : poses) check("batch", r);
  return exact ? 0 : 1;
}
