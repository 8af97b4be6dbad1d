// Controllers: PD + gravity (bind_controller.hpp gives each its common face; the H∞ regulator on
// each plant type is bound with its plant, bind_family.hpp); any_controller<N>() turns a Python
// controller into the AnyController the simulator runs.
#include "bind_baselines.hpp"
#include "bind_hinf.hpp"

namespace nlhinf_py {

using namespace nlhinf;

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
  throw py::type_error(name +
                       ": must be a controller of the core for this plant's joints (HinfRegulator, PDGravity, "
                       "...), got " +
                       std::string(py::str(py::type::handle_of(controller).attr("__name__"))));
}
template AnyController<2> any_controller<2>(py::handle, const std::string&);
template AnyController<Dynamic> any_controller<Dynamic>(py::handle, const std::string&);

void bind_controllers(py::module_& m) { bind_pd_gravity<TwoLinkArm>(m, "TwoLinkPDGravity"); }

}  // namespace nlhinf_py
