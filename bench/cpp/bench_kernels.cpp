// bench_kernels: times napose's kernels and whole solves in C++, without Python.
//
// For n in 6, 10, 20, 50, 100, 1000, 10000 points (Gaussian object points, sigma 1, 6 units in
// front of a camera with f = 800 px, 1 px of image noise; a non-planar and a planar object), the
// median over repeated batches of: the moments pass (accumulate_moments, the Omega accumulation per
// point), Omega from the moments, the 9x9 eigen-decomposition of Omega, one Theorem 6 update, and
// whole solves with auto, perspective+iter, affine+iter and lhm, in CPU time of the thread (POSIX
// CLOCK_THREAD_CPUTIME_ID: on a shared machine, time descheduled is not counted). Prints a table
// and, with --json FILE, writes the figures. A benchmark, not a test: nothing here passes or fails.
//
// Usage: bench_kernels [--json FILE] [--quick] [--only TEXT]
//   --quick: fewer and shorter batches; --only: time only the rows whose label
//   "<kernel> <general|planar> n=<n>" contains TEXT (for a profiler, e.g. --only "solve auto
//   general n=10").
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "napose/solve.hpp"
#include "scene.hpp"

namespace {

// The CPU time of this thread: on a shared machine, time spent descheduled is not counted.
struct Clock {
  static double now_ns() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return 1e9 * static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec);
  }
};
using napose_test::Rng;
using napose_test::Scene;

// Keeps the compiler from removing a computation whose result is unused.
template <class T>
void keep(const T& value) {
  asm volatile("" : : "r"(&value) : "memory");
}

// Median CPU nanoseconds per call of f(): warm-up, then `batches` batches of calls, each batch long
// enough to last about `batch_ns`.
template <class F>
double median_ns(F&& f, int batches, double batch_ns) {
  for (int i = 0; i < 3; ++i) f();
  long calls = 1;
  for (;;) {
    const double start = Clock::now_ns();
    for (long i = 0; i < calls; ++i) f();
    const double ns = Clock::now_ns() - start;
    if (ns > 0.2 * batch_ns) {
      calls = std::max(1L, static_cast<long>(calls * batch_ns / ns));
      break;
    }
    calls *= 4;
  }
  std::vector<double> per_call(static_cast<size_t>(batches));
  for (double& x : per_call) {
    const double start = Clock::now_ns();
    for (long i = 0; i < calls; ++i) f();
    x = (Clock::now_ns() - start) / calls;
  }
  std::nth_element(per_call.begin(), per_call.begin() + batches / 2, per_call.end());
  return per_call[batches / 2];
}

// n points 6 units in front of the camera (f = 800 px, principal point (320, 240)), pixels with
// 1 px of Gaussian noise; planar: the points in the object's z = 0 plane.
Scene bench_scene(Rng& rng, int n, bool planar) {
  for (;;) {
    Scene s = napose_test::random_scene(rng, n, Eigen::Vector3d(0.1, -0.2, 6.0));
    if (planar)
      for (int i = 0; i < n; ++i) s.object[3 * i + 2] = 0.0;
    if (s.min_depth() < 1.5) continue;
    Eigen::Matrix3d K;
    K << 800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d X = s.camera_point(i);
      s.set_d(i, Eigen::Vector2d(800.0 * X.x() / X.z() + 320.0, 800.0 * X.y() / X.z() + 240.0));
    }
    s.add_image_noise(rng, 1.0);
    s.normalization = napose::CameraNormalization::from_intrinsics(K);
    return s;
  }
}

struct Row {
  std::string name;
  bool planar;
  int n;
  double ns;
  double rotation_error_rad;  // of a solve; NaN for a kernel
};

}  // namespace

