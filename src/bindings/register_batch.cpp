// register_batch.cpp: napose._core.solve_batch() and estimate_batch(), many independent poses in
// one call, solved on a small pool of threads (std::thread) with the GIL released.
//
// The B problems arrive concatenated (napose.solve_batch() packs them): object points (N, 3) and
// image points (N, 2), with offsets (B + 1,) so that problem b is rows offsets[b] .. offsets[b+1];
// intrinsics (1, 3, 3) for all or (B, 3, 3), or none (normalized image points, solve_batch only);
// threads, 0 for the hardware concurrency. Each problem is validated and solved by napose::solve()
// (napose::estimate()), exactly as napose._core.solve() (estimate()) does, so the poses are
// bit-identical to solving one by one. Invalid input in a problem raises a ValueError naming the
// problem (the first one, by index); too few points or degenerate geometry is a status, as in
// solve(). Nothing is allocated per problem: the results are written straight into the output
// arrays, and each worker reuses one estimate workspace.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nanobind/stl/optional.h>
#include <nanobind/stl/string_view.h>
#include <Eigen/Core>

#include "arguments.hpp"
#include "bindings.hpp"
#include "napose/estimate.hpp"
#include "napose/solve.hpp"
#include "napose/validate.hpp"

namespace napose::bindings {

namespace {

using Offsets = nb::ndarray<const std::int64_t, nb::shape<-1>, nb::c_contig, nb::device::cpu>;
using IntrinsicsBatch =
    nb::ndarray<const double, nb::shape<-1, 3, 3>, nb::c_contig, nb::device::cpu>;

template <class T, int... Shape>
using OutArray = nb::ndarray<nb::numpy, T, nb::shape<Shape...>>;

// An owned array handed to Python (freed with its last reference), zero-initialized.
template <class T>
struct Owned {
  T* data;
  nb::capsule owner;
  explicit Owned(std::size_t count)
      : data(new T[std::max<std::size_t>(count, 1)]()),
        owner(data, [](void* p) noexcept { delete[] static_cast<T*>(p); }) {}
};

// Problems a worker claims at a time: small enough to balance the load, large enough that the
// shared counter is not contended.
constexpr std::int64_t kChunk = 64;

struct ProblemError {
  std::int64_t problem = -1;
  InputError error{};
};

// The concatenated problems: their number B, checked against the arrays, and each problem's
// camera normalization (one for all, or one per problem).
struct Batch {
  std::int64_t B = 0;
  const std::int64_t* offset = nullptr;
  std::vector<CameraNormalization> normalizations;
  int threads = 1;

  Correspondences problem(const ObjectPoints& object_points, const ImagePoints& image_points,
                          std::int64_t b) const {
    Correspondences c;
    c.object_points = object_points.data() + 3 * offset[b];
    c.image_points = image_points.data() + 2 * offset[b];
    c.n = static_cast<int>(offset[b + 1] - offset[b]);
    c.normalization = normalizations[normalizations.size() == 1 ? 0 : static_cast<std::size_t>(b)];
    return c;
  }
};

Batch make_batch(const ObjectPoints& object_points, const ImagePoints& image_points,
                 const Offsets& offsets, const std::optional<IntrinsicsBatch>& K,
                 nb::handle threads_arg) {
  Batch batch;
  if (offsets.shape(0) < 1) throw nb::value_error("offsets: must have at least one entry");
  const std::int64_t B = batch.B = static_cast<std::int64_t>(offsets.shape(0)) - 1;
  const std::int64_t* offset = batch.offset = offsets.data();
  const auto N = static_cast<std::int64_t>(object_points.shape(0));
  if (static_cast<std::int64_t>(image_points.shape(0)) != N)
    throw nb::value_error(("image_points: has " + std::to_string(image_points.shape(0)) +
                           " rows in all but object_points has " + std::to_string(N))
                              .c_str());
  if (offset[0] != 0 || offset[B] != N)
    throw nb::value_error("offsets: must start at 0 and end at the number of rows");
  for (std::int64_t b = 0; b < B; ++b)
    if (offset[b + 1] < offset[b] || offset[b + 1] - offset[b] > std::numeric_limits<int>::max())
      throw nb::value_error(
          ("offsets: problem " + std::to_string(b) + " has a negative or too large size").c_str());
  if (K && K->shape(0) != 1 && static_cast<std::int64_t>(K->shape(0)) != B)
    throw nb::value_error(("K: expected one intrinsic matrix or one per problem (" +
                           std::to_string(B) + "), got " + std::to_string(K->shape(0)))
                              .c_str());
  // threads: an integer >= 1, or None for the hardware concurrency.
  const int threads = threads_arg.is_none() ? 0 : integer(threads_arg, "threads");
  if (!threads_arg.is_none() && threads < 1)
    throw nb::value_error(
        ("threads: must be an integer >= 1 or None, got " + std::to_string(threads)).c_str());
  batch.threads =
      threads > 0 ? threads : static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));

