// napose/camera.hpp: camera models that map camera-frame points to pixels and back: pinhole K
// (fx, fy, cx, cy, skew), OpenCV's radial-tangential distortion (4, 5 or 8 coefficients
// k1 k2 p1 p2 [k3 [k4 k5 k6]], the rational model when k4..k6 are given) and OpenCV's fisheye
// (equidistant, k1..k4) model.
//
// Frames and units: X_cam is a point (or any non-zero direction) in the camera frame, the camera
// looking along +z; pixels are (u, v). K = [fx skew cx; 0 fy cy; 0 0 1] maps the distorted
// normalized point (xd, yd) to the pixel: u = fx xd + skew yd + cx, v = fy yd + cy.
//   radtan:  x = X/Z, y = Y/Z, r2 = x^2 + y^2,
//            g = (1 + k1 r2 + k2 r2^2 + k3 r2^3) / (1 + k4 r2 + k5 r2^2 + k6 r2^3),
//            xd = x g + 2 p1 x y + p2 (r2 + 2 x^2),  yd = y g + p1 (r2 + 2 y^2) + 2 p2 x y.
//   fisheye: r = |(X, Y)|, theta = atan2(r, Z) (so that points with Z <= 0 project too),
//            theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
//            (xd, yd) = theta_d (X, Y) / r.
// With skew = 0 these are exactly cv2.projectPoints and cv2.fisheye.projectPoints (whose alpha is
// skew / fx).
//
// Valid range. A model is used only where it is one-to-one, so that unproject() inverts project():
//   pinhole: Z > 0.
//   radtan:  Z > 0 and r2 < max_r2: the largest disc around the axis on which the distortion's
//            Jacobian d(xd, yd) / d(x, y) (symmetric) stays positive definite. It ends where r g(r)
//            stops increasing, where the rational denominator vanishes, or where the tangential
//            terms fold the plane, whichever comes first (+inf when none does). On the disc the
//            distortion is the gradient of a strictly convex function, hence one-to-one.
//   fisheye: theta < max_theta (the first theta where d theta_d / d theta reaches 0, at most pi).
// max_r2, max_theta and max_theta_d are computed once by make_camera() from the coefficients.
//
// Everything here is a value computation: no exceptions, no heap allocation.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>

#include <Eigen/Core>

#include "napose/detail/polynomial.hpp"
#include "napose/types.hpp"
#include "napose/validate.hpp"

namespace napose {

struct Camera {
  enum class Model : std::uint8_t { kPinhole, kRadialTangential, kFisheye };

  double fx = 1.0;
  double fy = 1.0;
  double cx = 0.0;
  double cy = 0.0;
  double skew = 0.0;
  Model model = Model::kPinhole;
  // OpenCV's order: radtan k1 k2 p1 p2 k3 k4 k5 k6; fisheye k1 k2 k3 k4. Unused entries are 0.
  std::array<double, 8> k{};
  int num_coefficients = 0;  // as given: 0 (pinhole), 4, 5 or 8 (radtan), 4 (fisheye)

  // The valid range (see above), derived from k by make_camera(); not to be set by hand.
  double max_r2 = std::numeric_limits<double>::infinity();
  double max_theta = kPi;
  double max_theta_d = kPi;

  Eigen::Matrix3d K() const {
    Eigen::Matrix3d K;
    K << fx, skew, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
    return K;
  }
  // Normalized errors -> pixel errors: the top-left 2x2 block of K.
  Eigen::Matrix2d K2() const {
    Eigen::Matrix2d K2;
    K2 << fx, skew, 0.0, fy;
    return K2;
  }
};

constexpr const char* to_string(Camera::Model model) {
  switch (model) {
    case Camera::Model::kPinhole: return "pinhole";
    case Camera::Model::kRadialTangential: return "radtan";
    case Camera::Model::kFisheye: return "fisheye";
  }
  return "unknown";
}

// Every camera model, in order (from_string(), names.hpp).
inline constexpr Camera::Model kCameraModels[] = {
    Camera::Model::kPinhole, Camera::Model::kRadialTangential, Camera::Model::kFisheye};

enum class UnprojectStatus : std::uint8_t {
  kOk = 0,
  // Newton's method hit its iteration cap, or stalled, before the residual met the tolerance.
  kNotConverged,
  // The pixel has no preimage in the model's valid range: beyond the fisheye's largest theta_d,
  // or where the radial-tangential distortion folds (its Jacobian is singular), or not finite.
  kOutOfRange,
  // The pixel lies within rounding of the largest double: the pixel of its bearing overflows.
  kOverflow,
};

constexpr const char* to_string(UnprojectStatus status) {
  switch (status) {
    case UnprojectStatus::kOk: return "ok";
    case UnprojectStatus::kNotConverged: return "not_converged";
    case UnprojectStatus::kOutOfRange: return "out_of_range";
    case UnprojectStatus::kOverflow: return "overflow";
  }
  return "unknown";
}

struct UnprojectOptions {
  double tol_px = 1e-10;    // converged when |project(bearing) - pixel| <= tol_px (see unproject())
  int max_iterations = 50;  // Newton steps (radtan: 2D steps after the radial start)

