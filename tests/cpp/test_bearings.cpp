// Tests of solving from bearing vectors (any central camera): exactness on noise-free data for
// every field of view, also with points behind the image plane, planar and not, n = 4..500; the
// accuracy of beta = (sum Q_i)^-1 on narrow, distant scenes off the optical axis; stationarity of
// the result on J = sum w_i |(I - b_i b_i^T) X_i|^2; cost, reprojection_rms, normalization, frames,
// statuses, validation, and no heap allocation.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "napose/solve.hpp"
#include "napose/validate.hpp"
#include "scene.hpp"

namespace napose_test::test_bearings {

using napose::Method;
using napose::Status;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A scene owns its arrays; view() gives the BearingCorrespondences the library reads. The stored
// bearings have random lengths (napose normalizes them); b(i) is the unit bearing.
struct BearingScene {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  std::vector<double> object;    // n x 3
  std::vector<double> bearings;  // n x 3, any length
  std::vector<double> weights;   // empty: none

  int n() const { return static_cast<int>(object.size() / 3); }
  Eigen::Vector3d p(int i) const { return {object[3 * i], object[3 * i + 1], object[3 * i + 2]}; }
  Eigen::Vector3d b(int i) const {
    return Eigen::Vector3d(bearings[3 * i], bearings[3 * i + 1], bearings[3 * i + 2]).normalized();
  }
  double w(int i) const { return weights.empty() ? 1.0 : weights[static_cast<size_t>(i)]; }
  Eigen::Vector3d camera_point(int i) const { return R * p(i) + t; }

  napose::BearingCorrespondences view() const {
    napose::BearingCorrespondences c;
    c.object_points = object.data();
    c.bearings = bearings.data();
    c.weights = weights.empty() ? nullptr : weights.data();
    c.n = n();
    return c;
  }

  void set_b(int i, const Eigen::Vector3d& b) {
    for (int k = 0; k < 3; ++k) bearings[3 * static_cast<size_t>(i) + k] = b[k];
  }
  // Bearing noise: b + sigma g (g Gaussian), an angular error of about sigma radians.
  void add_bearing_noise(Rng& rng, double sigma) {
    for (int i = 0; i < n(); ++i) set_b(i, b(i) + gauss3(rng, sigma));
  }
  void random_weights(Rng& rng) {
    weights.resize(static_cast<size_t>(n()));
    for (double& w : weights) w = uniform(rng, 0.1, 3.0);
  }
};

struct Geometry {
  const char* name;
  Eigen::Vector3d axis;  // the viewing direction of the object, camera frame
  double half_angle;     // of the cone of sight rays (radians)
  double depth;          // distance of the object's centre
  double thickness;      // +- along the rays (non-planar objects)
};

// From narrow and distant (beta nearly singular), also off the optical axis and behind the image
// plane, to fields of view beyond 180 degrees and all around the camera.
const std::vector<Geometry>& geometries() {
  static const std::vector<Geometry> g = {
      {"narrow, distant", {0.0, 0.0, 1.0}, 1e-3, 1000.0, 1.0},
      {"narrow, distant, 60 degrees off axis",
       {std::sin(1.05), 0.2, std::cos(1.05)},
       1e-3,
       1000.0,
       1.0},
      {"narrow, distant, behind the image plane", {0.3, 0.2, -1.0}, 1e-3, 1000.0, 1.0},
      {"medium, 30 units", {0.2, -0.1, 1.0}, 0.05, 30.0, 3.0},
      {"wide, 100 degrees", {0.0, 0.0, 1.0}, 0.87, 5.0, 2.0},
      {"fisheye, 220 degrees", {0.0, 0.0, 1.0}, 1.92, 5.0, 2.0},
      {"all around the camera", {0.0, 0.0, 1.0}, kPi, 5.0, 2.0},
  };
  return g;
}

// n noise-free points seen along rays within half_angle of the axis (uniform on the cap), at the
// distance depth +- thickness, or, for a planar object, where the rays meet a plane through
// depth * axis (redrawn when the meeting point is nearer than depth / 5 or farther than 5 depth);
// the world frame is a random pose away, with its origin near the object.
BearingScene cone_scene(Rng& rng, int n, const Geometry& g, bool planar) {
  BearingScene s;
  s.R = random_rotation(rng);
  const Eigen::Vector3d axis = g.axis.normalized();
  const Eigen::Vector3d e1 = axis.unitOrthogonal(), e2 = axis.cross(e1);
  const Eigen::Vector3d centre = g.depth * axis;
  Eigen::Vector3d normal;
  do normal = gauss3(rng).normalized();
  while (std::abs(normal.dot(axis)) < 0.5);
  s.t = centre + 0.1 * g.depth * gauss3(rng);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d X;
    for (;;) {
      const double cos_theta = uniform(rng, std::cos(g.half_angle), 1.0);
      const double sin_theta = std::sqrt(std::max(0.0, 1.0 - cos_theta * cos_theta));
      const double phi = uniform(rng, 0.0, 2.0 * kPi);
      const Eigen::Vector3d ray =
          cos_theta * axis + sin_theta * (std::cos(phi) * e1 + std::sin(phi) * e2);
      if (!planar) {
        X = (g.depth + uniform(rng, -g.thickness, g.thickness)) * ray;
        break;
      }
      const double along = normal.dot(centre) / normal.dot(ray);
      if (along > 0.2 * g.depth && along < 5.0 * g.depth) {
        X = along * ray;
        break;
      }
    }
    const Eigen::Vector3d p = s.R.transpose() * (X - s.t);
    const double length = std::exp(uniform(rng, -4.0, 4.0));
    const Eigen::Vector3d b = length * X.normalized();
    s.object.insert(s.object.end(), {p.x(), p.y(), p.z()});
    s.bearings.insert(s.bearings.end(), {b.x(), b.y(), b.z()});
  }
  return s;
}

