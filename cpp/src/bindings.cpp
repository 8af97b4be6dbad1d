// pybind11 bindings of the C++ core as nlhinf._core.
//
// Every argument is checked here, at the boundary (shape, finiteness, sign), and a failure
// raises ValueError (TypeError for a non-numeric value) naming the argument; the core below
// assumes checked input.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <sstream>
#include <string>

#include "nlhinf/nlhinf.hpp"

namespace py = pybind11;
using namespace nlhinf;

namespace {

using Arm = TwoLinkArm;
using PlantT = Plant<Arm>;
using RegulatorT = Regulator<Arm>;
using LoopT = ClosedLoop<Arm>;
constexpr int n = PlantT::n;
constexpr int nx = PlantT::nx;
constexpr int nw = PlantT::nw;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::string shape_text(const py::array& a) {
  std::ostringstream os;
  os << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) os << a.shape(i) << (a.ndim() == 1 ? "," : i + 1 < a.ndim() ? ", " : "");
  os << ")";
  return os.str();
}

// A finite float64 array of the expected shape, or a ValueError/TypeError naming the argument.
DoubleArray checked_array(const py::handle& h, const char* name, py::ssize_t rows, py::ssize_t cols,
                          const std::string& expected) {
  if (h.is_none() || py::isinstance<py::str>(h) || py::isinstance<py::bytes>(h))
    throw py::type_error(std::string(name) + ": must be a numeric array of shape " + expected);
  py::array raw = py::array::ensure(h);
  if (!raw) {
    PyErr_Clear();
    throw py::type_error(std::string(name) + ": must be a numeric array of shape " + expected);
  }
  const char kind = raw.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b')
    throw py::type_error(std::string(name) + ": must be a real numeric array of shape " + expected +
                         ", got dtype " + std::string(py::str(raw.dtype())));
  DoubleArray a = DoubleArray::ensure(raw);
  if (!a) {
    PyErr_Clear();
    throw py::type_error(std::string(name) + ": cannot be converted to float64");
  }
  const bool ok = cols < 0 ? (a.ndim() == 1 && a.shape(0) == rows)
                           : (a.ndim() == 2 && a.shape(0) == rows && a.shape(1) == cols);
  if (!ok) throw py::value_error(std::string(name) + ": must have shape " + expected + ", got " + shape_text(a));
  const double* p = a.data();
  for (py::ssize_t i = 0; i < a.size(); ++i)
    if (!std::isfinite(p[i])) throw py::value_error(std::string(name) + ": must be finite (no NaN or inf)");
  return a;
}

template <int R>
Vec<R> vec_arg(const py::handle& h, const char* name) {
  DoubleArray a = checked_array(h, name, R, -1, "(" + std::to_string(R) + ",)");
  return Eigen::Map<const Vec<R>>(a.data());
}

template <int R, int C>
Mat<R, C> mat_arg(const py::handle& h, const char* name) {
  DoubleArray a = checked_array(h, name, R, C, "(" + std::to_string(R) + ", " + std::to_string(C) + ")");
  return Eigen::Map<const Eigen::Matrix<double, R, C, Eigen::RowMajor>>(a.data());
}

template <int R>
Mat<R> symmetric_arg(const py::handle& h, const char* name) {
  Mat<R> A = mat_arg<R, R>(h, name);
  const double scale = std::max(1.0, A.cwiseAbs().maxCoeff());
  if ((A - A.transpose()).cwiseAbs().maxCoeff() > 1e-10 * scale)
    throw py::value_error(std::string(name) + ": must be symmetric (|A - A^T| <= 1e-10 max|A|)");
  return A;
}

double finite_arg(double value, const char* name) {
  if (!std::isfinite(value)) throw py::value_error(std::string(name) + "=" + std::to_string(value) + ": must be finite");
  return value;
}

double positive_arg(double value, const char* name) {
  finite_arg(value, name);
  if (value <= 0.0) {
    std::ostringstream os;
    os << name << "=" << value << ": must be > 0";
    throw py::value_error(os.str());
  }
  return value;
}

