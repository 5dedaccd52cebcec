// napose/pose.hpp: methods, options and the result of a solve.
#pragma once

#include <Eigen/Core>

#include "napose/status.hpp"

namespace napose {

enum class Method : std::uint8_t {
  kAuto = 0,          // napose's default: several Theorem 5 / Theorem 4 starts, each refined (solve.hpp)
  kAffine,            // Theorem 4 alone
  kPerspective,       // Theorem 5 alone, as printed in the paper (single eigenvector, sign by det)
  kAffineIter,        // Theorem 4, then Theorem 6
  kPerspectiveIter,   // Theorem 5, then Theorem 6
  kLhm,               // Lu-Hager-Mjolsness orthogonal iteration (the paper's baseline)
};

constexpr const char* to_string(Method method) {
  switch (method) {
    case Method::kAuto: return "auto";
    case Method::kAffine: return "affine";
    case Method::kPerspective: return "perspective";
    case Method::kAffineIter: return "affine+iter";
    case Method::kPerspectiveIter: return "perspective+iter";
    case Method::kLhm: return "lhm";
  }
  return "unknown";
}

// Default stopping tolerances. Theorem 6 stops when |w| / alpha < tol (the tangent of the last
// rotation step); LHM stops when the relative decrease of its object-space error is < tol.
constexpr double kDefaultTheorem6Tol = 1e-10;
constexpr double kDefaultLhmTol = 1e-5;  // objpose.m's TOL
constexpr double kLhmEpsilon = 1e-8;     // objpose.m's EPSILON: stop when the error is below it

struct SolveOptions {
  Method method = Method::kAuto;
  double tol = -1.0;  // < 0: the method's default (kDefaultTheorem6Tol or kDefaultLhmTol)
  int max_iterations = 100;
};

// A pose cam_from_world: X_cam = R p_world + t.
struct PoseResult {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Status status = Status::kDegenerate;
  Method method = Method::kAuto;
  int iterations = 0;         // Theorem 6 updates (or LHM steps, counted as objpose.m counts them)
  int total_iterations = 0;   // all Theorem 6 updates over every candidate refined by kAuto
  double cost = 0.0;          // J of eq. (4) at (R, t), normalized coordinates, with the weights
  double reprojection_rms = 0.0;  // sqrt(sum w_i |e_i|^2 / sum w_i), in pixels when K was given

  bool success() const { return status == Status::kOk; }
};

}  // namespace napose
