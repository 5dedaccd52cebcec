// pose_result.hpp: what Python sees of a napose::PoseResult (napose.PoseResult, registered by
// register_solve.cpp; napose.RobustResult extends it), and the pixel reprojection error through a
// camera model that the results of a napose.Camera report.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Core>

#include "napose/camera.hpp"
#include "napose/correspondences.hpp"
#include "napose/pose.hpp"
#include "napose/so3.hpp"
#include "napose/status.hpp"

namespace napose::bindings {

// What Python sees of a napose::PoseResult: R stored row-major so that R, t and rvec are handed
// out as read-only C-contiguous views of this object.
struct PyPoseResult {
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R;
  Eigen::Vector3d t;
  Eigen::Vector3d rvec;
  Status status;
  Method method;
  int iterations;
  int total_iterations;
  double cost;
  double reprojection_rms;
  bool ambiguous = false;
  std::vector<PyPoseResult> alternatives;

  PyPoseResult() = default;  // for __setstate__, which then sets every field
  explicit PyPoseResult(const PoseResult& r)
      : R(r.R),
        t(r.t),
        rvec(rotation_vector(r.R)),
        status(r.status),
        method(r.method),
        iterations(r.iterations),
        total_iterations(r.total_iterations),
        cost(r.cost),
        reprojection_rms(r.reprojection_rms),
        ambiguous(r.ambiguous) {
    for (int k = 0; k < r.num_alternatives; ++k) alternatives.emplace_back(r.alternatives[k], r.method);
  }

  // An alternative local minimum: 'ok' when every point is in front of the camera.
  PyPoseResult(const AlternativePose& a, Method method)
      : R(a.R),
        t(a.t),
        rvec(rotation_vector(a.R)),
        status(a.in_front ? Status::kOk : Status::kBehindCamera),
        method(method),
        iterations(0),
        total_iterations(0),
        cost(a.cost),
        reprojection_rms(a.reprojection_rms) {}
};

// The values of N doubles from `data`, as a tuple of Python floats when pickled.
template <int N>
std::array<double, N> flat(const double* data) {
  std::array<double, N> values;
  std::copy(data, data + N, values.begin());
  return values;
}

// The pickled state of a PyPoseResult (its __getstate__ and __setstate__, register_solve.cpp):
// every field, the status and the method by name.
using PoseState = std::tuple<std::array<double, 9>, std::array<double, 3>, std::array<double, 3>,
                             std::string, std::string, int, int, double, double, bool,
                             std::vector<PyPoseResult>>;
PoseState pose_state(const PyPoseResult& r);
void set_pose_state(PyPoseResult* r, const PoseState& state);

// sqrt(sum w_i |project(camera, R p_i + t) - u_i|^2 / sum w_i) over the points of positive weight,
// with the pixels u_i in c.image_points; infinite when such a point leaves the camera's valid range.
inline double camera_reprojection_rms(const Camera& camera, const Correspondences& c,
                                      const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  double sum_w = 0.0, sum_sq = 0.0;
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    if (w == 0.0) continue;
    const Eigen::Vector3d X = R * c.p(i) + t;
    const Eigen::Map<const Eigen::Vector2d> pixel(c.image_points + 2 * i);
    sum_sq += in_valid_range(camera, X) ? w * (project(camera, X) - pixel).squaredNorm()
                                        : std::numeric_limits<double>::infinity();
    sum_w += w;
  }
  return std::sqrt(sum_sq / sum_w);
}

}  // namespace napose::bindings
