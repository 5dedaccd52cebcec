// input_array.hpp: the one way in of every array argument of napose._core, read in place.
//
// An array that already is C-contiguous, of the scalar type (float64; int64 for offsets) and of
// the expected shape (a numpy array, or anything else with that buffer) is read through the buffer
// protocol: no copy, no Python code, no allocation by napose. Anything else (a list, another dtype,
// strides, a wrong shape, no array at all) is converted by numpy (numpy.asarray, then
// numpy.ascontiguousarray) or refused with a ValueError naming the argument:
//   "<name>: cannot be read as an array of numbers (<numpy's reason>)"
//   "<name>: expected shape (n, 3), got <the shape>"
//   "<name>: must hold real numbers, got dtype <dtype>" (int64: "must hold integers").
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <nanobind/nanobind.h>

namespace napose::bindings {

namespace nb = nanobind;

namespace detail {

// numpy, imported at the first conversion.
inline nb::handle numpy() {
  static nb::handle module = nb::module_::import_("numpy").release();
  return module;
}

}  // namespace detail

// `value` as a numpy array (numpy.asarray; an array as it is), or a ValueError naming the
// argument.
inline nb::object as_ndarray(nb::handle value, const char* name) {
  nb::handle np = detail::numpy();
  if (Py_TYPE(value.ptr()) == reinterpret_cast<PyTypeObject*>(np.attr("ndarray").ptr()))
    return nb::borrow(value);
  try {
    return np.attr("asarray")(value);
  } catch (nb::python_error& error) {
    if (!error.matches(PyExc_TypeError) && !error.matches(PyExc_ValueError)) throw;
    throw nb::value_error((std::string(name) + ": cannot be read as an array of numbers (" +
                           nb::str(error.value()).c_str() + ")")
                              .c_str());
  }
}

// The shape of a numpy array, as Python writes it: "(3, 2)", "(3,)".
inline std::string shape_string(nb::handle array) { return nb::repr(array.attr("shape")).c_str(); }

template <class Scalar = double>
class InputArray {
  static_assert(std::is_same_v<Scalar, double> || std::is_same_v<Scalar, std::int64_t>);

 public:
  // Extents of `shape` (at most 3): -1 for any number (written "n" in the errors).
  InputArray(nb::handle value, const char* name, std::initializer_list<int> shape) {
    std::copy(shape.begin(), shape.end(), shape_.begin());
    ndim_ = static_cast<int>(shape.size());
    if (view(value.ptr())) return;
    converted_ = convert(value, name);
    if (!view(converted_.ptr()))
      throw std::runtime_error(std::string(name) + ": numpy returned an unexpected array");
  }
  InputArray(const InputArray&) = delete;
  InputArray& operator=(const InputArray&) = delete;
  ~InputArray() { PyBuffer_Release(&buffer_); }

  const Scalar* data() const { return static_cast<const Scalar*>(buffer_.buf); }
  std::size_t shape(int axis) const { return static_cast<std::size_t>(buffer_.shape[axis]); }

 private:
  static bool is_scalar_format(const char* format) {
    if (format == nullptr) return false;
    if constexpr (std::is_same_v<Scalar, double>) {
      return std::strcmp(format, "d") == 0;
    } else {
      return std::strcmp(format, "q") == 0 || (sizeof(long) == 8 && std::strcmp(format, "l") == 0);
    }
  }

  bool has_shape(const Py_ssize_t* extents, int ndim) const {
    if (ndim != ndim_) return false;
    for (int axis = 0; axis < ndim; ++axis)
      if (shape_[axis] >= 0 && extents[axis] != shape_[axis]) return false;
    return true;
  }

  // Holds the buffer of `object` when it is C-contiguous, of Scalar and of the shape; else
  // releases it.
  bool view(PyObject* object) {
    if (PyObject_GetBuffer(object, &buffer_, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
      PyErr_Clear();
      buffer_.obj = nullptr;
      return false;
    }
    const bool ok = buffer_.itemsize == sizeof(Scalar) && is_scalar_format(buffer_.format) &&
                    has_shape(buffer_.shape, buffer_.ndim);
    if (!ok) PyBuffer_Release(&buffer_);
    return ok;
  }

  std::string expected_shape() const {
    std::string text = "(";
    for (int axis = 0; axis < ndim_; ++axis)
      text += (axis > 0 ? ", " : "") + (shape_[axis] < 0 ? "n" : std::to_string(shape_[axis]));
    return text + (ndim_ == 1 ? ",)" : ")");
  }

  nb::object convert(nb::handle value, const char* name) const {
    nb::object array = as_ndarray(value, name);
    nb::tuple extents = nb::cast<nb::tuple>(array.attr("shape"));
    std::array<Py_ssize_t, 3> sizes{};
    const bool fits = extents.size() == static_cast<std::size_t>(ndim_);
    for (int axis = 0; fits && axis < ndim_; ++axis)
      sizes[axis] = nb::cast<Py_ssize_t>(extents[static_cast<std::size_t>(axis)]);
    if (!fits || !has_shape(sizes.data(), ndim_))
      throw nb::value_error((std::string(name) + ": expected shape " + expected_shape() + ", got " +
                             shape_string(array))
                                .c_str());
    nb::handle dtype = array.attr("dtype");
    const std::string kind = nb::cast<std::string>(dtype.attr("kind"));
    constexpr bool real = std::is_same_v<Scalar, double>;
    if (kind != "i" && kind != "u" && (!real || kind != "f"))
      throw nb::value_error((std::string(name) + ": must hold " +
                             (real ? "real numbers" : "integers") + ", got dtype " +
                             nb::str(dtype).c_str())
                                .c_str());
    return detail::numpy().attr("ascontiguousarray")(array,
                                                     nb::arg("dtype") = real ? "float64" : "int64");
  }

  std::array<int, 3> shape_{};
  int ndim_ = 0;
  Py_buffer buffer_{};
  nb::object converted_;
};

// An optional array argument: absent when None.
class OptionalInputArray {
 public:
  OptionalInputArray(nb::handle value, const char* name, std::initializer_list<int> shape) {
    if (!value.is_none()) array_.emplace(value, name, shape);
  }
  const InputArray<>* get() const { return array_ ? &*array_ : nullptr; }

 private:
  std::optional<InputArray<>> array_;
};

}  // namespace napose::bindings
