// register_refine.cpp: napose._core.refine() and napose._core.refine_bearings() (the
// maximum-likelihood refinement of napose/refine.hpp) and the RefineResult they return.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>

#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/string_view.h>
#include <nanobind/stl/tuple.h>
#include <Eigen/Core>

#include "arguments.hpp"
#include "bindings.hpp"
#include "napose/camera.hpp"
#include "napose/names.hpp"
#include "napose/refine.hpp"
#include "napose/so3.hpp"
#include "napose/status.hpp"
#include "pose_result.hpp"

namespace napose::bindings {

RefineOptions make_refine_options(nb::handle loss, nb::handle loss_scale_arg,
                                  nb::handle max_iterations_arg, nb::handle sigma_arg,
                                  const char* unit, const char* container) {
  // The name of an option in errors: itself, or container['name'].
  const auto named = [container](const std::string& option) {
    return container ? std::string(container) + "['" + option + "']" : option;
  };
  const std::string loss_name = named("loss");
  const std::string scale_name = named("loss_scale_" + std::string(unit));
  const std::string iterations_name = named("max_iterations");
  const std::string sigma_name = named("sigma_" + std::string(unit));
  RefineOptions options;
  options.loss =
      parse_enum(name_argument(loss, loss_name.c_str()), kLosses, loss_name.c_str(), "loss");
  const double loss_scale = real_number(loss_scale_arg, scale_name.c_str());
  const int max_iterations = integer(max_iterations_arg, iterations_name.c_str());
  const std::optional<double> sigma = optional_real_number(sigma_arg, sigma_name.c_str());
  options.loss_scale = loss_scale;
  options.max_iterations = max_iterations;
  if (sigma) {
    if (!(std::isfinite(*sigma) && *sigma > 0.0))
      throw nb::value_error((sigma_name + ": must be a finite number > 0 (got " +
                             format_number(*sigma) + "), or None to estimate it")
                                .c_str());
    options.sigma = *sigma;
  }
  if (const auto error = options.check()) {
    const std::string argument = error->argument;
    const std::string name =
        named(argument == "loss_scale" || argument == "sigma" ? argument + "_" + unit : argument);
    std::string got;
    if (argument == "loss_scale") got = " (got " + format_number(loss_scale) + ")";
    if (argument == "max_iterations") got = " (got " + std::to_string(max_iterations) + ")";
    throw nb::value_error((name + ": " + error->problem + got).c_str());
  }
  return options;
}

void read_start(nb::handle R_arg, nb::handle t_arg, Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  const InputArray<> R_in(R_arg, "R", {3, 3});
  const InputArray<> t_in(t_arg, "t", {3});
  *R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R_in.data());
  *t = Eigen::Map<const Eigen::Vector3d>(t_in.data());
  if (const auto error = validate_rotation(*R)) raise_input_error(*error);
  if (!t->allFinite()) throw nb::value_error("t: contains NaN or Inf");
}

namespace {

using namespace nb::literals;

using Matrix33View = nb::ndarray<nb::numpy, const double, nb::shape<3, 3>, nb::c_contig>;
using Matrix66View = nb::ndarray<nb::numpy, const double, nb::shape<6, 6>, nb::c_contig>;
using Vector3View = nb::ndarray<nb::numpy, const double, nb::shape<3>, nb::c_contig>;

// What Python sees of an RefineResult; matrices row-major so that they are handed out as
// read-only C-contiguous views of this object.
struct PyRefineResult {
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R;
  Eigen::Vector3d t;
  Eigen::Vector3d rvec;
  Status status;
  int iterations;
  double cost;
  double reprojection_rms;
  Eigen::Matrix<double, 6, 6, Eigen::RowMajor> covariance;
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> camera_center_covariance;
  double sigma;
  bool sigma_estimated;
  int dof;
  int num_inliers;
  Loss loss;
  bool bearings;
  nb::object start;  // the PoseResult of solve(..., refine="ml"), else None