napose::PoseResult solve_with(const BearingScene& s, Method method) {
  napose::SolveOptions options;
  options.method = method;
  return napose::solve(s.view(), options);
}

// J = sum w_i |b_i x X_i|^2 (= |(I - b_i b_i^T) X_i|^2 for unit b_i).
double bearing_cost(const BearingScene& s, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  double J = 0.0;
  for (int i = 0; i < s.n(); ++i) J += s.w(i) * s.b(i).cross(R * s.p(i) + t).squaredNorm();
  return J;
}

double mean_distance(const BearingScene& s, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  double d = 0.0;
  for (int i = 0; i < s.n(); ++i) d += (R * s.p(i) + t).norm();
  return d / s.n();
}

// The gradient of J on SE(3), exact: for the rotation exp(hat(w)) R and the translation t + s v
// (s the mean distance of the points), dJ/dw = 2 sum w_i (R p_i) x (M_i X_i) and
// dJ/dv = 2 s sum w_i M_i X_i with M_i = I - b_i b_i^T. Its rounding error is far below what
// central differences of J leave on strongly noisy data (J's own rounding divided by the step).
Eigen::Matrix<double, 6, 1> cost_gradient(const BearingScene& s, const Eigen::Matrix3d& R,
                                          const Eigen::Vector3d& t) {
  const double scale = mean_distance(s, R, t);
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
  for (int i = 0; i < s.n(); ++i) {
    const Eigen::Vector3d Rp = R * s.p(i), b = s.b(i);
    const Eigen::Vector3d X = Rp + t;
    const Eigen::Vector3d MX = X - b * b.dot(X);
    g.head<3>() += 2.0 * s.w(i) * Rp.cross(MX);
    g.tail<3>() += 2.0 * s.w(i) * scale * MX;
  }
  return g;
}

// |grad J| at the pose against |grad J| a step of 1e-5 away: near zero at a stationary point.
double stationarity_ratio(const BearingScene& s, const Eigen::Matrix3d& R,
                          const Eigen::Vector3d& t) {
  const double step = 1e-5;
  const Eigen::Matrix3d R_off = exp_so3(step * Eigen::Vector3d(0.6, -0.48, 0.64)) * R;
  const Eigen::Vector3d t_off =
      t + step * mean_distance(s, R, t) * Eigen::Vector3d(-0.36, 0.8, 0.48);
  return cost_gradient(s, R, t).norm() / cost_gradient(s, R_off, t_off).norm();
}

