// fuzz_solve.cpp: libFuzzer harness of napose::solve() on pinhole correspondences (solve.hpp),
// called as the Python binding calls it: options and K checked (a bad one is refused, as the
// binding's ValueError), then validate(), then solve(). A pose claimed successful must be honest
// (fuzz_input.hpp), and a second call on the same input must give the same bits.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "fuzz_input.hpp"
#include "napose/solve.hpp"
#include "napose/validate.hpp"

namespace fuzz_solve {

namespace {

using napose::fuzz::Input;

// K: none (normalized image points), an ordinary one, or arbitrary numbers.
Eigen::Matrix3d decode_K(Input& in) {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  switch (in.byte() % 4) {
    case 0: return K;
    case 1:
    case 2: {
      const double f = in.positive();
      K << f, in.flag() ? 0.0 : in.small(5.0), in.small(1e3), 0.0, f * (1.5 + in.small(1.0)),
          in.small(1e3), 0.0, 0.0, 1.0;
      return K;
    }
    default:
      for (int k = 0; k < 9; ++k) K(k / 3, k % 3) = in.flag() ? K(k / 3, k % 3) : in.real(1e3);
      return K;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Input in(data, size);
  napose::SolveOptions options;
  if (!napose::fuzz::decode_solve_options(in, 6, &options)) return 0;
  const Eigen::Matrix3d K = decode_K(in);
  if (napose::validate_intrinsics(K)) return 0;
  napose::fuzz::Scene scene = napose::fuzz::decode_scene(in);
  std::vector<double> image(2 * static_cast<std::size_t>(scene.n));
  for (int i = 0; i < scene.n; ++i) {
    const Eigen::Vector3d X = Eigen::Map<const Eigen::Vector3d>(scene.X_cam.data() + 3 * i);
    Eigen::Map<Eigen::Vector2d>(image.data() + 2 * i) = (K * (X / X.z())).head<2>();
  }
  const std::vector<double> decoded_image = image, decoded_points = scene.object_points;
  napose::fuzz::corrupt(in, &image);
  napose::fuzz::corrupt(in, &scene.object_points);
  const bool clean = image == decoded_image && scene.object_points == decoded_points;

  napose::Correspondences c = napose::fuzz::view_of<napose::Correspondences>(scene, image);
  c.normalization = napose::CameraNormalization::from_intrinsics(K);
  if (napose::validate(c)) return 0;
  const napose::PoseResult r = napose::solve(c, options);
  napose::fuzz::check_pose(c, K, r);
  napose::fuzz::check_not_above_truth(c, scene, clean, options.method, r);
  NAPOSE_FUZZ_CHECK(napose::fuzz::same_pose(r, napose::solve(c, options)));
  return 0;
}

}  // namespace fuzz_solve
