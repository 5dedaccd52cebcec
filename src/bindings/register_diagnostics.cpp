// register_diagnostics.cpp: internals of the solvers exposed for tests and experiments.
#include <nanobind/eigen/dense.h>
#include <Eigen/Core>

#include "bindings.hpp"
#include "napose/solvers/theorem5_perspective.hpp"

namespace napose::bindings {

namespace {

using Matrix99 = Eigen::Matrix<double, 9, 9, Eigen::RowMajor>;

Matrix99 perspective_omega(nb::handle object_points_arg, nb::handle image_points_arg,
                           nb::handle weights_arg) {
  const InputArray<> object_points(object_points_arg, "object_points", {-1, 3});
  const InputArray<> image_points(image_points_arg, "image_points", {-1, 2});
  const OptionalInputArray weights(weights_arg, "weights", {-1});
  const Correspondences c = make_correspondences(object_points, image_points, weights.get());
  return validated(c, [&]() -> Matrix99 { return napose::perspective_omega(c); });
}

}  // namespace

void register_diagnostics(nb::module_& m) {
  m.def("perspective_omega", &perspective_omega, nb::arg("object_points"), nb::arg("image_points"),
        nb::arg("weights").none() = nb::none(),
        "The 9x9 matrix Omega of Theorem 5 (equal to F^T F of the paper) for normalized image\n"
        "coordinates (f = 1): object_points (n, 3), image_points (n, 2), weights (n,) or None.");
}

}  // namespace napose::bindings