  batch.normalizations.resize(K ? K->shape(0) : 1);
  for (std::size_t k = 0; k < batch.normalizations.size() && K; ++k) {
    const Eigen::Matrix3d intrinsics =
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(K->data() + 9 * k);
    if (const auto error = validate_intrinsics(intrinsics)) {
      throw nb::value_error(("K[" + std::to_string(k) + "]: " + error->problem).c_str());
    }
    batch.normalizations[k] = CameraNormalization::from_intrinsics(intrinsics);
  }
  return batch;
}

// The number of workers for B problems: one per chunk, at most `threads`.
int worker_count(const Batch& batch) {
  return static_cast<int>(
      std::clamp<std::int64_t>((batch.B + kChunk - 1) / kChunk, 1, batch.threads));
}

// solve_one(worker, b) for every problem b on worker_count() threads with the GIL released (the
// calling thread is worker 0); solve_one returns the problem's input error, if any. Then the
// error of the first problem that had one, as a ValueError "<argument>[b]: <problem> (row i)".
template <class SolveOne>
void for_each_problem(const Batch& batch, const SolveOne& solve_one) {
  const int workers = worker_count(batch);
  std::vector<ProblemError> errors(static_cast<std::size_t>(workers));
  {
    nb::gil_scoped_release release;
    std::atomic<std::int64_t> next{0};
    auto work = [&](int worker) {
      ProblemError& first = errors[static_cast<std::size_t>(worker)];
      for (;;) {
        const std::int64_t begin = next.fetch_add(kChunk, std::memory_order_relaxed);
        if (begin >= batch.B) return;
        const std::int64_t end = std::min(batch.B, begin + kChunk);
        for (std::int64_t b = begin; b < end; ++b) {
          const std::optional<InputError> error = solve_one(worker, b);
          if (error && (first.problem < 0 || b < first.problem)) first = {b, *error};
        }
      }
    };
    std::vector<std::thread> pool;
    pool.reserve(static_cast<std::size_t>(workers - 1));
    for (int w = 1; w < workers; ++w) pool.emplace_back(work, w);
    work(0);
    for (std::thread& thread : pool) thread.join();
  }
  const ProblemError* first = nullptr;
  for (const ProblemError& e : errors)
    if (e.problem >= 0 && (!first || e.problem < first->problem)) first = &e;
  if (first) {
    std::string message = std::string(first->error.argument) + "[" +
                          std::to_string(first->problem) + "]: " + first->error.problem;
    if (first->error.index >= 0) message += " (row " + std::to_string(first->error.index) + ")";
    throw nb::value_error(message.c_str());
  }
}

// The pose fields of B results, written in place by the workers.
struct PoseArrays {
  std::size_t count;
  Owned<double> R, t, cost;
  Owned<bool> success;
  Owned<std::uint8_t> status;
  Owned<std::int32_t> iterations;

  explicit PoseArrays(std::size_t B)
      : count(B), R(9 * B), t(3 * B), cost(B), success(B), status(B), iterations(B) {}

  void store(std::int64_t b, const PoseResult& r) const {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R.data + 9 * b) = r.R;
    Eigen::Map<Eigen::Vector3d>(t.data + 3 * b) = r.t;
    cost.data[b] = r.cost;
    success.data[b] = r.success();
    status.data[b] = static_cast<std::uint8_t>(r.status);
    iterations.data[b] = r.iterations;
  }

  // R, t, success, status, iterations, cost as numpy arrays.
  nb::tuple arrays() const {
    return nb::make_tuple(OutArray<double, -1, 3, 3>(R.data, {count, 3, 3}, R.owner),
                          OutArray<double, -1, 3>(t.data, {count, 3}, t.owner),
                          OutArray<bool, -1>(success.data, {count}, success.owner),
                          OutArray<std::uint8_t, -1>(status.data, {count}, status.owner),
                          OutArray<std::int32_t, -1>(iterations.data, {count}, iterations.owner),
                          OutArray<double, -1>(cost.data, {count}, cost.owner));
  }
};

