// register_focal.cpp: napose._core.refine_focal() and napose._core.solve_focal() (the pose with
// the focal length free, napose/refine_focal.hpp and napose/solve_focal.hpp) and the FocalResult
// they return.
#include <algorithm>
#include <array>
#include <cstdio>
#include <string>
#include <tuple>

#include <nanobind/stl/array.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <Eigen/Core>

#include "arguments.hpp"
#include "bindings.hpp"
#include "napose/camera.hpp"
#include "napose/names.hpp"
#include "napose/refine.hpp"
#include "napose/refine_focal.hpp"
#include "napose/so3.hpp"
#include "napose/solve_focal.hpp"
#include "napose/status.hpp"
#include "pose_result.hpp"

namespace napose::bindings {

namespace {

using namespace nb::literals;

using Matrix33View = nb::ndarray<nb::numpy, const double, nb::shape<3, 3>, nb::c_contig>;
using Matrix88View = nb::ndarray<nb::numpy, const double, nb::shape<8, 8>, nb::c_contig>;
using Vector3View = nb::ndarray<nb::numpy, const double, nb::shape<3>, nb::c_contig>;
using Vector2View = nb::ndarray<nb::numpy, const double, nb::shape<2>, nb::c_contig>;

// What Python sees of a FocalRefineResult; matrices row-major, handed out as read-only views.
struct PyFocalResult {
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R;
  Eigen::Vector3d t;
  Eigen::Vector3d rvec;
  double focal_px;
  double k1;
  Eigen::Vector2d principal_point;
  bool refine_radial;
  Camera camera;
  Status status;
  int iterations;
  double cost;
  double reprojection_rms;
  Eigen::Matrix<double, 8, 8, Eigen::RowMajor> covariance;
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> camera_center_covariance;
  double sigma;
  bool sigma_estimated;
  int dof;
  int num_inliers;
  Loss loss;

  PyFocalResult() = default;  // for __setstate__, which then sets every field
  PyFocalResult(const FocalRefineResult& r, const FocalModel& model, Loss loss)
      : R(r.R),
        t(r.t),
        rvec(rotation_vector(r.R)),
        focal_px(r.focal_px),
        k1(r.k1),
        principal_point(model.principal_point),
        refine_radial(model.refine_radial),
        camera(r.camera),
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
        loss(loss) {}
};

// FocalModel::check() as a ValueError naming the argument.
void check_focal_model(const FocalModel& model) {
  if (const auto error = model.check()) {
    const std::string argument = error->argument;
    std::string got;
    if (argument == "focal_px") got = " (got " + format_number(model.focal_px) + ")";
    if (argument == "k1") got = " (got " + format_number(model.k1) + ")";
    throw nb::value_error((argument + ": " + error->problem + got).c_str());
  }
}

// The principal point (a finite (2,) array) and refine_radial (a bool), checked.
FocalModel make_focal_model(nb::handle principal_point_arg, nb::handle refine_radial_arg) {
  const InputArray<> principal_point(principal_point_arg, "principal_point", {2});
  FocalModel model;
  model.principal_point = Eigen::Map<const Eigen::Vector2d>(principal_point.data());
  model.refine_radial = flag(refine_radial_arg, "refine_radial");
  check_focal_model(model);
  return model;
}

PyFocalResult refine_focal(nb::handle object_points_arg, nb::handle image_points_arg,
                           nb::handle R_arg, nb::handle t_arg, nb::handle focal_px,
                           nb::handle principal_point, nb::handle refine_radial, nb::handle k1,
                           nb::handle weights_arg, nb::handle loss, nb::handle loss_scale_px,
                           nb::handle max_iterations, nb::handle sigma_px) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> image_points(image_points_arg, "image_points", {-1, 2});
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  read_start(R_arg, t_arg, &R, &t);
  FocalModel model = make_focal_model(principal_point, refine_radial);
  model.focal_px = real_number(focal_px, "focal_px");
  model.k1 = real_number(k1, "k1");
  check_focal_model(model);
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const RefineOptions options =
      make_refine_options(loss, loss_scale_px, max_iterations, sigma_px, "px", nullptr);
  const Correspondences c = make_correspondences(object_points, image_points, weights.get());
  const FocalRefineResult result =
      validated(c, [&] { return napose::refine_focal(c, R, t, model, options); });
  return PyFocalResult(result, model, options.loss);
}

PyFocalResult solve_focal(nb::handle object_points_arg, nb::handle image_points_arg,
                          nb::handle principal_point, nb::handle refine_radial,
                          nb::handle weights_arg) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> image_points(image_points_arg, "image_points", {-1, 2});
  const FocalModel model = make_focal_model(principal_point, refine_radial);
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const Correspondences c = make_correspondences(object_points, image_points, weights.get());
  const FocalRefineResult result = validated(
      c, [&] { return napose::solve_focal(c, model.principal_point, model.refine_radial); });
  return PyFocalResult(result, model, Loss::kSquared);
}

