// register_solve.cpp: napose._core.solve() and the PoseResult it returns.
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/string_view.h>

#include "bindings.hpp"
#include "napose/pose.hpp"
#include "napose/so3.hpp"
#include "napose/solve.hpp"
#include "napose/status.hpp"

namespace napose::bindings {

namespace {

constexpr Method kMethods[] = {Method::kAuto,       Method::kAffine,          Method::kPerspective,
                               Method::kAffineIter, Method::kPerspectiveIter, Method::kLhm};
constexpr Status kStatuses[] = {Status::kOk,           Status::kDegenerate,
                                Status::kPlanarUnsupported, Status::kTooFewPoints,
                                Status::kNotConverged, Status::kBehindCamera};

// What Python sees of a napose::PoseResult: R stored row-major so that R, t and rvec are handed
// out as read-only C-contiguous views of this object.
struct PyPoseResult {
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R;
  Eigen::Vector3d t;
  Eigen::Vector3d rvec;
  Status status;
  Method method;
  int iterations;
  int total_iterations;
  double cost;
  double reprojection_rms;

  explicit PyPoseResult(const PoseResult& r)
      : R(r.R),
        t(r.t),
        rvec(rotation_vector(r.R)),
        status(r.status),
        method(r.method),
        iterations(r.iterations),
        total_iterations(r.total_iterations),
        cost(r.cost),
        reprojection_rms(r.reprojection_rms) {}
};

using Matrix33View = nb::ndarray<nb::numpy, const double, nb::shape<3, 3>, nb::c_contig>;
using Vector3View = nb::ndarray<nb::numpy, const double, nb::shape<3>, nb::c_contig>;

std::string format_number(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", x);
  return buffer;
}

std::string methods_list() {
  std::string names;
  for (Method method : kMethods) {
    if (!names.empty()) names += ", ";
    names += to_string(method);
  }
  return names;
}

Method parse_method(std::string_view name) {
  for (Method method : kMethods)
    if (name == to_string(method)) return method;
  throw nb::value_error(("method: unknown method '" + std::string(name) +
                         "' (expected one of " + methods_list() + ")")
                            .c_str());
}

SolveOptions make_options(std::string_view method, std::optional<double> tol,
                          int max_iterations) {
  SolveOptions options;
  options.method = parse_method(method);
  if (tol) {
    if (!(std::isfinite(*tol) && *tol > 0.0))
      throw nb::value_error(("tol: must be a finite number > 0 (got " + format_number(*tol) +
                             ")")
                                .c_str());
    options.tol = *tol;
  }
  if (max_iterations < 1)
    throw nb::value_error(
        ("max_iterations: must be >= 1 (got " + std::to_string(max_iterations) + ")").c_str());
  options.max_iterations = max_iterations;
  return options;
}

PyPoseResult solve(const ObjectPoints& object_points, const ImagePoints& image_points,
                   const std::optional<Intrinsics>& K, const std::optional<Weights>& weights,
                   std::string_view method, std::optional<double> tol, int max_iterations) {
  const SolveOptions options = make_options(method, tol, max_iterations);
  Correspondences c = make_correspondences(object_points, image_points, weights);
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

std::string repr(const PyPoseResult& r) {
  char buffer[512];
  std::snprintf(buffer, sizeof buffer,
                "PoseResult(success=%s, status='%s', method='%s', iterations=%d, "
                "total_iterations=%d, cost=%.6g, reprojection_rms=%.6g, "
                "rvec=[%.6g, %.6g, %.6g], t=[%.6g, %.6g, %.6g])",
                r.status == Status::kOk ? "True" : "False", to_string(r.status),
                to_string(r.method), r.iterations, r.total_iterations, r.cost,
                r.reprojection_rms, r.rvec(0), r.rvec(1), r.rvec(2), r.t(0), r.t(1), r.t(2));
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
          "'not_converged', 'behind_camera'.")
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
          "J of eq. (4) at the pose, in normalized image coordinates, with the weights.")
      .def_prop_ro(
          "reprojection_rms", [](const PyPoseResult& r) { return r.reprojection_rms; },
          "Weighted RMS reprojection error: pixels when K was given, normalized units otherwise.")
      .def("__repr__", &repr);

  m.def("solve", &solve, nb::arg("object_points"), nb::arg("image_points"),
        nb::arg("K") = nb::none(), nb::arg("weights") = nb::none(), nb::arg("method") = "auto",
        nb::arg("tol") = nb::none(), nb::arg("max_iterations") = 100,
        "Pose from float64 C-contiguous arrays, read in place; see napose.solve().");
}

}  // namespace napose::bindings
