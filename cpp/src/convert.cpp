// Argument conversion and error translation shared by the binding translation units.
#include "convert.hpp"

#include <climits>
#include <cmath>
#include <sstream>

#include <unistd.h>

namespace nlhinf_py {

std::string shape_text(const py::array& a) {
  std::ostringstream os;
  os << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) os << a.shape(i) << (a.ndim() == 1 ? "," : i + 1 < a.ndim() ? ", " : "");
  os << ")";
  return os.str();
}

namespace {
std::string expected_shape(py::ssize_t rows, py::ssize_t cols) {
  const std::string r = rows < 0 ? "N" : std::to_string(rows);
  return cols < 0 ? "(" + r + ",)" : "(" + r + ", " + std::to_string(cols) + ")";
}

std::string short_repr(py::handle h) {
  std::string text = py::repr(h).cast<std::string>();
  return text.size() <= 60 ? text : text.substr(0, 57) + "...";
}
}  // namespace

[[noreturn]] void raise_parameter_error(const std::string& name, const std::string& value, const std::string& rule) {
  py::object cls = py::module_::import("nlhinf.errors").attr("ParameterError");
  py::object shown = py::module_::import("nlhinf.errors").attr("Shown")(value);
  PyErr_SetObject(cls.ptr(), cls(name, shown, rule).ptr());
  throw py::error_already_set();
}

DoubleArray checked_array(py::handle h, const std::string& name, py::ssize_t rows, py::ssize_t cols, bool allow_inf) {
  DoubleArray a = real_array(h, name, rows, cols);
  const double* p = a.data();
  for (py::ssize_t i = 0; i < a.size(); ++i)
    if (!std::isfinite(p[i]) && !(allow_inf && p[i] > 0.0))
      raise_parameter_error(name, "<array>",
                            allow_inf ? "must not contain NaN or -inf" : "must be finite (no NaN or inf)");
  return a;
}

DoubleArray real_array(py::handle h, const std::string& name, py::ssize_t rows, py::ssize_t cols) {
  const std::string expected = expected_shape(rows, cols);
  if (h.is_none() || py::isinstance<py::str>(h) || py::isinstance<py::bytes>(h) || PyBool_Check(h.ptr()))
    throw py::type_error(name + ": must be a real numeric array of shape " + expected + ", got " +
                         std::string(py::str(py::type::handle_of(h).attr("__name__"))));
  py::array raw = py::array::ensure(h);
  if (!raw) {
    PyErr_Clear();
    throw py::type_error(name + ": must be a real numeric array of shape " + expected);
  }
  const char kind = raw.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::type_error(name + ": must be a real numeric array of shape " + expected + ", got dtype " +
                         std::string(py::str(raw.dtype())) +
                         (kind == 'c' ? " (complex values are refused rather than losing their imaginary part)" : ""));
  const bool ok = cols < 0 ? (raw.ndim() == 1 && (rows < 0 || raw.shape(0) == rows))
                           : (raw.ndim() == 2 && (rows < 0 || raw.shape(0) == rows) && raw.shape(1) == cols);
  if (!ok)
    raise_parameter_error(name, "<array of shape " + shape_text(raw) + ">",
                          "must have shape " + expected + ", got " + shape_text(raw));
  DoubleArray a;
  if (raw.dtype().is(py::dtype::of<double>())) {
    a = DoubleArray::ensure(raw);
  } else {  // a cast (e.g. long double beyond float64's range): no numpy warning out of it, inf is checked
    py::object errstate = py::module_::import("numpy").attr("errstate")(py::arg("all") = "ignore");
    errstate.attr("__enter__")();
    a = DoubleArray::ensure(raw);
    if (!a) PyErr_Clear();
    errstate.attr("__exit__")(py::none(), py::none(), py::none());
  }
  if (!a) {
    PyErr_Clear();
    throw py::type_error(name + ": cannot be converted to float64");
  }
  return a;
}

void check_memory(double bytes, const std::string& name, const std::string& value, const std::string& what) {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return;  // unknown: let the allocation decide
  const double memory = static_cast<double>(pages) * static_cast<double>(page);
  if (!(bytes <= memory)) {
    std::ostringstream os;
    os.precision(3);
    os << what << " would need " << bytes / 1e9 << " GB, more than this machine's memory (" << memory / 1e9 << " GB)";
    raise_parameter_error(name, value, os.str());
  }
}

double real_arg(py::handle h, const std::string& name) {
  if (PyBool_Check(h.ptr()) || !(PyFloat_Check(h.ptr()) || PyLong_Check(h.ptr()) ||
                                 py::isinstance(h, py::module_::import("numpy").attr("floating")) ||
                                 py::isinstance(h, py::module_::import("numpy").attr("integer"))))
    throw py::type_error(name + "=" + short_repr(h) + ": must be a real number, got " +
                         std::string(py::str(py::type::handle_of(h).attr("__name__"))));
  const double v = PyFloat_AsDouble(h.ptr());
  if (v == -1.0 && PyErr_Occurred()) {
    PyErr_Clear();
    raise_parameter_error(name, short_repr(h), "must be a representable real number");
  }
  return v;
}

std::int64_t int_arg(py::handle h, const std::string& name, std::int64_t lo, std::int64_t hi) {
  const bool is_int = PyLong_Check(h.ptr()) || py::isinstance(h, py::module_::import("numpy").attr("integer"));
  if (PyBool_Check(h.ptr()) || !is_int)
    throw py::type_error(name + "=" + short_repr(h) + ": must be an integer, got " +
                         std::string(py::str(py::type::handle_of(h).attr("__name__"))));
  py::object as_int = py::reinterpret_steal<py::object>(PyNumber_Index(h.ptr()));
  if (!as_int) throw py::error_already_set();
  int overflow = 0;
  const long long v = PyLong_AsLongLongAndOverflow(as_int.ptr(), &overflow);
  if (overflow != 0 || v < lo || v > hi)
    raise_parameter_error(name, short_repr(h),
                          "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

[[noreturn]] void raise_divergence(const nlhinf::DivergenceError& err) {
  py::object cls = py::module_::import("nlhinf.errors").attr("DivergenceError");
  py::array_t<double> last(static_cast<py::ssize_t>(err.last_state().size()));
  std::copy(err.last_state().begin(), err.last_state().end(), last.mutable_data());
  PyErr_SetObject(cls.ptr(), cls(err.what(), err.time(), err.component(), last).ptr());
  throw py::error_already_set();
}

}  // namespace nlhinf_py
