// Controllers: the H∞ regulator (33)–(34) on each plant type and PD + gravity (bind_controller.hpp
// gives each its common face); any_controller<N>() turns a Python controller into the
// AnyController the simulator runs.
#include "bind_controller.hpp"

namespace nlhinf_py {

using namespace nlhinf;

namespace {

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

template <int N>
std::vector<Recognizer<N>>& controller_registry() {
  static std::vector<Recognizer<N>> r;
  return r;
}
template std::vector<Recognizer<2>>& controller_registry<2>();
template std::vector<Recognizer<Dynamic>>& controller_registry<Dynamic>();

template <int N>
AnyController<N> any_controller(py::handle controller, const std::string& name) {
  for (const auto& recognize : controller_registry<N>())
    if (auto c = recognize(controller)) return *c;
  throw py::type_error(name + ": must be a controller of the core for this plant's joints (HinfRegulator, PDGravity, "
                       "...), got " + std::string(py::str(py::type::handle_of(controller).attr("__name__"))));
}
template AnyController<2> any_controller<2>(py::handle, const std::string&);
template AnyController<Dynamic> any_controller<Dynamic>(py::handle, const std::string&);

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