template <class T>
py::array_t<double> to_numpy(const T& m) {
  if constexpr (T::ColsAtCompileTime == 1) {
    py::array_t<double> a(static_cast<py::ssize_t>(m.size()));
    std::copy(m.data(), m.data() + m.size(), a.mutable_data());
    return a;
  } else {
    py::array_t<double> a({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
    Eigen::Map<Eigen::Matrix<double, T::RowsAtCompileTime, T::ColsAtCompileTime, Eigen::RowMajor>>(
        a.mutable_data(), m.rows(), m.cols()) = m;
    return a;
  }
}

PlantT make_plant(const py::handle& arm, const py::handle& fv, const py::handle& sigma1, const py::handle& fc) {
  const Vec<6> c = vec_arg<6>(arm, "arm");
  PlantT p;
  p.arm.m11 = c[0]; p.arm.m12 = c[1]; p.arm.m22 = c[2]; p.arm.b = c[3]; p.arm.g1 = c[4]; p.arm.g2 = c[5];
  p.friction.fv = vec_arg<n>(fv, "fv");
  p.friction.sigma1 = vec_arg<n>(sigma1, "sigma1");
  p.friction.fc = vec_arg<n>(fc, "fc");
  if ((p.friction.fv.array() < 0.0).any()) throw py::value_error("fv: every entry must be >= 0");
  if ((p.friction.sigma1.array() <= 0.0).any()) throw py::value_error("sigma1: every entry must be > 0");
  if ((p.friction.fc.array() <= 0.0).any()) throw py::value_error("fc: every entry must be > 0");
  for (double cos_q2 : {-1.0, 1.0}) {  // det M is concave in cos q2: check both ends
    const double a11 = c[0] + 2.0 * c[3] * cos_q2, a12 = c[1] + c[3] * cos_q2;
    if (c[2] <= 0.0 || a11 <= 0.0 || a11 * c[2] - a12 * a12 <= 0.0)
      throw py::value_error("arm: M(q) must be positive definite for all q (coefficients m11, m12, m22, b)");
  }
  return p;
}

py::dict trajectory_dict(const Trajectory<Arm>& tr) {
  py::dict d;
  d["t"] = to_numpy(tr.t);
  d["x"] = to_numpy(tr.x);
  d["xi"] = to_numpy(tr.xi);
  d["u"] = to_numpy(tr.u);
  d["tau"] = to_numpy(tr.tau);
  d["z"] = to_numpy(tr.z);
  return d;
}

[[noreturn]] void raise_divergence(const DivergenceError& err) {
  py::object cls = py::module_::import("nlhinf.errors").attr("DivergenceError");
  py::array_t<double> last(static_cast<py::ssize_t>(err.last_state().size()));
  std::copy(err.last_state().begin(), err.last_state().end(), last.mutable_data());
  PyErr_SetObject(cls.ptr(), cls(err.what(), err.time(), err.component(), last).ptr());
  throw py::error_already_set();
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "nlhinf C++ core (2-DOF arm): dynamics, Dahl friction, RK4, regulator (33)-(34), simulator";
  m.attr("NUM_JOINTS") = n;

  py::class_<PlantT>(m, "TwoLinkPlant", "The paper's 2-DOF arm with viscous + Dahl friction (formulation §1-§2).")
      .def(py::init(&make_plant), py::arg("arm"), py::arg("fv"), py::arg("sigma1"), py::arg("fc"),
           "arm: (6,) coefficients (m11, m12, m22, b, g1, g2); fv, sigma1, fc: (2,) friction.")
      .def("mass", [](const PlantT& p, py::handle q) { return to_numpy(p.arm.mass(vec_arg<n>(q, "q"))); }, py::arg("q"))
      .def("coriolis", [](const PlantT& p, py::handle q, py::handle v) {
             return to_numpy(p.arm.coriolis(vec_arg<n>(q, "q"), vec_arg<n>(v, "v"))); }, py::arg("q"), py::arg("v"))
      .def("gravity", [](const PlantT& p, py::handle q) { return to_numpy(p.arm.gravity(vec_arg<n>(q, "q"))); }, py::arg("q"))
      .def("gravity_jacobian", [](const PlantT& p, py::handle q) {
             return to_numpy(p.arm.gravity_jacobian(vec_arg<n>(q, "q"))); }, py::arg("q"))
      .def("potential_energy", [](const PlantT& p, py::handle q) { return p.arm.potential_energy(vec_arg<n>(q, "q")); },
           py::arg("q"))
      .def("friction_torque", [](const PlantT& p, py::handle v, py::handle Fd) {
             return to_numpy(p.friction.torque(vec_arg<n>(v, "v"), vec_arg<n>(Fd, "Fd"))); }, py::arg("v"), py::arg("Fd"))
      .def("dahl_rate", [](const PlantT& p, py::handle v, py::handle Fd, py::handle w2) {
             return to_numpy(p.friction.rate(vec_arg<n>(v, "v"), vec_arg<n>(Fd, "Fd"), vec_arg<n>(w2, "w2"))); },
           py::arg("v"), py::arg("Fd"), py::arg("w2"))
      .def("rhs", [](const PlantT& p, py::handle q_d, py::handle x, py::handle tau, py::handle w) {
             return to_numpy(p.rhs(vec_arg<n>(q_d, "q_d"), vec_arg<nx>(x, "x"), vec_arg<n>(tau, "tau"), vec_arg<nw>(w, "w")));
           }, py::arg("q_d"), py::arg("x"), py::arg("tau"), py::arg("w"),
           "Plant state rate (6,) for absolute torque tau; x = (e, v, F), w = (w0, w1, w2).")
      .def("rk4_step", [](const PlantT& p, py::handle q_d, py::handle x, py::handle tau, py::handle w, double dt) {
             const Vec<n> qd = vec_arg<n>(q_d, "q_d"), t = vec_arg<n>(tau, "tau");
             const Vec<nw> wv = vec_arg<nw>(w, "w");
             PlantT::State s = vec_arg<nx>(x, "x");
             positive_arg(dt, "dt");
             Rk4<nx> rk4;
             rk4.step([&](const PlantT::State& a, PlantT::State& da) { p.rhs(qd, a, t, wv, da); }, s, dt);
             return to_numpy(s);
           }, py::arg("q_d"), py::arg("x"), py::arg("tau"), py::arg("w"), py::arg("dt"))
      .def("stored_energy", [](const PlantT& p, py::handle q_d, py::handle x) {
             return p.stored_energy(vec_arg<n>(q_d, "q_d"), vec_arg<nx>(x, "x")); }, py::arg("q_d"), py::arg("x"));

  py::class_<RegulatorT>(m, "TwoLinkRegulator", "Observer-based H-infinity output feedback (33)-(34).")
      .def(py::init([](const PlantT& nominal, py::handle P, py::handle Z, double gamma, py::handle q_d, double rho) {
             return RegulatorT(nominal, symmetric_arg<nx>(P, "P"), symmetric_arg<nx>(Z, "Z"), positive_arg(gamma, "gamma"),
                               vec_arg<n>(q_d, "q_d"), positive_arg(rho, "rho"));
           }), py::arg("nominal"), py::arg("P"), py::arg("Z"), py::arg("gamma"), py::arg("q_d"), py::arg("rho"))
      .def("rhs", [](const RegulatorT& r, py::handle xi, py::handle y) {
             PlantT::State d;
             r.rhs(vec_arg<nx>(xi, "xi"), vec_arg<n>(y, "y"), d);
             return to_numpy(d);
           }, py::arg("xi"), py::arg("y"), "Regulator state rate (33) for measured absolute position y.")
      .def("control", [](const RegulatorT& r, py::handle xi) { return to_numpy(r.control(vec_arg<nx>(xi, "xi"))); },
           py::arg("xi"), "u = -g2(xi)^T P xi (34).")
      .def("step", [](RegulatorT& r, py::handle y, double dt) {
             const Vec<n> yv = vec_arg<n>(y, "y");
             return to_numpy(r.step(yv, positive_arg(dt, "dt")));
           }, py::arg("y"), py::arg("dt"), "Return u(xi_k), then advance xi by one RK4 step of dt with y held.")
      .def("torque", [](const RegulatorT& r, py::handle u) { return to_numpy(r.torque(vec_arg<n>(u, "u"))); }, py::arg("u"))
      .def("reset", [](RegulatorT& r, py::object xi0) {
             r.reset(xi0.is_none() ? PlantT::State::Zero().eval() : vec_arg<nx>(xi0, "xi0"));
           }, py::arg("xi0") = py::none())
      .def_property_readonly("state", [](const RegulatorT& r) { return to_numpy(r.state()); })
      .def_property_readonly("P", [](const RegulatorT& r) { return to_numpy(r.P()); })
      .def_property_readonly("Z", [](const RegulatorT& r) { return to_numpy(r.Z()); })
      .def_property_readonly("gamma", &RegulatorT::gamma)
      .def_property_readonly("rho", &RegulatorT::rho)
      .def_property_readonly("q_d", [](const RegulatorT& r) { return to_numpy(r.target()); })
      .def("copy", [](const RegulatorT& r) { return RegulatorT(r); });

  m.def("closed_loop_rhs", [](const PlantT& plant, const RegulatorT& reg, py::handle X, py::handle w) {
          LoopT::State d;
          LoopT::rhs(plant, reg, vec_arg<LoopT::nX>(X, "X"), vec_arg<nw>(w, "w"), d);
          return to_numpy(d);
        }, py::arg("plant"), py::arg("regulator"), py::arg("X"), py::arg("w"),
        "Continuous-time closed-loop rate (12,) of X = (x, xi).");

  m.def("simulate", [](const PlantT& plant, RegulatorT& reg, py::handle x0, double dt, std::int64_t steps,
                       int control_every, py::object disturbance, double state_bound) {
          SimulationOptions opt;
          opt.dt = positive_arg(dt, "dt");
          if (steps < 0) throw py::value_error("steps=" + std::to_string(steps) + ": must be >= 0");
          if (control_every < 1) throw py::value_error("control_every=" + std::to_string(control_every) + ": must be >= 1");
          opt.steps = steps;
          opt.control_every = control_every;
          opt.state_bound = positive_arg(state_bound, "state_bound");
          const PlantT::State x = vec_arg<nx>(x0, "x0");
          DoubleArray w_array;
          DisturbanceSignal w;
          if (!disturbance.is_none()) {
            py::array probe = py::array::ensure(disturbance);
            const bool constant = probe && probe.ndim() == 1;
            w_array = constant ? checked_array(disturbance, "disturbance", nw, -1, "(6,) or (steps, 6)")
                               : checked_array(disturbance, "disturbance", steps, nw, "(6,) or (steps, 6)");
            w.data = w_array.data();
            w.rows = constant ? 1 : steps;
          }
          Trajectory<Arm> tr;
          tr.resize(steps);
          try {
            py::gil_scoped_release release;
            simulate_into(plant, reg, x, opt, w, tr);
          } catch (const DivergenceError& err) {
            raise_divergence(err);
          }
          return trajectory_dict(tr);
        }, py::arg("plant"), py::arg("regulator"), py::arg("x0"), py::arg("dt"), py::arg("steps"),
        py::arg("control_every") = 1, py::arg("disturbance") = py::none(), py::arg("state_bound") = 1e6,
        "Sampled-data closed loop from x0 and the regulator's current state; returns a dict of arrays "
        "t, x, xi, u, tau, z with steps + 1 rows.");

  // Batch (issue #5): N runs of the closed loop, each its own plant, x0 and disturbance, one regulator
  // design; run on `threads` std::threads (0: all cores) with the GIL released. A diverged run is
  // reported in its entry of "errors" (message, time, component, last_state) and its rows after the
  // last finite sample are NaN; the other runs are unaffected.
  m.def("simulate_batch", [](py::sequence plants, const RegulatorT& reg, py::handle x0, double dt, std::int64_t steps,
                             int control_every, py::object disturbances, double state_bound, int threads) {
          SimulationOptions opt;
          opt.dt = positive_arg(dt, "dt");
          if (steps < 0) throw py::value_error("steps=" + std::to_string(steps) + ": must be >= 0");
          if (control_every < 1) throw py::value_error("control_every=" + std::to_string(control_every) + ": must be >= 1");
          if (threads < 0) throw py::value_error("threads=" + std::to_string(threads) + ": must be >= 0 (0: all cores)");
          opt.steps = steps;
          opt.control_every = control_every;
          opt.state_bound = positive_arg(state_bound, "state_bound");
          const py::ssize_t runs = static_cast<py::ssize_t>(py::len(plants));
          if (runs < 1) throw py::value_error("plants: must hold at least one TwoLinkPlant");
          const DoubleArray x0s = checked_array(x0, "x0", runs, nx, "(runs, 6) = (" + std::to_string(runs) + ", 6)");
          py::list ws = disturbances.is_none() ? py::list() : py::list(disturbances);
          if (!disturbances.is_none() && static_cast<py::ssize_t>(ws.size()) != runs)
            throw py::value_error("disturbances: must be None or one entry per run (" + std::to_string(runs) + "), got " +
                                  std::to_string(ws.size()));
          std::vector<BatchRun<Arm>> batch(static_cast<std::size_t>(runs));
          std::vector<DoubleArray> keep;  // checked disturbance arrays, alive until the runs end
          for (py::ssize_t i = 0; i < runs; ++i) {
            const std::string idx = "[" + std::to_string(i) + "]";
            try {
              batch[i].plant = plants[i].cast<PlantT>();
            } catch (const py::cast_error&) {
              throw py::type_error("plants" + idx + ": must be a TwoLinkPlant");
            }
            batch[i].x0 = Eigen::Map<const PlantT::State>(x0s.data() + i * nx);
            if (disturbances.is_none() || ws[i].is_none()) continue;
            if (i > 0 && ws[i].is(ws[i - 1])) {  // the same object for several runs: checked once
              batch[i].disturbance = batch[i - 1].disturbance;
              continue;
            }
            py::array probe = py::array::ensure(ws[i]);
            const bool constant = probe && probe.ndim() == 1;
            const std::string name = "disturbances" + idx;
            keep.push_back(constant ? checked_array(ws[i], name.c_str(), nw, -1, "(6,) or (steps, 6)")
                                    : checked_array(ws[i], name.c_str(), steps, nw, "(6,) or (steps, 6)"));
            batch[i].disturbance = DisturbanceSignal{keep.back().data(), constant ? 1 : steps};
          }
          const py::ssize_t rows = steps + 1;
          auto slab = [&](py::ssize_t cols) { return py::array_t<double>({runs, rows, cols}); };
          py::array_t<double> x = slab(nx), xi = slab(nx), u = slab(n), tau = slab(n), z = slab(2 * n);
          const BatchOutput out{x.mutable_data(), xi.mutable_data(), u.mutable_data(), tau.mutable_data(), z.mutable_data()};
          const RegulatorT design = reg;  // a private copy: Python may not touch it while the GIL is released
          std::vector<RunStatus> status;
          {
            py::gil_scoped_release release;
            status = simulate_batch(batch, design, opt, out, threads);
          }
          py::array_t<double> t(rows);
          for (py::ssize_t k = 0; k < rows; ++k) t.mutable_data()[k] = static_cast<double>(k) * dt;
          py::array_t<bool> diverged(runs);
          py::array_t<std::int64_t> filled(runs);
          py::list errors;
          for (py::ssize_t i = 0; i < runs; ++i) {
            const RunStatus& s = status[static_cast<std::size_t>(i)];
            diverged.mutable_data()[i] = s.diverged;
            filled.mutable_data()[i] = s.rows;
            if (!s.diverged) {
              errors.append(py::none());
              continue;
            }
            py::array_t<double> last(static_cast<py::ssize_t>(s.last_state.size()));
            std::copy(s.last_state.begin(), s.last_state.end(), last.mutable_data());
            errors.append(py::make_tuple(s.message, s.time, s.component, last));
          }
          py::dict d;
          d["t"] = t; d["x"] = x; d["xi"] = xi; d["u"] = u; d["tau"] = tau; d["z"] = z;
          d["diverged"] = diverged; d["rows"] = filled; d["errors"] = errors;
          d["threads"] = batch_threads(static_cast<std::size_t>(runs), threads);
          return d;
        }, py::arg("plants"), py::arg("regulator"), py::arg("x0"), py::arg("dt"), py::arg("steps"),
        py::arg("control_every") = 1, py::arg("disturbances") = py::none(), py::arg("state_bound") = 1e6,
        py::arg("threads") = 0,
        "N closed-loop runs (plants[i], x0[i], disturbances[i]) from the regulator's current state on `threads` "
        "threads (0: all cores), GIL released; dict of t (steps+1,), x, xi, u, tau, z (runs, steps+1, .), "
        "diverged, rows, errors (None or (message, time, component, last_state) per run), threads.");
}