  // The errors name "tol_px" or "max_iterations".
  std::optional<InputError> check() const {
    if (!(std::isfinite(tol_px) && tol_px > 0.0))
      return InputError{"tol_px", "must be a finite number > 0", -1};
    if (max_iterations < 1) return InputError{"max_iterations", "must be >= 1", -1};
    return std::nullopt;
  }
};

namespace detail {

// The radial factor g(r2) of the radial-tangential model and d g / d r2.
inline double radial_factor(const Camera& c, double r2, double* derivative) {
  const std::array<double, 8>& k = c.k;
  const double numerator = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
  const double denominator = 1.0 + r2 * (k[5] + r2 * (k[6] + r2 * k[7]));
  const double g = numerator / denominator;
  if (derivative) {
    const double d_numerator = k[0] + r2 * (2.0 * k[1] + 3.0 * r2 * k[4]);
    const double d_denominator = k[5] + r2 * (2.0 * k[6] + 3.0 * r2 * k[7]);
    *derivative = (d_numerator - g * d_denominator) / denominator;
  }
  return g;
}

// The undistorted radius r of the radial part alone, r g(r^2) = rho, by Newton's method safeguarded
// by bisection: r g increases on [0, sqrt(max_r2)), and without bound when max_r2 is infinite. The
// start of the 2D Newton iteration (which adds the tangential terms); when rho lies beyond the
// range, a radius just inside it.
inline double radial_inverse(const Camera& c, double rho) {
  const auto f = [&](double r) { return r * radial_factor(c, r * r, nullptr) - rho; };
  double lo = 0.0, hi;
  if (std::isfinite(c.max_r2)) {
    hi = std::sqrt(c.max_r2);
    if (!(f(hi) > 0.0)) return 0.999 * hi;
  } else {
    hi = std::fmax(rho, 1.0);
    for (int i = 0; i < 1000 && !(f(hi) > 0.0); ++i) hi *= 2.0;
  }
  double r = std::fmin(rho, 0.5 * hi);
  for (int iteration = 0; iteration < 200; ++iteration) {
    double dg;
    const double g = radial_factor(c, r * r, &dg);
    const double value = r * g - rho;
    if (value == 0.0) break;
    if (value < 0.0) {
      lo = r;
    } else {
      hi = r;
    }
    double next = r - value / (g + 2.0 * r * r * dg);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (next == r) break;
    r = next;
  }
  return r;
}

// Radial-tangential distortion of the normalized point x (x = X/Z, y = Y/Z) and, if asked, its
// Jacobian d(xd, yd) / d(x, y).
inline Eigen::Vector2d radtan_distort(const Camera& c, const Eigen::Vector2d& point,
                                      Eigen::Matrix2d* jacobian) {
  const std::array<double, 8>& k = c.k;
  const double x = point(0), y = point(1);
  const double r2 = x * x + y * y;
  double dg = 0.0;  // d g / d r2
  const double g = radial_factor(c, r2, jacobian ? &dg : nullptr);
  const double p1 = k[2], p2 = k[3];
  const double xy = x * y;
  const Eigen::Vector2d distorted(x * g + 2.0 * p1 * xy + p2 * (r2 + 2.0 * x * x),
                                  y * g + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * xy);
  if (jacobian) {
    const double off_diagonal = 2.0 * xy * dg + 2.0 * p1 * x + 2.0 * p2 * y;
    *jacobian << g + 2.0 * x * x * dg + 2.0 * p1 * y + 6.0 * p2 * x, off_diagonal, off_diagonal,
        g + 2.0 * y * y * dg + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return distorted;
}

inline double determinant(const Eigen::Matrix2d& A) {
  return A(0, 0) * A(1, 1) - A(0, 1) * A(1, 0);
}

// The smallest determinant of the radial-tangential Jacobian over the circle r2 = x^2 + y^2.
// With a = 2 r2 g'(r2), B = 8 g + 2 a and t = p1 y + p2 x, which ranges over [-P r, P r] on the
// circle (P^2 = p1^2 + p2^2), the determinant is g (g + a) + B t + 16 t^2 - 4 P^2 r2: a convex
// quadratic in t, minimized at t = -B / 32 or at an end of the range.
inline double min_jacobian_determinant(const Camera& c, double r2) {
  double dg;
  const double g = radial_factor(c, r2, &dg);
  const double a = 2.0 * r2 * dg;
  const double B = 8.0 * g + 2.0 * a;
  const double P2 = c.k[2] * c.k[2] + c.k[3] * c.k[3];
  const double t_max = std::sqrt(P2 * r2);
  const double t = std::fabs(B) / 32.0 <= t_max ? -B / 32.0 : (B > 0.0 ? -t_max : t_max);
  return g * (g + a) + B * t + 16.0 * t * t - 4.0 * P2 * r2;
}

// Whether the normalized point lies in the radial-tangential model's valid range (the disc).
inline bool radtan_in_range(const Camera& c, const Eigen::Vector2d& point) {
  return point.squaredNorm() < c.max_r2;
}

// theta_d / theta = 1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8 as a function of
// t2 = theta^2, and its derivative with respect to t2.
inline double fisheye_factor(const Camera& c, double t2, double* derivative) {
  const std::array<double, 8>& k = c.k;
  if (derivative) *derivative = k[0] + t2 * (2.0 * k[1] + t2 * (3.0 * k[2] + t2 * 4.0 * k[3]));
  return 1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3])));
}