int random_n(Rng& rng, int k) {
  if (k < 4) return 4 + k;  // 4, 5, 6, 7
  return static_cast<int>(std::round(std::exp(uniform(rng, std::log(4.0), std::log(500.0)))));
}

int count_behind_image_plane(const BearingScene& s) {
  int behind = 0;
  for (int i = 0; i < s.n(); ++i) behind += s.b(i).z() <= 0.0;
  return behind;
}

}  // namespace

TEST_CASE(
    "bearings: kAuto is exact on noise-free data, every field of view, planar or not, n = 4..500") {
  Rng rng(2718);
  int behind = 0;
  for (const Geometry& g : geometries()) {
    for (bool planar : {false, true}) {
      for (int k = 0; k < 24; ++k) {
        const std::string geometry = g.name;
        CAPTURE(geometry);
        CAPTURE(planar);
        CAPTURE(k);
        BearingScene s = cone_scene(rng, random_n(rng, k), g, planar);
        CAPTURE(s.n());
        if (k % 2) s.random_weights(rng);
        behind += count_behind_image_plane(s);
        const napose::PoseResult r = solve_with(s, Method::kAuto);
        CHECK(r.success());
        CHECK(rotation_error(r.R, s.R) < 1e-8);
        CHECK(relative_error(r.t, s.t) < 1e-8);
      }
    }
  }
  CHECK(behind > 1000);  // many points with bearing z <= 0 took part
}

TEST_CASE("bearings: the iterating methods and Theorem 5 alone are exact with n >= 6") {
  Rng rng(1618);
  for (Method method : {Method::kPerspectiveIter, Method::kAffineIter, Method::kPerspective}) {
    for (const Geometry& g : geometries()) {
      // Theorem 4 starts from the gnomonic image of the bearings: fields of view below 180 degrees.
      if (method == Method::kAffineIter && g.half_angle > 1.0) continue;
      for (int k = 0; k < 10; ++k) {
        const std::string method_name = napose::to_string(method), geometry = g.name;
        CAPTURE(method_name);
        CAPTURE(geometry);
        CAPTURE(k);
        const bool planar = k % 2 == 1;
        BearingScene s = cone_scene(rng, std::max(6, random_n(rng, k + 2)), g, planar);
        const napose::PoseResult r = solve_with(s, method);
        CHECK(r.success());
        // Theorem 5 alone: up to its conditioning eps / gap on distant scenes (test_solve.cpp).
        const double tol = method == Method::kPerspective && g.depth > 100.0 ? 1e-5 : 1e-8;
        CHECK(rotation_error(r.R, s.R) < tol);
        CHECK(relative_error(r.t, s.t) < tol);
      }
    }
  }
}

// On a narrow, distant view sum Q_i is nearly singular along the sight rays. In the working frame
// of the moments (z along the principal axis of the bearings) beta keeps every digit, and
// t(R_true) = -beta T vec(R_true) reproduces the true translation to about eps / (angular spread),
// the conditioning of the data themselves. Measured: 2e-13 with a spread of 1e-4 rad, on or off
// the axis; inverting sum w_i (I - b_i b_i^T) in the camera frame gives 2e-8 here.
TEST_CASE(
    "bearings: beta is accurate on narrow, distant views, off the axis and behind the camera") {
  Rng rng(577);
  for (double spread : {1e-2, 1e-3, 1e-4}) {
    for (double tilt : {0.0, 1.0, 2.5}) {
      for (int k = 0; k < 20; ++k) {
        CAPTURE(spread);
        CAPTURE(tilt);
        const Geometry g{
            "", {std::sin(tilt), 0.2 * std::sin(tilt), std::cos(tilt)}, spread, 1.0 / spread, 1.0};
        const BearingScene s = cone_scene(rng, uniform_int(rng, 6, 100), g, k % 2 == 1);
        const napose::BearingMoments m = napose::accumulate_moments(s.view());
        napose::PerspectiveSystem sys;
        REQUIRE(napose::build_perspective_system(m, &sys));
        // The system is in the working frame: the true pose there is (F R, F t).
        const Eigen::Vector3d t = sys.translation(m.frame * s.R);
        CHECK((m.frame.transpose() * t - s.t).norm() < 1e-11 * s.t.norm());
      }
    }
  }
}

