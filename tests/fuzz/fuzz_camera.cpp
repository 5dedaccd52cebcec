// fuzz_camera.cpp: libFuzzer harness of the camera models (camera.hpp): make_camera() with any
// parameters and coefficient counts, then project() and unproject() as Camera.project and
// Camera.unproject call them (validate_points() / validate_pixels() first).
//
// Properties: make_camera() refuses with an error naming one of its arguments and leaves the camera
// alone, or builds a camera with fx, fy > 0 and a valid range 0 < max_angle <= pi. A point in the
// valid range projects to a pixel; unproject() of a pixel ends (libFuzzer's -timeout catches a
// hang) with a unit bearing on kOk and NaN otherwise, and project(unproject(pixel)) returns to the
// pixel within 1e-9 px relative to its distance from the principal point, plus 4 times what
// rounding the bearing by 8 ulp either way moves the pixel by (the model's own conditioning; no
// bound when that leaves the valid range), as in tests/python/test_fuzz.py.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

#include <Eigen/Core>

#include "fuzz_input.hpp"
#include "napose/camera.hpp"

namespace fuzz_camera {

namespace {

using napose::Camera;
using napose::fuzz::Input;

constexpr double kUnprojectTolPx = 1e-9;
constexpr double kEps = std::numeric_limits<double>::epsilon();

bool named_argument(const char* argument) {
  for (const char* name : {"fx", "fy", "cx", "cy", "skew", "dist", "K"})
    if (std::strcmp(argument, name) == 0) return true;
  return false;
}

// The bearing b of `pixel` (status kOk) projects back onto it.
void check_round_trip(const Camera& camera, const Eigen::Vector2d& pixel,
                      const Eigen::Vector3d& b) {
  const Eigen::Vector2d back = napose::project(camera, b);
  double floor = 0.0;
  for (int k = 0; k < 6; ++k) {
    Eigen::Vector3d nudged = b;
    nudged(k % 3) += (k < 3 ? 8.0 : -8.0) * kEps;
    const double step = napose::in_valid_range(camera, nudged)
                            ? (napose::project(camera, nudged) - back).norm()
                            : std::numeric_limits<double>::infinity();
    // A NaN pixel of a nudged bearing in the valid range fails the check, as in test_fuzz.py.
    floor = std::isnan(floor) || std::isnan(step) ? std::numeric_limits<double>::quiet_NaN()
                                                  : std::fmax(floor, step);
  }
  const double offset = (pixel - Eigen::Vector2d(camera.cx, camera.cy)).norm();
  const double residual = (back - pixel).norm();
  if (!(residual <= kUnprojectTolPx * (1.0 + offset) + 4.0 * floor)) {
    std::fprintf(stderr, "pixel (%.17g, %.17g) -> (%.17g, %.17g): residual %.17g, floor %.17g\n",
                 pixel.x(), pixel.y(), back.x(), back.y(), residual, floor);
    NAPOSE_FUZZ_CHECK(!"project(unproject(pixel)) differs from the pixel");
  }
}

// unproject() of a finite pixel: a unit bearing (round trip checked) or NaN with a status.
void check_unproject(const Camera& camera, const Eigen::Vector2d& pixel) {
  Eigen::Vector3d b;
  const napose::UnprojectStatus status = napose::unproject(camera, pixel, &b);
  if (status != napose::UnprojectStatus::kOk) {
    NAPOSE_FUZZ_CHECK(status == napose::UnprojectStatus::kNotConverged ||
                      status == napose::UnprojectStatus::kOutOfRange ||
                      status == napose::UnprojectStatus::kOverflow);
    NAPOSE_FUZZ_CHECK(b.array().isNaN().all());
    return;
  }
  NAPOSE_FUZZ_CHECK(b.allFinite() && std::fabs(b.norm() - 1.0) <= 1e-12);
  check_round_trip(camera, pixel, b);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in(data, size);
  const auto model = static_cast<Camera::Model>(in.byte() % 3);
  int count;
  if (in.byte() % 4 == 0) {
    count = in.integer(0, 8);  // any count: refused unless the model takes it
  } else if (model == Camera::Model::kPinhole) {
    count = 0;
  } else if (model == Camera::Model::kFisheye) {
    count = 4;
  } else {
    constexpr int kRadtanCounts[] = {4, 5, 8};
    count = kRadtanCounts[in.byte() % 3];
  }
  std::array<double, 8> coefficients{};
  for (int i = 0; i < count; ++i) {
    // Ordinary coefficients, and ones at the model's limits (strong barrel, a vanishing rational
    // denominator, folding tangential terms) up to 1e12.
    coefficients[static_cast<std::size_t>(i)] = in.byte() % 3 == 0 ? in.small(2.0) : in.real(1.0);
  }
  Camera camera;
  camera.fx = -1.0;  // make_camera() leaves it alone on error
  const double focal = in.flag() ? in.positive() : in.real(1e3);
  const auto error = napose::make_camera(
      model, focal, in.flag() ? focal : in.real(1e3), in.real(1e3), in.real(1e3),
      in.flag() ? 0.0 : in.real(10.0), coefficients.data(), count, &camera);
  if (error) {
    NAPOSE_FUZZ_CHECK(named_argument(error->argument));
    NAPOSE_FUZZ_CHECK(camera.fx == -1.0);
    return 0;
  }
  NAPOSE_FUZZ_CHECK(camera.fx > 0.0 && camera.fy > 0.0);
  const double max_angle = napose::max_angle(camera);
  NAPOSE_FUZZ_CHECK(max_angle > 0.0 && max_angle <= napose::kPi);

  const int num_points = in.integer(0, 12);
  for (int i = 0; i < num_points; ++i) {
    // A direction at any angle from the optical axis, of length 1e-12 .. 1e12, or raw numbers.
    Eigen::Vector3d X;
    if (in.byte() % 4 == 0) {
      X << in.real(1.0), in.real(1.0), in.real(1.0);
    } else {
      const double angle = (0.5 + in.small(0.5)) * napose::kPi;
      const double azimuth = in.small(napose::kPi);
      X << std::sin(angle) * std::cos(azimuth), std::sin(angle) * std::sin(azimuth),
          std::cos(angle);
      X *= in.positive();
    }
    if (napose::validate_points(camera, X.data(), 1)) continue;
    NAPOSE_FUZZ_CHECK(napose::in_valid_range(camera, X));
    const Eigen::Vector2d pixel = napose::project(camera, X);
    // The model itself may overflow (coefficients of 1e12 far off axis): then no pixel to invert.
    if (pixel.allFinite()) check_unproject(camera, pixel);
  }
  const int num_pixels = in.integer(0, 12);
  for (int i = 0; i < num_pixels; ++i) {
    const double spread = std::pow(10.0, in.integer(-6, 12));
    const Eigen::Vector2d pixel(camera.cx + spread * in.real(1.0),
                                camera.cy + spread * in.real(1.0));
    if (napose::validate_pixels(pixel.data(), 1)) continue;
    check_unproject(camera, pixel);
  }
  return 0;
}

}  // namespace fuzz_camera