inline double fisheye_theta_d(const Camera& c, double theta) {
  return theta * fisheye_factor(c, theta * theta, nullptr);
}

// d theta_d / d theta.
inline double fisheye_slope(const Camera& c, double theta) {
  double d_factor;
  const double t2 = theta * theta;
  return fisheye_factor(c, t2, &d_factor) + 2.0 * t2 * d_factor;
}

// Fisheye distortion of the camera-frame point X ((xd, yd) = S (X, Y), S = theta_d / r) and, if
// asked, its Jacobian d(xd, yd) / dX. Written with a = theta / r, which is smooth on the optical
// axis (a series there), so that the Jacobian has no 1/r.
inline Eigen::Vector2d fisheye_distort(const Camera& c, const Eigen::Vector3d& X,
                                       Eigen::Matrix<double, 2, 3>* jacobian) {
  const double x = X(0), y = X(1), z = X(2);
  const double r2 = x * x + y * y;
  const double rho = r2 + z * z;
  double a;
  Eigen::Vector3d grad_a;
  if (z > 0.0 && r2 < 1e-6 * z * z) {
    // atan(t) / t = h(w) with w = t^2 = r2 / z^2 <= 1e-6: the series is exact to double precision.
    const double w = r2 / (z * z);
    const double h = 1.0 + w * (-1.0 / 3.0 + w * (1.0 / 5.0 - w / 7.0));
    const double dh = -1.0 / 3.0 + w * (2.0 / 5.0 - w * 3.0 / 7.0);
    a = h / z;
    const double z3 = z * z * z;
    grad_a << 2.0 * dh * x / z3, 2.0 * dh * y / z3, -h / (z * z) - 2.0 * dh * r2 / (z3 * z);
  } else {
    const double r = std::sqrt(r2);
    a = std::atan2(r, z) / r;
    const double da = (z / rho - a) / r2;  // (d a / d r) / r
    grad_a << da * x, da * y, -1.0 / rho;
  }
  const double theta = a * std::sqrt(r2);
  const double t2 = theta * theta;
  double d_factor;
  const double factor = fisheye_factor(c, t2, &d_factor);
  const double S = a * factor;
  if (jacobian) {
    // grad(theta^2) = 2 a (z x, z y, -r2) / rho; grad S = P grad a + a P' grad(theta^2).
    const Eigen::Vector3d grad_t2 = (2.0 * a / rho) * Eigen::Vector3d(z * x, z * y, -r2);
    const Eigen::Vector3d grad_S = factor * grad_a + a * d_factor * grad_t2;
    jacobian->row(0) = x * grad_S.transpose();
    jacobian->row(1) = y * grad_S.transpose();
    (*jacobian)(0, 0) += S;
    (*jacobian)(1, 1) += S;
  }
  return Eigen::Vector2d(S * x, S * y);
}

// X scaled by 2^-e, the power of two that brings its largest |component| into [1, 2): exact, and
// the same direction, so that the models' squares and ratios neither overflow nor underflow for
// any finite non-zero X (a unit bearing is left as it is). Precondition: X finite and not zero.
inline Eigen::Vector3d unit_scaled(const Eigen::Vector3d& X, int* e) {
  *e = std::ilogb(X.cwiseAbs().maxCoeff());
  return Eigen::Vector3d(std::ldexp(X(0), -*e), std::ldexp(X(1), -*e), std::ldexp(X(2), -*e));
}

