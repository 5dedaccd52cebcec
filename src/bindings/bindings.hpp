// bindings.hpp: the pieces of the napose._core extension and what they share. Each register_*()
// lives in its own register_*.cpp and is called from module.cpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include "napose/camera.hpp"
#include "napose/correspondences.hpp"
#include "napose/pose.hpp"
#include "napose/status.hpp"
#include "napose/validate.hpp"

namespace napose {
struct RobustOptions;  // napose/estimate.hpp
}  // namespace napose

namespace napose::bindings {

namespace nb = nanobind;

// Input arrays, read in place: float64, C-contiguous, on the CPU. An array that already has this
// form (napose.solve() makes sure of it) is wrapped without a copy.
using ObjectPoints = nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;
using ImagePoints = nb::ndarray<const double, nb::shape<-1, 2>, nb::c_contig, nb::device::cpu>;
using Weights = nb::ndarray<const double, nb::shape<-1>, nb::c_contig, nb::device::cpu>;
using Intrinsics = nb::ndarray<const double, nb::shape<3, 3>, nb::c_contig, nb::device::cpu>;

void register_solve(nb::module_& m);
void register_diagnostics(nb::module_& m);
void register_camera(nb::module_& m);
void register_batch(nb::module_& m);
void register_refine(nb::module_& m);

// The Method named `name` (one of napose.METHODS; not "lhm" for bearings), or a ValueError naming
// the argument (register_solve.cpp).
Method parse_method(std::string_view name, bool bearings = false);
void register_estimate(nb::module_& m);

// The Status named `name` (one of napose.STATUSES), or a ValueError (register_solve.cpp).
Status parse_status(std::string_view name);

// The options of napose.estimate() from its Python arguments (arguments.hpp), or a ValueError
// naming the one that is not a number or out of range (register_estimate.cpp); the threshold is
// max_error_rad when `angular`, else max_error_px.
RobustOptions make_robust_options(nb::handle max_error, bool angular, nb::handle confidence,
                                  nb::handle min_trials, nb::handle max_trials,
                                  nb::handle min_inliers, nb::handle seed,
                                  std::string_view final_refinement);

// "<argument>: <problem> (row i)" as a ValueError.
[[noreturn]] inline void raise_input_error(const InputError& error) {
  std::string message = std::string(error.argument) + ": " + error.problem;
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

// The number of rows n of object_points, checked against the rows of the second array (named
// `name`) and of the weights (a std::optional<Weights> or a pointer to an InputArray: anything
// that tests false when absent and has ->shape(0)), and to fit in an int.
template <class WeightsArray>
int checked_rows(std::size_t n, std::size_t rows, const char* name, const WeightsArray& weights) {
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

// A view of the arrays (no copy): nb::ndarray arguments or InputArrays (input_array.hpp). Checks
// that the row counts agree and fit in an int; the values are checked by napose::validate().
template <class Points3, class Points2, class WeightsArray>
Correspondences make_correspondences(const Points3& object_points, const Points2& image_points,
                                     const WeightsArray& weights) {
  Correspondences c;
  c.n = checked_rows(object_points.shape(0), image_points.shape(0), "image_points", weights);
  c.object_points = object_points.data();
  c.image_points = image_points.data();
  c.weights = weights ? weights->data() : nullptr;
  return c;
}

// The same for object points and bearings ((n, 3), any non-zero length).
template <class Points3, class WeightsArray>
BearingCorrespondences make_bearing_correspondences(const Points3& object_points,
                                                    const Points3& bearings,
                                                    const WeightsArray& weights) {
  BearingCorrespondences c;
  c.n = checked_rows(object_points.shape(0), bearings.shape(0), "bearings", weights);
  c.object_points = object_points.data();
  c.bearings = bearings.data();
  c.weights = weights ? weights->data() : nullptr;
  return c;
}

}  // namespace napose::bindings
