// register_camera.cpp: napose._core.Camera, the camera models of napose/camera.hpp (pinhole,
// OpenCV's radial-tangential and fisheye), with project() and unproject() over arrays of points.
#include <cstddef>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include <nanobind/stl/string.h>
#include <nanobind/stl/string_view.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>
#include <Eigen/Core>

#include "arguments.hpp"
#include "bindings.hpp"
#include "napose/camera.hpp"
#include "napose/names.hpp"

namespace napose::bindings {

namespace {

using namespace nb::literals;

using Model = Camera::Model;

[[noreturn]] void raise_camera_error(const InputError& error, std::size_t num_coefficients) {
  std::string message = std::string(error.argument) + ": " + error.problem;
  if (std::string_view(error.argument) == "dist") {
    if (error.index >= 0)
      message += " (coefficient " + std::to_string(error.index) + ")";
    else
      message += ", got " + std::to_string(num_coefficients);
    throw nb::value_error(message.c_str());
  }
  raise_input_error(error);
}

Camera build_camera(Model model, double fx, double fy, double cx, double cy, double skew,
                    const double* coefficients, std::size_t num_coefficients) {
  Camera camera;
  const int count = num_coefficients > 8 ? 9 : static_cast<int>(num_coefficients);
  if (const auto error = make_camera(model, fx, fy, cx, cy, skew, coefficients, count, &camera))
    raise_camera_error(*error, num_coefficients);
  return camera;
}

// dist: None (no coefficients) or a vector of coefficients in OpenCV's order, of shape (m,),
// (1, m) or (m, 1) as OpenCV returns them.
Camera build_camera(Model model, double fx, double fy, double cx, double cy, double skew,
                    nb::handle dist) {
  if (dist.is_none()) return build_camera(model, fx, fy, cx, cy, skew, nullptr, 0);
  nb::object array = as_ndarray(dist, "dist");
  nb::tuple shape = nb::cast<nb::tuple>(array.attr("shape"));
  std::size_t non_unit = 0;
  for (nb::handle extent : shape) non_unit += nb::cast<std::size_t>(extent) != 1;
  if (shape.size() == 0 || shape.size() > 2 || non_unit > 1)
    throw nb::value_error(
        ("dist: expected a vector of coefficients, got shape " + shape_string(array)).c_str());
  const InputArray<> coefficients(array.attr("reshape")(-1), "dist", {-1});
  return build_camera(model, fx, fy, cx, cy, skew, coefficients.data(), coefficients.shape(0));
}

Model parse_model(nb::handle name) {
  return parse_enum(name_argument(name, "model"), kCameraModels, "model", "model");
}

// model None: OpenCV's reading of a K with distCoeffs, radtan when dist is given, else pinhole.
Camera from_K(nb::handle K_arg, nb::handle dist, nb::handle model_name) {
  const Model model = !model_name.is_none() ? parse_model(model_name)
                      : dist.is_none()      ? Model::kPinhole
                                            : Model::kRadialTangential;
  if (K_arg.is_none()) raise_argument_error(K_arg, "K", "a (3, 3) intrinsic matrix");
  const Eigen::Matrix3d k = intrinsics(InputArray<>(K_arg, "K", {3, 3}));
  return build_camera(model, k(0, 0), k(1, 1), k(0, 2), k(1, 2), k(0, 1), dist);
}

// A new float64 numpy array of shape (rows, Columns) (or (rows,) for Columns = 0), owning its
// buffer.
template <typename T, std::size_t Columns>
auto new_array(std::size_t rows, T** data) {
  const std::size_t size = rows * (Columns == 0 ? 1 : Columns);
  std::unique_ptr<T[]> buffer(new T[size > 0 ? size : 1]);
  *data = buffer.get();
  nb::capsule owner(buffer.get(), [](void* p) noexcept { delete[] static_cast<T*>(p); });
  buffer.release();
  if constexpr (Columns == 0) {
    return nb::ndarray<nb::numpy, T, nb::shape<-1>>(*data, {rows}, owner);
  } else {
    return nb::ndarray<nb::numpy, T, nb::shape<-1, Columns>>(*data, {rows, Columns}, owner);
  }
}

int row_count(std::size_t rows, const char* name) {
  if (rows > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw nb::value_error((std::string(name) + ": too many rows").c_str());
  return static_cast<int>(rows);
}

nb::object project(const Camera& camera, nb::handle points_cam, nb::handle return_mask_arg) {
  const bool return_mask = flag(return_mask_arg, "return_mask");
  const InputArray<> points(points_cam, "points_cam", {-1, 3});
  const int n = row_count(points.shape(0), "points_cam");
  double* pixels;
  bool* ok = nullptr;
  auto pixels_array = new_array<double, 2>(static_cast<std::size_t>(n), &pixels);
  std::optional<nb::ndarray<nb::numpy, bool, nb::shape<-1>>> ok_array;
  if (return_mask) ok_array.emplace(new_array<bool, 0>(static_cast<std::size_t>(n), &ok));

  const Camera c = camera;
  std::optional<InputError> error;
  {
    nb::gil_scoped_release release;
    const double* data = points.data();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (int i = 0; i < n; ++i) {
      const Eigen::Map<const Eigen::Vector3d> X(data + 3 * i);
      const bool valid = in_valid_range(c, X);
      if (!valid && (!return_mask || !X.allFinite() || X.isZero(0.0))) {
        error = validate_points(c, X.data(), 1);
        error->index = i;
        break;
      }
      const Eigen::Vector2d pixel = valid ? project(c, X) : Eigen::Vector2d(nan, nan);
      pixels[2 * i] = pixel(0);
      pixels[2 * i + 1] = pixel(1);
      if (ok) ok[i] = valid;
    }
  }
  if (error) raise_input_error(*error);
  if (return_mask) return nb::make_tuple(pixels_array, *ok_array);
  return nb::cast(pixels_array);
}

const char* unproject_failure(const Camera& camera, UnprojectStatus status) {
  if (status == UnprojectStatus::kNotConverged) return "did not converge";
  if (status == UnprojectStatus::kOverflow)
    return "beyond the pixels the camera can represent (its bearing's pixel overflows)";
  switch (camera.model) {
    case Model::kPinhole: return "outside the pinhole model's valid range";
    case Model::kRadialTangential:
      return "outside the radial-tangential model's valid range (where the distortion folds)";
    case Model::kFisheye:
      return "outside the fisheye model's valid range (beyond its largest theta_d)";
  }
  return "failed";
}

nb::object unproject(const Camera& camera, nb::handle pixels_in, nb::handle return_mask_arg) {
  const bool return_mask = flag(return_mask_arg, "return_mask");
  const InputArray<> pixels(pixels_in, "pixels", {-1, 2});
  const int n = row_count(pixels.shape(0), "pixels");
  double* bearings;
  bool* ok = nullptr;
  auto bearings_array = new_array<double, 3>(static_cast<std::size_t>(n), &bearings);
  std::optional<nb::ndarray<nb::numpy, bool, nb::shape<-1>>> ok_array;
  if (return_mask) ok_array.emplace(new_array<bool, 0>(static_cast<std::size_t>(n), &ok));

  const Camera c = camera;
  std::optional<InputError> error;
  int failed_row = -1;
  UnprojectStatus failure = UnprojectStatus::kOk;
  {
    nb::gil_scoped_release release;
    const double* data = pixels.data();
    error = validate_pixels(data, n);
    for (int i = 0; i < n && !error; ++i) {
      Eigen::Vector3d bearing;
      const UnprojectStatus status =
          napose::unproject(c, Eigen::Map<const Eigen::Vector2d>(data + 2 * i), &bearing);
      Eigen::Map<Eigen::Vector3d>(bearings + 3 * i) = bearing;
      if (ok) ok[i] = status == UnprojectStatus::kOk;
      if (status != UnprojectStatus::kOk && !return_mask) {
        failed_row = i;
        failure = status;
        break;
      }
    }
  }
  if (error) raise_input_error(*error);
  if (failed_row >= 0)
    throw nb::value_error((std::string("pixels: ") + unproject_failure(c, failure) + " (row " +
                           std::to_string(failed_row) + ")")
                              .c_str());
  if (return_mask) return nb::make_tuple(bearings_array, *ok_array);
  return nb::cast(bearings_array);
}

std::vector<double> coefficients(const Camera& c) {
  return std::vector<double>(c.k.begin(), c.k.begin() + c.num_coefficients);
}

std::string repr(const Camera& c) {
  std::string text = "napose.Camera(fx=" + format_number(c.fx) + ", fy=" + format_number(c.fy) +
                     ", cx=" + format_number(c.cx) + ", cy=" + format_number(c.cy) +
                     ", skew=" + format_number(c.skew) + ", dist=";
  if (c.num_coefficients == 0) {
    text += "None";
  } else {
    text += "[";
    for (int i = 0; i < c.num_coefficients; ++i)
      text += (i > 0 ? ", " : "") + format_number(c.k[i]);
    text += "]";
  }
  return text + ", model='" + to_string(c.model) + "')";
}

using State = std::tuple<double, double, double, double, double, std::vector<double>, std::string>;

// What defines a camera: its pickled state, what __eq__ compares and __hash__ hashes.
State state(const Camera& c) {
  return State(c.fx, c.fy, c.cx, c.cy, c.skew, coefficients(c), to_string(c.model));
}

}  // namespace

void register_camera(nb::module_& m) {
  nb::class_<Camera>(
      m, "Camera",
      "A camera model: pinhole K = [[fx, skew, cx], [0, fy, cy], [0, 0, 1]], optionally with\n"
      "OpenCV's radial-tangential distortion (model='radtan', dist = k1 k2 p1 p2 [k3 [k4 k5 "
      "k6]])\n"
      "or OpenCV's fisheye model (model='fisheye', dist = k1 k2 k3 k4). project() maps "
      "camera-frame\n"
      "points to pixels, unproject() pixels to unit bearings. Immutable, picklable, comparable "
      "(==) and hashable.")
      .def(
          "__init__",
          [](Camera* self, nb::handle fx, nb::handle fy, nb::handle cx, nb::handle cy,
             nb::handle skew, nb::handle dist, nb::handle model) {
            new (self) Camera(build_camera(parse_model(model), real_number(fx, "fx"),
                                           real_number(fy, "fy"), real_number(cx, "cx"),
                                           real_number(cy, "cy"), real_number(skew, "skew"), dist));
          },
          "fx"_a.none(), "fy"_a.none(), "cx"_a.none(), "cy"_a.none(), "skew"_a.none() = 0.0,
          "dist"_a.none() = nb::none(), "model"_a.none() = "pinhole",
          "fx, fy > 0 and cx, cy, skew in pixels; dist: None for model='pinhole', 4, 5 or 8\n"
          "coefficients (OpenCV's order) for 'radtan', 4 for 'fisheye'. The model is never\n"
          "inferred. Invalid values raise ValueError naming the argument.")
      .def_static("from_K", &from_K, "K"_a.none(), "dist"_a.none() = nb::none(),
                  "model"_a.none() = nb::none(),
                  "A camera from a (3, 3) intrinsic matrix K (upper triangular, K[2] = [0, 0, 1],\n"
                  "fx, fy > 0; K[0, 1] is the skew) and optional distortion coefficients, as\n"
                  "Camera(). model None: 'radtan' when dist is given (as OpenCV reads K with\n"
                  "distCoeffs), 'pinhole' when it is not; or 'pinhole', 'radtan', 'fisheye'.")
      .def_prop_ro(
          "fx", [](const Camera& c) { return c.fx; }, "Focal length along u, pixels.")
      .def_prop_ro(
          "fy", [](const Camera& c) { return c.fy; }, "Focal length along v, pixels.")
      .def_prop_ro(
          "cx", [](const Camera& c) { return c.cx; }, "Principal point u, pixels.")
      .def_prop_ro(
          "cy", [](const Camera& c) { return c.cy; }, "Principal point v, pixels.")
      .def_prop_ro(
          "skew", [](const Camera& c) { return c.skew; }, "K[0, 1], pixels.")
      .def_prop_ro(
          "K",
          [](const Camera& c) {
            double* data;
            auto K = new_array<double, 3>(3, &data);
            Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> matrix(data);
            matrix = c.K();
            return K;
          },
          nb::rv_policy::move, "The (3, 3) intrinsic matrix (a new array).")
      .def_prop_ro(
          "dist",
          [](const Camera& c) {
            double* data;
            auto dist = new_array<double, 0>(static_cast<std::size_t>(c.num_coefficients), &data);
            for (int i = 0; i < c.num_coefficients; ++i) data[i] = c.k[i];
            return dist;
          },
          nb::rv_policy::move,
          "The distortion coefficients in OpenCV's order, (m,) float64 (empty for pinhole).")
      .def_prop_ro(
          "model", [](const Camera& c) { return to_string(c.model); },
          "'pinhole', 'radtan' or 'fisheye'.")
      .def_prop_ro(
          "max_angle", [](const Camera& c) { return max_angle(c); },
          "The model's valid range, as the largest angle (radians) between the optical axis and\n"
          "a point: pi/2 for pinhole; for radtan, the largest cone on which the distortion stays\n"
          "one-to-one (it ends where r * g(r) stops increasing, where the rational denominator\n"
          "vanishes or where the tangential terms fold the plane); for fisheye, where\n"
          "theta_d(theta) stops increasing, at most pi.")
      .def("project", &project, "points_cam"_a.none(), nb::kw_only(),
           "return_mask"_a.none() = false,
           "Pixels (n, 2) of camera-frame points (n, 3) (any non-zero length; only the direction\n"
           "matters). A point with NaN / Inf or zero length raises ValueError; so does a point\n"
           "outside the model's valid range (pinhole and radtan: z <= 0 or where the distortion\n"
           "folds; fisheye: beyond max_angle), unless return_mask=True: then the result is\n"
           "(pixels, ok) with ok (n,) bool and NaN pixels where ok is False.")
      .def("unproject", &unproject, "pixels"_a.none(), nb::kw_only(),
           "return_mask"_a.none() = false,
           "Unit bearings (n, 3) of pixels (n, 2): the exact inverse of project() (Newton's\n"
           "method to 1e-10 px of reprojection residual). NaN / Inf raises ValueError; so does a\n"
           "pixel that did not converge, lies outside the model's valid range or so close to the\n"
           "largest double that its bearing's pixel overflows, naming the row, unless\n"
           "return_mask=True: then the result is (bearings, ok) with ok (n,) bool and NaN\n"
           "bearings where ok is False.")
      .def("__repr__", &repr)
      .def(
          "__eq__", [](const Camera& a, const Camera& b) { return state(a) == state(b); },
          nb::is_operator())
      .def("__hash__",
           [](const Camera& c) {
             nb::tuple values = nb::cast<nb::tuple>(nb::cast(state(c)));
             nb::object dist = nb::steal(PySequence_Tuple(values[5].ptr()));
             return nb::hash(nb::make_tuple(values[0], values[1], values[2], values[3], values[4],
                                            dist, values[6]));
           })
      .def("__getstate__", &state)
      .def("__setstate__", [](Camera* self, const State& state) {
        const auto& [fx, fy, cx, cy, skew, dist, model] = state;
        new (self) Camera(build_camera(parse_enum(model, kCameraModels, "model", "model"), fx, fy,
                                       cx, cy, skew, dist.data(), dist.size()));
      });
}

}  // namespace napose::bindings
