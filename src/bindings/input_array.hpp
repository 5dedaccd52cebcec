// input_array.hpp: an array argument of a napose function as it arrives from Python, read in place.
//
// A C-contiguous float64 array of the expected shape (a numpy array, or anything else with that
// buffer) is read through the buffer protocol: no copy, no Python code, no allocation by napose.
// Anything else (a list, another dtype, strides, a wrong shape, no array at all) goes through
// napose._as_float64 (Python), which converts it or raises the ValueError naming the argument, so
// that both paths accept the same inputs and give the same errors.
#pragma once

#include <cstddef>
#include <cstring>
#include <stdexcept>

#include <nanobind/nanobind.h>

namespace napose::bindings {

namespace nb = nanobind;

class InputArray {
 public:
  // `rows` rows (-1: any number) of `cols` numbers each; cols = 0: a vector of `rows` numbers.
  InputArray(nb::handle value, const char* name, int rows, int cols) {
    if (view(value.ptr(), rows, cols)) return;
    nb::object length = rows < 0 ? nb::none() : nb::object(nb::int_(rows));
    converted_ = as_float64()(value, name,
                              cols == 0 ? nb::make_tuple(length) : nb::make_tuple(length, cols));
    if (!view(converted_.ptr(), rows, cols))
      throw std::runtime_error("napose._as_float64 returned an unexpected array");
  }
  InputArray(const InputArray&) = delete;
  InputArray& operator=(const InputArray&) = delete;
  ~InputArray() { PyBuffer_Release(&buffer_); }

  const double* data() const { return static_cast<const double*>(buffer_.buf); }
  std::size_t shape(int axis) const { return static_cast<std::size_t>(buffer_.shape[axis]); }

 private:
  // Holds the buffer of `object` when it is C-contiguous float64 of the shape; else releases it.
  bool view(PyObject* object, int rows, int cols) {
    if (PyObject_GetBuffer(object, &buffer_, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
      PyErr_Clear();
      buffer_.obj = nullptr;
      return false;
    }
    const Py_ssize_t* shape = buffer_.shape;
    const bool ok = buffer_.itemsize == sizeof(double) && buffer_.format != nullptr &&
                    std::strcmp(buffer_.format, "d") == 0 && buffer_.ndim == (cols == 0 ? 1 : 2) &&
                    (rows < 0 || shape[0] == rows) && (cols == 0 || shape[1] == cols);
    if (!ok) PyBuffer_Release(&buffer_);
    return ok;
  }

  // napose._as_float64(value, name, shape), imported at the first call that needs it.
  static nb::handle as_float64() {
    static nb::handle function =
        nb::object(nb::module_::import_("napose").attr("_as_float64")).release();
    return function;
  }

  Py_buffer buffer_{};
  nb::object converted_;
};

}  // namespace napose::bindings
