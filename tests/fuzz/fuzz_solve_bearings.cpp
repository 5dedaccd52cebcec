// fuzz_solve_bearings.cpp: libFuzzer harness of napose::solve() on bearings (solve.hpp), called as
// the Python binding solve_bearings() calls it: options checked ("lhm" is refused for bearings),
// validate(), solve(). Bearings of any length (1e-12 .. 1e12), some zero or reversed. A pose
// claimed successful must be honest (fuzz_input.hpp); a second call must give the same bits.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "fuzz_input.hpp"
#include "napose/solve.hpp"
#include "napose/validate.hpp"

namespace fuzz_solve_bearings {

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  napose::fuzz::Input in(data, size);
  napose::SolveOptions options;
  if (!napose::fuzz::decode_solve_options(in, 5, &options)) return 0;  // every method but kLhm
  napose::fuzz::Scene scene = napose::fuzz::decode_scene(in);
  std::vector<double> bearings = scene.X_cam;
  const bool unit = in.flag();
  for (int i = 0; i < scene.n; ++i) {
    Eigen::Map<Eigen::Vector3d> b(bearings.data() + 3 * i);
    const double length = unit ? 1.0 : in.positive();
    if (b.allFinite() && !b.isZero(0.0)) b = b.stableNormalized() * length;
    if (in.byte() % 16 == 0) b = in.flag() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(-b);
  }
  const std::vector<double> decoded_bearings = bearings, decoded_points = scene.object_points;
  napose::fuzz::corrupt(in, &bearings);
  napose::fuzz::corrupt(in, &scene.object_points);
  const bool clean = bearings == decoded_bearings && scene.object_points == decoded_points;

  const napose::BearingCorrespondences c =
      napose::fuzz::view_of<napose::BearingCorrespondences>(scene, bearings);
  if (napose::validate(c)) return 0;
  const napose::PoseResult r = napose::solve(c, options);
  napose::fuzz::check_pose(c, r);
  napose::fuzz::check_not_above_truth(c, scene, clean, options.method, r);
  NAPOSE_FUZZ_CHECK(napose::fuzz::same_pose(r, napose::solve(c, options)));
  return 0;
}

}  // namespace fuzz_solve_bearings
