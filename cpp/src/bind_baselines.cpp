// The baseline controllers on nlhinf._core's 2-DOF arm (templates in bind_baselines.hpp; the
// friction observer on each plant type is bound with its plant, bind_family.hpp) and their table.
#include "bind_baseline_table.hpp"
#include "bind_tracking.hpp"

namespace nlhinf_py {

void bind_baselines(py::module_& m) {
  bind_pid<TwoLinkArm>(m, "TwoLinkPID");
  bind_adrc<TwoLinkArm>(m, "TwoLinkADRC");
  bind_baseline_table<TwoLinkArm>(m);
  bind_tracking<TwoLinkArm>(m, "TwoLinkTracking");
}

}  // namespace nlhinf_py