TEST_CASE(
    "bearings: the result is a stationary point of J, also with points behind the image plane") {
  Rng rng(31);
  for (Method method : {Method::kAuto, Method::kPerspectiveIter}) {
    for (const Geometry& g : geometries()) {
      // J's numerical gradient is noise on distant scenes; Theorem 5 as printed mixes eigenvectors
      // on noisy, narrow ones (Table I), so Per+iter is run on wide ones only.
      if (g.depth > 100.0 || (method == Method::kPerspectiveIter && g.half_angle < 0.5)) continue;
      for (int k = 0; k < 6; ++k) {
        const std::string method_name = napose::to_string(method), geometry = g.name;
        CAPTURE(method_name);
        CAPTURE(geometry);
        CAPTURE(k);
        BearingScene s = cone_scene(rng, uniform_int(rng, 8, 200), g, k % 3 == 2);
        s.add_bearing_noise(rng, 2e-3);
        if (k % 2) s.random_weights(rng);
        const napose::PoseResult r = solve_with(s, method);
        REQUIRE(r.success());
        CHECK(r.iterations >= 1);
        CHECK(stationarity_ratio(s, r.R, r.t) < 1e-6);
      }
    }
  }
}

// Few points, strong noise: J is large beside the curvature Theorem 6 assumes, and the iteration as
// printed can wander or oscillate about the minimum (solvers/theorem6_iteration.hpp). kAuto's
// safeguard (Newton's step on SO(3) once Theorem 6 misbehaves) converges to a stationary point, for
// bearings and pinhole.
TEST_CASE("kAuto converges on few points with strong noise") {
  Rng rng(808);
  const napose::SolveOptions options;
  for (double noise : {3e-2, 1e-1}) {
    for (int k = 0; k < 120; ++k) {
      CAPTURE(noise);
      CAPTURE(k);
      BearingScene s = cone_scene(rng, 4 + k % 3, geometries()[4], k % 2 == 1);
      s.add_bearing_noise(rng, noise);
      const napose::PoseResult r = napose::solve(s.view(), options);
      CHECK(r.status != Status::kNotConverged);
      if (r.success()) CHECK(stationarity_ratio(s, r.R, r.t) < 1e-6);
    }
  }
  for (int k = 0; k < 120; ++k) {
    CAPTURE(k);
    Scene s = random_front_scene(rng, 4 + k % 3, 5.0, 0.3);
    s.add_image_noise(rng, 3e-2);
    const napose::PoseResult r = napose::solve(s.view(), napose::SolveOptions{});
    CHECK(r.status != Status::kNotConverged);
  }
}

TEST_CASE("bearings: cost is J and reprojection_rms the RMS angle (radians) at the pose") {
  Rng rng(99);
  for (const Geometry& g : geometries()) {
    const std::string geometry = g.name;
    CAPTURE(geometry);
    BearingScene s = cone_scene(rng, 40, g, false);
    const double noise = 1e-2 * std::min(g.half_angle, 0.1);  // well below the spread of the rays
    s.add_bearing_noise(rng, noise);
    s.random_weights(rng);
    const napose::PoseResult r = solve_with(s, Method::kAuto);
    REQUIRE(r.success());
    CHECK(r.cost == doctest::Approx(bearing_cost(s, r.R, r.t)).epsilon(1e-9));
    double sum_w = 0.0, sum_sq = 0.0;
    for (int i = 0; i < s.n(); ++i) {
      const Eigen::Vector3d X = r.R * s.p(i) + r.t;
      const double angle = std::acos(std::clamp(s.b(i).dot(X.normalized()), -1.0, 1.0));
      sum_w += s.w(i);
      sum_sq += s.w(i) * angle * angle;
    }
    CHECK(r.reprojection_rms == doctest::Approx(std::sqrt(sum_sq / sum_w)).epsilon(1e-6));
    CHECK(r.reprojection_rms < 3.0 * noise);
  }
  // The fit of a pose that puts points behind: they count, and their angles exceed pi / 2.
  const BearingScene s = cone_scene(rng, 20, geometries()[4], false);
  const napose::PoseFit fit = napose::evaluate_pose(s.view(), s.R, -s.t);
  CHECK(fit.num_behind > 0);
  CHECK(napose::count_behind(s.view(), s.R, -s.t) == fit.num_behind);
  CHECK(std::isfinite(fit.reprojection_rms));
  CHECK(napose::count_behind(s.view(), s.R, s.t) == 0);
  CHECK(napose::evaluate_pose(s.view(), s.R, s.t).reprojection_rms < 1e-12);
}

