// pose_result.hpp: what Python sees of a napose::PoseResult (napose.PoseResult, registered by
// register_solve.cpp; napose.RobustResult extends it) and its pickled state.
#pragma once

#include <algorithm>
#include <array>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Core>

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
    for (int k = 0; k < r.num_alternatives; ++k)
      alternatives.emplace_back(r.alternatives[k], r.method);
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
using PoseState =
    std::tuple<std::array<double, 9>, std::array<double, 3>, std::array<double, 3>, std::string,
               std::string, int, int, double, double, bool, std::vector<PyPoseResult>>;
PoseState pose_state(const PyPoseResult& r);
void set_pose_state(PyPoseResult* r, const PoseState& state);

}  // namespace napose::bindings