// The arguments of make_camera(), checked: finite intrinsics, fx, fy > 0, a coefficient count the
// model takes, finite coefficients.
inline std::optional<InputError> check_camera_arguments(Camera::Model model, double fx, double fy,
                                                        double cx, double cy, double skew,
                                                        const double* coefficients,
                                                        int num_coefficients) {
  if (!std::isfinite(fx)) return InputError{"fx", "contains NaN or Inf", -1};
  if (!std::isfinite(fy)) return InputError{"fy", "contains NaN or Inf", -1};
  if (!std::isfinite(cx)) return InputError{"cx", "contains NaN or Inf", -1};
  if (!std::isfinite(cy)) return InputError{"cy", "contains NaN or Inf", -1};
  if (!std::isfinite(skew)) return InputError{"skew", "contains NaN or Inf", -1};
  if (!(fx > 0.0)) return InputError{"fx", "must be > 0", -1};
  if (!(fy > 0.0)) return InputError{"fy", "must be > 0", -1};
  switch (model) {
    case Camera::Model::kPinhole:
      if (num_coefficients != 0)
        return InputError{"dist",
                          "the pinhole model takes no distortion coefficients (use model "
                          "'radtan' or 'fisheye')",
                          -1};
      break;
    case Camera::Model::kRadialTangential:
      if (num_coefficients != 4 && num_coefficients != 5 && num_coefficients != 8)
        return InputError{"dist",
                          "the radtan model takes 4, 5 or 8 coefficients (k1 k2 p1 p2 [k3 [k4 "
                          "k5 k6]])",
                          -1};
      break;
    case Camera::Model::kFisheye:
      if (num_coefficients != 4)
        return InputError{"dist", "the fisheye model takes 4 coefficients (k1 k2 k3 k4)", -1};
      break;
  }
  for (int i = 0; i < num_coefficients; ++i)
    if (!std::isfinite(coefficients[i])) return InputError{"dist", "contains NaN or Inf", i};
  return std::nullopt;
}

// The radtan model's radial limit: d(r g) / dr = (N D + 2 s (N' D - N D')) / D^2 with s = r^2,
// N = 1 + k1 s + k2 s^2 + k3 s^3, D = 1 + k4 s + k5 s^2 + k6 s^3; the first positive root of its
// numerator q or of D.
inline double radtan_radial_max_r2(const std::array<double, 8>& k) {
  const double N[4] = {1.0, k[0], k[1], k[4]};
  const double D[4] = {1.0, k[5], k[6], k[7]};
  const double dN[3] = {k[0], 2.0 * k[1], 3.0 * k[4]};
  const double dD[3] = {k[5], 2.0 * k[6], 3.0 * k[7]};
  double q[7] = {};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) q[i + j] += N[i] * D[j];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) q[i + j + 1] += 2.0 * (dN[i] * D[j] - N[j] * dD[i]);
  const double inf = std::numeric_limits<double>::infinity();
  return std::fmin(first_positive_root(q, 6, inf), first_positive_root(D, 3, inf));
}

// The tangential terms can fold the plane earlier than c.max_r2: the first radius where the
// smallest Jacobian determinant over its circle reaches 0, found on a grid of angles from the axis
// (steps of 0.02 degrees) and refined by bisection; c.max_r2 when it does not fold before.
inline double radtan_tangential_max_r2(const Camera& c) {
  constexpr int kSteps = 4096;
  const double step = 0.5 * kPi / kSteps;
  double previous = 0.0;
  for (int i = 1; i < kSteps; ++i) {
    const double angle = i * step;
    const double r2 = std::tan(angle) * std::tan(angle);
    if (!(r2 < c.max_r2)) break;
    if (min_jacobian_determinant(c, r2) > 0.0) {
      previous = angle;
      continue;
    }
    double lo = previous, hi = angle;
    for (int j = 0; j < 200; ++j) {
      const double mid = 0.5 * (lo + hi);
      if (!(mid > lo && mid < hi)) break;
      if (min_jacobian_determinant(c, std::tan(mid) * std::tan(mid)) > 0.0) {
        lo = mid;
      } else {
        hi = mid;
      }
    }
    return std::tan(lo) * std::tan(lo);
  }
  return c.max_r2;
}

