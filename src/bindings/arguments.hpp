// arguments.hpp: the one rule by which every napose function reads its scalar arguments.
//
// A number is a real number: an int, a float, or a numpy integer or floating scalar (anything
// registered as numbers.Real), never a bool (nor numpy.bool_) and never a str. An integer is such
// a number registered as numbers.Integral (5, numpy.int32(5); not 5.0). A flag is a bool (or
// numpy.bool_), a name a str. Anything else, None for a required argument included, is a
// ValueError naming the argument: "<argument>: must be ..., got <repr>".
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>

namespace napose::bindings {

namespace nb = nanobind;

[[noreturn]] inline void raise_argument_error(nb::handle value, const char* name,
                                              const char* expected) {
  throw nb::value_error(
      (std::string(name) + ": must be " + expected + ", got " + nb::repr(value).c_str()).c_str());
}

namespace detail {

// isinstance(value, numbers.Real) / numbers.Integral, numbers imported at the first call.
inline bool is_instance(nb::handle value, nb::handle type) {
  const int result = PyObject_IsInstance(value.ptr(), type.ptr());
  if (result < 0) throw nb::python_error();
  return result == 1;
}
inline nb::handle numbers_type(const char* name) {
  return nb::object(nb::module_::import_("numbers").attr(name)).release();
}

inline bool is_bool(nb::handle value) {
  if (PyBool_Check(value.ptr())) return true;
  nb::handle type = reinterpret_cast<PyObject*>(Py_TYPE(value.ptr()));
  return nb::cast<std::string>(type.attr("__module__")) == "numpy" &&
         nb::cast<std::string>(type.attr("__name__")).rfind("bool", 0) == 0;
}

inline bool is_real(nb::handle value) {
  if (PyFloat_CheckExact(value.ptr()) || PyLong_CheckExact(value.ptr())) return true;
  static nb::handle real = numbers_type("Real");
  return !is_bool(value) && is_instance(value, real);
}

inline bool is_integer(nb::handle value) {
  if (PyLong_CheckExact(value.ptr())) return true;
  static nb::handle integral = numbers_type("Integral");
  return !is_bool(value) && is_instance(value, integral);
}

// The value of the integer `value` as a T, or a ValueError saying it must be `range`.
template <class T>
T integer_in(nb::handle value, const char* name, const char* range) {
  nb::object index = nb::steal(PyNumber_Index(value.ptr()));
  if (!index.is_valid()) throw nb::python_error();
  T result;
  if (!nb::try_cast(index, result)) {
    PyErr_Clear();
    raise_argument_error(value, name, range);
  }
  return result;
}

}  // namespace detail

// A required real number.
inline double real_number(nb::handle value, const char* name) {
  if (value.is_valid() && !value.is_none() && detail::is_real(value)) {
    const double result = PyFloat_AsDouble(value.ptr());
    if (result == -1.0 && PyErr_Occurred()) {
      PyErr_Clear();
      raise_argument_error(value, name, "a real number representable as a float");
    }
    return result;
  }
  raise_argument_error(value, name, "a real number");
}

// A real number, or None (std::nullopt).
inline std::optional<double> optional_real_number(nb::handle value, const char* name) {
  if (value.is_none()) return std::nullopt;
  if (!detail::is_real(value)) raise_argument_error(value, name, "a real number or None");
  return real_number(value, name);
}

// A required integer that fits in an int.
inline int integer(nb::handle value, const char* name) {
  if (value.is_none() || !detail::is_integer(value))
    raise_argument_error(value, name, "an integer");
  return detail::integer_in<int>(value, name, "an integer that fits in 32 bits");
}

// A required integer in [0, 2**64).
inline std::uint64_t unsigned_integer(nb::handle value, const char* name) {
  if (value.is_none() || !detail::is_integer(value))
    raise_argument_error(value, name, "an integer");
  return detail::integer_in<std::uint64_t>(value, name, "an integer in [0, 2**64)");
}

// A required bool.
inline bool flag(nb::handle value, const char* name) {
  if (value.is_none() || !detail::is_bool(value))
    raise_argument_error(value, name, "True or False");
  return PyObject_IsTrue(value.ptr()) == 1;
}

// A required str.
inline std::string name_argument(nb::handle value, const char* name) {
  if (value.is_none() || !PyUnicode_Check(value.ptr())) raise_argument_error(value, name, "a str");
  return nb::cast<std::string>(value);
}

}  // namespace napose::bindings
