// fuzz_input.hpp: what the libFuzzer harnesses in this folder share: the decoding of libFuzzer's
// bytes into sizes, numbers and scenes, and the honesty checks of a returned pose.
//
// Decoding. Every value is read from the front of the input; an exhausted input reads as zeros, so
// every byte string is a valid input. A number (real()) is usually ordinary, often extreme (a
// power of ten from 1e-12 to 1e12 times an ordinary one, 0, -0, 1e300, 1e-300, the smallest
// subnormal, the largest double) and sometimes NaN, +-Inf or any 64-bit pattern. A scene is either
// raw numbers, or the images of points under a pose (every point in front, planar, nearly flat
// with noise, collinear, identical or duplicated points, some rows then replaced by arbitrary
// numbers), so that the solvers also reach their successful paths.
//
// Checks. A violated property prints what failed and calls std::abort(), which libFuzzer reports as
// a crash with the input that caused it. The properties are those of tests/python/test_fuzz.py:
// a pose claimed successful has a rotation (orthonormal to 1e-9, det +1), a finite translation,
// every point of positive weight in front of the camera, and the reprojection_rms that it really
// has on the data, recomputed here independently of the library's own evaluation; on a nearly flat
// scene, kAuto's success costs no more than the true pose (check_not_above_truth).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SVD>

#include "napose/correspondences.hpp"
#include "napose/pose.hpp"
#include "napose/so3.hpp"
#include "napose/status.hpp"

