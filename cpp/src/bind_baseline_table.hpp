// m.baselines(): the classes of an arm's friction-independent controllers by role, so that
// Python asks the module for them (nlhinf.control.base.core_class) instead of building names.
#pragma once

#include "bind_baselines.hpp"
#include "bind_tracking.hpp"

namespace nlhinf_py {

// Binds m.baselines(): the arm's friction-independent controller classes by role, so Python asks
// the module for them instead of building class names ({'PDGravity': ..., 'PID': ..., 'ADRC': ...,
// 'Tracking': ...}; the tracking wrapper takes any controller of the arm).
template <class Arm>
void bind_baseline_table(py::module_& m) {
  m.def(
      "baselines",
      []() {
        py::dict d;
        d["PDGravity"] = py::type::of<Live<PdGravity<Arm>>>();
        d["PID"] = py::type::of<Live<Pid<Arm>>>();
        d["ADRC"] = py::type::of<Live<Adrc<Arm>>>();
        d["Tracking"] = py::type::of<Live<nlhinf::Tracking<Arm, nlhinf::AnyController<Arm::dof>>>>();
        return d;
      },
      "The classes of this module's friction-independent controllers: {'PDGravity': ..., 'PID': ..., 'ADRC': ..., "
      "'Tracking': ...}.");
}

}  // namespace nlhinf_py
