// register_solve.cpp: napose._core.solve(), napose._core.solve_bearings() and the PoseResult they
// return.
#include <algorithm>
#include <cmath>
#include <cstdio>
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
#include "napose/camera.hpp"
#include "napose/pose.hpp"
#include "napose/so3.hpp"
#include "napose/solve.hpp"
#include "napose/solve_camera.hpp"
#include "napose/solve_upright.hpp"
#include "napose/status.hpp"
#include "pose_result.hpp"

namespace napose::bindings {

namespace {

using Matrix33View = nb::ndarray<nb::numpy, const double, nb::shape<3, 3>, nb::c_contig>;
using Vector3View = nb::ndarray<nb::numpy, const double, nb::shape<3>, nb::c_contig>;

// LHM reads image points (solvers/lhm.hpp): not available for bearings.
constexpr Method kBearingMethods[] = {Method::kAuto, Method::kAffine, Method::kPerspective,
                                      Method::kAffineIter, Method::kPerspectiveIter};

}  // namespace

Method parse_method(std::string_view name, bool bearings) {
  if (!bearings) return parse_enum(name, kSolveMethods, "method", "method");
  if (from_string(name, kSolveMethods) && !from_string(name, kBearingMethods))
    throw nb::value_error(("method: '" + std::string(name) +
                           "' is not available for bearings (expected one of " +
                           names_of(kBearingMethods) + ")")
                              .c_str());
  return parse_enum(name, kBearingMethods, "method", "method");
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
  r->status = parse_enum(status, kStatuses, "status", "status");
  r->method = parse_enum(method, kMethods, "method", "method");
  r->iterations = iterations;
  r->total_iterations = total_iterations;
  r->cost = cost;
  r->reprojection_rms = reprojection_rms;
  r->ambiguous = ambiguous;
  r->alternatives = alternatives;
}

GravityPrior make_gravity_prior(nb::handle gravity_cam_arg, nb::handle up_world_arg) {
  const InputArray<> gravity_cam(gravity_cam_arg, "gravity_cam", {3});
  const InputArray<> up_world(up_world_arg, "up_world", {3});
  GravityPrior prior;
  prior.gravity_cam = Eigen::Map<const Eigen::Vector3d>(gravity_cam.data());
  prior.up_world = Eigen::Map<const Eigen::Vector3d>(up_world.data());
  if (const auto error = prior.check()) raise_input_error(*error);
  return prior;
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
  options.max_iterations = max_iterations;
  // The method is parsed and tol checked above (stricter: a given tol must be > 0, None is the
  // default): what check() can refuse here is max_iterations.
  if (const auto error = options.check())
    throw nb::value_error((std::string(error->argument) + ": " + error->problem + " (got " +
                           std::to_string(max_iterations) + ")")
                              .c_str());
  return options;
}

// The arrays, in the order napose.solve() documents them: object_points, image_points, weights,
// K (input_array.hpp).
PyPoseResult solve(nb::handle object_points_arg, nb::handle image_points_arg, nb::handle K_arg,
                   nb::handle weights_arg, nb::handle method, nb::handle tol,
                   nb::handle max_iterations) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> image_points(image_points_arg, "image_points", {-1, 2});
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const OptionalInputArray K(K_arg, "K", {3, 3});
  const SolveOptions options = make_options(method, tol, max_iterations);
  Correspondences c = make_correspondences(object_points, image_points, weights.get());
  if (K.get()) c.normalization = CameraNormalization::from_intrinsics(intrinsics(*K.get()));
  return validated(c, [&] { return PyPoseResult(napose::solve(c, options)); });
}

// validate(c), then solve(&workspace, &failure) with the GIL released, a solver from the pixels of
// a camera (napose/solve_camera.hpp); a pixel it could not unproject raises the ValueError naming
// its row.
template <class Solve>
PyPoseResult validated_through_camera(const Correspondences& c, const Solve& solve) {
  UnprojectFailure failure;
  PyPoseResult result = validated(c, [&] {
    CameraSolveWorkspace ws;
    return PyPoseResult(solve(&ws, &failure));
  });
  if (failure.row >= 0) raise_unproject_error(failure);
  return result;
}

// Pixels of a napose.Camera (napose/solve_camera.hpp).
PyPoseResult solve_camera(nb::handle object_points_arg, nb::handle image_points_arg,
                          const Camera& camera, nb::handle weights_arg, nb::handle method,
                          nb::handle tol, nb::handle max_iterations) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> image_points(image_points_arg, "image_points", {-1, 2});
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const SolveOptions options =
      make_options(method, tol, max_iterations, camera.model == Camera::Model::kFisheye);
  const Correspondences c = make_correspondences(object_points, image_points, weights.get());
  const Camera cam = camera;
  return validated_through_camera(c, [&](CameraSolveWorkspace* ws, UnprojectFailure* failure) {
    return napose::solve(c, cam, options, ws, failure);
  });
}

