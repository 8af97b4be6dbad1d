// What every bound controller shares: its Python class (a Live<C>: the shared model and its own
// data) with the real-time step, reset, state, copy and labels, registered so that the simulator's
// any_controller<N>() recognizes it. A translation unit that binds a controller calls
// bind_controller<C>() and adds the controller's own constructor and properties.
#pragma once

#include <cmath>
#include <functional>
#include <optional>
#include <vector>

#include "bound_types.hpp"

namespace nlhinf_py {

template <int N>
using Recognizer = std::function<std::optional<nlhinf::AnyController<N>>(py::handle)>;

// The recognizers of the bound controller classes of N joints (N = Dynamic: run-time joints).
template <int N>
std::vector<Recognizer<N>>& controller_registry();

// A state or measurement given to a controller from outside must lie within its checked step's
// bound, or every later step would be refused.
template <class V>
void within_bound(const V& v, const char* name, double bound) {
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (!(std::abs(v[i]) <= bound))
      raise_parameter_error(name, nlhinf::check::show(v),
                            "every entry must lie within state_bound = " + nlhinf::check::show(bound));
}

template <class C>
py::class_<Live<C>> bind_controller(py::module_& m, const char* name, const char* doc) {
  using L = Live<C>;
  constexpr int n = C::dof;
  controller_registry<n>().push_back([](py::handle h) -> std::optional<nlhinf::AnyController<n>> {
    if (!py::isinstance<L>(h)) return std::nullopt;
    return nlhinf::AnyController<n>(h.cast<const L&>().model);
  });
  py::class_<L> cls(m, name, doc);
  cls.def(
         "step",
         [](L& c, py::handle y, py::handle dt) {
           // y: type and shape here; a non-finite or out-of-bound y is checked_step's to refuse, as a
           // ControllerFault (what a real-time loop catches), not a ParameterError.
           const int nv = c.model->nv();
           const DoubleArray ya = real_array(y, "y", nv, -1);
           const nlhinf::Vec<n> yv = Eigen::Map<const nlhinf::Vec<n>>(ya.data(), nv);
           const double h = nlhinf::check::positive(real_arg(dt, "dt"), "dt");
           const bool first = !c.started;
           if (first) c.model->reset(c.data, yv);
           try {
             const auto& tau = nlhinf::checked_step(*c.model, c.data, c.saved, yv, h, c.state_bound);
             c.started = true;
             return to_numpy(tau);
           } catch (const nlhinf::ControllerFault& e) {
             if (first) c.model->reset(c.data, c.model->target());  // a refused first step does not start it
             py::object cls = py::module_::import("nlhinf.errors").attr("ControllerFault");
             PyErr_SetString(cls.ptr(), e.what());
             throw py::error_already_set();
           }
         },
         py::arg("y"), py::arg("dt"),
         "The torque to hold for dt from the measured absolute position y, then the state advanced by dt. "
         "The first step after construction or reset() starts the controller at y. Raises ControllerFault "
         "(state unchanged) instead of returning a non-finite torque or leaving the state bound.")
      .def_property(
          "state_bound", [](const L& c) { return c.state_bound; },
          [](L& c, py::handle b) {
            c.state_bound = nlhinf::check::positive(real_arg(b, "state_bound"), "state_bound");
          })
      .def(
          "reset",
          [](L& c, py::object y0) {
            if (y0.is_none()) {
              c.started = false;
              c.model->reset(c.data, c.model->target());
            } else {
              const nlhinf::Vec<n> y = vec_arg<n>(y0, "y0", c.model->nv());
              within_bound(y, "y0", c.state_bound);
              c.model->reset(c.data, y);
              c.started = true;
            }
          },
          py::arg("y0") = py::none(), "Back to the initial state (at y0, or at the next step's y).")
      .def(
          "set_state",
          [](L& c, py::handle s) {
            const Eigen::VectorXd state = vec_arg<nlhinf::Dynamic>(s, "state", c.model->state_size());
            within_bound(state, "state", c.state_bound);
            c.model->set_state(c.data, state);
            c.started = true;
          },
          py::arg("state"), "Set the state (state_size entries, each within ±state_bound).")
      .def_property_readonly("state", [](const L& c) { return to_numpy(c.model->state(c.data)); })
      .def_property_readonly("started", [](const L& c) { return c.started; })
      .def_property_readonly("state_labels",
                             [](const L& c) {
                               std::vector<std::string> labels;
                               for (int i = 0; i < c.model->state_size(); ++i)
                                 labels.push_back(c.model->state_label(i));
                               return labels;
                             })
      .def_property_readonly("q_d", [](const L& c) { return to_numpy(c.model->target()); })
      .def_property_readonly("equilibrium_torque", [](const L& c) { return to_numpy(c.model->equilibrium_torque()); })
      .def(
          "copy", [](const L& c) { return L(c); }, "An independent controller: the same model, a copy of the state.");
  return cls;
}

}  // namespace nlhinf_py
