// register_solve.cpp: napose._core.solve(), napose._core.solve_bearings() and the PoseResult they
// return.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/string_view.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>
#include <Eigen/Core>

#include "arguments.hpp"
#include "bindings.hpp"
#include "input_array.hpp"
#include "napose/camera.hpp"
#include "napose/pose.hpp"
#include "napose/so3.hpp"
#include "napose/solve.hpp"
#include "napose/status.hpp"
#include "pose_result.hpp"

namespace napose::bindings {

namespace {

constexpr Method kMethods[] = {Method::kAuto,       Method::kAffine,          Method::kPerspective,
                               Method::kAffineIter, Method::kPerspectiveIter, Method::kLhm};
constexpr Status kStatuses[] = {
    Status::kOk,           Status::kDegenerate,   Status::kPlanarUnsupported, Status::kTooFewPoints,
    Status::kNotConverged, Status::kBehindCamera, Status::kLocalMinimum};

using Matrix33View = nb::ndarray<nb::numpy, const double, nb::shape<3, 3>, nb::c_contig>;
using Vector3View = nb::ndarray<nb::numpy, const double, nb::shape<3>, nb::c_contig>;

std::string format_number(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", x);
  return buffer;
}

// LHM reads image points (solvers/lhm.hpp): not available for bearings.
constexpr bool available_for_bearings(Method method) { return method != Method::kLhm; }

std::string methods_list(bool bearings) {
  std::string names;
  for (Method method : kMethods) {
    if (bearings && !available_for_bearings(method)) continue;
    if (!names.empty()) names += ", ";
    names += to_string(method);
  }
  return names;
}

}  // namespace

Method parse_method(std::string_view name, bool bearings) {
  for (Method method : kMethods)
    if (name == to_string(method)) {
      if (bearings && !available_for_bearings(method))
        throw nb::value_error(("method: '" + std::string(name) +
                               "' is not available for bearings (expected one of " +
                               methods_list(true) + ")")
                                  .c_str());
      return method;
    }
  throw nb::value_error(("method: unknown method '" + std::string(name) + "' (expected one of " +
                         methods_list(bearings) + ")")
                            .c_str());
}

Status parse_status(std::string_view name) {
  for (Status status : kStatuses)
    if (name == to_string(status)) return status;
  throw nb::value_error(("status: unknown status '" + std::string(name) + "'").c_str());
}

PoseState pose_state(const PyPoseResult& r) {
  return PoseState(flat<9>(r.R.data()), flat<3>(r.t.data()), flat<3>(r.rvec.data()),
                   to_string(r.status), to_string(r.method), r.iterations, r.total_iterations,
                   r.cost, r.reprojection_rms, r.ambiguous, r.alternatives);
}

void set_pose_state(PyPoseResult* r, const PoseState& state) {
  const auto& [R, t, rvec, status, method, iterations, total_iterations, cost, reprojection_rms,
               ambiguous, alternatives] = state;
  std::copy(R.begin(), R.end(), r->R.data());
  std::copy(t.begin(), t.end(), r->t.data());
  std::copy(rvec.begin(), rvec.end(), r->rvec.data());
  r->status = parse_status(status);
  r->method = parse_method(method);
  r->iterations = iterations;
  r->total_iterations = total_iterations;
  r->cost = cost;
  r->reprojection_rms = reprojection_rms;
  r->ambiguous = ambiguous;
  r->alternatives = alternatives;
}

namespace {

// The options from the Python arguments (arguments.hpp), checked.
SolveOptions make_options(nb::handle method_arg, nb::handle tol_arg, nb::handle max_iterations_arg,
                          bool bearings = false) {
  SolveOptions options;
  options.method = parse_method(name_argument(method_arg, "method"), bearings);
  const std::optional<double> tol = optional_real_number(tol_arg, "tol");
  const int max_iterations = integer(max_iterations_arg, "max_iterations");
  if (tol) {
    if (!(std::isfinite(*tol) && *tol > 0.0))
      throw nb::value_error(
          ("tol: must be a finite number > 0 (got " + format_number(*tol) + ")").c_str());
    options.tol = *tol;
  }
  if (max_iterations < 1)
    throw nb::value_error(
        ("max_iterations: must be >= 1 (got " + std::to_string(max_iterations) + ")").c_str());
  options.max_iterations = max_iterations;
  return options;
}

// The weights argument, absent when None.
class OptionalWeights {
 public:
  explicit OptionalWeights(nb::handle weights) {
    if (!weights.is_none()) array_.emplace(weights, "weights", -1, 0);
  }
  const InputArray* get() const { return array_ ? &*array_ : nullptr; }