// The fisheye model's limit: d theta_d / d theta = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 + 9 k4 s^4
// with s = theta^2 reaches 0 (or theta = pi).
inline void set_fisheye_range(Camera* c) {
  const std::array<double, 8>& k = c->k;
  const double slope[5] = {1.0, 3.0 * k[0], 5.0 * k[1], 7.0 * k[2], 9.0 * k[3]};
  const double s = first_positive_root(slope, 4, kPi * kPi);
  c->max_theta = std::fmin(kPi, std::sqrt(s));
  c->max_theta_d = fisheye_theta_d(*c, c->max_theta);
}

}  // namespace detail

// Builds a camera, checking its parameters: fx, fy > 0, every value finite, and as many
// coefficients as the model takes (pinhole: none; radtan: 4, 5 or 8; fisheye: 4), leaving the model
// a valid range that is not empty. On success the
// camera is written (with its valid range) and nullopt returned; otherwise the error names the
// argument ("fx", "fy", "cx", "cy", "skew" or "dist") and *camera is left alone.
inline std::optional<InputError> make_camera(Camera::Model model, double fx, double fy, double cx,
                                             double cy, double skew, const double* coefficients,
                                             int num_coefficients, Camera* camera) {
  if (auto error = detail::check_camera_arguments(model, fx, fy, cx, cy, skew, coefficients,
                                                  num_coefficients))
    return error;
  Camera c;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  c.skew = skew;
  c.model = model;
  c.num_coefficients = num_coefficients;
  for (int i = 0; i < num_coefficients; ++i) c.k[i] = coefficients[i];
  if (model == Camera::Model::kRadialTangential) {
    c.max_r2 = detail::radtan_radial_max_r2(c.k);
    if (c.k[2] != 0.0 || c.k[3] != 0.0) c.max_r2 = detail::radtan_tangential_max_r2(c);
  } else if (model == Camera::Model::kFisheye) {
    detail::set_fisheye_range(&c);
  }
  // Coefficients so extreme (|p1|, |p2| of 1e300) that the model folds at the axis itself.
  if (!(c.max_r2 > 0.0 && c.max_theta > 0.0))
    return InputError{"dist",
                      "the coefficients leave the model no valid range (it folds at the optical "
                      "axis)",
                      -1};
  *camera = c;
  return std::nullopt;
}

// The same from an intrinsic matrix K (checked by validate_intrinsics(), errors name "K").
inline std::optional<InputError> make_camera(Camera::Model model, const Eigen::Matrix3d& K,
                                             const double* coefficients, int num_coefficients,
                                             Camera* camera) {
  if (const auto error = validate_intrinsics(K)) return error;
  return make_camera(model, K(0, 0), K(1, 1), K(0, 2), K(1, 2), K(0, 1), coefficients,
                     num_coefficients, camera);
}

// The valid range as the largest angle (radians) between the optical axis and a point: pi/2
// (pinhole), atan(sqrt(max_r2)) (radtan), max_theta (fisheye).
inline double max_angle(const Camera& c) {
  switch (c.model) {
    case Camera::Model::kPinhole: return kPi / 2.0;
    case Camera::Model::kRadialTangential: return std::atan(std::sqrt(c.max_r2));
    case Camera::Model::kFisheye: return c.max_theta;
  }
  return 0.0;
}

// Whether X_cam lies in the model's valid range (see the top of this file); false for a non-finite
// or zero X_cam. Precondition: c built by make_camera().
inline bool in_valid_range(const Camera& c, const Eigen::Vector3d& X) {
  if (!X.allFinite() || X.isZero(0.0)) return false;
  int e;
  const Eigen::Vector3d X_cam = detail::unit_scaled(X, &e);
  switch (c.model) {
    case Camera::Model::kPinhole: return X_cam(2) > 0.0;
    case Camera::Model::kRadialTangential:
      return X_cam(2) > 0.0 && detail::radtan_in_range(c, X_cam.head<2>() / X_cam(2));
    case Camera::Model::kFisheye: return std::atan2(X_cam.head<2>().norm(), X_cam(2)) < c.max_theta;
  }
  return false;
}