  PyRefineResult() = default;  // for __setstate__, which then sets every field
  PyRefineResult(const RefineResult& r, Loss loss, bool bearings, nb::object start)
      : R(r.R),
        t(r.t),
        rvec(rotation_vector(r.R)),
        status(r.status),
        iterations(r.iterations),
        cost(r.cost),
        reprojection_rms(r.reprojection_rms),
        covariance(r.covariance),
        camera_center_covariance(r.camera_center_covariance),
        sigma(r.sigma),
        sigma_estimated(r.sigma_estimated),
        dof(r.dof),
        num_inliers(r.num_inliers),
        loss(loss),
        bearings(bearings),
        start(std::move(start)) {}
};

// A start from solve() or estimate() (a PoseResult) that did not produce a pose (anything but
// 'ok' or 'not_converged') is not refined: its status is returned.
std::optional<Status> failed_start(const nb::object& start) {
  if (start.is_none()) return std::nullopt;
  const Status status = nb::cast<const PyPoseResult&>(start).status;
  if (status == Status::kOk || status == Status::kNotConverged) return std::nullopt;
  return status;
}

// Runs refine_view(R, t) on the view with the GIL released (not at all when the start from solve()
// failed).
template <class View, class Kernel>
PyRefineResult run(const View& c, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                   const RefineOptions& options, bool bearings, nb::object start,
                   const Kernel& refine_view) {
  if (const auto status = failed_start(start)) {
    RefineResult result;
    result.R = R;
    result.t = t;
    result.status = *status;
    return PyRefineResult(result, options.loss, bearings, std::move(start));
  }
  const RefineResult result = validated(c, [&] { return refine_view(R, t); });
  return PyRefineResult(result, options.loss, bearings, std::move(start));
}

// The arguments in the order of napose.refine(): object_points, image_points, camera, R, t,
// weights.
PyRefineResult refine(nb::handle object_points_arg, nb::handle image_points_arg,
                      const Camera& camera, nb::handle R_arg, nb::handle t_arg,
                      nb::handle weights_arg, nb::handle loss, nb::handle loss_scale_px,
                      nb::handle max_iterations, nb::handle sigma_px, nb::object start) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> image_points(image_points_arg, "image_points", {-1, 2});
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  read_start(R_arg, t_arg, &R, &t);
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const RefineOptions options =
      make_refine_options(loss, loss_scale_px, max_iterations, sigma_px, "px", nullptr);
  const Correspondences c = make_correspondences(object_points, image_points, weights.get());
  const Camera cam = camera;
  return run(c, R, t, options, false, std::move(start),
             [&](const Eigen::Matrix3d& R0, const Eigen::Vector3d& t0) {
               return napose::refine(c, cam, R0, t0, options);
             });
}

PyRefineResult refine_bearings(nb::handle object_points_arg, nb::handle bearings_arg,
                               nb::handle R_arg, nb::handle t_arg, nb::handle weights_arg,
                               nb::handle loss, nb::handle loss_scale_rad,
                               nb::handle max_iterations, nb::handle sigma_rad, nb::object start) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> bearings(bearings_arg, "bearings", {-1, 3});
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  read_start(R_arg, t_arg, &R, &t);
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const RefineOptions options =
      make_refine_options(loss, loss_scale_rad, max_iterations, sigma_rad, "rad", nullptr);
  const BearingCorrespondences c =
      make_bearing_correspondences(object_points, bearings, weights.get());
  return run(c, R, t, options, true, std::move(start),
             [&](const Eigen::Matrix3d& R0, const Eigen::Vector3d& t0) {
               return napose::refine(c, R0, t0, options);
             });
}

// The pickled state of a PyRefineResult: every field, the status and the loss by name.
using RefineState =
    std::tuple<std::array<double, 9>, std::array<double, 3>, std::array<double, 3>, std::string,
               int, double, double, std::array<double, 36>, std::array<double, 9>, double, bool,
               int, int, std::string, bool, nb::object>;

