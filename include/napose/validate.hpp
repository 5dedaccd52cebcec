// napose/validate.hpp: input checks that name the argument and the problem. The bindings turn an
// InputError into a ValueError; C++ callers get it as a value.
#pragma once

#include <cmath>
#include <optional>

#include <Eigen/Core>

#include "napose/correspondences.hpp"

namespace napose {

struct InputError {
  const char* argument;  // "object_points", "image_points", "weights" or "K"
  const char* problem;   // a short sentence, e.g. "contains NaN or Inf"
  int index;             // the offending row, or -1
};

// Finite coordinates, finite non-negative weights that are not all zero.
inline std::optional<InputError> validate(const Correspondences& c) {
  for (int i = 0; i < c.n; ++i) {
    const double* p = c.object_points + 3 * i;
    if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2])))
      return InputError{"object_points", "contains NaN or Inf", i};
    const double* d = c.image_points + 2 * i;
    if (!(std::isfinite(d[0]) && std::isfinite(d[1])))
      return InputError{"image_points", "contains NaN or Inf", i};
  }
  if (c.weights) {
    bool any_positive = false;
    for (int i = 0; i < c.n; ++i) {
      const double w = c.weights[i];
      if (!std::isfinite(w)) return InputError{"weights", "contains NaN or Inf", i};
      if (w < 0.0) return InputError{"weights", "must be >= 0", i};
      any_positive = any_positive || w > 0.0;
    }
    if (!any_positive) return InputError{"weights", "are all zero", -1};
  }
  return std::nullopt;
}

// K = [fx s cx; 0 fy cy; 0 0 1] with finite entries and fx, fy > 0.
inline std::optional<InputError> validate_intrinsics(const Eigen::Matrix3d& K) {
  if (!K.allFinite()) return InputError{"K", "contains NaN or Inf", -1};
  if (K(1, 0) != 0.0 || K(2, 0) != 0.0 || K(2, 1) != 0.0 || K(2, 2) != 1.0)
    return InputError{"K", "must be upper triangular with K[2] = [0, 0, 1]", -1};
  if (!(K(0, 0) > 0.0 && K(1, 1) > 0.0))
    return InputError{"K", "is not invertible: fx and fy must be > 0", -1};
  return std::nullopt;
}

}  // namespace napose
