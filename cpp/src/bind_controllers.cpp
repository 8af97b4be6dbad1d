// Controllers: the H∞ regulator (33)–(34) on each plant type and PD + gravity. Each Python
// controller object is a Live<C> (a shared model and its own data); any_controller_2() turns
// one into the AnyController the simulator runs.
#include <functional>
#include <optional>

#include "bound_types.hpp"

namespace nlhinf_py {

using namespace nlhinf;

namespace {

// Recognizers of the bound controller classes of 2 joints, in registration order.
using Recognizer = std::function<std::optional<AnyController<2>>(py::handle)>;
std::vector<Recognizer>& registry_2() {
  static std::vector<Recognizer> r;
  return r;
}

// The methods every controller has: the real-time step, reset, state, copy and labels.
template <class C>
py::class_<Live<C>> bind_controller(py::module_& m, const char* name, const char* doc) {
  using L = Live<C>;
  constexpr int n = C::dof;
  registry_2().push_back([](py::handle h) -> std::optional<AnyController<2>> {
    if (!py::isinstance<L>(h)) return std::nullopt;
    return AnyController<2>(h.cast<const L&>().model);
  });
  py::class_<L> cls(m, name, doc);
  cls.def("step", [](L& c, py::handle y, py::handle dt) {
        const Vec<n> yv = vec_arg<n>(y, "y");
        const double h = check::positive(real_arg(dt, "dt"), "dt");
        if (!c.started) {
          c.model->reset(c.data, yv);
          c.started = true;
        }
        try {
          return to_numpy(checked_step(*c.model, c.data, c.saved, yv, h, c.state_bound));
        } catch (const ControllerFault& e) {
          py::object cls = py::module_::import("nlhinf.errors").attr("ControllerFault");
          PyErr_SetString(cls.ptr(), e.what());
          throw py::error_already_set();
        }
      }, py::arg("y"), py::arg("dt"),
      "The torque to hold for dt from the measured absolute position y, then the state advanced by dt. "
      "The first step after construction or reset() starts the controller at y. Raises ControllerFault "
      "(state unchanged) instead of returning a non-finite torque or leaving the state bound.")
      .def_property("state_bound", [](const L& c) { return c.state_bound; },
                    [](L& c, py::handle b) { c.state_bound = check::positive(real_arg(b, "state_bound"), "state_bound"); })
      .def("reset", [](L& c, py::object y0) {
        if (y0.is_none()) {
          c.started = false;
          c.model->reset(c.data, c.model->target());
        } else {
          c.model->reset(c.data, vec_arg<n>(y0, "y0"));
          c.started = true;
        }
      }, py::arg("y0") = py::none(), "Back to the initial state (at y0, or at the next step's y).")
      .def("set_state", [](L& c, py::handle s) {
        c.model->set_state(c.data, vec_arg<Dynamic>(s, "state", c.model->state_size()));
        c.started = true;
      }, py::arg("state"))
      .def_property_readonly("state", [](const L& c) { return to_numpy(c.model->state(c.data)); })
      .def_property_readonly("started", [](const L& c) { return c.started; })
      .def_property_readonly("state_labels", [](const L& c) {
        std::vector<std::string> labels;
        for (int i = 0; i < c.model->state_size(); ++i) labels.push_back(c.model->state_label(i));
        return labels;
      })
      .def_property_readonly("q_d", [](const L& c) { return to_numpy(c.model->target()); })
      .def_property_readonly("equilibrium_torque", [](const L& c) { return to_numpy(c.model->equilibrium_torque()); })
      .def("copy", [](const L& c) { return L(c); }, "An independent controller: the same model, a copy of the state.");
  return cls;
}

template <class P>
void bind_hinf(py::module_& m, const char* name) {
  using C = HinfRegulator<P>;
  using L = Live<C>;
  constexpr int nx = P::nx;
  auto cls = bind_controller<C>(m, name, "Observer-based nonlinear H-infinity output feedback (33)-(34).");
  cls.def(py::init([](const P& nominal, py::handle P_, py::handle Z, py::handle gamma, py::handle q_d) {
        return L(std::make_shared<const C>(nominal, mat_arg<nx>(P_, "P"), mat_arg<nx>(Z, "Z"), real_arg(gamma, "gamma"),
                                           vec_arg<P::dof>(q_d, "q_d")));
      }), py::kw_only(), py::arg("nominal"), py::arg("P"), py::arg("Z"), py::arg("gamma"), py::arg("q_d"))
      .def("rhs", [](L& c, py::handle xi, py::handle y) {
        typename P::State d;
        c.model->rhs(c.data, vec_arg<nx>(xi, "xi"), vec_arg<P::dof>(y, "y"), d);
        return to_numpy(d);
      }, py::arg("xi"), py::arg("y"), "Regulator state rate (33) for the measured absolute position y.")
      .def("control", [](L& c, py::handle xi) { return to_numpy(c.model->control(c.data, vec_arg<nx>(xi, "xi"))); },
           py::arg("xi"), "u = -g2(xi)^T P xi (34).")
      .def_property_readonly("P", [](const L& c) { return to_numpy(c.model->P()); })
      .def_property_readonly("Z", [](const L& c) { return to_numpy(c.model->Z()); })
      .def_property_readonly("gamma", [](const L& c) { return c.model->gamma(); });
}

}  // namespace

AnyController<2> any_controller_2(py::handle controller, const std::string& name) {
  for (const auto& recognize : registry_2())
    if (auto c = recognize(controller)) return *c;
  throw py::type_error(name + ": must be a controller of the 2-joint core (HinfRegulator, PDGravity, ...), got " +
                       std::string(py::str(py::type::handle_of(controller).attr("__name__"))));
}

void bind_controllers(py::module_& m) {
  bind_hinf<TwoLinkDahl>(m, "TwoLinkDahlHinfRegulator");
  bind_hinf<TwoLinkLuGre>(m, "TwoLinkLuGreHinfRegulator");

  using PD = PdGravity<TwoLinkArm>;
  auto pd = bind_controller<PD>(m, "TwoLinkPDGravity", "PD + gravity compensation from the measured position.");
  pd.def(py::init([](const TwoLinkArm& arm, py::handle q_d, py::handle kp, py::handle kd, py::handle tf, py::object limit) {
       const Vec2 lim = limit.is_none() ? Vec2::Constant(std::numeric_limits<double>::infinity()).eval()
                                        : vec_arg<2>(limit, "torque_limit", 2, true);
       return Live<PD>(std::make_shared<const PD>(arm, vec_arg<2>(q_d, "q_d"), vec_arg<2>(kp, "kp"), vec_arg<2>(kd, "kd"),
                                                  vec_arg<2>(tf, "tf"), lim));
     }), py::kw_only(), py::arg("arm"), py::arg("q_d"), py::arg("kp"), py::arg("kd"), py::arg("tf"),
     py::arg("torque_limit") = py::none())
      .def_property_readonly("kp", [](const Live<PD>& c) { return to_numpy(c.model->kp()); })
      .def_property_readonly("kd", [](const Live<PD>& c) { return to_numpy(c.model->kd()); })
      .def_property_readonly("tf", [](const Live<PD>& c) { return to_numpy(c.model->tf()); })
      .def_property_readonly("torque_limit", [](const Live<PD>& c) { return to_numpy(c.model->torque_limit()); });
}

}  // namespace nlhinf_py