 private:
  std::optional<InputArray> array_;
};

// The arrays are taken as Python objects and read in place by InputArray (input_array.hpp), in
// the order napose.solve() documents them: object_points, image_points, weights, K.
PyPoseResult solve(nb::handle object_points_arg, nb::handle image_points_arg, nb::handle K_arg,
                   nb::handle weights_arg, nb::handle method, nb::handle tol,
                   nb::handle max_iterations) {
  const InputArray object_points(object_points_arg, "object_points", -1, 3);
  const InputArray image_points(image_points_arg, "image_points", -1, 2);
  const OptionalWeights weights(weights_arg);
  std::optional<InputArray> K;
  if (!K_arg.is_none()) K.emplace(K_arg, "K", 3, 3);
  const SolveOptions options = make_options(method, tol, max_iterations);
  Correspondences c = make_correspondences(object_points, image_points, weights.get());
  if (K) {
    const Eigen::Matrix3d intrinsics =
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(K->data());
    if (const auto error = validate_intrinsics(intrinsics)) raise_input_error(*error);
    c.normalization = CameraNormalization::from_intrinsics(intrinsics);
  }

  std::optional<InputError> error;
  std::optional<PyPoseResult> result;
  {
    nb::gil_scoped_release release;
    error = validate(c);
    if (!error) result.emplace(napose::solve(c, options));
  }
  if (error) raise_input_error(*error);
  return *result;
}

// Pixels of a camera with distortion. Each pixel is unprojected (camera.hpp); a radial-tangential
// camera then solves on the undistorted normalized points (the cost J of (4) in that plane), a
// fisheye on the bearings (the object-space cost, so sight rays beyond 90 degrees work). The
// reprojection error is measured where the pixels are: through the camera model, in pixels.
PyPoseResult solve_camera(const ObjectPoints& object_points, const ImagePoints& image_points,
                          const Camera& camera, const std::optional<Weights>& weights,
                          nb::handle method, nb::handle tol, nb::handle max_iterations) {
  const bool bearings = camera.model == Camera::Model::kFisheye;
  const SolveOptions options = make_options(method, tol, max_iterations, bearings);
  Correspondences c = make_correspondences(object_points, image_points, weights);
  std::optional<InputError> error = validate(c);
  if (error) raise_input_error(*error);
  std::vector<double> rays(3 * static_cast<std::size_t>(c.n));
  std::optional<PyPoseResult> result;
  UnprojectFailure failure;
  {
    nb::gil_scoped_release release;
    failure = unproject_rows(camera, c.image_points, c.n, rays.data());
    // Radial-tangential: the undistorted normalized points, written over the bearings in place
    // (point i moves from 3 i to 2 i, below any bearing not yet read).
    if (!bearings && failure.row < 0)
      for (int i = 0; i < c.n; ++i)
        Eigen::Map<Eigen::Vector2d>(rays.data() + 2 * i) =
            Eigen::Vector2d(rays[3 * i], rays[3 * i + 1]) / rays[3 * i + 2];
    if (failure.row < 0) {
      PoseResult r;
      if (bearings) {
        BearingCorrespondences cb;
        cb.object_points = c.object_points;
        cb.bearings = rays.data();
        cb.weights = c.weights;
        cb.n = c.n;
        r = napose::solve(cb, options);
      } else {
        Correspondences cn = c;
        cn.image_points = rays.data();
        cn.normalization = CameraNormalization::identity();
        r = napose::solve(cn, options);
      }
      result.emplace(r);
      result->reprojection_rms = camera_reprojection_rms(camera, c, r.R, r.t);
      // A point the camera cannot see at this pose (outside the model's valid range: an infinite
      // RMS) has no pixel: as a point behind a pinhole camera, the pose is not a success.
      if (!std::isfinite(result->reprojection_rms) && result->status == Status::kOk)
        result->status = Status::kBehindCamera;
    }
  }
  if (failure.row >= 0) raise_unproject_error(failure);
  return *result;
}

// Object points with the bearings of their sight rays, read in place (no copy).
PyPoseResult solve_bearings(nb::handle object_points_arg, nb::handle bearings_arg,
                            nb::handle weights_arg, nb::handle method, nb::handle tol,
                            nb::handle max_iterations) {
  const InputArray object_points(object_points_arg, "object_points", -1, 3);
  const InputArray bearings(bearings_arg, "bearings", -1, 3);
  const OptionalWeights weights(weights_arg);
  const SolveOptions options = make_options(method, tol, max_iterations, true);
  const BearingCorrespondences c =
      make_bearing_correspondences(object_points, bearings, weights.get());

  std::optional<InputError> error;
  std::optional<PyPoseResult> result;
  {
    nb::gil_scoped_release release;
    error = validate(c);
    if (!error) result.emplace(napose::solve(c, options));
  }
  if (error) raise_input_error(*error);
  return *result;
}

std::string repr(const PyPoseResult& r) {
  char buffer[512];
  std::snprintf(buffer, sizeof buffer,
                "PoseResult(success=%s, status='%s', method='%s', iterations=%d, "
                "total_iterations=%d, cost=%.6g, reprojection_rms=%.6g, "
                "rvec=[%.6g, %.6g, %.6g], t=[%.6g, %.6g, %.6g])",
                r.status == Status::kOk ? "True" : "False", to_string(r.status),
                to_string(r.method), r.iterations, r.total_iterations, r.cost, r.reprojection_rms,
                r.rvec(0), r.rvec(1), r.rvec(2), r.t(0), r.t(1), r.t(2));
  return buffer;
}

}  // namespace

void register_solve(nb::module_& m) {
  nb::list methods, statuses;
  for (Method method : kMethods) methods.append(to_string(method));
  for (Status status : kStatuses) statuses.append(to_string(status));
  m.attr("METHODS") = nb::tuple(methods);
  m.attr("STATUSES") = nb::tuple(statuses);

  nb::class_<PyPoseResult>(
      m, "PoseResult",
      "A camera pose cam_from_world (X_cam = R p + t) and how it was found. Read-only.")
      .def_prop_ro(
          "R", [](const PyPoseResult& r) { return Matrix33View(r.R.data()); },
          nb::rv_policy::reference_internal, "Rotation world -> camera, (3, 3) float64.")
      .def_prop_ro(
          "t", [](const PyPoseResult& r) { return Vector3View(r.t.data()); },
          nb::rv_policy::reference_internal,
          "Translation world -> camera, (3,) float64, in the unit of the object points.")
      .def_prop_ro(
          "rvec", [](const PyPoseResult& r) { return Vector3View(r.rvec.data()); },
          nb::rv_policy::reference_internal,
          "R as a rotation vector (axis * angle in radians, OpenCV's Rodrigues), (3,) float64.")
      .def_prop_ro(
          "success", [](const PyPoseResult& r) { return r.status == Status::kOk; },
          "True when status is 'ok'.")
      .def_prop_ro(
          "status", [](const PyPoseResult& r) { return to_string(r.status); },
          "One of napose.STATUSES: 'ok', 'degenerate', 'planar_unsupported', 'too_few_points', "
          "'not_converged', 'behind_camera', 'local_minimum'.")
      .def_prop_ro(
          "method", [](const PyPoseResult& r) { return to_string(r.method); },
          "The method that produced the pose (one of napose.METHODS).")
      .def_prop_ro(
          "iterations", [](const PyPoseResult& r) { return r.iterations; },
          "Theorem 6 updates (or LHM steps) spent on the returned pose.")
      .def_prop_ro(
          "total_iterations", [](const PyPoseResult& r) { return r.total_iterations; },
          "Theorem 6 updates over every candidate refined (differs from iterations for 'auto').")
      .def_prop_ro(
          "cost", [](const PyPoseResult& r) { return r.cost; },
          "J at the pose, with the weights: solve(), J of eq. (4) in normalized image coordinates; "
          "solve_bearings(), sum w_i |(I - b_i b_i^T) X_i|^2 in object units squared.")
      .def_prop_ro(
          "reprojection_rms", [](const PyPoseResult& r) { return r.reprojection_rms; },
          "Weighted RMS reprojection error: solve(), pixels when K was given, normalized units "
          "otherwise; solve_bearings(), the angle between b_i and X_i in radians.")
      .def_prop_ro(
          "alternatives", [](const PyPoseResult& r) { return r.alternatives; },
          "Other local minima of J, refined, sorted by cost: for a planar target with an iterating "
          "method, its mirror pose (the two-fold ambiguity); empty otherwise.")
      .def_prop_ro(
          "ambiguous", [](const PyPoseResult& r) { return r.ambiguous; },
          "True when an alternative has every point in front and the data cannot tell the two "
          "apart: (J_alt - J) / sigma^2 < 6 with sigma^2 = J / (2 n - 6) estimated from this fit "
          "(n points of positive weight), i.e. J_alt < (1 + 6 / (2 n - 6)) J: a cost ratio of 4 "
          "for a 4-point marker, 1.09 for 35 points.")
      .def("__repr__", &repr)
      .def("__getstate__", &pose_state)
      .def("__setstate__", [](PyPoseResult* self, const PoseState& state) {
        set_pose_state(new (self) PyPoseResult(), state);
      });

  m.def("solve", &solve, nb::arg("object_points"), nb::arg("image_points"),
        nb::arg("K").none() = nb::none(), nb::arg("weights").none() = nb::none(),
        nb::arg("method").none() = "auto", nb::arg("tol").none() = nb::none(),
        nb::arg("max_iterations").none() = 100,
        "Pose from arrays (C-contiguous float64 ones read in place, others converted by "
        "napose._as_float64); see napose.solve().");
  m.def("solve_camera", &solve_camera, nb::arg("object_points"), nb::arg("image_points"),
        nb::arg("camera"), nb::arg("weights") = nb::none(), nb::arg("method").none() = "auto",
        nb::arg("tol").none() = nb::none(), nb::arg("max_iterations").none() = 100,
        "Pose from pixels of a napose.Camera (with distortion); see napose.solve().");
  m.def("solve_bearings", &solve_bearings, nb::arg("object_points"), nb::arg("bearings"),
        nb::arg("weights").none() = nb::none(), nb::arg("method").none() = "auto",
        nb::arg("tol").none() = nb::none(), nb::arg("max_iterations").none() = 100,
        "Pose from object points and bearings (C-contiguous float64 arrays read in place, others "
        "converted by napose._as_float64); see napose.solve_bearings().");
}

}  // namespace napose::bindings
