// bindings.hpp: the pieces of the napose._core extension and what they share. Each register_*()
// lives in its own register_*.cpp and is called from module.cpp. The bindings convert the Python
// arguments (arguments.hpp, input_array.hpp), release the GIL, call the library and turn its
// errors into ValueErrors; the work is in include/napose/.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include "input_array.hpp"
#include "napose/camera.hpp"
#include "napose/correspondences.hpp"
#include "napose/names.hpp"
#include "napose/pose.hpp"
#include "napose/status.hpp"
#include "napose/validate.hpp"

namespace napose {
struct RobustOptions;  // napose/estimate.hpp
struct RefineOptions;  // napose/refine.hpp
struct GravityPrior;   // napose/solve_upright.hpp
}  // namespace napose

namespace napose::bindings {

namespace nb = nanobind;

void register_solve(nb::module_& m);
void register_diagnostics(nb::module_& m);
void register_camera(nb::module_& m);
void register_batch(nb::module_& m);
void register_refine(nb::module_& m);
void register_estimate(nb::module_& m);
void register_focal(nb::module_& m);

// A number in messages and reprs as Python writes a float: the shortest text that reads back as
// the same double ("0.5", "1e-300", "-1.0").
inline std::string format_number(double x) { return nb::repr(nb::float_(x)).c_str(); }

// ", " between the names of `values`.
template <class Enum, std::size_t N>
std::string names_of(const Enum (&values)[N]) {
  std::string names;
  for (Enum value : values) names += (names.empty() ? "" : ", ") + std::string(to_string(value));
  return names;
}

// The value of `values` named `name` (from_string, names.hpp), or the ValueError
// "<argument>: unknown <what> '<name>' (expected one of <names>)".
template <class Enum, std::size_t N>
Enum parse_enum(std::string_view name, const Enum (&values)[N], const char* argument,
                const char* what) {
  if (const std::optional<Enum> value = from_string(name, values)) return *value;
  throw nb::value_error((std::string(argument) + ": unknown " + what + " '" + std::string(name) +
                         "' (expected one of " + names_of(values) + ")")
                            .c_str());
}

// The Method named `name` (one of napose.METHODS; not "lhm" for bearings), or a ValueError naming
// the argument (register_solve.cpp).
Method parse_method(std::string_view name, bool bearings = false);

// R (a rotation to 1e-6) and t (finite) of a refinement's start, or a ValueError naming "R" or
// "t" (register_refine.cpp).
void read_start(nb::handle R_arg, nb::handle t_arg, Eigen::Matrix3d* R, Eigen::Vector3d* t);

// The options of napose.refine() from its Python arguments, checked, or a ValueError naming the
// argument: loss_scale_<unit> and sigma_<unit> for unit "px" or "rad", as <container>['<name>']
// when they came in a dict of that name (register_refine.cpp).
RefineOptions make_refine_options(nb::handle loss, nb::handle loss_scale, nb::handle max_iterations,
                                  nb::handle sigma, const char* unit, const char* container);

// The gravity prior from (3,) arrays gravity_cam and up_world, checked (GravityPrior::check()), or
// a ValueError naming the argument (register_solve.cpp).
GravityPrior make_gravity_prior(nb::handle gravity_cam, nb::handle up_world);

// The options of napose.estimate() from its Python arguments (arguments.hpp), or a ValueError
// naming the one that is not a number or out of range (register_estimate.cpp); the threshold is
// max_error_rad when `angular`, else max_error_px. `refine` names the final refinement (one of
// kFinalRefinements); `refine_arguments` is the tuple (loss, loss_scale, max_iterations, sigma)
// of its maximum-likelihood refinement, as napose.refine() takes them (px or rad by `angular`).
RobustOptions make_robust_options(nb::handle max_error, bool angular, nb::handle confidence,
                                  nb::handle min_trials, nb::handle max_trials,
                                  nb::handle min_inliers, nb::handle max_nfa, nb::handle seed,
                                  nb::handle refine, nb::handle refine_arguments);

// "<argument>: <problem> (row i)" as a ValueError; a batch's "<argument>[<problem>]: ...".
[[noreturn]] inline void raise_input_error(const InputError& error, std::int64_t problem = -1) {
  std::string message = error.argument;
  if (problem >= 0) message += "[" + std::to_string(problem) + "]";
  message += std::string(": ") + error.problem;
  if (error.index >= 0) message += " (row " + std::to_string(error.index) + ")";
  throw nb::value_error(message.c_str());
}

// "image_points: cannot be unprojected by the camera (<status>) (row i)" as a ValueError.
[[noreturn]] inline void raise_unproject_error(const UnprojectFailure& failure) {
  throw nb::value_error(("image_points: cannot be unprojected by the camera (" +
                         std::string(to_string(failure.status)) + ") (row " +
                         std::to_string(failure.row) + ")")
                            .c_str());
}

// validate(c), then run() with the GIL released; a failed validation as a ValueError.
template <class View, class Run>
auto validated(const View& c, const Run& run) {
  std::optional<InputError> error;
  std::optional<decltype(run())> result;
  {
    nb::gil_scoped_release release;
    error = validate(c);
    if (!error) result.emplace(run());
  }
  if (error) raise_input_error(*error);
  return std::move(*result);
}

// The number of rows n of object_points, checked against the rows of the second array (named
// `name`) and of the weights (absent: nullptr), and to fit in an int.
inline int checked_rows(std::size_t n, std::size_t rows, const char* name,
                        const InputArray<>* weights) {
  if (rows != n)
    throw nb::value_error((std::string(name) + ": has " + std::to_string(rows) +
                           " rows but object_points has " + std::to_string(n))
                              .c_str());
  if (weights && weights->shape(0) != n)
    throw nb::value_error(("weights: has " + std::to_string(weights->shape(0)) +
                           " entries but object_points has " + std::to_string(n) + " rows")
                              .c_str());
  if (n > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw nb::value_error("object_points: too many rows");
  return static_cast<int>(n);
}

// A view of the arrays (no copy). Checks that the row counts agree and fit in an int; the values
// are checked by napose::validate().
inline Correspondences make_correspondences(const InputArray<>& object_points,
                                            const InputArray<>& image_points,
                                            const InputArray<>* weights) {
  Correspondences c;
  c.n = checked_rows(object_points.shape(0), image_points.shape(0), "image_points", weights);
  c.object_points = object_points.data();
  c.image_points = image_points.data();
  c.weights = weights ? weights->data() : nullptr;
  return c;
}

// The same for object points and bearings ((n, 3), any non-zero length).
inline BearingCorrespondences make_bearing_correspondences(const InputArray<>& object_points,
                                                           const InputArray<>& bearings,
                                                           const InputArray<>* weights) {
  BearingCorrespondences c;
  c.n = checked_rows(object_points.shape(0), bearings.shape(0), "bearings", weights);
  c.object_points = object_points.data();
  c.bearings = bearings.data();
  c.weights = weights ? weights->data() : nullptr;
  return c;
}

// The (3, 3) intrinsic matrix of the array K (row-major), checked by validate_intrinsics().
inline Eigen::Matrix3d intrinsics(const InputArray<>& K) {
  const Eigen::Matrix3d matrix =
      Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(K.data());
  if (const auto error = validate_intrinsics(matrix)) raise_input_error(*error);
  return matrix;
}

}  // namespace napose::bindings
