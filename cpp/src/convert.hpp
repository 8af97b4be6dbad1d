// Crossing the Python boundary: strict conversion of arguments (named in every error), numpy
// views of results, and the live controller (a model plus its data) the Python faces hold.
//
// The rules of values (signs, symmetry, definiteness, …) are the core's own (nlhinf/check.hpp):
// its ArgumentError becomes nlhinf.ParameterError. What is checked here is only what Python
// adds: the type (real numbers; bool, complex, str, object refused), the shape, finiteness,
// and integer ranges before any conversion or allocation.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "nlhinf/nlhinf.hpp"

namespace nlhinf_py {

namespace py = pybind11;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::string shape_text(const py::array& a);

// A finite float64 array of shape (rows,) (cols < 0) or (rows, cols); rows < 0 accepts any
// number of rows. Refuses None, str, bytes, bool/complex/object dtypes with a TypeError.
// allow_inf: +inf entries pass (limits, where inf means none); NaN and −inf never do.
DoubleArray checked_array(py::handle h, const std::string& name, py::ssize_t rows, py::ssize_t cols,
                          bool allow_inf = false);
// The same type and shape checks without the finiteness check: for a real-time measurement,
// whose non-finite entries are the checked step's to refuse (as a ControllerFault).
DoubleArray real_array(py::handle h, const std::string& name, py::ssize_t rows, py::ssize_t cols);

// Refuses (ParameterError naming `name`) a result of `bytes` bytes that this machine's physical
// memory cannot hold, before anything is allocated: a clear error instead of the OOM killer.
void check_memory(double bytes, const std::string& name, const std::string& value, const std::string& what);

// A real number (int or float, numpy scalars too); bool and everything else is a TypeError.
double real_arg(py::handle h, const std::string& name);
// An integer in [lo, hi]; bool is a TypeError; out of range (also beyond 64 bits) a ParameterError.
std::int64_t int_arg(py::handle h, const std::string& name, std::int64_t lo, std::int64_t hi);

[[noreturn]] void raise_parameter_error(const std::string& name, const std::string& value, const std::string& rule);
[[noreturn]] void raise_divergence(const nlhinf::DivergenceError& err);

// An argument that must be an object of a bound C++ class T (a plant, an arm): a TypeError naming
// the argument otherwise (pybind11's own message would list the whole signature).
template <class T>
const T& object_arg(py::handle h, const std::string& name) {
  if (!py::isinstance<T>(h))
    throw py::type_error(name + ": must be a " + std::string(py::str(py::type::of<T>().attr("__name__"))) + ", got " +
                         std::string(py::str(py::type::handle_of(h).attr("__name__"))));
  return h.cast<const T&>();
}

template <int R>
nlhinf::Vec<R> vec_arg(py::handle h, const std::string& name, int size = R, bool allow_inf = false) {
  DoubleArray a = checked_array(h, name, size, -1, allow_inf);
  return Eigen::Map<const nlhinf::Vec<R>>(a.data(), size);
}

// A torque-limit-like vector: None is no limit (inf for every joint); inf entries allowed.
template <int N>
nlhinf::Vec<N> limit_arg(py::handle h, const std::string& name, int n) {
  if (h.is_none()) return nlhinf::Vec<N>::Constant(n, std::numeric_limits<double>::infinity());
  return vec_arg<N>(h, name, n, true);
}

// A str; anything else is a TypeError naming the argument.
inline std::string str_arg(py::handle h, const std::string& name) {
  if (!py::isinstance<py::str>(h))
    throw py::type_error(name + ": must be a str, got " +
                         std::string(py::str(py::type::handle_of(h).attr("__name__"))));
  return h.cast<std::string>();
}

template <int R>
nlhinf::Mat<R> mat_arg(py::handle h, const std::string& name, int size = R) {
  DoubleArray a = checked_array(h, name, size, size);
  return Eigen::Map<const Eigen::Matrix<double, R, R, Eigen::RowMajor>>(a.data(), size, size);
}

template <class T>
py::array_t<double> to_numpy(const Eigen::MatrixBase<T>& m) {
  if constexpr (T::ColsAtCompileTime == 1) {
    py::array_t<double> a(static_cast<py::ssize_t>(m.size()));
    Eigen::Map<Eigen::VectorXd>(a.mutable_data(), m.size()) = m;
    return a;
  } else {
    py::array_t<double> a({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(a.mutable_data(), m.rows(),
                                                                                       m.cols()) = m;
    return a;
  }
}

// A controller model and one Data of it: what a Python controller object holds. The model is
// shared (copies of the controller and simulations share it); the data is its own. Until the
// first step or an explicit reset(y0) the controller is "not started": step() resets it at its
// first measurement, so a derivative filter starts at y(0).
template <class C>
struct Live {
  std::shared_ptr<const C> model;
  typename C::Data data;
  bool started = false;
  double state_bound = 1e6;  // checked_step's bound on y and the state
  Eigen::VectorXd saved;     // checked_step's copy of the state
  explicit Live(std::shared_ptr<const C> m)
      : model(std::move(m)), data(model->createData()), saved(model->state_size()) {}
};

}  // namespace nlhinf_py
