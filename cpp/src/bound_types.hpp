// The concrete models the Python modules offer, and the functions the binding translation units
// share: one place to add an arm, a friction model or a controller.
#pragma once

#include "convert.hpp"

namespace nlhinf_py {

// The friction models bound are the core's list, nlhinf::FrictionModels (friction/models.hpp).
// Each gets its Python class (nlhinf._core.<name>Friction, run-time sized, bind_models.cpp), and
// in each arm family (bind_family.hpp) a plant <Arm><name>Plant and, if it has a state, the
// controllers built on a plant of it (<Arm><name>HinfRegulator, <Arm><name>FrictionObserverPD).

using TwoLinkDahl = nlhinf::Plant<nlhinf::TwoLinkArm, nlhinf::DahlFriction<2>>;
using TwoLinkLuGre = nlhinf::Plant<nlhinf::TwoLinkArm, nlhinf::LuGreFriction<2>>;
using DahlN = nlhinf::DahlFriction<nlhinf::Dynamic>;
using LuGreN = nlhinf::LuGreFriction<nlhinf::Dynamic>;

void bind_models(py::module_& m);
void bind_controllers(py::module_& m);
void bind_baselines(py::module_& m);
void bind_simulation(py::module_& m);

// The controller behind a Python controller object of N joints (N = Dynamic for run-time
// joints), model shared; a TypeError naming the argument if it is not one.
template <int N>
nlhinf::AnyController<N> any_controller(py::handle controller, const std::string& name);

}  // namespace nlhinf_py
