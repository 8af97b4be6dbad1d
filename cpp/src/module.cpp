// The Python module nlhinf._core: the C++ core's models, controllers and simulator.
#include "bound_types.hpp"

PYBIND11_MODULE(_core, m) {
  namespace py = pybind11;
  m.doc() = "nlhinf C++ core: arms, friction models, plants, controllers and the sampled-data simulator";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const nlhinf::ArgumentError& e) {
      try {
        nlhinf_py::raise_parameter_error(e.name(), e.value(), e.rule());
      } catch (py::error_already_set& err) {
        err.restore();
      }
    }
  });
  nlhinf_py::bind_models(m);
  nlhinf_py::bind_controllers(m);
  nlhinf_py::bind_baselines(m);
  nlhinf_py::bind_simulation(m);
}