TEST_CASE("bearings: lengths do not matter, frame rotates the camera, weights scale J") {
  Rng rng(123);
  for (const Geometry& g : geometries()) {
    const std::string geometry = g.name;
    CAPTURE(geometry);
    BearingScene s = cone_scene(rng, 30, g, false);
    s.add_bearing_noise(rng, 1e-3);
    const napose::PoseResult a = solve_with(s, Method::kAuto);
    REQUIRE(a.success());

    BearingScene unit = s;
    for (int i = 0; i < s.n(); ++i) unit.set_b(i, s.b(i));
    const napose::PoseResult b = solve_with(unit, Method::kAuto);
    CHECK(rotation_error(a.R, b.R) < 1e-12);
    CHECK((a.t - b.t).norm() < 1e-12 * a.t.norm());
    CHECK(b.cost == doctest::Approx(a.cost).epsilon(1e-10));

    // Bearings read as Q r_i: the pose of the camera rotated by Q.
    const Eigen::Matrix3d Q = random_rotation(rng);
    napose::BearingCorrespondences rotated = s.view();
    rotated.frame = Q;
    const napose::PoseResult c = napose::solve(rotated);
    CHECK(rotation_error(c.R, Q * a.R) < 1e-10);
    CHECK((c.t - Q * a.t).norm() < 1e-10 * a.t.norm());

    s.weights.assign(static_cast<size_t>(s.n()), 2.5);
    const napose::PoseResult d = solve_with(s, Method::kAuto);
    CHECK(rotation_error(a.R, d.R) < 1e-9);
    CHECK(d.cost == doctest::Approx(2.5 * a.cost).epsilon(1e-8));
  }
}

// A 4-point planar target: the result fits at least as well as the truth. With noise the mirror
// pose can fit better than the truth, which is then near the alternative. The tilt of a small
// target is ill-conditioned (about noise / spread^2), so the pose itself is checked on wide views.
TEST_CASE("bearings: planar targets report the refined mirror pose") {
  Rng rng(55);
  for (const Geometry& g : geometries()) {
    for (int k = 0; k < 5; ++k) {
      const std::string geometry = g.name;
      CAPTURE(geometry);
      CAPTURE(k);
      BearingScene s = cone_scene(rng, 4, g, true);
      s.add_bearing_noise(rng, 1e-3 * std::min(g.half_angle, 0.1));
      const napose::PoseResult r = solve_with(s, Method::kAuto);
      REQUIRE(r.success());
      CHECK(r.cost <= bearing_cost(s, s.R, s.t) * (1.0 + 1e-9));
      double error = rotation_error(r.R, s.R);
      for (int a = 0; a < r.num_alternatives; ++a) {
        const napose::AlternativePose& alt = r.alternatives[a];
        CHECK(alt.cost == doctest::Approx(bearing_cost(s, alt.R, alt.t)).epsilon(1e-9));
        CHECK(rotation_error(alt.R, r.R) > 1e-6);
        error = std::min(error, rotation_error(alt.R, s.R));
      }
      if (g.half_angle >= 0.5) CHECK(error < 1e-2);
    }
  }
}

