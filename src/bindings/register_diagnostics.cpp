// register_diagnostics.cpp: internals of the solvers exposed for tests and experiments.
#include <optional>

#include <nanobind/eigen/dense.h>
#include <nanobind/stl/optional.h>
#include <Eigen/Core>

#include "bindings.hpp"
#include "napose/solvers/theorem5_perspective.hpp"

namespace napose::bindings {

namespace {

using Matrix99 = Eigen::Matrix<double, 9, 9, Eigen::RowMajor>;

Matrix99 perspective_omega(const ObjectPoints& object_points, const ImagePoints& image_points,
                           const std::optional<Weights>& weights) {
  const Correspondences c = make_correspondences(object_points, image_points, weights);
  std::optional<InputError> error;
  Matrix99 omega;
  {
    nb::gil_scoped_release release;
    error = validate(c);
    if (!error) omega = napose::perspective_omega(c);
  }
  if (error) raise_input_error(*error);
  return omega;
}

}  // namespace

void register_diagnostics(nb::module_& m) {
  m.def("perspective_omega", &perspective_omega, nb::arg("object_points"), nb::arg("image_points"),
        nb::arg("weights") = nb::none(),
        "The 9x9 matrix Omega of Theorem 5 (equal to F^T F of the paper) for normalized image\n"
        "coordinates (f = 1): object_points (n, 3), image_points (n, 2), weights (n,) or None.");
}

}  // namespace napose::bindings
