// solvers/certificate.hpp and kAuto's early stop: a certified minimum is the least J over every
// start, and the certificate refuses minima that are not global.
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <limits>

#include "napose/solve.hpp"
#include "scene.hpp"

namespace napose_test::test_certificate {

namespace {

// A noisy scene of n points at `depth` (f = 800 px, noise in pixels).
Scene noisy_scene(Rng& rng, int n, double depth, double noise_px) {
  Scene s = random_front_scene(rng, n, depth);
  s.add_image_noise(rng, noise_px / 800.0);
  return s;
}

// Every start of the full search (solve.hpp's solve_auto) refined to the end, without abandoning.
double least_refined_cost(const napose::PerspectiveSystem& sys, const napose::Moments& m,
                          bool* any_other) {
  const Eigen::SelfAdjointEigenSolver<napose::Matrix9d> eig(sys.omega);
  std::array<Eigen::Matrix3d, 7> starts;
  for (int j = 0; j < 3; ++j) {
    const Eigen::Matrix3d A = napose::unvec_rows(eig.eigenvectors().col(j));
    starts[2 * j] = napose::nearest_rotation(A);
    starts[2 * j + 1] = napose::nearest_rotation(-A);
  }
  napose::AffinePose affine;
  REQUIRE(napose::affine_pose(napose::affine_moments(m), &affine));
  starts[6] = affine.R;
  double least = std::numeric_limits<double>::infinity();
  double first = 0.0;
  *any_other = false;
  for (int k = 0; k < 7; ++k) {
    const napose::Theorem6Result r = napose::refine_theorem6(
        sys, starts[k], 1e-10, 100, std::numeric_limits<double>::infinity(), true);
    if (k == 0) first = r.cost;
    if (r.converged && r.cost > first * (1.0 + 1e-6)) *any_other = true;
    least = std::min(least, r.cost);
  }
  return least;
}

}  // namespace

TEST_CASE("certificate: a certified minimum costs no more than any start of the full search") {
  Rng rng(71);
  int certified = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Scene s =
        noisy_scene(rng, uniform_int(rng, 6, 30), uniform(rng, 2.0, 30.0), uniform(rng, 0.5, 5.0));
    const napose::Correspondences c = s.view();
    const napose::Moments m = napose::accumulate_moments(c);
    napose::PerspectiveSystem sys;
    REQUIRE(napose::build_perspective_system(m, &sys));
    const Eigen::Matrix3d R5 = napose::perspective_rotation(sys);
    const napose::Theorem6Result r =
        napose::refine_theorem6(sys, R5, 1e-10, 100, std::numeric_limits<double>::infinity(), true);
    if (!r.converged || !napose::certified_global_minimum(sys.omega, r.R)) continue;
    ++certified;
    bool any_other = false;
    const double least = least_refined_cost(sys, m, &any_other);
    CAPTURE(trial);
    CHECK(r.cost <= least * (1.0 + 1e-9) + 1e-15 * sys.omega.trace());
    // kAuto returns that minimum (or one at least as good) when it has every point in front;
    // otherwise it prefers a candidate in front (solve.hpp), which costs more.
    const napose::PoseResult solved = napose::solve(c);
    if (napose::count_behind(c, r.R, sys.translation(r.R)) == 0)
      CHECK(sys.cost(solved.R) <= r.cost * (1.0 + 1e-9) + 1e-15 * sys.omega.trace());
    else
      CHECK(sys.cost(solved.R) >= r.cost * (1.0 - 1e-9));
  }
  // Near scenes like these are the usual case the certificate is for.
  CHECK(certified > 150);
}

