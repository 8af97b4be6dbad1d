// One arm family's bindings, written once for every friction model of the core's list
// (nlhinf::FrictionModels): for an arm A and each model F, the plant A<F>Plant and, when F has a
// state, the controllers built on such a plant (A<F>HinfRegulator, A<F>FrictionObserverPD); then
// the module's simulate / simulate_batch, which find a plant's closed loop by its Python type in
// the family's table, and family(friction), which gives Python the classes of a friction model.
// nlhinf._core binds the 2-DOF arm's family (bind_simulate.cpp), nlhinf._urdf the URDF arms'.
#pragma once

#include <memory>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <vector>

#include "bind_baselines.hpp"
#include "bind_hinf.hpp"
#include "bind_simulate.hpp"

namespace nlhinf_py {

// Methods every plant offers to Python.
template <class P, class Cls>
void plant_methods(Cls& cls) {
  using State = typename P::State;
  constexpr int n = P::dof, nx = P::nx, nw = P::nw;
  cls.def_property_readonly("arm", &P::arm)
      .def_property_readonly("dof", &P::nv)
      .def_property_readonly("torque_limit", [](const P& p) { return to_numpy(p.torque_limit()); })
      .def(
          "rhs",
          [](const P& p, py::handle q_d, py::handle x, py::handle tau, py::handle w) {
            const int nv = p.nv();
            auto d = p.createData();
            State dx(3 * nv);
            p.rhs(d, vec_arg<n>(q_d, "q_d", nv), vec_arg<nx>(x, "x", 3 * nv), vec_arg<n>(tau, "tau", nv),
                  vec_arg<nw>(w, "w", 3 * nv), dx);
            return to_numpy(dx);
          },
          py::arg("q_d"), py::arg("x"), py::arg("tau"), py::arg("w"),
          "State rate of x = (e, v, s) for the absolute torque tau and w = (w0, w1, w2).")
      .def(
          "step",
          [](const P& p, py::handle q_d, py::handle x, py::handle tau, py::handle w, py::handle dt) {
            const int nv = p.nv();
            auto d = p.createData();
            State s = vec_arg<nx>(x, "x", 3 * nv);
            const auto qd = vec_arg<n>(q_d, "q_d", nv);
            const auto t = vec_arg<n>(tau, "tau", nv);
            const auto wv = vec_arg<nw>(w, "w", 3 * nv);
            p.step(d, qd, s, t, wv, check::positive(real_arg(dt, "dt"), "dt"));
            return to_numpy(s);
          },
          py::arg("q_d"), py::arg("x"), py::arg("tau"), py::arg("w"), py::arg("dt"),
          "x after one plant step of dt (RK4; for stiff friction the split exponential step, sub-stepped while "
          "bristles stick).")
      .def(
          "stored_energy",
          [](const P& p, py::handle q_d, py::handle x) {
            auto d = p.createData();
            return p.stored_energy(d, vec_arg<n>(q_d, "q_d", p.nv()), vec_arg<nx>(x, "x", 3 * p.nv()));
          },
          py::arg("q_d"), py::arg("x"));
}

// The plant class P = Plant<Arm, F<N>>, made from an arm and the run-time sized friction object
// FN = F<Dynamic> of nlhinf._core.
template <class P, class FN>
void bind_plant(py::module_& m, const std::string& name, const std::string& doc) {
  using Arm = typename P::Arm;
  py::class_<P> cls(m, name.c_str(), doc.c_str());
  cls.def(py::init([](py::handle arm_arg, py::handle friction_arg, py::handle torque_limit) {
            const Arm& arm = object_arg<Arm>(arm_arg, "arm");
            const FN& friction = object_arg<FN>(friction_arg, "friction");
            if (friction.nv() != arm.nv())  // before friction_as reads the arm's joint count of entries
              raise_parameter_error("friction", "<" + std::to_string(friction.nv()) + " joints>",
                                    "must have as many joints as the arm (" + std::to_string(arm.nv()) + ")");
            const auto limit = limit_arg<P::dof>(torque_limit, "torque_limit", arm.nv());
            if constexpr (std::is_same_v<FN, typename P::Friction>) {
              return P(arm, friction, limit);
            } else {
              return P(arm, friction_as<typename P::Friction>(friction), limit);
            }
          }),
          py::arg("arm"), py::arg("friction"), py::arg("torque_limit") = py::none());
  plant_methods<P>(cls);
}

// A bound plant type's closed loop and batch (bind_simulate.hpp), by the plant's Python type.
struct PlantLoops {
  std::string name;
  py::dict (*one)(py::handle, py::handle, py::handle, py::handle, py::handle, py::handle, py::handle, py::handle,
                  py::handle, py::handle);
  py::dict (*many)(py::sequence, py::handle, py::handle, py::handle, py::handle, py::handle, py::object, py::handle,
                   py::handle, py::handle, py::handle, py::handle);
};

template <class P>
PlantLoops loops_of(const std::string& name) {
  return {
      name,
      [](py::handle plant, py::handle controller, py::handle x0, py::handle dt, py::handle steps, py::handle every,
         py::handle w, py::handle bound, py::handle state0, py::handle fx) {
        return simulate_one(plant.cast<const P&>(), controller, x0, dt, steps, every, w, bound, state0, fx);
      },
      [](py::sequence plants, py::handle controller, py::handle x0, py::handle dt, py::handle steps, py::handle every,
         py::object ws, py::handle bound, py::handle threads, py::handle state0, py::handle fx, py::handle seeds) {
        return simulate_many<P>(plants, controller, x0, dt, steps, every, ws, bound, threads, state0, fx, seeds);
      }};
}

// What bind_family gives its module: the loops by plant type, and the family's classes by
// friction type.
struct __attribute__((visibility("hidden"))) Family {  // (hidden: it holds pybind11 objects)
  std::unordered_map<PyObject*, PlantLoops> loops;     // keys: the plant classes (alive with the module)
  py::dict classes;                                    // friction class -> {role: class}
  std::string plant_names;                             // "TwoLinkDahlPlant, TwoLinkLuGrePlant" for messages
};

template <class Arm, template <int> class F>
void bind_member(py::module_& m, const std::string& arm_name, Family& family) {
  using P = nlhinf::Plant<Arm, F<Arm::dof>>;
  using FN = F<nlhinf::Dynamic>;
  const std::string stem = arm_name + FN::name;
  bind_plant<P, FN>(m, stem + "Plant", "The " + arm_name + " arm with " + FN::name + " friction (plant.hpp).");
  py::dict roles;
  roles["Plant"] = m.attr((stem + "Plant").c_str());
  if constexpr (FN::has_state) {  // the designs that carry a friction state (friction/concept.hpp)
    bind_hinf<P>(m, (stem + "HinfRegulator").c_str());
    bind_friction_observer<P>(m, (stem + "FrictionObserverPD").c_str());
    roles["HinfRegulator"] = m.attr((stem + "HinfRegulator").c_str());
    roles["FrictionObserverPD"] = m.attr((stem + "FrictionObserverPD").c_str());
  }
  family.classes[py::type::of<FN>()] = roles;
  family.loops.emplace(py::type::of<P>().ptr(), loops_of<P>(stem + "Plant"));
  family.plant_names += (family.plant_names.empty() ? "" : ", ") + stem + "Plant";
}

// Binds the family of Arm (bound already, as arm_name + "Arm" or otherwise) into m; `where` names
// the module in messages ("the core", "nlhinf._urdf").
template <class Arm, template <int> class... F>
void bind_family(py::module_& m, const std::string& arm_name, const std::string& where, nlhinf::FrictionList<F...>) {
  auto family = std::make_shared<Family>();
  (bind_member<Arm, F>(m, arm_name, *family), ...);
  auto loops = [family, where](py::handle plant, const std::string& name) -> const PlantLoops& {
    auto it = family->loops.find(reinterpret_cast<PyObject*>(Py_TYPE(plant.ptr())));
    if (it == family->loops.end())
      throw py::type_error(name + ": must be a plant of " + where + " (" + family->plant_names + "), got " +
                           std::string(py::str(py::type::handle_of(plant).attr("__name__"))));
    return it->second;
  };
  m.def(
      "simulate",
      [loops](py::handle plant, py::handle controller, py::handle x0, py::handle dt, py::handle steps,
              py::handle control_every, py::handle disturbance, py::handle state_bound, py::handle state0,
              py::handle implementation) {
        return loops(plant, "plant")
            .one(plant, controller, x0, dt, steps, control_every, disturbance, state_bound, state0, implementation);
      },
      py::arg("plant"), py::arg("controller"), py::arg("x0"), py::arg("dt"), py::arg("steps"),
      py::arg("control_every") = 1, py::arg("disturbance") = py::none(), py::arg("state_bound") = 1e6,
      py::arg("controller_state0") = py::none(), py::arg("implementation") = py::none(),
      "One sampled-data closed loop from x0 = (e, v, s), the controller reset at its first measurement (or set to "
      "controller_state0), with the implementation effects (None or (delay, counts_per_rev, noise_rms, jitter, "
      "seed)); dict of t, x, c (controller state), y (measurement), u, tau with steps + 1 rows.");
  m.def(
      "simulate_batch",
      [loops](py::sequence plants, py::handle controller, py::handle x0, py::handle dt, py::handle steps,
              py::handle control_every, py::object disturbances, py::handle state_bound, py::handle threads,
              py::handle state0, py::handle implementation, py::handle seeds) {
        if (py::len(plants) < 1) raise_parameter_error("plants", "[]", "must hold at least one plant");
        py::object first = plant_at(plants, 0);
        return loops(first, "plants[0]")
            .many(plants, controller, x0, dt, steps, control_every, disturbances, state_bound, threads, state0,
                  implementation, seeds);
      },
      py::arg("plants"), py::arg("controller"), py::arg("x0"), py::arg("dt"), py::arg("steps"),
      py::arg("control_every") = 1, py::arg("disturbances") = py::none(), py::arg("state_bound") = 1e6,
      py::arg("threads") = 0, py::arg("controller_state0") = py::none(), py::arg("implementation") = py::none(),
      py::arg("seeds") = py::none(),
      "N closed-loop runs (plants[i], x0[i], disturbances[i]) of one controller on `threads` threads (0: all cores), "
      "GIL released, with the implementation effects (as simulate; run i's noise and jitter seed seeds[i], default "
      "seed + i); dict of t (steps+1,), t_runs (runs, steps+1; under jitter only), x, c, y, u, tau (runs, steps+1, .), "
      "diverged, rows, errors, threads.");
  m.def(
      "family",
      [family](py::handle friction) -> py::dict {
        py::object cls = py::reinterpret_borrow<py::object>(py::type::handle_of(friction));
        if (!family->classes.contains(cls))
          throw py::type_error("friction: must be a friction model of nlhinf._core, got " +
                               std::string(py::str(cls.attr("__name__"))));
        return family->classes[cls];
      },
      py::arg("friction"),
      "The classes this module binds for a friction model (an nlhinf._core friction object): {'Plant': ..., and "
      "for a model with a state 'HinfRegulator', 'FrictionObserverPD'}.");
}

}  // namespace nlhinf_py
