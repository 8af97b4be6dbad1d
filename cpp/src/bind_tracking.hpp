// The point-to-point tracking wrapper's Python face (control/tracking.hpp), for any arm: it wraps
// any bound controller of the same joints (its model shared, through AnyController).
#pragma once

#include <memory>

#include "bind_controller.hpp"
#include "nlhinf/control/tracking.hpp"

namespace nlhinf_py {

template <class Arm>
void bind_tracking(py::module_& m, const char* name) {
  constexpr int n = Arm::dof;
  using C = nlhinf::Tracking<Arm, nlhinf::AnyController<n>>;
  using L = Live<C>;
  auto cls = bind_controller<C>(m, name,
                                "A regulator about q_d tracking a minimum-jerk move from q0 to q_d (with the "
                                "model's inverse dynamics along the move as feed-forward).");
  cls.def(py::init([](py::handle inner, py::handle arm_arg, py::handle q0, py::handle duration, bool feedforward,
                      py::handle fv, py::handle fc, py::handle limit) {
            const Arm& arm = object_arg<Arm>(arm_arg, "arm");
            const int nv = arm.nv();
            return L(std::make_shared<const C>(any_controller<n>(inner, "controller"), arm, vec_arg<n>(q0, "q0", nv),
                                               real_arg(duration, "duration"), feedforward, vec_arg<n>(fv, "fv", nv),
                                               vec_arg<n>(fc, "fc", nv), limit_arg<n>(limit, "torque_limit", nv)));
          }),
          py::kw_only(), py::arg("controller"), py::arg("arm"), py::arg("q0"), py::arg("duration"),
          py::arg("feedforward"), py::arg("fv"), py::arg("fc"), py::arg("torque_limit") = py::none())
      .def(
          "reference",
          [](const L& c, py::handle t) {
            auto d = c.model->createData();
            c.model->reference(d, real_arg(t, "t"));
            return py::make_tuple(to_numpy(d.r), to_numpy(d.dr), to_numpy(d.ddr));
          },
          py::arg("t"), "(r, ṙ, r̈) of the move at time t.")
      .def_property_readonly("q0", [](const L& c) { return to_numpy(c.model->q0()); })
      .def_property_readonly("duration", [](const L& c) { return c.model->duration(); })
      .def_property_readonly("feedforward", [](const L& c) { return c.model->feedforward(); })
      .def_property_readonly("fv", [](const L& c) { return to_numpy(c.model->fv()); })
      .def_property_readonly("fc", [](const L& c) { return to_numpy(c.model->fc()); })
      .def_property_readonly("torque_limit", [](const L& c) { return to_numpy(c.model->torque_limit()); });
}

}  // namespace nlhinf_py