namespace napose::fuzz {

// Stops the fuzzer with the property that failed (libFuzzer saves the input as a crash).
#define NAPOSE_FUZZ_CHECK(condition)                                                          \
  do {                                                                                        \
    if (!(condition)) {                                                                       \
      std::fprintf(stderr, "%s:%d: property violated: %s\n", __FILE__, __LINE__, #condition); \
      std::abort();                                                                           \
    }                                                                                         \
  } while (false)

inline constexpr double kOrthonormalTol = 1e-9;
// Reported and recomputed reprojection_rms agree to this relative tolerance (or eps cond(K)), plus
// kRmsAtol times the size of the image coordinates.
inline constexpr double kRmsRtol = 1e-6;
inline constexpr double kRmsAtol = 1e-9;

class Input {
 public:
  Input(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}

  std::uint8_t byte() { return position_ < size_ ? data_[position_++] : 0; }
  bool flag() { return byte() & 1; }
  // An integer in [lo, hi] (hi - lo < 2^16).
  int integer(int lo, int hi) {
    const unsigned value = static_cast<unsigned>(byte()) << 8 | byte();
    return lo + static_cast<int>(value % static_cast<unsigned>(hi - lo + 1));
  }
  std::uint64_t word() {
    std::uint64_t w = 0;
    for (int i = 0; i < 8; ++i) w = w << 8 | byte();
    return w;
  }
  // An ordinary number of magnitude up to `width`, or an extreme or non-finite one (see the top).
  double real(double width = 1.0) {
    static constexpr double kSpecial[] = {std::numeric_limits<double>::quiet_NaN(),
                                          std::numeric_limits<double>::infinity(),
                                          -std::numeric_limits<double>::infinity(),
                                          0.0,
                                          -0.0,
                                          1e300,
                                          -1e300,
                                          1e-300,
                                          5e-324,
                                          std::numeric_limits<double>::max(),
                                          -std::numeric_limits<double>::max(),
                                          std::numeric_limits<double>::min(),
                                          1e12,
                                          -1e12,
                                          1e-12,
                                          1.0};
    const int kind = byte() % 16;
    if (kind < 8) return ordinary(width);
    if (kind < 11) return ordinary(width) * std::pow(10.0, integer(-12, 12));
    if (kind < 13) return kSpecial[byte() % (sizeof kSpecial / sizeof kSpecial[0])];
    if (kind == 13) {
      const std::uint64_t bits = word();
      double x;
      std::memcpy(&x, &bits, sizeof x);
      return x;
    }
    return static_cast<double>(static_cast<int>(byte()) - 128);  // small integers: exact ties
  }
  // A finite number > 0 spanning 1e-12 .. 1e12 (a scale, a focal length, a threshold).
  double positive() { return std::pow(10.0, integer(-12000, 12000) / 1000.0); }
  // An ordinary number in [-width, width) (an angle, a coordinate of a posed scene).
  double small(double width) { return ordinary(width); }

 private:
  double ordinary(double width) {
    const auto value = static_cast<std::int16_t>(static_cast<unsigned>(byte()) << 8 | byte());
    return width * value / 32768.0;
  }

  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t position_ = 0;
};

// Object points, their camera-frame points under the pose (R, t) (X_cam = R p + t; for a raw
// scene, unrelated numbers and the identity pose) and weights.
struct Scene {
  int n = 0;
  std::vector<double> object_points;  // n x 3
  std::vector<double> X_cam;          // n x 3
  std::vector<double> weights;        // n, empty for none
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  bool nearly_flat = false;  // see check_not_above_truth
};

inline Scene decode_scene(Input& in, int max_points = 24) {
  Scene s;
  s.n = in.integer(0, max_points);
  s.object_points.resize(3 * static_cast<std::size_t>(s.n));
  s.X_cam.resize(3 * static_cast<std::size_t>(s.n));
  const int kind = in.byte() % 6;
  if (kind == 0) {  // raw numbers
    for (double& x : s.object_points) x = in.real(10.0);
    for (double& x : s.X_cam) x = in.real(10.0);
  } else {
    // A pose, and points of the given layout around the origin, scaled by 1e-12 .. 1e12.
    const Eigen::Matrix3d R = s.R =
        rotation_from_vector(Eigen::Vector3d(in.small(4.0), in.small(4.0), in.small(4.0)));
    const double scale = in.positive();
    const double distance = std::pow(10.0, in.integer(-2000, 3000) / 1000.0);
    const Eigen::Vector3d t = s.t = scale * Eigen::Vector3d(in.small(1.0), in.small(1.0), distance);
    const Eigen::Vector3d direction(in.small(1.0), in.small(1.0), in.small(1.0));
    for (int i = 0; i < s.n; ++i) {
      Eigen::Map<Eigen::Vector3d> p(s.object_points.data() + 3 * i);
      switch (kind) {
        case 1: p << in.small(1.0), in.small(1.0), in.small(1.0); break;  // general
        case 2:  // nearly flat: thickness 1e-6 .. 1e-1 of the width (issue 13)
          p << in.small(1.0), in.small(1.0),
              std::pow(10.0, -1.0 - 5.0 * std::fabs(direction.x())) * in.small(1.0);
          break;
        case 3: p << in.small(1.0), in.small(1.0), 0.0; break;  // planar
        case 4: p = in.small(1.0) * direction; break;           // collinear
        default:                                                // duplicates
          if (i > 0 && in.flag()) {
            p = Eigen::Map<const Eigen::Vector3d>(s.object_points.data() +
                                                  3 * in.integer(0, i - 1));
          } else {
            p << in.small(1.0), in.small(1.0), in.small(1.0);
          }
      }
      p *= scale;
      Eigen::Map<Eigen::Vector3d> X(s.X_cam.data() + 3 * i);
      X = R * p + t;
      // Noise on the nearly flat object's images: up to 1e-3 (about 1 px at f = 1000).
      if (kind == 2)
        X.head<2>() +=
            1e-3 * std::fabs(direction.y()) * X.z() * Eigen::Vector2d(in.small(1.0), in.small(1.0));
    }
    s.nearly_flat = kind == 2;
    // Behind the camera: the mirror image through the centre, whose images are the same.
    if (in.byte() % 8 == 0)
      for (double& x : s.X_cam) x = -x;
  }
  if (in.flag()) {
    s.weights.resize(static_cast<std::size_t>(s.n));
    const int how = in.byte() % 4;
    for (double& w : s.weights) w = how == 0 ? 1.0 : how == 1 ? in.positive() : in.real(2.0);
  }
  return s;
}

// Solve options as the bindings take them: one of the first num_methods methods, the default or
// a decoded tol, max_iterations; false for options the bindings refuse (tol not a finite number
// > 0, max_iterations < 1).
inline bool decode_solve_options(Input& in, int num_methods, SolveOptions* options) {
  options->method = static_cast<Method>(in.byte() % num_methods);
  if (in.flag()) options->tol = in.real(1e-3);
  options->max_iterations = in.flag() ? 100 : in.integer(-2, 300);
  return (options->tol == SolveOptions{}.tol ||
          (std::isfinite(options->tol) && options->tol > 0.0)) &&
         options->max_iterations >= 1;
}

// Replaces a few entries of values (n rows of `width`) by arbitrary numbers (outliers, NaN, Inf).
inline void corrupt(Input& in, std::vector<double>* values) {
  const int count = values->empty() ? 0 : in.byte() % 4;
  for (int k = 0; k < count; ++k)
    (*values)[static_cast<std::size_t>(in.integer(0, static_cast<int>(values->size()) - 1))] =
        in.real(1e3);
}

inline const double* weights_of(const Scene& s) {
  return s.weights.empty() ? nullptr : s.weights.data();
}

inline bool valid_status(Status status) {
  return static_cast<unsigned>(status) <= static_cast<unsigned>(Status::kLocalMinimum);
}

inline void check_rotation(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  NAPOSE_FUZZ_CHECK(R.allFinite() && t.allFinite());
  NAPOSE_FUZZ_CHECK((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <
                    kOrthonormalTol);
  NAPOSE_FUZZ_CHECK(std::fabs(R.determinant() - 1.0) < kOrthonormalTol);
}

// The reported RMS is the recomputed one: conditioning is that of the map from normalized
// coordinates to pixels (cond(K)), through whose inverse napose solves; size the largest |image
// coordinate|.
inline void check_rms(double reported, double recomputed, double size, double conditioning = 1.0) {
  NAPOSE_FUZZ_CHECK(std::isfinite(reported) && reported >= 0.0);
  const double rtol = std::fmax(kRmsRtol, 1e-15 * conditioning);
  if (!(std::fabs(reported - recomputed) <= rtol * recomputed + kRmsAtol * std::fmax(1.0, size))) {
    std::fprintf(stderr, "reprojection_rms %.17g, recomputed %.17g\n", reported, recomputed);
    NAPOSE_FUZZ_CHECK(!"reprojection_rms differs from the recomputed one");
  }
}

inline double condition_number(const Eigen::Matrix3d& K) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(K);
  return svd.singularValues()(0) / svd.singularValues()(2);
}

// The largest |x| of n rows of `width` values (0 for none).
inline double max_abs(const double* values, int n, int width) {
  double m = 0.0;
  for (int i = 0; i < n * width; ++i) m = std::fmax(m, std::fabs(values[i]));
  return m;
}

// The fields that a PoseResult shares with every result: a status, counts in range.
inline void check_fields(const PoseResult& r) {
  NAPOSE_FUZZ_CHECK(valid_status(r.status));
  NAPOSE_FUZZ_CHECK(0 <= r.iterations && r.iterations <= r.total_iterations);
  NAPOSE_FUZZ_CHECK(0 <= r.num_alternatives && r.num_alternatives <= kMaxAlternatives);
  for (int k = 0; k < r.num_alternatives; ++k)
    check_rotation(r.alternatives[k].R, r.alternatives[k].t);
}

// The view (Correspondences or BearingCorrespondences) of a scene's object points with its image
// points or bearings (n rows each).
inline void set_second(Correspondences* c, const double* image_points) {
  c->image_points = image_points;
}
inline void set_second(BearingCorrespondences* c, const double* bearings) {
  c->bearings = bearings;
}

template <class View>
View view_of(const Scene& s, const std::vector<double>& second) {
  View c;
  c.object_points = s.object_points.data();
  set_second(&c, second.data());
  c.weights = weights_of(s);
  c.n = s.n;
  return c;
}

// sqrt(sum w_i e_i^2 / sum w_i) over the points of positive weight (and, with a mask, marked in
// it) at X_i = R p_i + t, where error(i, X_i) returns e_i^2 after checking the point's own
// properties (in front, in range).
template <class View, class Error>
double recomputed_rms(const View& c, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                      const Error& error, const std::uint8_t* mask = nullptr) {
  double sum_w = 0.0, sum_sq = 0.0;
  for (int i = 0; i < c.n; ++i) {
    if (c.w(i) == 0.0 || (mask && !mask[i])) continue;
    sum_sq += c.w(i) * error(i, Eigen::Vector3d(R * c.p(i) + t));
    sum_w += c.w(i);
  }
  return std::sqrt(sum_sq / sum_w);
}

// Pinhole: the squared pixel error through K of a point that must lie in front (z > 0).
inline auto pixel_error(const Correspondences& c, const Eigen::Matrix3d& K) {
  return [&c, K](int i, const Eigen::Vector3d& X) {
    NAPOSE_FUZZ_CHECK(X.z() > 0.0);
    const Eigen::Vector2d e =
        (K * (X / X.z())).head<2>() - Eigen::Map<const Eigen::Vector2d>(c.image_points + 2 * i);
    NAPOSE_FUZZ_CHECK(e.allFinite());
    return e.squaredNorm();
  };
}

// Bearings: the squared angle between b_i and X_i (or, with tangent, its squared tangent) of a
// point that must lie along its sight ray (b . X > 0).
inline auto bearing_error(const BearingCorrespondences& c, bool tangent = false) {
  return [&c, tangent](int i, const Eigen::Vector3d& X) {
    const Eigen::Vector3d b = c.b(i);
    NAPOSE_FUZZ_CHECK(b.dot(X) > 0.0);
    const double e =
        tangent ? b.cross(X).norm() / b.dot(X) : std::atan2(b.cross(X).norm(), b.dot(X));
    return e * e;
  };
}

// A successful pose: a rotation, a finite cost, and the RMS it reports (pixels through K, identity:
// normalized coordinates; bearings: radians), every point of positive weight in front.
inline void check_pose(const Correspondences& c, const Eigen::Matrix3d& K, const PoseResult& r) {
  check_fields(r);
  if (!r.success()) return;
  check_rotation(r.R, r.t);
  NAPOSE_FUZZ_CHECK(std::isfinite(r.cost) && r.cost >= 0.0);
  check_rms(r.reprojection_rms, recomputed_rms(c, r.R, r.t, pixel_error(c, K)),
            max_abs(c.image_points, c.n, 2), condition_number(K));
}

inline void check_pose(const BearingCorrespondences& c, const PoseResult& r) {
  check_fields(r);
  if (!r.success()) return;
  check_rotation(r.R, r.t);
  NAPOSE_FUZZ_CHECK(std::isfinite(r.cost) && r.cost >= 0.0);
  check_rms(r.reprojection_rms, recomputed_rms(c, r.R, r.t, bearing_error(c)), 1.0);
}

// J of cost.hpp at X = R p_i + t, recomputed: pinhole |P2 X - z d_i|^2, bearings |b_i x X|^2.
inline double squared_residual(const Correspondences& c, int i, const Eigen::Vector3d& X) {
  return (X.head<2>() - X.z() * c.d(i)).squaredNorm();
}
inline double squared_residual(const BearingCorrespondences& c, int i, const Eigen::Vector3d& X) {
  return c.b(i).cross(X).squaredNorm();
}
inline bool in_front(const Correspondences&, int, const Eigen::Vector3d& X) { return X.z() > 0.0; }
inline bool in_front(const BearingCorrespondences& c, int i, const Eigen::Vector3d& X) {
  return c.b(i).dot(X) > 0.0;
}

// A nearly flat scene, as decoded (not corrupted; `clean`), whose true pose has every point of
// positive weight in front: a success of kAuto costs no more than the true pose (whose J bounds
// the least J in front, docs/math.md#sec-7-2) times the ambiguity statistic's ratio (pose.hpp),
// plus rounding (1e-9 sum w |X|^2).
template <class View>
void check_not_above_truth(const View& c, const Scene& s, bool clean, Method method,
                           const PoseResult& r) {
  if (!s.nearly_flat || !clean || method != Method::kAuto || !r.success()) return;
  double truth = 0.0, size = 0.0;
  int n = 0;
  for (int i = 0; i < c.n; ++i) {
    if (c.w(i) == 0.0) continue;
    const Eigen::Vector3d X = s.R * c.p(i) + s.t;
    if (!in_front(c, i, X)) return;
    truth += c.w(i) * squared_residual(c, i, X);
    size += c.w(i) * X.squaredNorm();
    ++n;
  }
  if (!(r.cost <= ambiguous_cost_ratio(n) * truth + 1e-9 * size)) {
    std::fprintf(stderr, "cost %.17g, the true pose's %.17g\n", r.cost, truth);
    NAPOSE_FUZZ_CHECK(!"a success costs more than the true pose");
  }
}

// Bit-identical results of two calls on the same input (no state, no uninitialized memory read).
template <class T>
bool same_bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

inline bool same_pose(const PoseResult& a, const PoseResult& b) {
  return same_bits(a.R, b.R) && same_bits(a.t, b.t) && same_bits(a.cost, b.cost) &&
         same_bits(a.reprojection_rms, b.reprojection_rms) && a.status == b.status &&
         a.iterations == b.iterations && a.total_iterations == b.total_iterations &&
         a.num_alternatives == b.num_alternatives && a.ambiguous == b.ambiguous;
}

}  // namespace napose::fuzz
