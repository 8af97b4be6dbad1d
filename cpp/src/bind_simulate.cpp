// nlhinf._core's arm family (bind_family.hpp): the 2-DOF arm's plant for every friction model,
// the H∞ regulator and the friction observer on each plant with a friction state, and the
// closed loop and the batch over them.
#include "bind_family.hpp"

namespace nlhinf_py {

void bind_simulation(py::module_& m) { bind_family<TwoLinkArm>(m, "TwoLink", "the core", nlhinf::FrictionModels{}); }

}  // namespace nlhinf_py
