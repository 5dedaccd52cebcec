// napose/types.hpp: the fixed-size Eigen types shared by the headers (the 6x6 and 9x9 systems of
// the planar and general solvers, the 6-dimensional pose tangent of the refinement) and pi.
#pragma once

#include <Eigen/Core>

namespace napose {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix32d = Eigen::Matrix<double, 3, 2>;

inline constexpr double kPi = 3.14159265358979323846;

}  // namespace napose