// The pixel (u, v) of the camera-frame point X_cam (any length unit: the pixel depends on its
// direction only) and d pixel / d X_cam (2x3, pixels per unit of X_cam), by the equations at the
// top of this file. X_cam is first scaled by a power of two (unit_scaled(): exact), so that points
// of any finite magnitude project (1e-310 or 1e300 as well as 1), and the Jacobian scaled back.
// Preconditions: c built by make_camera(); X_cam in the valid range (in_valid_range(); elsewhere
// the value is meaningless). No checks, no exceptions.
inline Eigen::Vector2d project_with_jacobian(const Camera& c, const Eigen::Vector3d& X,
                                             Eigen::Matrix<double, 2, 3>* jacobian) {
  int e;
  const Eigen::Vector3d X_cam = detail::unit_scaled(X, &e);
  Eigen::Vector2d distorted;
  Eigen::Matrix<double, 2, 3> d_distorted;
  if (c.model == Camera::Model::kFisheye) {
    distorted = detail::fisheye_distort(c, X_cam, jacobian ? &d_distorted : nullptr);
  } else {
    const double inv_z = 1.0 / X_cam(2);
    const Eigen::Vector2d normalized = X_cam.head<2>() * inv_z;
    Eigen::Matrix<double, 2, 3> d_normalized;
    if (jacobian)
      d_normalized << inv_z, 0.0, -normalized(0) * inv_z, 0.0, inv_z, -normalized(1) * inv_z;
    if (c.model == Camera::Model::kRadialTangential) {
      Eigen::Matrix2d d_radtan;
      distorted = detail::radtan_distort(c, normalized, jacobian ? &d_radtan : nullptr);
      if (jacobian) d_distorted = d_radtan * d_normalized;
    } else {
      distorted = normalized;
      if (jacobian) d_distorted = d_normalized;
    }
  }
  if (jacobian)
    *jacobian = (c.K2() * d_distorted).unaryExpr([e](double v) { return std::ldexp(v, -e); });
  return Eigen::Vector2d(c.fx * distorted(0) + c.skew * distorted(1) + c.cx,
                         c.fy * distorted(1) + c.cy);
}

// The pixel of X_cam alone; the preconditions of project_with_jacobian().
inline Eigen::Vector2d project(const Camera& c, const Eigen::Vector3d& X_cam) {
  return project_with_jacobian(c, X_cam, nullptr);
}

