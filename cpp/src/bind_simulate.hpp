// The sampled-data closed loop (sim/simulate.hpp) and the batch (sim/batch.hpp) of one plant
// type, for every controller of its joint count, with the GIL released while C++ runs: written
// once for the plants of nlhinf._core (bind_simulate.cpp) and of nlhinf._urdf (urdf/).
#pragma once

#include "bound_types.hpp"

namespace nlhinf_py {

using namespace nlhinf;

// The implementation effects (sim/implementation.hpp): None (none) or the tuple (delay,
// counts_per_rev, noise_rms, jitter, seed); the rules are ImplementationEffects::validate's.
inline ImplementationEffects effects_arg(py::handle h) {
  ImplementationEffects fx;
  if (h.is_none()) return fx;
  if (!py::isinstance<py::tuple>(h) || py::len(h) != 5)
    throw py::type_error("implementation: must be None or a tuple (delay, counts_per_rev, noise_rms, jitter, seed)");
  py::tuple t = h.cast<py::tuple>();
  fx.delay = static_cast<int>(int_arg(t[0], "delay", 0, ImplementationEffects::max_delay));
  fx.counts_per_rev = int_arg(t[1], "counts_per_rev", 0, ImplementationEffects::max_counts);
  fx.noise_rms = real_arg(t[2], "noise_rms");
  fx.jitter = real_arg(t[3], "jitter");
  fx.seed = static_cast<std::uint64_t>(int_arg(t[4], "seed", 0, std::numeric_limits<std::int64_t>::max()));
  fx.validate();
  return fx;
}

inline SimulationOptions options(py::handle dt, py::handle steps, py::handle control_every, py::handle state_bound,
                                 py::handle implementation) {
  SimulationOptions opt;
  opt.effects = effects_arg(implementation);
  opt.dt = real_arg(dt, "dt");
  opt.steps = int_arg(steps, "steps", 0, SimulationOptions::max_steps);
  opt.control_every = static_cast<int>(int_arg(control_every, "control_every", 1, std::numeric_limits<int>::max()));
  opt.state_bound = real_arg(state_bound, "state_bound");
  opt.validate();
  return opt;
}

// A disturbance argument: None, (3n,) held over the run, or (steps, 3n) one row per step.
inline DisturbanceSignal disturbance_arg(py::handle w, const std::string& name, std::int64_t steps, int nw,
                                         DoubleArray& keep) {
  if (w.is_none()) return {};
  py::array probe = py::array::ensure(w);
  if (!probe) PyErr_Clear();
  const bool constant = probe && probe.ndim() == 1;
  keep = checked_array(w, name, constant ? nw : steps, constant ? -1 : nw);
  if (!constant && steps == 0) return {};  // no rows: nothing is applied (and nothing may be read)
  return {keep.data(), constant ? 1 : steps};
}

// plants[i], with an IndexError (a sequence whose len() lies) as a TypeError naming plants.
inline py::object plant_at(py::sequence plants, py::ssize_t i) {
  try {
    return plants[i];
  } catch (py::error_already_set& e) {
    if (!e.matches(PyExc_IndexError)) throw;
    throw py::type_error("plants: len(plants) = " + std::to_string(py::len(plants)) + " but plants[" +
                         std::to_string(i) + "] raised IndexError: must be a list of plants");
  }
}

// Bytes of the samples of `runs` runs (C++ rows plus the numpy copies), with `workers` C++
// trajectories, checked against the machine's memory before anything is allocated.
inline void check_trajectory_memory(std::int64_t steps, std::int64_t runs, std::int64_t workers, int nx, int nc,
                                    int n) {
  const double row = 8.0 * (2 + nx + nc + 3 * n);  // t (per run under jitter), x, c, y, u, tau
  const double rows = static_cast<double>(steps) + 1.0;
  const double bytes = rows * row * (static_cast<double>(workers) + static_cast<double>(runs));
  check_memory(bytes, "steps", std::to_string(steps),
               "the samples of " + std::to_string(runs) + (runs == 1 ? " run" : " runs") + " of " +
                   std::to_string(steps) + " steps");
}

template <class P>
py::dict simulate_one(const P& plant, py::handle controller, py::handle x0, py::handle dt, py::handle steps,
                      py::handle control_every, py::handle disturbance, py::handle state_bound, py::handle state0,
                      py::handle implementation) {
  constexpr int nx = P::nx;  // (Dynamic for run-time joints: the sizes below are the plant's)
  const SimulationOptions opt = options(dt, steps, control_every, state_bound, implementation);
  const AnyController<P::dof> ctrl = any_controller<P::dof>(controller, "controller");
  const int n = plant.nv();
  const typename P::State x = vec_arg<nx>(x0, "x0", 3 * n);
  DoubleArray w_keep;
  const DisturbanceSignal w = disturbance_arg(disturbance, "disturbance", opt.steps, 3 * n, w_keep);
  auto cd = ctrl.createData();
  if (ctrl.nv() != n)
    raise_parameter_error("controller", std::to_string(ctrl.nv()) + " joints",
                          "must have as many joints as the plant (" + std::to_string(n) + ")");
  typename P::JointVec y0 = ctrl.target() + x.template head<P::dof>(n);
  if (w.data != nullptr) y0 += Eigen::Map<const typename P::JointVec>(w.data, n);
  Measurement(opt.effects).apply(y0, 0);  // the first measurement, as the loop's first tick sees it
  ctrl.reset(cd, y0);
  if (!state0.is_none()) ctrl.set_state(cd, vec_arg<Dynamic>(state0, "controller_state0", ctrl.state_size()));
  check_trajectory_memory(opt.steps, 1, 1, 3 * n, ctrl.state_size(), n);  // (nx is Dynamic for run-time joints)
  Trajectory<P> tr;
  tr.resize(opt.steps, plant.nv(), ctrl.state_size());
  auto pd = plant.createData();
  try {
    py::gil_scoped_release release;
    simulate_into(plant, pd, ctrl, cd, x, opt, w, tr);
  } catch (const DivergenceError& err) {
    raise_divergence(err);
  }
  py::dict d;
  d["t"] = to_numpy(tr.t);
  d["x"] = to_numpy(tr.x);
  d["c"] = to_numpy(tr.c);
  d["y"] = to_numpy(tr.y);
  d["u"] = to_numpy(tr.u);
  d["tau"] = to_numpy(tr.tau);
  return d;
}

template <class P>
py::dict simulate_many(py::sequence plants, py::handle controller, py::handle x0, py::handle dt, py::handle steps,
                       py::handle control_every, py::object disturbances, py::handle state_bound, py::handle threads,
                       py::handle state0, py::handle implementation, py::handle seeds) {
  const SimulationOptions opt = options(dt, steps, control_every, state_bound, implementation);
  const int nthreads = static_cast<int>(int_arg(threads, "threads", 0, 4096));
  const AnyController<P::dof> ctrl = any_controller<P::dof>(controller, "controller");
  const py::ssize_t runs = static_cast<py::ssize_t>(py::len(plants));
  if (runs < 1) raise_parameter_error("plants", "[]", "must hold at least one plant");
  const int n = ctrl.nv(), nx = 3 * n;
  check_trajectory_memory(opt.steps, runs, batch_threads(static_cast<std::size_t>(runs), nthreads), nx,
                          ctrl.state_size(), n);
  py::list plant_refs;  // the plants first: a wrong one is named before the arrays sized by their count
  for (py::ssize_t i = 0; i < runs; ++i) {
    const std::string idx = "[" + std::to_string(i) + "]";
    py::object p = plant_at(plants, i);
    if (!py::isinstance<P>(p))
      throw py::type_error("plants" + idx + ": must be a " + std::string(py::str(py::type::of<P>().attr("__name__"))) +
                           " like plants[0]");
    const int joints = p.cast<const P&>().nv();
    if (joints != n)
      raise_parameter_error("plants" + idx, std::to_string(joints) + " joints",
                            "must have as many joints as the controller (" + std::to_string(n) + ")");
    plant_refs.append(p);
  }
  {  // one row per plant: say so when the counts differ (before the shape message)
    py::array probe = py::array::ensure(x0);
    if (!probe) PyErr_Clear();
    if (probe && probe.ndim() == 2 && probe.shape(0) != runs)
      raise_parameter_error(
          "x0", "<array of shape " + shape_text(probe) + ">",
          "needs one row per plant: " + std::to_string(runs) + " plants, " + std::to_string(probe.shape(0)) + " rows");
  }
  const DoubleArray x0s = checked_array(x0, "x0", runs, nx);
  py::list ws = disturbances.is_none() ? py::list() : py::list(disturbances);
  if (!disturbances.is_none() && static_cast<py::ssize_t>(ws.size()) != runs)
    raise_parameter_error("disturbances", "<" + std::to_string(ws.size()) + " entries>",
                          "must be None or one entry per run (" + std::to_string(runs) + ")");
  const int nc = ctrl.state_size();
  // A default DoubleArray is an empty array, not a null handle: whether there is an initial
  // state is kept apart (reading c0.data() of the empty one read past its buffer).
  const bool has_c0 = !state0.is_none();
  DoubleArray c0;
  if (has_c0) c0 = checked_array(state0, "controller_state0", runs, nc);
  // The runs' noise and jitter seeds: seeds[i], or the implementation's seed + i.
  std::vector<std::uint64_t> run_seeds(static_cast<std::size_t>(runs));
  if (seeds.is_none()) {
    for (py::ssize_t i = 0; i < runs; ++i) run_seeds[i] = opt.effects.seed + static_cast<std::uint64_t>(i);
  } else {
    if (!py::isinstance<py::sequence>(seeds) || py::len(seeds) != static_cast<std::size_t>(runs))
      throw py::type_error("seeds: must be None or a sequence of one integer per run (" + std::to_string(runs) + ")");
    py::sequence seq = seeds.cast<py::sequence>();
    for (py::ssize_t i = 0; i < runs; ++i)
      run_seeds[i] = static_cast<std::uint64_t>(
          int_arg(seq[i], "seeds[" + std::to_string(i) + "]", 0, std::numeric_limits<std::int64_t>::max()));
  }
  std::vector<BatchRun<P>> batch(static_cast<std::size_t>(runs));
  std::vector<DoubleArray> keep(static_cast<std::size_t>(runs));  // checked arrays, alive until the runs end
  for (py::ssize_t i = 0; i < runs; ++i) {
    const std::string idx = "[" + std::to_string(i) + "]";
    batch[i].plant = &plant_refs[static_cast<std::size_t>(i)].cast<const P&>();
    batch[i].x0 = Eigen::Map<const typename P::State>(x0s.data() + i * nx, nx);
    batch[i].seed = run_seeds[static_cast<std::size_t>(i)];
    if (has_c0) batch[i].controller_state0 = c0.data() + i * nc;
    if (disturbances.is_none()) continue;
    if (i > 0 && ws[i].is(ws[i - 1])) {  // the same object for several runs: checked once
      batch[i].disturbance = batch[i - 1].disturbance;
      continue;
    }
    batch[i].disturbance = disturbance_arg(ws[i], "disturbances" + idx, opt.steps, 3 * n, keep[i]);
  }
  const py::ssize_t rows = opt.steps + 1;
  auto slab = [&](py::ssize_t cols) { return py::array_t<double>({runs, rows, cols}); };
  py::array_t<double> x = slab(nx), c = slab(nc), u = slab(n), tau = slab(n), y = slab(n);
  const bool jittered = opt.effects.jittered();
  py::array_t<double> t_runs = jittered ? py::array_t<double>({runs, rows}) : py::array_t<double>(0);
  const BatchOutput out{x.mutable_data(),   c.mutable_data(), u.mutable_data(),
                        tau.mutable_data(), y.mutable_data(), jittered ? t_runs.mutable_data() : nullptr};
  std::vector<RunStatus> status;
  {
    py::gil_scoped_release release;
    status = simulate_batch(batch, ctrl, opt, out, nthreads);
  }
  py::array_t<double> t(rows);
  for (py::ssize_t k = 0; k < rows; ++k) t.mutable_data()[k] = static_cast<double>(k) * opt.dt;
  py::array_t<bool> diverged(runs);
  py::array_t<std::int64_t> filled(runs);
  py::list errors;
  for (py::ssize_t i = 0; i < runs; ++i) {
    const RunStatus& s = status[static_cast<std::size_t>(i)];
    diverged.mutable_data()[i] = s.diverged;
    filled.mutable_data()[i] = s.rows;
    if (!s.diverged) {
      errors.append(py::none());
      continue;
    }
    py::array_t<double> last(static_cast<py::ssize_t>(s.last_state.size()));
    std::copy(s.last_state.begin(), s.last_state.end(), last.mutable_data());
    errors.append(py::make_tuple(s.message, s.time, s.component, last));
  }
  py::dict d;
  d["t"] = t;
  if (jittered) d["t_runs"] = t_runs;  // (runs, steps + 1): each run's real row times
  d["x"] = x;
  d["c"] = c;
  d["y"] = y;
  d["u"] = u;
  d["tau"] = tau;
  d["diverged"] = diverged;
  d["rows"] = filled;
  d["errors"] = errors;
  d["threads"] = batch_threads(static_cast<std::size_t>(runs), nthreads);
  return d;
}

}  // namespace nlhinf_py
