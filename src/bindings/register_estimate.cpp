// register_estimate.cpp: napose._core.estimate(), estimate_camera(), estimate_bearings() (robust
// estimation with outliers, napose/estimate.hpp) and the RobustResult they return.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>
#include <Eigen/Core>

#include "arguments.hpp"
#include "bindings.hpp"
#include "napose/camera.hpp"
#include "napose/estimate.hpp"
#include "napose/estimate_camera.hpp"
#include "napose/names.hpp"
#include "pose_result.hpp"

namespace napose::bindings {

RobustOptions make_robust_options(nb::handle max_error, bool angular, nb::handle confidence,
                                  nb::handle min_trials, nb::handle max_trials,
                                  nb::handle min_inliers, nb::handle max_nfa, nb::handle seed,
                                  nb::handle refine, nb::handle refine_arguments) {
  RobustOptions o;
  (angular ? o.max_error_rad : o.max_error_px) =
      real_number(max_error, angular ? "max_error_rad" : "max_error_px");
  o.confidence = real_number(confidence, "confidence");
  o.min_trials = integer(min_trials, "min_trials");
  o.max_trials = integer(max_trials, "max_trials");
  o.min_inliers = integer(min_inliers, "min_inliers");
  o.max_nfa = real_number(max_nfa, "max_nfa");
  o.seed = unsigned_integer(seed, "seed");
  o.final_refinement =
      parse_enum(name_argument(refine, "refine"), kFinalRefinements, "refine", "refinement");
  const nb::tuple arguments = nb::borrow<nb::tuple>(refine_arguments);
  o.refine = make_refine_options(arguments[0], arguments[1], arguments[2], arguments[3],
                                 angular ? "rad" : "px", "refine_options");
  if (const auto error = o.check(angular)) raise_input_error(*error);
  return o;
}

namespace {

using Mask = nb::ndarray<nb::numpy, const bool, nb::ndim<1>, nb::c_contig>;

// A PoseResult with the inlier mask and the counts of the robust loop.
struct PyRobustResult : PyPoseResult {
  Mask inlier_mask;
  int num_inliers;
  int num_trials;
  int num_unprojectable;
  double log10_nfa;

  PyRobustResult(const RobustResult& r, Mask mask)
      : PyPoseResult(r.pose),
        inlier_mask(std::move(mask)),
        num_inliers(r.num_inliers),
        num_trials(r.num_trials),
        num_unprojectable(r.num_unprojectable),
        log10_nfa(r.log10_nfa) {}
  PyRobustResult() = default;  // for __setstate__, which then sets every field
};

// A numpy bool array of n entries that C++ fills in place (with the GIL released) and Python owns.
struct MaskBuffer {
  std::uint8_t* data;
  Mask array;

  explicit MaskBuffer(std::size_t n) : data(new std::uint8_t[n > 0 ? n : 1]()) {
    nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<std::uint8_t*>(p); });
    array = Mask(reinterpret_cast<const bool*>(data), {n}, owner);
  }
};

// The pickled state of a PyRobustResult: that of its PoseResult, the inlier mask, the counts.
using ReadMask = nb::ndarray<const bool, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using RobustState = std::tuple<PoseState, Mask, int, int, int, double>;

RobustState robust_state(const PyRobustResult& r) {
  return RobustState(pose_state(r), r.inlier_mask, r.num_inliers, r.num_trials, r.num_unprojectable,
                     r.log10_nfa);
}

void set_robust_state(PyRobustResult* r,
                      const std::tuple<PoseState, ReadMask, int, int, int, double>& state) {
  const auto& [pose, mask, num_inliers, num_trials, num_unprojectable, log10_nfa] = state;
  set_pose_state(r, pose);
  MaskBuffer copy(mask.shape(0));
  std::copy(mask.data(), mask.data() + mask.shape(0), reinterpret_cast<bool*>(copy.data));
  r->inlier_mask = copy.array;
  r->num_inliers = num_inliers;
  r->num_trials = num_trials;
  r->num_unprojectable = num_unprojectable;
  r->log10_nfa = log10_nfa;
}

// The gravity prior of estimate() into the options: none when gravity_cam is None (then up_world
// must be None too); up_world None is +z. ValueErrors name gravity_cam or up_world.
void set_gravity(nb::handle gravity_cam, nb::handle up_world, RobustOptions* options) {
  if (gravity_cam.is_none()) {
    if (!up_world.is_none())
      throw nb::value_error("up_world: given without gravity_cam (the prior needs both)");
    return;
  }
  options->gravity = up_world.is_none()
                         ? make_gravity_prior(gravity_cam, nb::make_tuple(0.0, 0.0, 1.0))
                         : make_gravity_prior(gravity_cam, up_world);
  if (const auto error = options->check()) raise_input_error(*error);
}