RefineState refine_state(const PyRefineResult& r) {
  return RefineState(flat<9>(r.R.data()), flat<3>(r.t.data()), flat<3>(r.rvec.data()),
                     to_string(r.status), r.iterations, r.cost, r.reprojection_rms,
                     flat<36>(r.covariance.data()), flat<9>(r.camera_center_covariance.data()),
                     r.sigma, r.sigma_estimated, r.dof, r.num_inliers, to_string(r.loss),
                     r.bearings, r.start);
}

void set_refine_state(PyRefineResult* r, const RefineState& state) {
  const auto& [R, t, rvec, status, iterations, cost, reprojection_rms, covariance,
               camera_center_covariance, sigma, sigma_estimated, dof, num_inliers, loss, bearings,
               start] = state;
  std::copy(R.begin(), R.end(), r->R.data());
  std::copy(t.begin(), t.end(), r->t.data());
  std::copy(rvec.begin(), rvec.end(), r->rvec.data());
  r->status = parse_enum(status, kStatuses, "status", "status");
  r->iterations = iterations;
  r->cost = cost;
  r->reprojection_rms = reprojection_rms;
  std::copy(covariance.begin(), covariance.end(), r->covariance.data());
  std::copy(camera_center_covariance.begin(), camera_center_covariance.end(),
            r->camera_center_covariance.data());
  r->sigma = sigma;
  r->sigma_estimated = sigma_estimated;
  r->dof = dof;
  r->num_inliers = num_inliers;
  r->loss = parse_enum(loss, kLosses, "loss", "loss");
  r->bearings = bearings;
  r->start = start;
}

std::string repr(const PyRefineResult& r) {
  char buffer[512];
  std::snprintf(buffer, sizeof buffer,
                "RefineResult(success=%s, status='%s', loss='%s', iterations=%d, cost=%.6g, "
                "reprojection_rms=%.6g, sigma=%.6g (%s), dof=%d, rvec=[%.6g, %.6g, %.6g], "
                "t=[%.6g, %.6g, %.6g])",
                r.status == Status::kOk ? "True" : "False", to_string(r.status), to_string(r.loss),
                r.iterations, r.cost, r.reprojection_rms, r.sigma,
                r.sigma_estimated ? "estimated" : "given", r.dof, r.rvec(0), r.rvec(1), r.rvec(2),
                r.t(0), r.t(1), r.t(2));
  return buffer;
}

}  // namespace