// The pickled state: every field but the camera (rebuilt from the intrinsics), the status and
// the loss by name.
using FocalState =
    std::tuple<std::array<double, 9>, std::array<double, 3>, std::array<double, 3>, double, double,
               std::array<double, 2>, bool, std::string, int, double, double,
               std::array<double, 64>, std::array<double, 9>, double, bool, int, int, std::string>;

FocalState focal_state(const PyFocalResult& r) {
  return FocalState(flat<9>(r.R.data()), flat<3>(r.t.data()), flat<3>(r.rvec.data()), r.focal_px,
                    r.k1, flat<2>(r.principal_point.data()), r.refine_radial, to_string(r.status),
                    r.iterations, r.cost, r.reprojection_rms, flat<64>(r.covariance.data()),
                    flat<9>(r.camera_center_covariance.data()), r.sigma, r.sigma_estimated, r.dof,
                    r.num_inliers, to_string(r.loss));
}

void set_focal_state(PyFocalResult* r, const FocalState& state) {
  const auto& [R, t, rvec, focal_px, k1, principal_point, refine_radial, status, iterations, cost,
               reprojection_rms, covariance, camera_center_covariance, sigma, sigma_estimated, dof,
               num_inliers, loss] = state;
  std::copy(R.begin(), R.end(), r->R.data());
  std::copy(t.begin(), t.end(), r->t.data());
  std::copy(rvec.begin(), rvec.end(), r->rvec.data());
  r->focal_px = focal_px;
  r->k1 = k1;
  std::copy(principal_point.begin(), principal_point.end(), r->principal_point.data());
  r->refine_radial = refine_radial;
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
  FocalModel model;
  model.principal_point = r->principal_point;
  model.focal_px = focal_px;
  model.k1 = k1;
  model.refine_radial = refine_radial;
  model.camera(&r->camera);  // left the default when no camera has these intrinsics
}

std::string repr(const PyFocalResult& r) {
  char buffer[512];
  std::snprintf(buffer, sizeof buffer,
                "FocalResult(success=%s, status='%s', focal_px=%.10g, k1=%.6g, iterations=%d, "
                "cost=%.6g, reprojection_rms=%.6g, rvec=[%.6g, %.6g, %.6g], t=[%.6g, %.6g, "
                "%.6g])",
                r.status == Status::kOk ? "True" : "False", to_string(r.status), r.focal_px, r.k1,
                r.iterations, r.cost, r.reprojection_rms, r.rvec(0), r.rvec(1), r.rvec(2), r.t(0),
                r.t(1), r.t(2));
  return buffer;
}

}  // namespace

