// Test-only cameras: make() builds a camera (REQUIRE-ing valid parameters), test_cameras() the
// cameras of the tests (pinhole, radial-tangential with 4, 5 and 8 coefficients, fisheye), each
// with the image size its grid spans.
#pragma once

#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "napose/camera.hpp"

namespace napose_test {

inline napose::Camera make(napose::Camera::Model model, double fx, double fy, double cx, double cy,
                           double skew, std::vector<double> k) {
  napose::Camera c;
  const auto error =
      napose::make_camera(model, fx, fy, cx, cy, skew, k.data(), static_cast<int>(k.size()), &c);
  REQUIRE_FALSE(error.has_value());
  return c;
}

struct TestCamera {
  std::string name;
  napose::Camera camera;
  double width, height;
};

inline std::vector<TestCamera> test_cameras() {
  using Model = napose::Camera::Model;
  return {
      {"pinhole", make(Model::kPinhole, 500.0, 510.0, 319.5, 241.0, 1.5, {}), 640, 480},
      {"chessboard",
       make(Model::kRadialTangential, 535.91573396163199, 535.91573396163199, 342.28315473308373,
            235.57082909788173, 0.0,
            {-0.26637260909660682, -0.038588898922304653, 0.0017831947042852964,
             -0.00028122100441115472, 0.23839153080878486}),
       640, 480},
      {"barrel (4 coefficients, skew)",
       make(Model::kRadialTangential, 1000.0, 1000.0, 641.3, 478.2, 3.0,
            {-0.42, 0.18, 8e-4, -5e-4}),
       1280, 960},
      {"rational",
       make(Model::kRadialTangential, 1450.0, 1452.0, 955.0, 545.0, 0.0,
            {2.9, -0.45, 2e-4, -1e-4, -0.01, 3.3, 0.4, -0.07}),
       1920, 1080},
      {"fisheye (skew)",
       make(Model::kFisheye, 330.0, 331.0, 642.5, 511.2, 2.0, {0.03, -0.008, 0.0012, -0.0001}),
       1280, 1024},
  };
}

}  // namespace napose_test
