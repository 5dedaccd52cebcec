// register_batch.cpp: napose._core.solve_batch(), many independent poses in one call, solved on a
// small pool of threads (std::thread) with the GIL released.
//
// The B problems arrive concatenated (napose.solve_batch() packs them): object points (N, 3) and
// image points (N, 2), with offsets (B + 1,) so that problem b is rows offsets[b] .. offsets[b+1];
// intrinsics (1, 3, 3) for all or (B, 3, 3), or none (normalized image points); threads, 0 for the
// hardware concurrency. Each problem is validated and solved by napose::solve(), exactly as
// napose._core.solve() does, so the poses are bit-identical to solving one by one. Invalid input in
// a problem raises a ValueError naming the problem (the first one, by index); too few points or
// degenerate geometry is a status, as in solve().
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <Eigen/Core>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string_view.h>

#include "bindings.hpp"
#include "napose/solve.hpp"
#include "napose/validate.hpp"

namespace napose::bindings {

namespace {

using Offsets = nb::ndarray<const std::int64_t, nb::shape<-1>, nb::c_contig, nb::device::cpu>;
using IntrinsicsBatch = nb::ndarray<const double, nb::shape<-1, 3, 3>, nb::c_contig, nb::device::cpu>;

template <class T, int... Shape>
using OutArray = nb::ndarray<nb::numpy, T, nb::shape<Shape...>>;

// An owned array handed to Python (freed with its last reference).
template <class T>
struct Owned {
  T* data;
  nb::capsule owner;
  explicit Owned(std::size_t count)
      : data(new T[std::max<std::size_t>(count, 1)]),
        owner(data, [](void* p) noexcept { delete[] static_cast<T*>(p); }) {}
};

// Problems a worker claims at a time: small enough to balance the load, large enough that the
// shared counter is not contended.
constexpr std::int64_t kChunk = 64;

struct ProblemError {
  std::int64_t problem = -1;
  InputError error{};
};

nb::tuple solve_batch(const ObjectPoints& object_points, const ImagePoints& image_points,
                      const Offsets& offsets, const std::optional<IntrinsicsBatch>& K,
                      std::string_view method, int threads) {
  SolveOptions options;
  options.method = parse_method(method);
  if (offsets.shape(0) < 1) throw nb::value_error("offsets: must have at least one entry");
  const std::int64_t B = static_cast<std::int64_t>(offsets.shape(0)) - 1;
  const std::int64_t* offset = offsets.data();
  const auto N = static_cast<std::int64_t>(object_points.shape(0));
  if (static_cast<std::int64_t>(image_points.shape(0)) != N)
    throw nb::value_error(("image_points: has " + std::to_string(image_points.shape(0)) +
                           " rows in all but object_points has " + std::to_string(N))
                              .c_str());
  if (offset[0] != 0 || offset[B] != N)
    throw nb::value_error("offsets: must start at 0 and end at the number of rows");
  for (std::int64_t b = 0; b < B; ++b)
    if (offset[b + 1] < offset[b] || offset[b + 1] - offset[b] > std::numeric_limits<int>::max())
      throw nb::value_error(("offsets: problem " + std::to_string(b) + " has a negative or too large size").c_str());
  if (K && K->shape(0) != 1 && static_cast<std::int64_t>(K->shape(0)) != B)
    throw nb::value_error(("K: expected one intrinsic matrix or one per problem (" + std::to_string(B) +
                           "), got " + std::to_string(K->shape(0)))
                              .c_str());
  if (threads < 0) throw nb::value_error(("threads: must be >= 0 (got " + std::to_string(threads) + ")").c_str());
  if (threads == 0) threads = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));

  std::vector<CameraNormalization> normalizations(K ? K->shape(0) : 1);
  for (std::size_t k = 0; k < normalizations.size() && K; ++k) {
    const Eigen::Matrix3d intrinsics = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(K->data() + 9 * k);
    if (const auto error = validate_intrinsics(intrinsics)) {
      throw nb::value_error(("K[" + std::to_string(k) + "]: " + error->problem).c_str());
    }
    normalizations[k] = CameraNormalization::from_intrinsics(intrinsics);
  }

  const auto count = static_cast<std::size_t>(B);
  Owned<double> R(9 * count), t(3 * count), cost(count);
  Owned<bool> success(count);
  Owned<std::uint8_t> status(count);
  Owned<std::int32_t> iterations(count);

  const int workers = static_cast<int>(std::clamp<std::int64_t>((B + kChunk - 1) / kChunk, 1, threads));
  std::vector<ProblemError> errors(static_cast<std::size_t>(workers));
  {
    nb::gil_scoped_release release;
    std::atomic<std::int64_t> next{0};
    auto work = [&](int worker) {
      ProblemError& first = errors[static_cast<std::size_t>(worker)];
      for (;;) {
        const std::int64_t begin = next.fetch_add(kChunk, std::memory_order_relaxed);
        if (begin >= B) return;
        const std::int64_t end = std::min(B, begin + kChunk);
        for (std::int64_t b = begin; b < end; ++b) {
          Correspondences c;
          c.object_points = object_points.data() + 3 * offset[b];
          c.image_points = image_points.data() + 2 * offset[b];
          c.n = static_cast<int>(offset[b + 1] - offset[b]);
          c.normalization = normalizations[normalizations.size() == 1 ? 0 : static_cast<std::size_t>(b)];
          if (const auto error = validate(c)) {  // reported after the join: no pose needed
            if (first.problem < 0 || b < first.problem) first = {b, *error};
            continue;
          }
          const PoseResult r = napose::solve(c, options);
          Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R.data + 9 * b) = r.R;
          Eigen::Map<Eigen::Vector3d>(t.data + 3 * b) = r.t;
          cost.data[b] = r.cost;
          success.data[b] = r.success();
          status.data[b] = static_cast<std::uint8_t>(r.status);
          iterations.data[b] = r.iterations;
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
    std::string message = std::string(first->error.argument) + "[" + std::to_string(first->problem) +
                          "]: " + first->error.problem;
    if (first->error.index >= 0) message += " (row " + std::to_string(first->error.index) + ")";
    throw nb::value_error(message.c_str());
  }
  return nb::make_tuple(OutArray<double, -1, 3, 3>(R.data, {count, 3, 3}, R.owner),
                        OutArray<double, -1, 3>(t.data, {count, 3}, t.owner),
                        OutArray<bool, -1>(success.data, {count}, success.owner),
                        OutArray<std::uint8_t, -1>(status.data, {count}, status.owner),
                        OutArray<std::int32_t, -1>(iterations.data, {count}, iterations.owner),
                        OutArray<double, -1>(cost.data, {count}, cost.owner));
}

}  // namespace

void register_batch(nb::module_& m) {
  m.def("solve_batch", &solve_batch, nb::arg("object_points"), nb::arg("image_points"),
        nb::arg("offsets"), nb::arg("K").none(), nb::arg("method"), nb::arg("threads"),
        "Many poses from concatenated float64 arrays, on a pool of threads; see napose.solve_batch().");
}

}  // namespace napose::bindings
