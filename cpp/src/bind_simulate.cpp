// nlhinf._core's arm family (bind_family.hpp): the 2-DOF arm's plant for every friction model,
// the H∞ regulator and the friction observer on each plant with a friction state, and the
// closed loop and the batch over them.
#include "bind_family.hpp"

namespace nlhinf_py {

void bind_simulation(py::module_& m) {
  bind_family<TwoLinkArm>(m, "TwoLink", "the core", nlhinf::FrictionModels{});
  m.def(
      "check_implementation",
      [](py::handle delay, py::handle counts_per_rev, py::handle noise_rms, py::handle jitter, py::handle seed) {
        effects_arg(py::make_tuple(delay, counts_per_rev, noise_rms, jitter, seed));
      },
      py::arg("delay"), py::arg("counts_per_rev"), py::arg("noise_rms"), py::arg("jitter"), py::arg("seed"),
      "Checks implementation effects by the core's rules (sim/implementation.hpp): ParameterError naming the field.");
}

}  // namespace nlhinf_py