void require_three(int n) {
  if (n < 3)
    throw nb::value_error(
        ("object_points: at least 3 points are needed, got " + std::to_string(n)).c_str());
}

// The match scores of n correspondences (None: nullptr), checked by validate_scores().
const double* checked_scores(const OptionalInputArray& scores, int n) {
  const InputArray<>* array = scores.get();
  if (!array) return nullptr;
  if (array->shape(0) != static_cast<std::size_t>(n))
    throw nb::value_error(("scores: has " + std::to_string(array->shape(0)) +
                           " entries but object_points has " + std::to_string(n) + " rows")
                              .c_str());
  if (const auto error = validate_scores(array->data(), n)) raise_input_error(*error);
  return array->data();
}

// At least 3 points, validate(c), then run(mask) with the GIL released, the mask filled in place.
template <class View, class Run>
PyRobustResult validated_estimate(const View& c, const Run& run) {
  require_three(c.n);
  MaskBuffer mask(static_cast<std::size_t>(c.n));
  const RobustResult r = validated(c, [&] { return run(mask.data); });
  return PyRobustResult(r, mask.array);
}

PyRobustResult estimate(nb::handle object_points_arg, nb::handle image_points_arg, nb::handle K_arg,
                        nb::handle weights_arg, nb::handle max_error_px, nb::handle confidence,
                        nb::handle min_trials, nb::handle max_trials, nb::handle min_inliers,
                        nb::handle max_nfa, nb::handle seed, nb::handle refine,
                        nb::handle refine_arguments, nb::handle scores_arg, nb::handle gravity_cam,
                        nb::handle up_world) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> image_points(image_points_arg, "image_points", {-1, 2});
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const OptionalInputArray scores_array(scores_arg, "scores", {-1});
  const InputArray<> K(K_arg, "K", {3, 3});
  RobustOptions options =
      make_robust_options(max_error_px, false, confidence, min_trials, max_trials, min_inliers,
                          max_nfa, seed, refine, refine_arguments);
  set_gravity(gravity_cam, up_world, &options);
  Correspondences c = make_correspondences(object_points, image_points, weights.get());
  c.normalization = CameraNormalization::from_intrinsics(intrinsics(K));
  const double* scores = checked_scores(scores_array, c.n);
  return validated_estimate(c, [&](std::uint8_t* mask) {
    RobustWorkspace ws;
    return napose::estimate(c, options, &ws, mask, scores);
  });
}

// Pixels of a camera with distortion (napose/estimate_camera.hpp).
PyRobustResult estimate_camera(nb::handle object_points_arg, nb::handle image_points_arg,
                               const Camera& camera, nb::handle weights_arg,
                               nb::handle max_error_px, nb::handle confidence,
                               nb::handle min_trials, nb::handle max_trials, nb::handle min_inliers,
                               nb::handle max_nfa, nb::handle seed, nb::handle refine,
                               nb::handle refine_arguments, nb::handle scores_arg,
                               nb::handle gravity_cam, nb::handle up_world) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> image_points(image_points_arg, "image_points", {-1, 2});
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const OptionalInputArray scores_array(scores_arg, "scores", {-1});
  RobustOptions options =
      make_robust_options(max_error_px, false, confidence, min_trials, max_trials, min_inliers,
                          max_nfa, seed, refine, refine_arguments);
  set_gravity(gravity_cam, up_world, &options);
  const Correspondences c = make_correspondences(object_points, image_points, weights.get());
  const Camera cam = camera;
  const double* scores = checked_scores(scores_array, c.n);
  return validated_estimate(c, [&](std::uint8_t* mask) {
    CameraRobustWorkspace ws;
    return napose::estimate(c, cam, options, &ws, mask, scores);
  });
}

PyRobustResult estimate_bearings(nb::handle object_points_arg, nb::handle bearings_arg,
                                 nb::handle weights_arg, nb::handle max_error_rad,
                                 nb::handle confidence, nb::handle min_trials,
                                 nb::handle max_trials, nb::handle min_inliers, nb::handle max_nfa,
                                 nb::handle seed, nb::handle refine, nb::handle refine_arguments,
                                 nb::handle scores_arg, nb::handle gravity_cam,
                                 nb::handle up_world) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> bearings(bearings_arg, "bearings", {-1, 3});
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const OptionalInputArray scores_array(scores_arg, "scores", {-1});
  RobustOptions options =
      make_robust_options(max_error_rad, true, confidence, min_trials, max_trials, min_inliers,
                          max_nfa, seed, refine, refine_arguments);
  set_gravity(gravity_cam, up_world, &options);
  const BearingCorrespondences c =
      make_bearing_correspondences(object_points, bearings, weights.get());
  const double* scores = checked_scores(scores_array, c.n);
  return validated_estimate(c, [&](std::uint8_t* mask) {
    RobustWorkspace ws;
    return napose::estimate(c, nullptr, options, &ws, mask, scores);
  });
}

}  // namespace

