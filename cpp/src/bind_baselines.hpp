// The baseline controllers' Python faces (PD + gravity, PID with anti-windup, friction observer
// + PD + gravity of issue #10, linear ADRC), for any arm or plant type: nlhinf._core instantiates them for
// the 2-DOF arm, nlhinf._urdf for URDF arms. Each gets the common controller face from
// bind_controller<C>() and its own constructor and properties here.
#pragma once

#include <limits>
#include <memory>
#include <string>

#include "bind_controller.hpp"
#include "nlhinf/control/adrc.hpp"

namespace nlhinf_py {

using namespace nlhinf;

inline AntiWindup anti_windup_arg(py::handle h) {
  const std::string s = str_arg(h, "anti_windup");
  if (s == "back_calculation") return AntiWindup::back_calculation;
  if (s == "conditional") return AntiWindup::conditional;
  if (s == "none") return AntiWindup::none;
  raise_parameter_error("anti_windup", "'" + s.substr(0, 40) + "'",
                        "must be 'back_calculation', 'conditional' or 'none'");
}

inline GravityCompensation gravity_arg(py::handle h) {
  const std::string s = str_arg(h, "gravity");
  if (s == "measured") return GravityCompensation::measured;
  if (s == "target") return GravityCompensation::target;
  if (s == "none") return GravityCompensation::none;
  raise_parameter_error("gravity", "'" + s.substr(0, 40) + "'",
                        "must be 'measured' (G(y)), 'target' (G(q_d)) or 'none'");
}

inline const char* name_of(AntiWindup a) {
  switch (a) {
    case AntiWindup::back_calculation:
      return "back_calculation";
    case AntiWindup::conditional:
      return "conditional";
    default:
      return "none";
  }
}

inline const char* name_of(GravityCompensation g) {
  switch (g) {
    case GravityCompensation::measured:
      return "measured";
    case GravityCompensation::target:
      return "target";
    default:
      return "none";
  }
}

template <class Arm>
void bind_pid(py::module_& m, const char* name) {
  using C = Pid<Arm>;
  using L = Live<C>;
  constexpr int n = C::dof;
  auto cls =
      bind_controller<C>(m, name, "PID with anti-windup and optional gravity compensation from the measured position.");
  cls.def(py::init([](py::handle arm_arg, py::handle q_d, py::handle kp, py::handle ki, py::handle kd, py::handle tf,
                      py::handle limit, py::handle anti_windup, py::handle tt, py::handle gravity) {
            const Arm& arm = object_arg<Arm>(arm_arg, "arm");
            const int nv = arm.nv();
            return L(std::make_shared<const C>(
                arm, vec_arg<n>(q_d, "q_d", nv), vec_arg<n>(kp, "kp", nv), vec_arg<n>(ki, "ki", nv),
                vec_arg<n>(kd, "kd", nv), vec_arg<n>(tf, "tf", nv), limit_arg<n>(limit, "torque_limit", nv),
                anti_windup_arg(anti_windup), limit_arg<n>(tt, "tt", nv), gravity_arg(gravity)));
          }),
          py::kw_only(), py::arg("arm"), py::arg("q_d"), py::arg("kp"), py::arg("ki"), py::arg("kd"), py::arg("tf"),
          py::arg("torque_limit") = py::none(), py::arg("anti_windup") = "back_calculation", py::arg("tt") = py::none(),
          py::arg("gravity") = "measured")
      .def_property_readonly("kp", [](const L& c) { return to_numpy(c.model->kp()); })
      .def_property_readonly("ki", [](const L& c) { return to_numpy(c.model->ki()); })
      .def_property_readonly("kd", [](const L& c) { return to_numpy(c.model->kd()); })
      .def_property_readonly("tf", [](const L& c) { return to_numpy(c.model->tf()); })
      .def_property_readonly("tt", [](const L& c) { return to_numpy(c.model->tt()); })
      .def_property_readonly("torque_limit", [](const L& c) { return to_numpy(c.model->torque_limit()); })
      .def_property_readonly("anti_windup", [](const L& c) { return name_of(c.model->anti_windup()); })
      .def_property_readonly("gravity", [](const L& c) { return name_of(c.model->gravity()); });
}

template <class P>
void bind_friction_observer(py::module_& m, const char* name) {
  using C = FrictionObserverPd<P>;
  using L = Live<C>;
  constexpr int n = C::dof;
  auto cls = bind_controller<C>(m, name,
                                "Friction observer (the nominal friction model driven by the estimated velocity) "
                                "with F-hat fed forward, plus PD + gravity compensation.");
  cls.def(py::init([](py::handle nominal_arg, py::handle q_d, py::handle kp, py::handle kd, py::handle tf,
                      py::handle ko, py::handle limit) {
            const P& nominal = object_arg<P>(nominal_arg, "nominal");
            const int nv = nominal.nv();
            return L(std::make_shared<const C>(nominal, vec_arg<n>(q_d, "q_d", nv), vec_arg<n>(kp, "kp", nv),
                                               vec_arg<n>(kd, "kd", nv), vec_arg<n>(tf, "tf", nv),
                                               vec_arg<n>(ko, "ko", nv), limit_arg<n>(limit, "torque_limit", nv)));
          }),
          py::kw_only(), py::arg("nominal"), py::arg("q_d"), py::arg("kp"), py::arg("kd"), py::arg("tf"), py::arg("ko"),
          py::arg("torque_limit") = py::none())
      .def(
          "estimate",
          [](L& c, py::handle state, py::handle y, py::handle dt) {
            const int nv = c.model->nv();
            typename C::State s = vec_arg<times(2, n)>(state, "state", 2 * nv);
            const double h = check::positive(real_arg(dt, "dt"), "dt");
            typename C::JointVec v(nv), F(nv);
            c.model->estimate(c.data, s, vec_arg<n>(y, "y", nv), h, v, F);
            return py::make_tuple(to_numpy(v), to_numpy(F));
          },
          py::arg("state"), py::arg("y"), py::arg("dt"),
          "(v_hat, F_hat) the controller uses at measurement y from the state (y_f, s_hat), period dt.")
      .def_property_readonly("kp", [](const L& c) { return to_numpy(c.model->kp()); })
      .def_property_readonly("kd", [](const L& c) { return to_numpy(c.model->kd()); })
      .def_property_readonly("tf", [](const L& c) { return to_numpy(c.model->tf()); })
      .def_property_readonly("ko", [](const L& c) { return to_numpy(c.model->ko()); })
      .def_property_readonly("torque_limit", [](const L& c) { return to_numpy(c.model->torque_limit()); });
}

template <class Arm>
void bind_pd_gravity(py::module_& m, const char* name) {
  using C = PdGravity<Arm>;
  using L = Live<C>;
  constexpr int n = C::dof;
  auto cls = bind_controller<C>(m, name, "PD + gravity compensation from the measured position.");
  cls.def(py::init(
              [](py::handle arm_arg, py::handle q_d, py::handle kp, py::handle kd, py::handle tf, py::handle limit) {
                const Arm& arm = object_arg<Arm>(arm_arg, "arm");
                const int nv = arm.nv();
                return L(std::make_shared<const C>(arm, vec_arg<n>(q_d, "q_d", nv), vec_arg<n>(kp, "kp", nv),
                                                   vec_arg<n>(kd, "kd", nv), vec_arg<n>(tf, "tf", nv),
                                                   limit_arg<n>(limit, "torque_limit", nv)));
              }),
          py::kw_only(), py::arg("arm"), py::arg("q_d"), py::arg("kp"), py::arg("kd"), py::arg("tf"),
          py::arg("torque_limit") = py::none())
      .def_property_readonly("kp", [](const L& c) { return to_numpy(c.model->kp()); })
      .def_property_readonly("kd", [](const L& c) { return to_numpy(c.model->kd()); })
      .def_property_readonly("tf", [](const L& c) { return to_numpy(c.model->tf()); })
      .def_property_readonly("torque_limit", [](const L& c) { return to_numpy(c.model->torque_limit()); });
}

template <class Arm>
void bind_adrc(py::module_& m, const char* name) {
  using C = Adrc<Arm>;
  using L = Live<C>;
  constexpr int n = C::dof;
  auto cls = bind_controller<C>(m, name,
                                "Linear ADRC (Gao 2003): an extended-state observer per joint, PD on the "
                                "estimates with the estimated disturbance cancelled, gravity feed-forward.");
  cls.def(py::init([](py::handle arm_arg, py::handle q_d, py::handle omega_o, py::handle omega_c, py::handle limit) {
            const Arm& arm = object_arg<Arm>(arm_arg, "arm");
            const int nv = arm.nv();
            return L(std::make_shared<const C>(arm, vec_arg<n>(q_d, "q_d", nv), vec_arg<n>(omega_o, "omega_o", nv),
                                               vec_arg<n>(omega_c, "omega_c", nv),
                                               limit_arg<n>(limit, "torque_limit", nv)));
          }),
          py::kw_only(), py::arg("arm"), py::arg("q_d"), py::arg("omega_o"), py::arg("omega_c"),
          py::arg("torque_limit") = py::none())
      .def_property_readonly("omega_o", [](const L& c) { return to_numpy(c.model->omega_o()); })
      .def_property_readonly("omega_c", [](const L& c) { return to_numpy(c.model->omega_c()); })
      .def_property_readonly("b0", [](const L& c) { return to_numpy(c.model->b0()); })
      .def_property_readonly("torque_limit", [](const L& c) { return to_numpy(c.model->torque_limit()); });
}

}  // namespace nlhinf_py