// Object points with the bearings of their sight rays, read in place (no copy).
PyPoseResult solve_bearings(nb::handle object_points_arg, nb::handle bearings_arg,
                            nb::handle weights_arg, nb::handle method, nb::handle tol,
                            nb::handle max_iterations) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> bearings(bearings_arg, "bearings", {-1, 3});
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const SolveOptions options = make_options(method, tol, max_iterations, true);
  const BearingCorrespondences c =
      make_bearing_correspondences(object_points, bearings, weights.get());
  return validated(c, [&] { return PyPoseResult(napose::solve(c, options)); });
}

PyPoseResult solve_upright(nb::handle object_points_arg, nb::handle image_points_arg,
                           nb::handle K_arg, nb::handle gravity_cam, nb::handle up_world,
                           nb::handle weights_arg) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> image_points(image_points_arg, "image_points", {-1, 2});
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const OptionalInputArray K(K_arg, "K", {3, 3});
  const GravityPrior prior = make_gravity_prior(gravity_cam, up_world);
  Correspondences c = make_correspondences(object_points, image_points, weights.get());
  if (K.get()) c.normalization = CameraNormalization::from_intrinsics(intrinsics(*K.get()));
  return validated(c, [&] { return PyPoseResult(napose::solve_upright(c, prior)); });
}

PyPoseResult solve_upright_camera(nb::handle object_points_arg, nb::handle image_points_arg,
                                  const Camera& camera, nb::handle gravity_cam, nb::handle up_world,
                                  nb::handle weights_arg) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> image_points(image_points_arg, "image_points", {-1, 2});
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const GravityPrior prior = make_gravity_prior(gravity_cam, up_world);
  const Correspondences c = make_correspondences(object_points, image_points, weights.get());
  const Camera cam = camera;
  return validated_through_camera(c, [&](CameraSolveWorkspace* ws, UnprojectFailure* failure) {
    return napose::solve_upright(c, cam, prior, ws, failure);
  });
}

PyPoseResult solve_upright_bearings(nb::handle object_points_arg, nb::handle bearings_arg,
                                    nb::handle gravity_cam, nb::handle up_world,
                                    nb::handle weights_arg) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> bearings(bearings_arg, "bearings", {-1, 3});
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const GravityPrior prior = make_gravity_prior(gravity_cam, up_world);
  const BearingCorrespondences c =
      make_bearing_correspondences(object_points, bearings, weights.get());
  return validated(c, [&] { return PyPoseResult(napose::solve_upright(c, prior)); });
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
  for (Method method : kSolveMethods) methods.append(to_string(method));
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
          "'not_converged', 'behind_camera', 'local_minimum', 'not_significant' (robust "
          "estimation only).")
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
        "numpy); see napose.solve().");
  m.def("solve_camera", &solve_camera, nb::arg("object_points"), nb::arg("image_points"),
        nb::arg("camera"), nb::arg("weights").none() = nb::none(),
        nb::arg("method").none() = "auto", nb::arg("tol").none() = nb::none(),
        nb::arg("max_iterations").none() = 100,
        "Pose from pixels of a napose.Camera (with distortion); see napose.solve().");
  m.def("solve_bearings", &solve_bearings, nb::arg("object_points"), nb::arg("bearings"),
        nb::arg("weights").none() = nb::none(), nb::arg("method").none() = "auto",
        nb::arg("tol").none() = nb::none(), nb::arg("max_iterations").none() = 100,
        "Pose from object points and bearings (C-contiguous float64 arrays read in place, others "
        "converted by numpy); see napose.solve_bearings().");
  m.def("solve_upright", &solve_upright, nb::arg("object_points"), nb::arg("image_points"),
        nb::arg("K").none(), nb::arg("gravity_cam"), nb::arg("up_world"), nb::arg("weights").none(),
        "Pose with a gravity prior; see napose.solve_upright().");
  m.def("solve_upright_camera", &solve_upright_camera, nb::arg("object_points"),
        nb::arg("image_points"), nb::arg("camera"), nb::arg("gravity_cam"), nb::arg("up_world"),
        nb::arg("weights").none(),
        "Pose with a gravity prior from pixels of a napose.Camera; see napose.solve_upright().");
  m.def("solve_upright_bearings", &solve_upright_bearings, nb::arg("object_points"),
        nb::arg("bearings"), nb::arg("gravity_cam"), nb::arg("up_world"), nb::arg("weights").none(),
        "Pose with a gravity prior from bearings; see napose.solve_upright_bearings().");
}

}  // namespace napose::bindings