TEST_CASE("bearings: statuses of too few points, degenerate geometry and LHM") {
  Rng rng(7);
  const BearingScene full = cone_scene(rng, 6, geometries()[4], false);
  auto first = [&](int m) {
    BearingScene s = full;
    s.object.resize(3 * static_cast<size_t>(m));
    s.bearings.resize(3 * static_cast<size_t>(m));
    return s;
  };
  for (Method method : {Method::kAuto, Method::kAffine, Method::kAffineIter}) {
    CHECK(solve_with(first(3), method).status == Status::kTooFewPoints);
    CHECK(solve_with(first(4), method).status != Status::kTooFewPoints);
  }
  CHECK(solve_with(first(5), Method::kPerspective).status == Status::kTooFewPoints);
  CHECK(solve_with(first(6), Method::kPerspective).success());
  // LHM reads image points: not available for bearings.
  const napose::PoseResult lhm = solve_with(full, Method::kLhm);
  CHECK(lhm.status == Status::kDegenerate);
  CHECK(lhm.method == Method::kLhm);
  // All bearings on one line through the camera centre (both directions): no pose.
  BearingScene line = full;
  for (int i = 0; i < line.n(); ++i)
    line.set_b(i, (i % 2 ? -1.0 : 2.0) * Eigen::Vector3d(0.3, -0.2, 1.0));
  CHECK(solve_with(line, Method::kAuto).status == Status::kDegenerate);
  // Identical object points.
  BearingScene same = full;
  for (size_t i = 3; i < same.object.size(); ++i) same.object[i] = same.object[i % 3];
  CHECK(solve_with(same, Method::kAuto).status == Status::kDegenerate);
}

TEST_CASE("bearings: validate names the argument, the problem and the row") {
  Rng rng(3);
  BearingScene s = cone_scene(rng, 8, geometries()[4], false);
  CHECK_FALSE(napose::validate(s.view()).has_value());
  {
    BearingScene bad = s;
    bad.bearings[3 * 5 + 1] = std::nan("");
    const auto e = napose::validate(bad.view());
    REQUIRE(e.has_value());
    CHECK(std::string(e->argument) == "bearings");
    CHECK(e->index == 5);
  }
  {
    BearingScene bad = s;
    bad.set_b(2, Eigen::Vector3d::Zero());
    const auto e = napose::validate(bad.view());
    REQUIRE(e.has_value());
    CHECK(std::string(e->argument) == "bearings");
    CHECK(std::string(e->problem).find("zero length") != std::string::npos);
    CHECK(e->index == 2);
  }
  {
    BearingScene bad = s;
    bad.object[3 * 4] = INFINITY;
    const auto e = napose::validate(bad.view());
    REQUIRE(e.has_value());
    CHECK(std::string(e->argument) == "object_points");
    CHECK(e->index == 4);
  }
  {
    BearingScene bad = s;
    bad.weights.assign(8, 0.0);
    const auto e = napose::validate(bad.view());
    REQUIRE(e.has_value());
    CHECK(std::string(e->argument) == "weights");
  }
  // Tiny and huge lengths are fine: they are scaled before normalizing.
  BearingScene extreme = s;
  for (int i = 0; i < s.n(); ++i) extreme.set_b(i, (i % 2 ? 1e-300 : 1e300) * s.b(i));
  CHECK_FALSE(napose::validate(extreme.view()).has_value());
  const napose::PoseResult r = solve_with(extreme, Method::kAuto);
  CHECK(r.success());
  CHECK(rotation_error(r.R, s.R) < 1e-8);
}

TEST_CASE("bearings: solve allocates nothing on the heap") {
  Rng rng(41);
  BearingScene s = cone_scene(rng, 300, geometries()[5], false);
  s.add_bearing_noise(rng, 1e-3);
  s.random_weights(rng);
  BearingScene planar = cone_scene(rng, 50, geometries()[4], true);
  planar.add_bearing_noise(rng, 1e-3);
  const napose::BearingCorrespondences c = s.view(), cp = planar.view();
  napose::solve(c);  // function-local statics outside the measured region
  for (Method method : {Method::kAuto, Method::kAffine, Method::kPerspective, Method::kAffineIter,
                        Method::kPerspectiveIter}) {
    napose::SolveOptions options;
    options.method = method;
    Eigen::internal::set_is_malloc_allowed(false);
    const napose::PoseResult r = napose::solve(c, options);
    const napose::PoseResult rp = napose::solve(cp, options);
    Eigen::internal::set_is_malloc_allowed(true);
    const std::string name = napose::to_string(method);
    CAPTURE(name);
    CHECK(r.status != Status::kDegenerate);
    CHECK(rp.status != Status::kDegenerate);
  }
}

}  // namespace napose_test::test_bearings