nb::tuple solve_batch(const ObjectPoints& object_points, const ImagePoints& image_points,
                      const Offsets& offsets, const std::optional<IntrinsicsBatch>& K,
                      nb::handle method, nb::handle threads) {
  SolveOptions options;
  options.method = parse_method(name_argument(method, "method"));
  const Batch batch = make_batch(object_points, image_points, offsets, K, threads);
  const PoseArrays out(static_cast<std::size_t>(batch.B));
  for_each_problem(batch, [&](int, std::int64_t b) -> std::optional<InputError> {
    const Correspondences c = batch.problem(object_points, image_points, b);
    if (const auto error = validate(c)) return error;  // reported after the join: no pose needed
    out.store(b, napose::solve(c, options));
    return std::nullopt;
  });
  return out.arrays();
}

// napose.estimate() (pinhole, no weights, any final refinement) of every problem with the same
// options: the pose arrays, then num_inliers (B,), num_trials (B,) and the inlier masks
// concatenated as the rows (N,).
nb::tuple estimate_batch(const ObjectPoints& object_points, const ImagePoints& image_points,
                         const Offsets& offsets, const IntrinsicsBatch& K, nb::handle max_error_px,
                         nb::handle confidence, nb::handle min_trials, nb::handle max_trials,
                         nb::handle min_inliers, nb::handle seed, std::string_view final_refinement,
                         nb::handle threads) {
  const RobustOptions options = make_robust_options(
      max_error_px, false, confidence, min_trials, max_trials, min_inliers, seed, final_refinement);
  const Batch batch = make_batch(object_points, image_points, offsets, K, threads);
  const auto count = static_cast<std::size_t>(batch.B);
  const PoseArrays out(count);
  const Owned<std::int32_t> num_inliers(count), num_trials(count);
  const std::size_t rows = object_points.shape(0);
  const Owned<bool> mask(rows);
  std::vector<RobustWorkspace> workspaces(static_cast<std::size_t>(worker_count(batch)));
  for_each_problem(batch, [&](int worker, std::int64_t b) -> std::optional<InputError> {
    const Correspondences c = batch.problem(object_points, image_points, b);
    if (c.n < 3) return InputError{"object_points", "at least 3 points are needed", -1};
    if (const auto error = validate(c)) return error;
    const RobustResult r =
        napose::estimate(c, options, &workspaces[static_cast<std::size_t>(worker)],
                         reinterpret_cast<std::uint8_t*>(mask.data + batch.offset[b]));
    out.store(b, r.pose);
    num_inliers.data[b] = r.num_inliers;
    num_trials.data[b] = r.num_trials;
    return std::nullopt;
  });
  return nb::make_tuple(out.arrays(),
                        OutArray<std::int32_t, -1>(num_inliers.data, {count}, num_inliers.owner),
                        OutArray<std::int32_t, -1>(num_trials.data, {count}, num_trials.owner),
                        OutArray<const bool, -1>(mask.data, {rows}, mask.owner));
}

}  // namespace

void register_batch(nb::module_& m) {
  m.def("solve_batch", &solve_batch, nb::arg("object_points"), nb::arg("image_points"),
        nb::arg("offsets"), nb::arg("K").none(), nb::arg("method").none(),
        nb::arg("threads").none(),
        "Many poses from concatenated float64 arrays, on a pool of threads; see "
        "napose.solve_batch().");
  m.def("estimate_batch", &estimate_batch, nb::arg("object_points"), nb::arg("image_points"),
        nb::arg("offsets"), nb::arg("K"), nb::arg("max_error_px").none(),
        nb::arg("confidence").none(), nb::arg("min_trials").none(), nb::arg("max_trials").none(),
        nb::arg("min_inliers").none(), nb::arg("seed").none(), nb::arg("final_refinement"),
        nb::arg("threads").none(),
        "Many robust poses from concatenated float64 arrays, on a pool of threads; see "
        "napose.estimate_batch().");
}

}  // namespace napose::bindings
