// The baseline controllers on nlhinf._core's 2-DOF plants (templates in bind_baselines.hpp).
#include "bind_baselines.hpp"

namespace nlhinf_py {

void bind_baselines(py::module_& m) {
  bind_pid<TwoLinkArm>(m, "TwoLinkPID");
  bind_adrc<TwoLinkArm>(m, "TwoLinkADRC");
  bind_friction_observer<TwoLinkDahl>(m, "TwoLinkDahlFrictionObserverPD");
  bind_friction_observer<TwoLinkLuGre>(m, "TwoLinkLuGreFrictionObserverPD");
}

}  // namespace nlhinf_py
