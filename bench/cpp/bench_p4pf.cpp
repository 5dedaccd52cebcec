// bench_p4pf: times the P4Pf minimal solver (solvers/p4pf.hpp) per call, in C++.
//
// On the noise-free samples of the tests (tests/cpp/scene.hpp, random_focal_sample: f
// log-uniform in 200-5000 px, four points in a cube 4 to 10 units away), the median over repeated
// passes of the CPU time of the thread per call (POSIX CLOCK_THREAD_CPUTIME_ID: time descheduled
// on a shared machine is not counted), with the error of the best solution (the larger of the
// relative focal error and the rotation angle): its median, 99th percentile and worst, and how
// many samples are above 1e-9; and the mean number of solutions. A benchmark, not a test: nothing
// here passes or fails.
//
// Usage: bench_p4pf [--samples N] [--passes P]   (defaults 1000 and 15)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>

#include "napose/solvers/p4pf.hpp"
#include "scene.hpp"

namespace {

double thread_cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e9 * static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec);
}

}  // namespace

int main(int argc, char** argv) {
  int samples = 1000, passes = 15;
  for (int a = 1; a + 1 < argc; a += 2) {
    if (std::strcmp(argv[a], "--samples") == 0) samples = std::atoi(argv[a + 1]);
    if (std::strcmp(argv[a], "--passes") == 0) passes = std::atoi(argv[a + 1]);
  }
  if (samples < 1 || passes < 1) {
    std::fprintf(stderr, "usage: bench_p4pf [--samples N] [--passes P]\n");
    return 2;
  }
  napose_test::Rng rng(2017);
  std::vector<napose_test::FocalSample> data;
  for (int k = 0; k < samples; ++k) data.push_back(napose_test::random_focal_sample(rng));

  std::vector<double> errors;
  long total_solutions = 0;
  for (const auto& s : data) {
    const napose::P4PfSolutions sol = napose::p4pf(s.X, s.x);
    total_solutions += sol.num_solutions;
    double best = INFINITY;
    for (int k = 0; k < sol.num_solutions; ++k)
      best = std::min(best, std::max(std::fabs(sol.focal[k] / s.focal - 1.0),
                                     napose_test::rotation_error(sol.R[k], s.R)));
    errors.push_back(best);
  }
  std::sort(errors.begin(), errors.end());
  const long above = errors.end() - std::upper_bound(errors.begin(), errors.end(), 1e-9);

  std::vector<double> per_call_ns;
  double checksum = 0.0;
  for (int p = 0; p < passes; ++p) {
    const double start = thread_cpu_ns();
    for (const auto& s : data) {
      const napose::P4PfSolutions sol = napose::p4pf(s.X, s.x);
      checksum += sol.num_solutions > 0 ? sol.focal[0] : 0.0;
    }
    per_call_ns.push_back((thread_cpu_ns() - start) / samples);
  }
  std::sort(per_call_ns.begin(), per_call_ns.end());
  std::printf("p4pf: %d samples x %d passes: median %.2f us per call (fastest pass %.2f us)\n",
              samples, passes, 1e-3 * per_call_ns[per_call_ns.size() / 2],
              1e-3 * per_call_ns.front());
  std::printf(
      "      error of the best solution: median %.2g, 99th percentile %.2g, worst %.2g; "
      "%ld of %d above 1e-9\n",
      errors[errors.size() / 2], errors[errors.size() * 99 / 100], errors.back(), above, samples);
  std::printf("      mean solutions %.2f (checksum %.6g)\n",
              static_cast<double>(total_solutions) / samples, checksum);
  return 0;
}
