// compare_auto: solves a fixed, varied set of random problems with Method::kAuto and compares the
// results with those of another build of napose (an older version), problem by problem. A tool for
// changes to kAuto's search, not a test: it times nothing and passes or fails nothing.
//
// The problems (a fixed seed; the same sequence in every build made with the same compiler and
// standard library): n from 4 to 200 (log-uniform), a third of the objects planar, Gaussian object
// points (sigma 1) at a distance from 2 to 1000 units (log-uniform, lateral offset up to 0.3 of
// it), focal lengths of 200, 800 or 5000 px (wide to narrow fields of view) with the points
// projected through K, pixel noise from 0 to 5 px (a tenth of the problems noise-free), and a fifth
// of the problems as bearings (the unit sight rays of the noisy pixels) instead of pixels.
//
// Usage:
//   compare_auto --write FILE [--problems N]    solve, write the results to FILE
//   compare_auto --against FILE [--problems N]  solve, compare with FILE (written by another build)
// Comparing two versions: build this file against the older headers (for example those of
// `git archive <commit> include`), run it with --write, then run this build with --against.
// Reported: how often the cost of this build exceeds the other's by more than 1e-9 relative beyond
// the rounding floor of J (below), the worst such problems,
// how often the rotation changed, status and `ambiguous` changes, and the CPU time of the solves.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "napose/solve.hpp"
#include "scene.hpp"

namespace {

using napose_test::Rng;
using napose_test::Scene;
using napose_test::uniform;

struct Problem {
  Scene scene;
  std::vector<double> bearings;  // n x 3 when solved as bearings, else empty
  double depth = 0.0;
  double noise_px = 0.0;
  double focal_px = 0.0;
  bool planar = false;
};

// The record written per problem.
struct Outcome {
  double cost;
  double R[9];
  int status;
  int ambiguous;
  int num_alternatives;
  int pad;
};

Problem random_problem(Rng& rng) {
  Problem p;
  const int n =
      static_cast<int>(std::lround(std::exp(uniform(rng, std::log(4.0), std::log(200.0)))));
  p.planar = uniform(rng, 0.0, 1.0) < 1.0 / 3.0;
  p.depth = std::exp(uniform(rng, std::log(2.0), std::log(1000.0)));
  const double focal[3] = {200.0, 800.0, 5000.0};
  p.focal_px = focal[napose_test::uniform_int(rng, 0, 2)];
  p.noise_px = uniform(rng, 0.0, 1.0) < 0.1 ? 0.0 : uniform(rng, 0.0, 5.0);
  const bool bearings = uniform(rng, 0.0, 1.0) < 0.2;
  for (;;) {
    const Eigen::Vector3d t(uniform(rng, -0.3, 0.3) * p.depth, uniform(rng, -0.3, 0.3) * p.depth,
                            p.depth);
    Scene s = napose_test::random_scene(rng, n, t);
    if (p.planar)
      for (int i = 0; i < n; ++i) s.object[3 * i + 2] = 0.0;
    if (s.min_depth() < 0.25 * p.depth) continue;
    Eigen::Matrix3d K;
    K << p.focal_px, 0.0, 320.0, 0.0, p.focal_px, 240.0, 0.0, 0.0, 1.0;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d X = s.camera_point(i);
      s.set_d(i, Eigen::Vector2d(p.focal_px * X.x() / X.z() + 320.0,
                                 p.focal_px * X.y() / X.z() + 240.0));
    }
    s.add_image_noise(rng, p.noise_px);
    s.normalization = napose::CameraNormalization::from_intrinsics(K);
    if (bearings) {
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector2d d = s.normalization(s.d(i));
        p.bearings.insert(p.bearings.end(), {d.x(), d.y(), 1.0});
      }
    }
    p.scene = std::move(s);
    return p;
  }
}

Outcome solve(const Problem& p) {
  napose::PoseResult r;
  if (p.bearings.empty()) {
    r = napose::solve(p.scene.view());
  } else {
    napose::BearingCorrespondences c;
    c.object_points = p.scene.object.data();
    c.bearings = p.bearings.data();
    c.n = p.scene.n();
    r = napose::solve(c);
  }
  Outcome o{};
  o.cost = r.cost;
  for (int k = 0; k < 9; ++k) o.R[k] = r.R(k / 3, k % 3);
  o.status = static_cast<int>(r.status);
  o.ambiguous = r.ambiguous;
  o.num_alternatives = r.num_alternatives;
  return o;
}

double cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

int main(int argc, char** argv) {
  const char* write_path = nullptr;
  const char* against_path = nullptr;
  long num_problems = 100000;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--write") && i + 1 < argc) {
      write_path = argv[++i];
    } else if (!std::strcmp(argv[i], "--against") && i + 1 < argc) {
      against_path = argv[++i];
    } else if (!std::strcmp(argv[i], "--problems") && i + 1 < argc) {
      num_problems = std::atol(argv[++i]);
    } else {
      write_path = against_path = nullptr;
      break;
    }
  }
  if (!write_path == !against_path || num_problems <= 0) {
    std::fprintf(stderr, "usage: %s (--write FILE | --against FILE) [--problems N]\n", argv[0]);
    return 2;
  }
  std::FILE* f = std::fopen(write_path ? write_path : against_path, write_path ? "wb" : "rb");
  if (!f) {
    std::fprintf(stderr, "compare_auto: cannot open %s\n", write_path ? write_path : against_path);
    return 1;
  }
  Rng rng(20261217);
  double solve_seconds = 0.0;
  long exceed = 0, status_changed = 0, ambiguous_changed = 0, lower = 0, rotation_changed = 0;
  struct Worst {
    double rel;
    double dR;
    long index;
    Problem problem;
    Outcome now, then;
  };
  std::vector<Worst> worst;
  for (long k = 0; k < num_problems; ++k) {
    const Problem p = random_problem(rng);
    const double start = cpu_seconds();
    const Outcome now = solve(p);
    solve_seconds += cpu_seconds() - start;
    if (write_path) {
      std::fwrite(&now, sizeof now, 1, f);
      continue;
    }
    Outcome then;
    if (std::fread(&then, sizeof then, 1, f) != 1) {
      std::fprintf(stderr, "compare_auto: %s has fewer than %ld problems\n", against_path,
                   num_problems);
      return 1;
    }
    status_changed += now.status != then.status;
    ambiguous_changed += now.ambiguous != then.ambiguous;
    double dR = 0.0;
    for (int j = 0; j < 9; ++j) dR = std::max(dR, std::abs(now.R[j] - then.R[j]));
    rotation_changed += dR > 1e-6;
    // Beyond J's rounding floor: with each residual of J moved by rounding of up to
    // eps = 1e-14 (distance + 1), J moves by up to (sqrt(J) + sqrt(n) eps)^2 - J.
    const double eps = 1e-14 * (p.depth + 1.0);
    const double floor =
        std::pow(std::sqrt(then.cost) + std::sqrt(p.scene.n()) * eps, 2) - then.cost;
    const double rel = (now.cost - then.cost - floor) / std::max(then.cost, 1e-300);
    lower += then.cost - now.cost - floor > 1e-9 * then.cost;
    if (rel > 1e-9 || dR > 1e-6 || now.status != then.status || now.ambiguous != then.ambiguous) {
      exceed += rel > 1e-9;
      worst.push_back({rel, dR, k, p, now, then});
      std::sort(worst.begin(), worst.end(),
                [](const Worst& a, const Worst& b) { return a.rel > b.rel; });
      if (worst.size() > 20) worst.pop_back();
    }
  }
  std::fclose(f);
  std::printf("problems: %ld, CPU time of the solves: %.3f s (%.2f us per solve)\n", num_problems,
              solve_seconds, 1e6 * solve_seconds / num_problems);
  if (write_path) return 0;
  std::printf("cost above the other build's by > 1e-9 relative: %ld\n", exceed);
  std::printf("cost below the other build's by > 1e-9 relative: %ld\n", lower);
  std::printf("rotation changed by > 1e-6 (largest entry): %ld\n", rotation_changed);
  std::printf("status changed: %ld, ambiguous changed: %ld\n", status_changed, ambiguous_changed);
  for (const Worst& w : worst)
    std::printf(
        "  #%ld rel %.3g dR %.2g (cost %.6g vs %.6g) status %d vs %d ambiguous %d vs %d: n %d %s%s "
        "depth %.4g "
        "f %.0f px noise %.3g px\n",
        w.index, w.rel, w.dR, w.now.cost, w.then.cost, w.now.status, w.then.status, w.now.ambiguous,
        w.then.ambiguous, w.problem.scene.n(), w.problem.planar ? "planar" : "general",
        w.problem.bearings.empty() ? "" : " bearings", w.problem.depth, w.problem.focal_px,
        w.problem.noise_px);
  return 0;
}