void register_focal(nb::module_& m) {
  nb::class_<PyFocalResult>(
      m, "FocalResult",
      "A maximum-likelihood pose cam_from_world (X_cam = R p + t) with the focal length (and k1) "
      "of a square-pixel camera, and their covariance. Read-only.")
      .def_prop_ro(
          "R", [](const PyFocalResult& r) { return Matrix33View(r.R.data()); },
          nb::rv_policy::reference_internal, "Rotation world -> camera, (3, 3) float64.")
      .def_prop_ro(
          "t", [](const PyFocalResult& r) { return Vector3View(r.t.data()); },
          nb::rv_policy::reference_internal,
          "Translation world -> camera, (3,) float64, in the unit of the object points.")
      .def_prop_ro(
          "rvec", [](const PyFocalResult& r) { return Vector3View(r.rvec.data()); },
          nb::rv_policy::reference_internal,
          "R as a rotation vector (axis * angle in radians, OpenCV's Rodrigues), (3,) float64.")
      .def_prop_ro(
          "focal_px", [](const PyFocalResult& r) { return r.focal_px; },
          "The focal length in pixels (fx = fy).")
      .def_prop_ro(
          "k1", [](const PyFocalResult& r) { return r.k1; },
          "The radial coefficient (u = f (1 + k1 r^2) m + pp); the value given when not refined.")
      .def_prop_ro(
          "principal_point",
          [](const PyFocalResult& r) { return Vector2View(r.principal_point.data()); },
          nb::rv_policy::reference_internal, "The principal point given, (2,) float64, pixels.")
      .def_prop_ro(
          "refine_radial", [](const PyFocalResult& r) { return r.refine_radial; },
          "Whether k1 was refined.")
      .def_prop_ro(
          "camera", [](const PyFocalResult& r) { return r.camera; },
          "The napose.Camera of focal_px, the principal point and k1 ('pinhole' when k1 is 0 and "
          "held, else 'radtan' with [k1, 0, 0, 0]).")
      .def_prop_ro(
          "success", [](const PyFocalResult& r) { return r.status == Status::kOk; },
          "True when status is 'ok'.")
      .def_prop_ro(
          "status", [](const PyFocalResult& r) { return to_string(r.status); },
          "One of napose.STATUSES. 'degenerate': the data do not determine the pose and the "
          "focal length (J^T W J singular, e.g. a planar object seen frontally, collinear "
          "points); 'too_few_points': fewer than 4 points of positive weight (5 with k1); "
          "'behind_camera': a point behind the camera at the start; 'not_converged'.")
      .def_prop_ro(
          "iterations", [](const PyFocalResult& r) { return r.iterations; },
          "Levenberg-Marquardt steps tried (solve_focal: of its last refinement).")
      .def_prop_ro(
          "cost", [](const PyFocalResult& r) { return r.cost; },
          "sum_i w_i rho(|r_i|^2) at the result, r_i the reprojection error in pixels.")
      .def_prop_ro(
          "reprojection_rms", [](const PyFocalResult& r) { return r.reprojection_rms; },
          "sqrt(sum w_i |r_i|^2 / sum w_i) over the points of positive weight, pixels.")
      .def_prop_ro(
          "covariance", [](const PyFocalResult& r) { return Matrix88View(r.covariance.data()); },
          nb::rv_policy::reference_internal,
          "(8, 8) covariance sigma^2 (J^T W J)^-1 of [dw; dt; df; dk1]: the pose error as in\n"
          "RefineResult.covariance, df the focal length's in pixels, dk1 k1's (its row and\n"
          "column zero when k1 is held). NaN when the status is not 'ok' or 'not_converged'.")
      .def_prop_ro(
          "camera_center_covariance",
          [](const PyFocalResult& r) { return Matrix33View(r.camera_center_covariance.data()); },
          nb::rv_policy::reference_internal,
          "(3, 3) covariance of the camera centre C = -R^T t (world frame).")
      .def_prop_ro(
          "sigma", [](const PyFocalResult& r) { return r.sigma; },
          "The residuals' standard deviation (pixels) used in covariance, given or estimated.")
      .def_prop_ro(
          "sigma_estimated", [](const PyFocalResult& r) { return r.sigma_estimated; },
          "True when sigma was estimated as sqrt(sum W_i |r_i|^2 / dof).")
      .def_prop_ro(
          "dof", [](const PyFocalResult& r) { return r.dof; },
          "Degrees of freedom of the residuals: 2 * num_inliers - 7 (- 8 with k1).")
      .def_prop_ro(
          "num_inliers", [](const PyFocalResult& r) { return r.num_inliers; },
          "Points whose final IRLS weight is > 0.")
      .def_prop_ro(
          "loss", [](const PyFocalResult& r) { return to_string(r.loss); },
          "The loss minimized (one of napose.LOSSES).")
      .def("__repr__", &repr)
      .def("__getstate__", &focal_state)
      .def("__setstate__", [](PyFocalResult* self, const FocalState& state) {
        set_focal_state(new (self) PyFocalResult(), state);
      });

  m.def("refine_focal", &refine_focal, "object_points"_a, "image_points"_a, "R"_a, "t"_a,
        "focal_px"_a.none(), "principal_point"_a.none(), "refine_radial"_a.none(), "k1"_a.none(),
        "weights"_a.none(), "loss"_a.none(), "loss_scale_px"_a.none(), "max_iterations"_a.none(),
        "sigma_px"_a.none(),
        "Maximum-likelihood pose and focal length from pixels; see napose.refine_focal().");
  m.def("solve_focal", &solve_focal, "object_points"_a, "image_points"_a,
        "principal_point"_a.none(), "refine_radial"_a.none(), "weights"_a.none(),
        "Pose and focal length from outlier-free pixels; see napose.solve_focal().");
}

}  // namespace napose::bindings
