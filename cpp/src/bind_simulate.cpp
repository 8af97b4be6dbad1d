// The sampled-data closed loop (sim/simulate.hpp) and the batch (sim/batch.hpp) for every plant
// type of nlhinf._core and every controller, with the GIL released while C++ runs.
#include "bind_simulate.hpp"

namespace nlhinf_py {

namespace {

[[noreturn]] void not_a_plant(py::handle p, const std::string& name) {
  throw py::type_error(name + ": must be a plant of the core (TwoLinkDahlPlant, TwoLinkLuGrePlant), got " +
                       std::string(py::str(py::type::handle_of(p).attr("__name__"))));
}

}  // namespace

void bind_simulation(py::module_& m) {
  m.def("simulate", [](py::handle plant, py::handle controller, py::handle x0, py::handle dt, py::handle steps,
                       py::handle control_every, py::handle disturbance, py::handle state_bound, py::handle state0) {
          if (py::isinstance<TwoLinkDahl>(plant))
            return simulate_one(plant.cast<const TwoLinkDahl&>(), controller, x0, dt, steps, control_every, disturbance,
                                state_bound, state0);
          if (py::isinstance<TwoLinkLuGre>(plant))
            return simulate_one(plant.cast<const TwoLinkLuGre&>(), controller, x0, dt, steps, control_every, disturbance,
                                state_bound, state0);
          not_a_plant(plant, "plant");
        }, py::arg("plant"), py::arg("controller"), py::arg("x0"), py::arg("dt"), py::arg("steps"),
        py::arg("control_every") = 1, py::arg("disturbance") = py::none(), py::arg("state_bound") = 1e6,
        py::arg("controller_state0") = py::none(),
        "One sampled-data closed loop from x0 = (e, v, s), the controller reset at its first measurement (or set to "
        "controller_state0); dict of t, x, c (controller state), u, tau with steps + 1 rows.");

  m.def("simulate_batch", [](py::sequence plants, py::handle controller, py::handle x0, py::handle dt, py::handle steps,
                             py::handle control_every, py::object disturbances, py::handle state_bound, py::handle threads,
                             py::handle state0) {
          if (py::len(plants) < 1) raise_parameter_error("plants", "[]", "must hold at least one plant");
          py::object first = plant_at(plants, 0);
          if (py::isinstance<TwoLinkDahl>(first))
            return simulate_many<TwoLinkDahl>(plants, controller, x0, dt, steps, control_every, disturbances, state_bound,
                                              threads, state0);
          if (py::isinstance<TwoLinkLuGre>(first))
            return simulate_many<TwoLinkLuGre>(plants, controller, x0, dt, steps, control_every, disturbances, state_bound,
                                               threads, state0);
          not_a_plant(first, "plants[0]");
        }, py::arg("plants"), py::arg("controller"), py::arg("x0"), py::arg("dt"), py::arg("steps"),
        py::arg("control_every") = 1, py::arg("disturbances") = py::none(), py::arg("state_bound") = 1e6,
        py::arg("threads") = 0, py::arg("controller_state0") = py::none(),
        "N closed-loop runs (plants[i], x0[i], disturbances[i]) of one controller on `threads` threads (0: all cores), "
        "GIL released; dict of t (steps+1,), x, c, u, tau (runs, steps+1, .), diverged, rows, errors, threads.");
}

}  // namespace nlhinf_py