TEST_CASE("certificate: refuses a local minimum that is not global; certifies the global one") {
  Rng rng(72);
  int refused = 0;
  for (int trial = 0; trial < 400 && refused < 20; ++trial) {
    const Scene s = noisy_scene(rng, uniform_int(rng, 6, 12), uniform(rng, 20.0, 200.0),
                                uniform(rng, 1.0, 5.0));
    const napose::Moments m = napose::accumulate_moments(s.view());
    napose::PerspectiveSystem sys;
    REQUIRE(napose::build_perspective_system(m, &sys));
    // Local minima from the starts of the full search: any one with a higher cost than another
    // must be refused.
    const Eigen::SelfAdjointEigenSolver<napose::Matrix9d> eig(sys.omega);
    std::array<napose::Theorem6Result, 6> minima;
    for (int j = 0; j < 3; ++j)
      for (int sign = 0; sign < 2; ++sign) {
        const Eigen::Matrix3d A = napose::unvec_rows(eig.eigenvectors().col(j));
        minima[2 * j + sign] =
            napose::refine_theorem6(sys, napose::nearest_rotation(sign ? Eigen::Matrix3d(-A) : A),
                                    1e-10, 100, std::numeric_limits<double>::infinity(), true);
      }
    for (const napose::Theorem6Result& a : minima)
      for (const napose::Theorem6Result& b : minima)
        if (a.converged && b.converged && a.cost > b.cost * (1.0 + 1e-6)) {
          CHECK_FALSE(napose::certified_global_minimum(sys.omega, a.R));
          ++refused;
        }
  }
  CHECK(refused >= 20);

  // The refinement of the true rotation of a noisy scene is certified, and no rotation costs less:
  // neither the true one nor those of the other starts.
  const Scene s = noisy_scene(rng, 20, 6.0, 1.0);
  napose::PerspectiveSystem sys;
  const napose::Moments m = napose::accumulate_moments(s.view());
  REQUIRE(napose::build_perspective_system(m, &sys));
  const napose::Theorem6Result r = napose::refine_theorem6(sys, s.R, 1e-10, 100);
  REQUIRE(napose::certified_global_minimum(sys.omega, r.R));
  CHECK(r.cost <= sys.cost(s.R));
  bool any_other = false;
  CHECK(r.cost <=
        least_refined_cost(sys, m, &any_other) * (1.0 + 1e-9) + 1e-15 * sys.omega.trace());
}

TEST_CASE("certificate: planar minima, and the mirror minimum that costs more is refused") {
  Rng rng(73);
  int certified = 0, refused = 0;
  for (int trial = 0; trial < 100; ++trial) {
    Scene s = random_front_scene(rng, uniform_int(rng, 4, 30), uniform(rng, 2.0, 10.0));
    for (int i = 0; i < s.n(); ++i) s.object[3 * i + 2] = 0.0;
    s.project_perspective();
    s.add_image_noise(rng, uniform(rng, 0.5, 3.0) / 800.0);
    const napose::Moments m = napose::accumulate_moments(s.view());
    napose::PerspectiveSystem sys;
    REQUIRE(napose::build_perspective_system(m, &sys));
    const napose::PlanarSystem planar = napose::build_planar_system(m, sys);
    const auto planar_m = [&](const Eigen::Matrix3d& R) {
      return Eigen::Matrix<double, 3, 2>(R * planar.basis.leftCols<2>());
    };
    const napose::Theorem6Result a =
        napose::refine_theorem6(sys, napose::planar_perspective_rotations(planar, sys)[0], 1e-10,
                                100, std::numeric_limits<double>::infinity(), true);
    const napose::Theorem6Result b = napose::refine_theorem6(
        sys, napose::mirrored_rotation(a.R, sys.centred_translation(a.R), planar.basis), 1e-10, 100,
        std::numeric_limits<double>::infinity(), true);
    if (!a.converged || !b.converged || napose::detail::same_rotation(a.R, b.R)) continue;
    const napose::Theorem6Result& high = a.cost > b.cost ? a : b;
    const napose::Theorem6Result& low = a.cost > b.cost ? b : a;
    if (high.cost > low.cost * (1.0 + 1e-6)) {
      CHECK_FALSE(napose::certified_global_minimum(planar.omega, planar_m(high.R)));
      ++refused;
    }
    certified += napose::certified_global_minimum(planar.omega, planar_m(low.R));
  }
  CHECK(refused > 50);
  CHECK(certified > 50);
}

}  // namespace napose_test::test_certificate