int main(int argc, char** argv) {
  const char* json_path = nullptr;
  bool quick = false;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--json") && i + 1 < argc) {
      json_path = argv[++i];
    } else if (!std::strcmp(argv[i], "--quick")) {
      quick = true;
    } else if (!std::strcmp(argv[i], "--only") && i + 1 < argc) {
      only = argv[++i];
    } else {
      std::fprintf(stderr, "usage: %s [--json FILE] [--quick] [--only TEXT]\n", argv[0]);
      return 2;
    }
  }
  const int batches = quick ? 5 : 15;
  const double batch_ns = quick ? 2e5 : 2e6;
  const double nan = std::numeric_limits<double>::quiet_NaN();

  std::vector<Row> rows;
  Rng rng(2026);
  for (const bool planar : {false, true}) {
    for (const int n : {6, 10, 20, 50, 100, 1000, 10000}) {
      const Scene s = bench_scene(rng, n, planar);
      const napose::Correspondences c = s.view();
      const char* shape = planar ? "planar" : "general";
      // Times f() under `name` unless --only excludes it.
      // error(): the rotation error of a solve, NaN for a kernel (computed only for timed rows).
      auto add = [&](const std::string& name, auto&& f, auto&& error) {
        const std::string label = name + " " + shape + " n=" + std::to_string(n);
        if (!only.empty() && label.find(only) == std::string::npos) return;
        rows.push_back({name, planar, n, median_ns(f, batches, batch_ns), error()});
      };
      auto no_error = [&] { return nan; };
      const napose::Moments m = napose::accumulate_moments(c);
      napose::PerspectiveSystem sys;
      napose::build_perspective_system(m, &sys);
      if (!planar) {
        add("moments (Omega accumulation)", [&] { keep(napose::accumulate_moments(c)); }, no_error);
        add(
            "Omega from the moments",
            [&] {
              napose::PerspectiveSystem out;
              keep(napose::build_perspective_system(m, &out));
              keep(out);
            },
            no_error);
        add(
            "9x9 eigen (SelfAdjointEigenSolver)",
            [&] { keep(Eigen::SelfAdjointEigenSolver<napose::Matrix9d>(sys.omega)); }, no_error);
        add("Theorem 6 update", [&] { keep(napose::theorem6_update(sys.omega, s.R)); }, no_error);
      }
      for (const napose::Method method : {napose::Method::kAuto, napose::Method::kPerspectiveIter,
                                          napose::Method::kAffineIter, napose::Method::kLhm}) {
        if (planar && method == napose::Method::kLhm) continue;
        napose::SolveOptions options;
        options.method = method;
        add(
            std::string("solve ") + napose::to_string(method),
            [&] { keep(napose::solve(c, options)); },
            [&] { return napose_test::rotation_error(napose::solve(c, options).R, s.R); });
      }
      std::fprintf(stderr, "bench_kernels: %s n = %d done\n", shape, n);
    }
  }

  std::printf("%-36s %-8s %6s %12s %12s %14s\n", "kernel", "object", "n", "median us", "ns / point",
              "rot. error deg");
  for (const Row& r : rows) {
    std::printf("%-36s %-8s %6d %12.3f %12.2f", r.name.c_str(), r.planar ? "planar" : "general",
                r.n, r.ns * 1e-3, r.ns / r.n);
    if (r.rotation_error_rad == r.rotation_error_rad)
      std::printf(" %14.4f\n", r.rotation_error_rad * 180.0 / M_PI);
    else
      std::printf(" %14s\n", "");
  }
  if (json_path) {
    FILE* f = std::fopen(json_path, "w");
    if (!f) {
      std::fprintf(stderr, "bench_kernels: cannot write %s\n", json_path);
      return 1;
    }
    std::fprintf(f, "[\n");
    for (size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      std::fprintf(f, "  {\"kernel\": \"%s\", \"object\": \"%s\", \"n\": %d, \"median_ns\": %.1f",
                   r.name.c_str(), r.planar ? "planar" : "general", r.n, r.ns);
      if (r.rotation_error_rad == r.rotation_error_rad)
        std::fprintf(f, ", \"rotation_error_rad\": %.6g", r.rotation_error_rad);
      std::fprintf(f, "}%s\n", i + 1 < rows.size() ? "," : "");
    }
    std::fprintf(f, "]\n");
    std::fclose(f);
  }
  return 0;
}