namespace detail {

// unproject() (below) but for its last check.
// Newton steps stop below the rounding of the unknown.
constexpr double kUnprojectRoundoff = 4.0 * std::numeric_limits<double>::epsilon();

// invert() for the radtan model: the radial inverse as the start (halved into the valid disc), then
// damped Newton steps on distort(x) = m, m the normalized distorted point of `pixel`.
inline UnprojectStatus invert_radtan(const Camera& c, const Eigen::Vector2d& pixel,
                                     const Eigen::Vector2d& m, Eigen::Vector3d* bearing,
                                     const UnprojectOptions& options) {
  const Eigen::Matrix2d K2 = c.K2();
  const double rho = std::hypot(m(0), m(1));  // finite where m.norm() would overflow
  Eigen::Vector2d x = m;
  if (rho > 0.0) x *= radial_inverse(c, rho) / rho;
  // Into the valid disc: halving a finite x reaches the origin's neighbourhood in at most
  // about 2100 steps.
  for (int i = 0; i < 2200 && !radtan_in_range(c, x); ++i) x *= 0.5;
  if (!radtan_in_range(c, x)) return UnprojectStatus::kOutOfRange;
  // |project(x) - pixel|, from the distorted point: K2 (distorted - m) would cancel where m's
  // skew term dwarfs the pixel (a tiny fy).
  const Eigen::Vector2d center(c.cx, c.cy);
  const auto pixel_error = [&](const Eigen::Vector2d& distorted) {
    return (K2 * distorted + center - pixel).norm();
  };
  Eigen::Matrix2d J;
  const Eigen::Vector2d distorted = radtan_distort(c, x, &J);
  Eigen::Vector2d error = distorted - m;
  double residual = pixel_error(distorted);
  for (int iteration = 0; iteration <= options.max_iterations; ++iteration) {
    // The Newton step -J^-1 error with J scaled by its largest entry: det(J) itself overflows
    // where the distortion is that steep (coefficients of 1e200), which made the step 0.
    const double scale = J.cwiseAbs().maxCoeff();
    const Eigen::Matrix2d Js = J / scale;
    const double det = determinant(Js);
    if (!(det > 0.0)) return UnprojectStatus::kOutOfRange;
    const Eigen::Vector2d step = -Eigen::Vector2d(Js(1, 1) * error(0) - Js(0, 1) * error(1),
                                                  -Js(1, 0) * error(0) + Js(0, 0) * error(1)) /
                                 det / scale;
    // Converged: the residual meets the tolerance, or (far outside any image, where the
    // pixel's own rounding exceeds it) the Newton step is below the rounding of x.
    if (residual <= options.tol_px || step.norm() <= kUnprojectRoundoff * x.norm()) {
      *bearing = Eigen::Vector3d(x(0), x(1), 1.0).stableNormalized();
      return UnprojectStatus::kOk;
    }
    if (iteration == options.max_iterations) break;
    bool accepted = false;
    bool left_range = false;
    double lambda = 1.0;
    for (int halving = 0; halving < 60 && !accepted; ++halving, lambda *= 0.5) {
      const Eigen::Vector2d trial = x + lambda * step;
      if (!radtan_in_range(c, trial)) {
        left_range = true;
        continue;
      }
      Eigen::Matrix2d J_trial;
      const Eigen::Vector2d distorted_trial = radtan_distort(c, trial, &J_trial);
      const double residual_trial = pixel_error(distorted_trial);
      if (residual_trial < residual) {
        x = trial;
        J = J_trial;
        error = distorted_trial - m;
        residual = residual_trial;
        accepted = true;
      }
    }
    if (!accepted)
      return left_range ? UnprojectStatus::kOutOfRange : UnprojectStatus::kNotConverged;
  }
  return UnprojectStatus::kNotConverged;
}

// invert() for the fisheye model: theta_d(theta) = |m| by safeguarded Newton on [0, max_theta].
inline UnprojectStatus invert_fisheye(const Camera& c, const Eigen::Vector2d& m,
                                      Eigen::Vector3d* bearing, const UnprojectOptions& options) {
  const Eigen::Matrix2d K2 = c.K2();
  const double theta_d = m.norm();
  if (theta_d == 0.0) {
    *bearing = Eigen::Vector3d(0.0, 0.0, 1.0);
    return UnprojectStatus::kOk;
  }
  if (!(theta_d < c.max_theta_d)) return UnprojectStatus::kOutOfRange;
  const Eigen::Vector2d direction = m / theta_d;
  const double px_per_radian = (K2 * direction).norm();
  // theta_d(theta) increases on [0, max_theta] from 0 to max_theta_d > theta_d.
  double lo = 0.0, hi = c.max_theta;
  double theta = std::fmin(theta_d, 0.5 * (lo + hi));
  for (int iteration = 0; iteration <= options.max_iterations; ++iteration) {
    const double f = fisheye_theta_d(c, theta) - theta_d;
    const double step = f / fisheye_slope(c, theta);
    if (std::fabs(f) * px_per_radian <= options.tol_px ||
        std::fabs(step) <= kUnprojectRoundoff * theta) {
      *bearing << std::sin(theta) * direction, std::cos(theta);
      return UnprojectStatus::kOk;
    }
    if (iteration == options.max_iterations) break;
    if (f < 0.0) {
      lo = theta;
    } else {
      hi = theta;
    }
    double next = theta - step;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (next == theta) break;
    theta = next;
  }
  return UnprojectStatus::kNotConverged;
}

inline UnprojectStatus invert(const Camera& c, const Eigen::Vector2d& pixel,
                              Eigen::Vector3d* bearing, const UnprojectOptions& options) {
  bearing->setConstant(std::numeric_limits<double>::quiet_NaN());
  if (!pixel.allFinite()) return UnprojectStatus::kOutOfRange;
  const double yd = (pixel(1) - c.cy) / c.fy;
  const Eigen::Vector2d m((pixel(0) - c.cx - c.skew * yd) / c.fx, yd);
  if (!m.allFinite()) return UnprojectStatus::kOutOfRange;  // overflowed: beyond any valid range
  switch (c.model) {
    case Camera::Model::kPinhole:
      *bearing = Eigen::Vector3d(m(0), m(1), 1.0).stableNormalized();
      return UnprojectStatus::kOk;
    case Camera::Model::kRadialTangential: return invert_radtan(c, pixel, m, bearing, options);
    case Camera::Model::kFisheye: return invert_fisheye(c, m, bearing, options);
  }
  return UnprojectStatus::kOutOfRange;
}

}  // namespace detail

// The unit bearing of a pixel: the inverse of project() on the valid range. The distortion is
// inverted by Newton's method with the analytic Jacobian (radtan: in 2D, started from the inverse
// of the radial part alone, with a backtracking line search that keeps the iterate in the valid
// range; fisheye: in theta, safeguarded by bisection on the monotonic range), until
// |project(bearing) - pixel| <= options.tol_px, or, for pixels so far out that their own rounding
// exceeds tol_px, until the Newton step is below the rounding of the iterate. A bearing on kOk
// projects to a finite pixel: one whose projection overflows (a pixel within rounding of the
// largest double) is kOverflow. On any status but kOk *bearing is NaN. The bearing is in the camera
// frame (unit length, z > 0 for the pinhole and radtan models, any direction within max_theta of +z
// for the fisheye). Precondition: c built by make_camera() (its valid range set); any pixel, finite
// or not, is accepted (a non-finite one is kOutOfRange). Every loop is bounded: it ends for every
// input.
inline UnprojectStatus unproject(const Camera& c, const Eigen::Vector2d& pixel,
                                 Eigen::Vector3d* bearing, const UnprojectOptions& options = {}) {
  const UnprojectStatus status = detail::invert(c, pixel, bearing, options);
  if (status == UnprojectStatus::kOk && !project(c, *bearing).allFinite()) {
    bearing->setConstant(std::numeric_limits<double>::quiet_NaN());
    return UnprojectStatus::kOverflow;
  }
  return status;
}

