// The solvers allocate nothing on the heap: every sum is fixed-size, whatever n is.
// The whole test executable is built with EIGEN_RUNTIME_NO_MALLOC (CMakeLists.txt), so Eigen
// asserts on any heap allocation while it is forbidden; operator new is counted as well.
#include <doctest/doctest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <string>

#include <Eigen/Core>

#include "heap_counter.hpp"
#include "napose/refine.hpp"
#include "napose/solve.hpp"
#include "napose/solvers/lhm.hpp"
#include "scene.hpp"

std::atomic<long> napose_test::g_new_calls{0};

void* operator new(std::size_t size) {
  ++napose_test::g_new_calls;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  ++napose_test::g_new_calls;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace napose_test::test_no_heap {

using napose::Method;

TEST_CASE("lhm and solve allocate nothing") {
  Rng rng(41);
  Scene s = random_front_scene(rng, 300, 10.0);
  s.add_image_noise(rng, 1e-3);
  s.random_weights(rng);
  const napose::Correspondences c = s.view();
  // Warm up function-local statics outside the measured region.
  napose::solve(c);

  for (Method method : {Method::kAuto, Method::kAffine, Method::kPerspective, Method::kAffineIter,
                        Method::kPerspectiveIter, Method::kLhm}) {
    napose::SolveOptions options;
    options.method = method;
    const long before = g_new_calls.load();
    Eigen::internal::set_is_malloc_allowed(false);
    const napose::PoseResult r = napose::solve(c, options);
    Eigen::internal::set_is_malloc_allowed(true);
    const long calls = g_new_calls.load() - before;
    const std::string name = napose::to_string(method);
    CAPTURE(name);
    CHECK(r.success());
    CHECK(calls == 0);
  }
  // The certificate of kAuto's early stop (solvers/certificate.hpp).
  napose::PerspectiveSystem sys;
  REQUIRE(napose::build_perspective_system(napose::accumulate_moments(c), &sys));
  const napose::PoseResult solved = napose::solve(c);
  long before = g_new_calls.load();
  Eigen::internal::set_is_malloc_allowed(false);
  const bool certified = napose::certified_global_minimum(sys.omega, solved.R);
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(g_new_calls.load() - before == 0);
  CHECK(certified);

  before = g_new_calls.load();
  Eigen::internal::set_is_malloc_allowed(false);
  const napose::PoseResult r = napose::lhm(c);
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(g_new_calls.load() - before == 0);
  CHECK(r.success());
}

TEST_CASE("ml_refine allocates nothing") {
  Rng rng(43);
  Scene s = random_front_scene(rng, 300, 10.0);
  s.add_image_noise(rng, 1e-3);
  s.random_weights(rng);
  const napose::Correspondences c = s.view();  // normalized coordinates: a camera with f = 1
  const napose::Camera camera;
  const Eigen::Matrix3d R0 = exp_so3(Eigen::Vector3d(0.02, -0.01, 0.03)) * s.R;
  for (napose::Loss loss : {napose::Loss::kSquared, napose::Loss::kHuber, napose::Loss::kCauchy,
                            napose::Loss::kTruncated}) {
    napose::RefineOptions options;
    options.loss = loss;
    options.loss_scale = 2e-3;
    const long before = g_new_calls.load();
    Eigen::internal::set_is_malloc_allowed(false);
    const napose::RefineResult r = napose::refine(c, camera, R0, s.t, options);
    Eigen::internal::set_is_malloc_allowed(true);
    const std::string name = napose::to_string(loss);
    CAPTURE(name);
    CHECK(r.success());
    CHECK(g_new_calls.load() - before == 0);
  }
}

}  // namespace napose_test::test_no_heap