void register_refine(nb::module_& m) {
  nb::list losses;
  for (Loss loss : kLosses) losses.append(to_string(loss));
  m.attr("LOSSES") = nb::tuple(losses);

  nb::class_<PyRefineResult>(
      m, "RefineResult",
      "A maximum-likelihood pose cam_from_world (X_cam = R p + t) with its covariance. Read-only.")
      .def_prop_ro(
          "R", [](const PyRefineResult& r) { return Matrix33View(r.R.data()); },
          nb::rv_policy::reference_internal, "Rotation world -> camera, (3, 3) float64.")
      .def_prop_ro(
          "t", [](const PyRefineResult& r) { return Vector3View(r.t.data()); },
          nb::rv_policy::reference_internal,
          "Translation world -> camera, (3,) float64, in the unit of the object points.")
      .def_prop_ro(
          "rvec", [](const PyRefineResult& r) { return Vector3View(r.rvec.data()); },
          nb::rv_policy::reference_internal,
          "R as a rotation vector (axis * angle in radians, OpenCV's Rodrigues), (3,) float64.")
      .def_prop_ro(
          "success", [](const PyRefineResult& r) { return r.status == Status::kOk; },
          "True when status is 'ok'.")
      .def_prop_ro(
          "status", [](const PyRefineResult& r) { return to_string(r.status); },
          "One of napose.STATUSES. 'behind_camera': a point of positive weight is behind the "
          "camera or outside the camera model's valid range at the start; 'degenerate': J^T W J "
          "is singular; 'not_converged': max_iterations reached (the pose and covariance are "
          "those of the last accepted step).")
      .def_prop_ro(
          "iterations", [](const PyRefineResult& r) { return r.iterations; },
          "Levenberg-Marquardt steps tried (accepted or not).")
      .def_prop_ro(
          "cost", [](const PyRefineResult& r) { return r.cost; },
          "sum_i w_i rho(|r_i|^2) at the pose: r_i the reprojection error in pixels (refine) or "
          "the tangent-plane residual (refine_bearings), rho the loss.")
      .def_prop_ro(
          "reprojection_rms", [](const PyRefineResult& r) { return r.reprojection_rms; },
          "sqrt(sum w_i |r_i|^2 / sum w_i) over the points of positive weight (outliers "
          "included): pixels (refine) or tangent units ~ radians (refine_bearings).")
      .def_prop_ro(
          "covariance", [](const PyRefineResult& r) { return Matrix66View(r.covariance.data()); },
          nb::rv_policy::reference_internal,
          "(6, 6) covariance sigma^2 (J^T W J)^-1 of the pose error x = [dw; dt] in the\n"
          "left-perturbation chart R = exp(hat(dw)) R_hat, t = t_hat + dt: dw a rotation\n"
          "vector (radians) and dt a translation (unit of the object points), both in the\n"
          "camera frame; order [dw_x, dw_y, dw_z, dt_x, dt_y, dt_z]. NaN when the status is\n"
          "not 'ok' or 'not_converged', or when sigma is estimated with dof = 0.")
      .def_prop_ro(
          "camera_center_covariance",
          [](const PyRefineResult& r) { return Matrix33View(r.camera_center_covariance.data()); },
          nb::rv_policy::reference_internal,
          "(3, 3) covariance of the camera centre C = -R^T t (world frame), propagated from\n"
          "covariance by dC = -R^T hat(t) dw - R^T dt.")
      .def_prop_ro(
          "sigma", [](const PyRefineResult& r) { return r.sigma; },
          "The residuals' standard deviation (for weight 1) used in covariance: pixels (refine) "
          "or tangent units (refine_bearings); given (sigma_px / sigma_rad) or estimated.")
      .def_prop_ro(
          "sigma_estimated", [](const PyRefineResult& r) { return r.sigma_estimated; },
          "True when sigma was estimated as sqrt(sum W_i |r_i|^2 / dof), W the final IRLS "
          "weights.")
      .def_prop_ro(
          "dof", [](const PyRefineResult& r) { return r.dof; },
          "Degrees of freedom of the residuals: 2 * num_inliers - 6.")
      .def_prop_ro(
          "num_inliers", [](const PyRefineResult& r) { return r.num_inliers; },
          "Points whose final IRLS weight is > 0 (all points of positive weight but for the "
          "truncated loss).")
      .def_prop_ro(
          "loss", [](const PyRefineResult& r) { return to_string(r.loss); },
          "The loss minimized (one of napose.LOSSES).")
      .def_prop_ro(
          "start", [](const PyRefineResult& r) { return r.start; },
          "solve(..., refine='ml'): the PoseResult of the solve it started from (its method, "
          "alternatives, ambiguous flag); None for refine().")
      .def("__repr__", &repr)
      .def("__getstate__", &refine_state)
      .def("__setstate__", [](PyRefineResult* self, const RefineState& state) {
        set_refine_state(new (self) PyRefineResult(), state);
      });

  m.def("refine", &refine, "object_points"_a, "image_points"_a, "camera"_a, "R"_a, "t"_a,
        "weights"_a.none() = nb::none(), "loss"_a.none() = "squared",
        "loss_scale_px"_a.none() = 1.0, "max_iterations"_a.none() = 100,
        "sigma_px"_a.none() = nb::none(), "start"_a = nb::none(),
        "Maximum-likelihood pose from pixels; see napose.refine().");
  m.def("refine_bearings", &refine_bearings, "object_points"_a, "bearings"_a, "R"_a, "t"_a,
        "weights"_a.none() = nb::none(), "loss"_a.none() = "squared",
        "loss_scale_rad"_a.none() = 1e-3, "max_iterations"_a.none() = 100,
        "sigma_rad"_a.none() = nb::none(), "start"_a = nb::none(),
        "Maximum-likelihood pose from bearings; see napose.refine_bearings().");
}

}  // namespace napose::bindings
