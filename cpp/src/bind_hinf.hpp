// The H∞ regulator's Python face, for any plant type (nlhinf._core's 2-DOF plants and
// nlhinf._urdf's run-time sized ones instantiate the same template).
#pragma once

#include <memory>
#include <string>

#include "bind_controller.hpp"

namespace nlhinf_py {

// A strict bool (True/False or numpy bool); anything else is a TypeError naming the argument.
inline bool bool_arg(py::handle h, const std::string& name) {
  if (PyBool_Check(h.ptr())) return h.ptr() == Py_True;
  if (py::isinstance(h, py::module_::import("numpy").attr("bool_"))) return h.cast<bool>();
  throw py::type_error(name + ": must be True or False, got " +
                       std::string(py::str(py::type::handle_of(h).attr("__name__"))));
}

// P or Z: 3n x 3n, or 4n x 4n with integral action (checked before any Eigen object of bounded
// size is made from it).
template <class C>
typename C::Gain gain_arg(py::handle h, const std::string& name, int n) {
  py::ssize_t cols = 3 * n;  // for the message when h is not a matrix
  if (!h.is_none() && !py::isinstance<py::str>(h) && !py::isinstance<py::bytes>(h) && !PyBool_Check(h.ptr())) {
    py::array raw = py::array::ensure(h);
    if (!raw)
      PyErr_Clear();
    else if (raw.ndim() == 2)
      cols = raw.shape(1);
  }
  DoubleArray a = checked_array(h, name, -1, cols);
  const py::ssize_t r = a.shape(0);
  if (r != 3 * n && r != 4 * n)
    raise_parameter_error(name, "<array of shape " + shape_text(a) + ">",
                          "must be square of size 3n = " + std::to_string(3 * n) +
                              ", or 4n = " + std::to_string(4 * n) + " with integral action");
  if (a.shape(1) != r) raise_parameter_error(name, "<array of shape " + shape_text(a) + ">", "must be square");
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(a.data(), r, r);
}

template <class P>
void bind_hinf(py::module_& m, const char* name) {
  using C = nlhinf::HinfRegulator<P>;
  using L = Live<C>;
  constexpr int n = P::dof;
  auto cls =
      bind_controller<C>(m, name,
                         "Observer-based nonlinear H-infinity output feedback (33)-(34), weighted, with optional "
                         "integral action, friction compensation and torque limits with anti-windup.");
  cls.def(
         py::init([](py::handle nominal_arg, py::handle P_, py::handle Z, py::handle gamma, py::handle q_d,
                     py::object u_weight, py::object noise_weight, py::object torque_weight, py::object friction_weight,
                     py::object torque_limit, py::handle initial_estimate, py::handle friction_compensation,
                     py::handle anti_windup, py::handle integrator, py::handle period) {
           const P& nominal = object_arg<P>(nominal_arg, "nominal");
           const int nv = nominal.nv();
           auto o = C::Options::paper(nv);
           auto weight = [&](py::object h, const char* what, Vec<n>& out) {
             if (!h.is_none()) out = vec_arg<n>(h, what, nv);
           };
           weight(u_weight, "u_weight", o.u_weight);
           weight(noise_weight, "noise_weight", o.noise_weight);
           weight(torque_weight, "torque_weight", o.torque_weight);
           weight(friction_weight, "friction_weight", o.friction_weight);
           if (!torque_limit.is_none()) o.torque_limit = vec_arg<n>(torque_limit, "torque_limit", nv, true);
           if (!py::isinstance<py::str>(initial_estimate))
             throw py::type_error("initial_estimate: must be \"zero\" or \"measurement\"");
           const std::string ie = initial_estimate.cast<std::string>();
           if (ie == "zero") {
             o.initial_estimate = C::InitialEstimate::zero;
           } else if (ie == "measurement") {
             o.initial_estimate = C::InitialEstimate::measurement;
           } else {
             raise_parameter_error("initial_estimate", "'" + ie + "'", "must be \"zero\" or \"measurement\"");
           }
           o.friction_compensation = bool_arg(friction_compensation, "friction_compensation");
           o.anti_windup = bool_arg(anti_windup, "anti_windup");
           if (!py::isinstance<py::str>(integrator))
             throw py::type_error("integrator: must be \"rk4\" or \"exponential\"");
           const std::string in = integrator.cast<std::string>();
           if (in == "rk4") {
             o.integrator = C::Integrator::rk4;
           } else if (in == "exponential") {
             o.integrator = C::Integrator::exponential;
           } else {
             raise_parameter_error("integrator", "'" + in + "'", "must be \"rk4\" or \"exponential\"");
           }
           if (!period.is_none()) o.period = nlhinf::check::positive(real_arg(period, "period"), "period");
           return L(std::make_shared<const C>(nominal, gain_arg<C>(P_, "P", nv), gain_arg<C>(Z, "Z", nv),
                                              real_arg(gamma, "gamma"), vec_arg<n>(q_d, "q_d", nv), o));
         }),
         py::kw_only(), py::arg("nominal"), py::arg("P"), py::arg("Z"), py::arg("gamma"), py::arg("q_d"),
         py::arg("u_weight") = py::none(), py::arg("noise_weight") = py::none(), py::arg("torque_weight") = py::none(),
         py::arg("friction_weight") = py::none(), py::arg("torque_limit") = py::none(),
         py::arg("initial_estimate") = "zero", py::arg("friction_compensation") = false, py::arg("anti_windup") = true,
         py::arg("integrator") = "rk4", py::arg("period") = py::none())
      .def(
          "rhs",
          [](L& c, py::handle xi, py::handle y) {
            const int size = c.model->state_size();
            const typename C::State x = vec_arg<Dynamic>(xi, "xi", size);
            typename C::State d(size);
            c.model->rhs(c.data, x, vec_arg<n>(y, "y", c.model->nv()), d);
            return to_numpy(d);
          },
          py::arg("xi"), py::arg("y"), "Regulator state rate (33) for the measured absolute position y.")
      .def(
          "control",
          [](L& c, py::handle xi) {
            return to_numpy(c.model->control(c.data, vec_arg<Dynamic>(xi, "xi", c.model->state_size())));
          },
          py::arg("xi"), "u = -W_u^-2 g2(xi)^T P xi (34), before friction compensation and the torque limit.")
      .def(
          "torque",
          [](L& c, py::handle xi) {
            return to_numpy(c.model->torque(c.data, vec_arg<Dynamic>(xi, "xi", c.model->state_size())));
          },
          py::arg("xi"), "The absolute torque applied at xi: G(q_d) + u (+ F(v, s)), clipped to the torque limit.")
      .def_property_readonly("P", [](const L& c) { return to_numpy(c.model->P()); })
      .def_property_readonly("Z", [](const L& c) { return to_numpy(c.model->Z()); })
      .def_property_readonly("gamma", [](const L& c) { return c.model->gamma(); })
      .def_property_readonly("integral", [](const L& c) { return c.model->integral(); })
      .def_property_readonly("observer_gain", [](const L& c) { return to_numpy(c.model->observer_gain()); })
      .def_property_readonly("torque_limit", [](const L& c) { return to_numpy(c.model->options().torque_limit); })
      .def_property_readonly("u_weight", [](const L& c) { return to_numpy(c.model->options().u_weight); })
      .def_property_readonly("noise_weight", [](const L& c) { return to_numpy(c.model->options().noise_weight); })
      .def_property_readonly("torque_weight", [](const L& c) { return to_numpy(c.model->options().torque_weight); })
      .def_property_readonly("friction_weight", [](const L& c) { return to_numpy(c.model->options().friction_weight); })
      .def_property_readonly("initial_estimate",
                             [](const L& c) {
                               return std::string(c.model->options().initial_estimate == C::InitialEstimate::zero
                                                      ? "zero"
                                                      : "measurement");
                             })
      .def_property_readonly("friction_compensation",
                             [](const L& c) { return c.model->options().friction_compensation; })
      .def_property_readonly("anti_windup", [](const L& c) { return c.model->options().anti_windup; })
      .def_property_readonly(
          "integrator",
          [](const L& c) {
            return std::string(c.model->options().integrator == C::Integrator::rk4 ? "rk4" : "exponential");
          })
      .def_property_readonly("period",
                             [](const L& c) -> py::object {
                               const double T = c.model->options().period;
                               return T == 0.0 ? py::object(py::none()) : py::object(py::float_(T));
                             })
      .def_property_readonly(
          "rk4_dt_limit", [](const L& c) { return c.model->rk4_dt_limit(); },
          "RK4: the largest dt a step accepts (its decaying modes stay decaying); inf: any.")
      .def_property_readonly(
          "linearization", [](const L& c) { return to_numpy(c.model->linearization()); },
          "A_L = d(xi_dot)/d(xi) at (0, q_d), by central differences of the step's evaluation.")
      .def_property_readonly(
          "exponential_matrices",
          [](const L& c) {
            return py::make_tuple(to_numpy(c.model->exponential_phi1()), to_numpy(c.model->exponential_w1()),
                                  to_numpy(c.model->exponential_w2()));
          },
          "(T phi1(T A_L), W1, W2) of the exponential step (empty matrices for RK4).");
}

}  // namespace nlhinf_py