// Checks of the arguments of project() and unproject() over rows of an array; the errors name the
// argument ("points_cam", "pixels"), the problem and the row.
inline std::optional<InputError> validate_points(const Camera& c, const double* points_cam, int n) {
  for (int i = 0; i < n; ++i) {
    const Eigen::Map<const Eigen::Vector3d> X(points_cam + 3 * i);
    if (!X.allFinite()) return InputError{"points_cam", "contains NaN or Inf", i};
    if (X.isZero(0.0)) return InputError{"points_cam", "has zero length", i};
    if (in_valid_range(c, X)) continue;
    switch (c.model) {
      case Camera::Model::kPinhole:
        return InputError{"points_cam", "is behind the camera (z <= 0)", i};
      case Camera::Model::kRadialTangential:
        if (!(X(2) > 0.0)) return InputError{"points_cam", "is behind the camera (z <= 0)", i};
        return InputError{"points_cam",
                          "is outside the radial-tangential model's valid range (where the "
                          "distortion folds)",
                          i};
      case Camera::Model::kFisheye:
        return InputError{"points_cam",
                          "is outside the fisheye model's valid range (angle from the optical "
                          "axis beyond the largest where theta_d still increases)",
                          i};
    }
  }
  return std::nullopt;
}

// The first pixel of a batch that unproject() refuses: its row (-1: none) and the reason.
struct UnprojectFailure {
  int row = -1;
  UnprojectStatus status = UnprojectStatus::kOk;
};

// unproject() of n pixels (row-major n x 2) into unit bearings (row-major n x 3) and, when
// jacobians is not null, d pixel / d X_cam of project() at each bearing (row-major n x 6, one 2x3
// block per point). Stops at the first pixel unproject() refuses (rows from it on are not written).
// Allocates nothing.
inline UnprojectFailure unproject_rows(const Camera& c, const double* pixels, int n,
                                       double* bearings, double* jacobians = nullptr) {
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d b;
    const UnprojectStatus status =
        unproject(c, Eigen::Map<const Eigen::Vector2d>(pixels + 2 * i), &b);
    if (status != UnprojectStatus::kOk) return UnprojectFailure{i, status};
    Eigen::Map<Eigen::Vector3d>(bearings + 3 * i) = b;
    if (jacobians != nullptr) {
      Eigen::Matrix<double, 2, 3> J;
      project_with_jacobian(c, b, &J);
      Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>(jacobians + 6 * i) = J;
    }
  }
  return UnprojectFailure{};
}

// The pixels of c as a pinhole problem of `camera` (its K as c.normalization). Precondition:
// camera.model == kPinhole.
inline Correspondences pinhole_view(const Correspondences& c, const Camera& camera) {
  Correspondences pinhole = c;
  pinhole.normalization = CameraNormalization::from_intrinsics(camera.K());
  return pinhole;
}

// sqrt(sum w_i |project(camera, R p_i + t) - u_i|^2 / sum w_i) over the points of positive weight,
// with the pixels u_i in c.image_points; infinite when such a point leaves the camera's valid
// range.
inline double camera_reprojection_rms(const Camera& camera, const Correspondences& c,
                                      const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  double sum_w = 0.0, sum_sq = 0.0;
  for (int i = 0; i < c.n; ++i) {
    const double w = c.w(i);
    if (w == 0.0) continue;
    const Eigen::Vector3d X = R * c.p(i) + t;
    const Eigen::Map<const Eigen::Vector2d> pixel(c.image_points + 2 * i);
    sum_sq += in_valid_range(camera, X) ? w * (project(camera, X) - pixel).squaredNorm()
                                        : std::numeric_limits<double>::infinity();
    sum_w += w;
  }
  return std::sqrt(sum_sq / sum_w);
}

inline std::optional<InputError> validate_pixels(const double* pixels, int n) {
  for (int i = 0; i < n; ++i)
    if (!(std::isfinite(pixels[2 * i]) && std::isfinite(pixels[2 * i + 1])))
      return InputError{"pixels", "contains NaN or Inf", i};
  return std::nullopt;
}

}  // namespace napose
