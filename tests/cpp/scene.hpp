// Test-only helpers: random scenes, projections and pose errors.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "napose/correspondences.hpp"

namespace napose_test {

using Rng = std::mt19937_64;

inline double gauss(Rng& rng, double sigma = 1.0) {
  return std::normal_distribution<double>(0.0, sigma)(rng);
}

inline double uniform(Rng& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

inline int uniform_int(Rng& rng, int lo, int hi) {
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}

inline Eigen::Vector3d gauss3(Rng& rng, double sigma = 1.0) {
  return {gauss(rng, sigma), gauss(rng, sigma), gauss(rng, sigma)};
}

// R = exp(hat(w)) for a rotation vector w.
inline Eigen::Matrix3d exp_so3(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

// exp of a Gaussian rotation vector (the paper's R = exp(hat(w)), w Gaussian).
inline Eigen::Matrix3d random_rotation(Rng& rng, double sigma = 1.0) {
  return exp_so3(gauss3(rng, sigma));
}

// The angle of R_a^T R_b, accurate for small angles: ||R_a - R_b||_F = 2 sqrt(2) sin(angle / 2).
inline double rotation_error(const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb) {
  const double s = (Ra - Rb).norm() / (2.0 * std::sqrt(2.0));
  return 2.0 * std::asin(std::min(1.0, s));
}

inline double relative_error(const Eigen::Vector3d& estimate, const Eigen::Vector3d& truth) {
  return (estimate - truth).norm() / truth.norm();
}

// A scene owns its arrays; view() gives the Correspondences the library reads.
struct Scene {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  std::vector<double> object;   // n x 3 row-major
  std::vector<double> image;    // n x 2 row-major, normalized (f = 1) unless a K is applied
  std::vector<double> weights;  // empty: none (all ones)
  napose::CameraNormalization normalization = napose::CameraNormalization::identity();

  int n() const { return static_cast<int>(object.size() / 3); }
  Eigen::Vector3d p(int i) const { return {object[3 * i], object[3 * i + 1], object[3 * i + 2]}; }
  Eigen::Vector2d d(int i) const { return {image[2 * i], image[2 * i + 1]}; }
  void set_d(int i, const Eigen::Vector2d& d) {
    image[2 * i] = d.x();
    image[2 * i + 1] = d.y();
  }
  Eigen::Vector3d camera_point(int i) const { return R * p(i) + t; }

  napose::Correspondences view() const {
    napose::Correspondences c;
    c.object_points = object.data();
    c.image_points = image.data();
    c.weights = weights.empty() ? nullptr : weights.data();
    c.n = n();
    c.normalization = normalization;
    return c;
  }

  void add_point(const Eigen::Vector3d& p) {
    object.insert(object.end(), {p.x(), p.y(), p.z()});
    image.insert(image.end(), {0.0, 0.0});
  }

  // Perspective projection (1), f = 1: d = P2 X / z.
  void project_perspective() {
    for (int i = 0; i < n(); ++i) {
      const Eigen::Vector3d X = camera_point(i);
      set_d(i, X.head<2>() / X.z());
    }
  }

  // Affine camera (2), f = 1: d = P2 (R p + t) / t_z.
  void project_affine() {
    for (int i = 0; i < n(); ++i) set_d(i, camera_point(i).head<2>() / t.z());
  }

  void add_image_noise(Rng& rng, double sigma) {
    for (double& x : image) x += gauss(rng, sigma);
  }

  void random_weights(Rng& rng, double lo = 0.1, double hi = 3.0) {
    weights.resize(static_cast<size_t>(n()));
    for (double& w : weights) w = uniform(rng, lo, hi);
  }

  double min_depth() const {
    double m = INFINITY;
    for (int i = 0; i < n(); ++i) m = std::min(m, camera_point(i).z());
    return m;
  }
};

// n Gaussian object points p ~ N(0, sigma^2 I), a rotation exp(hat(w)) with w ~ N(0, I), a
// translation t; the image points are left unset (call a projection).
inline Scene random_scene(Rng& rng, int n, const Eigen::Vector3d& t, double sigma = 1.0) {
  Scene s;
  s.R = random_rotation(rng);
  s.t = t;
  for (int i = 0; i < n; ++i) s.add_point(gauss3(rng, sigma));
  return s;
}

// A noise-free perspective scene with every point in front of the camera: depth of the object
// centre `depth`, lateral offset up to `lateral` (in units of the depth), redrawn until the nearest
// point is at least a quarter of the depth away.
inline Scene random_front_scene(Rng& rng, int n, double depth, double lateral = 0.3) {
  for (;;) {
    const Eigen::Vector3d t(uniform(rng, -lateral, lateral) * depth,
                            uniform(rng, -lateral, lateral) * depth, depth);
    Scene s = random_scene(rng, n, t);
    if (s.min_depth() < 0.25 * depth) continue;
    s.project_perspective();
    return s;
  }
}

// The paper's translations (Section V): t_x, t_y ~ N(0, 10^2); t_z = 1000 + N(0, 10^2) (Table I,
// affine-like) or |N(0, 10^2)| (Table II).
inline Eigen::Vector3d table1_translation(Rng& rng) {
  return {gauss(rng, 10.0), gauss(rng, 10.0), 1000.0 + gauss(rng, 10.0)};
}
inline Eigen::Vector3d table2_translation(Rng& rng) {
  return {gauss(rng, 10.0), gauss(rng, 10.0), std::abs(gauss(rng, 10.0))};
}

// J of eq. (4), f = 1, normalized coordinates: sum w_i ||P2 X_i - z_i d_i||^2, X_i = R p_i + t.
inline double cost_j(const Scene& s, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  double J = 0.0;
  const napose::Correspondences c = s.view();
  for (int i = 0; i < s.n(); ++i) {
    const Eigen::Vector3d X = R * s.p(i) + t;
    J += c.w(i) * (X.head<2>() - X.z() * c.d(i)).squaredNorm();
  }
  return J;
}

// A minimal sample for an unknown focal length (solvers/p4pf.hpp): four points in a cube of side
// 2 seen from 4 to 10 units away (a field of view of about 30 degrees), the focal length
// log-uniform in [200, 5000] px, image points centred on the principal point, the world frame
// away from the camera's and scaled by world_scale.
struct FocalSample {
  std::array<Eigen::Vector3d, 4> X;
  std::array<Eigen::Vector2d, 4> x;
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  double focal;
};

inline FocalSample random_focal_sample(Rng& rng, double world_scale = 1.0) {
  FocalSample s;
  s.R = random_rotation(rng);
  s.focal = std::exp(uniform(rng, std::log(200.0), std::log(5000.0)));
  const Eigen::Vector3d centre(uniform(rng, -0.5, 0.5), uniform(rng, -0.5, 0.5),
                               uniform(rng, 4.0, 10.0));
  const Eigen::Vector3d origin = gauss3(rng, 10.0);
  s.t = world_scale * (centre - s.R * origin);
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d Xc =
        centre +
        Eigen::Vector3d(uniform(rng, -1.0, 1.0), uniform(rng, -1.0, 1.0), uniform(rng, -1.0, 1.0));
    s.x[i] = s.focal * Xc.head<2>() / Xc.z();
    s.X[i] = world_scale * (s.R.transpose() * (Xc - centre) + origin);
  }
  return s;
}

}  // namespace napose_test