void register_estimate(nb::module_& m) {
  nb::list refinements;
  for (FinalRefinement refinement : kFinalRefinements) refinements.append(to_string(refinement));
  m.attr("REFINEMENTS") = nb::tuple(refinements);

  nb::class_<PyRobustResult, PyPoseResult>(
      m, "RobustResult",
      "A PoseResult from robust estimation (napose.estimate), with its inliers. Read-only.")
      .def_prop_ro(
          "inlier_mask", [](const PyRobustResult& r) { return r.inlier_mask; },
          nb::rv_policy::automatic,
          "(n,) bool, read-only: True for the inliers of the returned pose.")
      .def_ro("num_inliers", &PyRobustResult::num_inliers, "The number of inliers.")
      .def_ro("num_trials", &PyRobustResult::num_trials,
              "The minimal samples drawn (degenerate ones included).")
      .def_ro("num_unprojectable", &PyRobustResult::num_unprojectable,
              "Pixels the camera could not unproject (outside its valid range): outliers, never "
              "sampled nor inliers; 0 without distortion.")
      .def_ro("log10_nfa", &PyRobustResult::log10_nfa,
              "log10 of the pose's number of false alarms: how many poses as good as it a search "
              "over random matches would find (an upper bound; docs/robust.md). Below "
              "log10(max_nfa) the pose is significant; above it the status is 'not_significant'. "
              "-inf for exact data, inf when no pose was found.")
      .def("__repr__",
           [](const PyRobustResult& r) {
             return "RobustResult(success=" +
                    std::string(r.status == Status::kOk ? "True" : "False") + ", status='" +
                    to_string(r.status) + "', num_inliers=" + std::to_string(r.num_inliers) +
                    " of " + std::to_string(r.inlier_mask.shape(0)) +
                    ", num_trials=" + std::to_string(r.num_trials) +
                    ", num_unprojectable=" + std::to_string(r.num_unprojectable) +
                    ", log10_nfa=" + std::to_string(r.log10_nfa) +
                    ", reprojection_rms=" + std::to_string(r.reprojection_rms) + ")";
           })
      .def("__getstate__", &robust_state)
      .def("__setstate__", [](PyRobustResult* self,
                              const std::tuple<PoseState, ReadMask, int, int, int, double>& state) {
        set_robust_state(new (self) PyRobustResult(), state);
      });

  m.def("estimate", &estimate, nb::arg("object_points"), nb::arg("image_points"), nb::arg("K"),
        nb::arg("weights").none(), nb::arg("max_error_px").none(), nb::arg("confidence").none(),
        nb::arg("min_trials").none(), nb::arg("max_trials").none(), nb::arg("min_inliers").none(),
        nb::arg("max_nfa").none(), nb::arg("seed").none(), nb::arg("refine").none(),
        nb::arg("refine_arguments"), nb::arg("scores").none() = nb::none(),
        nb::arg("gravity_cam").none() = nb::none(), nb::arg("up_world").none() = nb::none(),
        "Robust pose from pixels of a pinhole K; see napose.estimate().");
  m.def("estimate_camera", &estimate_camera, nb::arg("object_points"), nb::arg("image_points"),
        nb::arg("camera"), nb::arg("weights").none(), nb::arg("max_error_px").none(),
        nb::arg("confidence").none(), nb::arg("min_trials").none(), nb::arg("max_trials").none(),
        nb::arg("min_inliers").none(), nb::arg("max_nfa").none(), nb::arg("seed").none(),
        nb::arg("refine").none(), nb::arg("refine_arguments"),
        nb::arg("scores").none() = nb::none(), nb::arg("gravity_cam").none() = nb::none(),
        nb::arg("up_world").none() = nb::none(),
        "Robust pose from pixels of a napose.Camera; see napose.estimate().");
  m.def("estimate_bearings", &estimate_bearings, nb::arg("object_points"), nb::arg("bearings"),
        nb::arg("weights").none(), nb::arg("max_error_rad").none(), nb::arg("confidence").none(),
        nb::arg("min_trials").none(), nb::arg("max_trials").none(), nb::arg("min_inliers").none(),
        nb::arg("max_nfa").none(), nb::arg("seed").none(), nb::arg("refine").none(),
        nb::arg("refine_arguments"), nb::arg("scores").none() = nb::none(),
        nb::arg("gravity_cam").none() = nb::none(), nb::arg("up_world").none() = nb::none(),
        "Robust pose from object points and bearings; see napose.estimate_bearings().");
}

}  // namespace napose::bindings
