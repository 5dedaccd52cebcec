// fuzz_ml_refine.cpp: libFuzzer harness of napose::refine() (refine.hpp), on pixels of a
// camera (pinhole, radial-tangential or fisheye, built by make_camera()) and on bearings, called as
// the Python bindings refine() / refine_bearings() call it: options checked (validate()), the start
// checked (validate_rotation(), t finite), validate() of the view, then refine(). The start is
// the scene's pose perturbed, or arbitrary numbers; the images get outliers, NaN and extreme values
// in some rows (fuzz_input.hpp).
//
// Properties: a status; iterations within [0, max_iterations]; on success a rotation, a finite
// translation, every point of positive weight in the camera's valid range (bearings: b . X > 0),
// a finite cost >= 0, the reprojection_rms the pose has (pixels through the camera model; tangent
// units for bearings), recomputed here, and a symmetric covariance where it is finite; a second
// call gives the same bits.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "fuzz_input.hpp"
#include "napose/camera.hpp"
#include "napose/refine.hpp"
#include "napose/so3.hpp"
#include "napose/validate.hpp"

namespace fuzz_ml_refine {

namespace {

using napose::fuzz::Input;

napose::RefineOptions decode_options(Input& in) {
  napose::RefineOptions o;
  o.loss = static_cast<napose::Loss>(in.byte() % 5);  // 4: an unknown loss, refused by validate()
  if (in.flag()) o.loss_scale = in.flag() ? in.positive() : in.real(2.0);
  if (in.flag()) o.max_iterations = in.integer(-1, 200);
  if (in.flag()) o.sigma = in.flag() ? in.positive() : in.real(1.0);
  return o;
}

// The scene's pose, perturbed by a rotation of up to ~0.3 rad and a shift, or arbitrary numbers.
void decode_start(Input& in, const napose::fuzz::Scene& scene, Eigen::Matrix3d* R,
                  Eigen::Vector3d* t) {
  if (in.byte() % 8 == 0) {
    for (int k = 0; k < 9; ++k) (*R)(k / 3, k % 3) = in.real(1.0);
    *t << in.real(10.0), in.real(10.0), in.real(10.0);
    return;
  }
  const double size = 0.3 * std::pow(10.0, -in.integer(0, 6));
  *R = napose::rotation_from_vector(
           Eigen::Vector3d(in.small(size), in.small(size), in.small(size))) *
       scene.R;
  *t = scene.t +
       size * scene.t.norm() * Eigen::Vector3d(in.small(1.0), in.small(1.0), in.small(1.0));
}

bool same_result(const napose::RefineResult& a, const napose::RefineResult& b) {
  using napose::fuzz::same_bits;
  return same_bits(a.R, b.R) && same_bits(a.t, b.t) && a.status == b.status &&
         a.iterations == b.iterations && same_bits(a.cost, b.cost) &&
         same_bits(a.reprojection_rms, b.reprojection_rms) && a.num_inliers == b.num_inliers &&
         a.dof == b.dof && same_bits(a.sigma, b.sigma) && same_bits(a.covariance, b.covariance) &&
         same_bits(a.camera_center_covariance, b.camera_center_covariance);
}

template <int N>
bool symmetric(const Eigen::Matrix<double, N, N>& A) {
  return (A - A.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * A.cwiseAbs().maxCoeff();
}

// refine() runs refine() on the view c; error(i, X) is the squared residual of a point, which
// checks that it is in range (fuzz_input.hpp); size that of check_rms().
template <class View, class Refine, class Error>
void check_refine(const View& c, const napose::RefineOptions& o, const Refine& refine,
                  const Error& error, double size) {
  const napose::RefineResult r = refine();
  NAPOSE_FUZZ_CHECK(napose::fuzz::valid_status(r.status));
  NAPOSE_FUZZ_CHECK(r.iterations >= 0 && r.iterations <= o.max_iterations);
  NAPOSE_FUZZ_CHECK(r.num_inliers >= 0 && r.num_inliers <= c.n);
  if (r.success()) {
    napose::fuzz::check_rotation(r.R, r.t);
    NAPOSE_FUZZ_CHECK(std::isfinite(r.cost) && r.cost >= 0.0);
    NAPOSE_FUZZ_CHECK(r.dof == 2 * r.num_inliers - 6);
    if (r.covariance.allFinite()) NAPOSE_FUZZ_CHECK(symmetric<6>(r.covariance));
    if (r.camera_center_covariance.allFinite())
      NAPOSE_FUZZ_CHECK(symmetric<3>(r.camera_center_covariance));
    napose::fuzz::check_rms(r.reprojection_rms, napose::fuzz::recomputed_rms(c, r.R, r.t, error),
                            size);
  }
  NAPOSE_FUZZ_CHECK(same_result(r, refine()));
}

void fuzz_pixels(Input& in, const napose::fuzz::Scene& scene, const napose::RefineOptions& options,
                 const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  const auto model = static_cast<napose::Camera::Model>(in.byte() % 3);
  std::array<double, 8> k{};
  const int count = model == napose::Camera::Model::kPinhole   ? 0
                    : model == napose::Camera::Model::kFisheye ? 4
                                                               : 5;
  for (int i = 0; i < count; ++i)
    k[static_cast<std::size_t>(i)] = in.byte() % 2 ? in.small(0.5) : in.real(1.0);
  const double f = in.positive();
  napose::Camera camera;
  if (napose::make_camera(model, f, f * (1.5 + in.small(1.0)), in.small(1e3), in.small(1e3),
                          in.flag() ? 0.0 : in.small(5.0), k.data(), count, &camera))
    return;
  std::vector<double> image(2 * static_cast<std::size_t>(scene.n));
  for (int i = 0; i < scene.n; ++i) {
    const Eigen::Vector3d X = Eigen::Map<const Eigen::Vector3d>(scene.X_cam.data() + 3 * i);
    Eigen::Map<Eigen::Vector2d>(image.data() + 2 * i) =
        napose::in_valid_range(camera, X) ? napose::project(camera, X)
                                          : Eigen::Vector2d(in.real(1e3), in.real(1e3));
  }
  napose::fuzz::corrupt(in, &image);
  const napose::Correspondences c = napose::fuzz::view_of<napose::Correspondences>(scene, image);
  if (napose::validate(c)) return;
  const auto error = [&](int i, const Eigen::Vector3d& X) {
    NAPOSE_FUZZ_CHECK(napose::in_valid_range(camera, X));
    return (napose::project(camera, X) - Eigen::Map<const Eigen::Vector2d>(c.image_points + 2 * i))
        .squaredNorm();
  };
  check_refine(
      c, options, [&] { return napose::refine(c, camera, R, t, options); }, error,
      napose::fuzz::max_abs(c.image_points, c.n, 2));
}

void fuzz_bearings(Input& in, const napose::fuzz::Scene& scene,
                   const napose::RefineOptions& options, const Eigen::Matrix3d& R,
                   const Eigen::Vector3d& t) {
  std::vector<double> bearings = scene.X_cam;
  napose::fuzz::corrupt(in, &bearings);
  const napose::BearingCorrespondences c =
      napose::fuzz::view_of<napose::BearingCorrespondences>(scene, bearings);
  if (napose::validate(c)) return;
  check_refine(
      c, options, [&] { return napose::refine(c, R, t, options); },
      napose::fuzz::bearing_error(c, true), 1.0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in(data, size);
  const bool bearings = in.flag();
  const napose::RefineOptions options = decode_options(in);
  if (options.check()) return 0;
  napose::fuzz::Scene scene = napose::fuzz::decode_scene(in);
  napose::fuzz::corrupt(in, &scene.object_points);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  decode_start(in, scene, &R, &t);
  if (napose::validate_rotation(R) || !t.allFinite()) return 0;
  if (bearings) {
    fuzz_bearings(in, scene, options, R, t);
  } else {
    fuzz_pixels(in, scene, options, R, t);
  }
  return 0;
}

}  // namespace fuzz_ml_refine
