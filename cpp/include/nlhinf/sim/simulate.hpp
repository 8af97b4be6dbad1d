// The sampled-data closed loop of any plant and any controller (control/controller.hpp),
// written once.
//
// At each controller tick t_k: y_k = q(t_k) + w0 (then the implementation effects' noise and
// quantization, sim/implementation.hpp), the controller returns τ_k from its state at t_k and
// advances its state over the controller period; τ_k clipped to the plant's torque limits is
// held (zero-order hold) from t_k, or d ticks later with a computation delay of d samples; the
// plant advances by steps of dt (of T_k/control_every under tick jitter) with τ and the
// disturbance row held. Samples are recorded at row k = 0..steps (time k·dt; its real time in t
// under jitter): the plant state, the controller state at the last tick before the step (the one
// that produced the torque held from then when there is no delay), the measurement y the
// controller last received, u = τ − τ_eq (τ_eq the controller's equilibrium_torque()) and the
// applied τ. Row `steps` holds the torque applied from t_N (the controller is stepped once more,
// past the horizon).
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "nlhinf/check.hpp"
#include "nlhinf/sim/divergence.hpp"
#include "nlhinf/sim/implementation.hpp"

namespace nlhinf {

struct SimulationOptions {
  double dt = 1e-3;               // plant step [s], > 0
  std::int64_t steps = 20000;     // plant steps, in [0, max_steps]
  int control_every = 1;          // controller period = control_every · dt, ≥ 1
  double state_bound = 1e6;       // |any state| beyond this stops the run, > 0
  ImplementationEffects effects;  // delay, quantization, noise, jitter (none by default)

  // Enough for a day at 1 kHz; keeps every size computation (rows · columns · 8 bytes) far from overflow.
  static constexpr std::int64_t max_steps = std::int64_t{1} << 31;

  void validate() const {
    check::positive(dt, "dt");
    check::count(steps, 0, max_steps, "steps");
    check::count(control_every, 1, std::numeric_limits<int>::max(), "control_every");
    check::positive(state_bound, "state_bound");
    if (!std::isfinite(static_cast<double>(steps) * dt)) check::fail("dt", check::show(dt), "steps·dt must be finite");
    effects.validate();
  }
};

// Disturbance w = (w0, w1, w2) over a run: one row held over all steps (rows == 1) or one row
// per plant step, held on [t_k, t_{k+1}). Row-major data, nw columns; not owned.
struct DisturbanceSignal {
  const double* data = nullptr;  // nullptr: no disturbance
  std::int64_t rows = 0;
};

// Samples at t_k = k·dt, k = 0..steps, row-major so each row is one sample.
template <class PlantT>
struct Trajectory {
  static constexpr int n = PlantT::dof;
  static constexpr int nx = PlantT::nx;
  template <int C>
  using Rows = Eigen::Matrix<double, Eigen::Dynamic, C, C == 1 ? Eigen::ColMajor : Eigen::RowMajor>;
  Eigen::VectorXd t;  // time of the row [s]: k·dt, or the real time under tick jitter
  Rows<nx> x;         // plant state (e, v, s)
  Rows<Dynamic> c;    // controller state at the last tick (before its step)
  Rows<n> y;          // the measurement the controller received at the last tick
  Rows<n> u;          // τ − τ_eq held on [t_k, t_{k+1})
  Rows<n> tau;        // applied torque (after the plant's limits)
  Rows<n> pending;    // scratch: the delay line of computed torques (max_delay + 1 rows)

  void resize(std::int64_t steps, int joints, int controller_states) {
    check::count(steps, 0, SimulationOptions::max_steps, "steps");
    const Eigen::Index rows = static_cast<Eigen::Index>(steps + 1);
    t.resize(rows);
    x.resize(rows, 3 * joints);
    c.resize(rows, controller_states);
    y.resize(rows, joints);
    u.resize(rows, joints);
    pending.resize(ImplementationEffects::max_delay + 1, joints);
    tau.resize(rows, joints);
  }
};

// Label of component i of the plant state (e, v, s), 1-based joints.
template <class PlantT>
std::string plant_state_label(int i, int n) {
  static const char* blocks[] = {"e", "v", PlantT::Friction::state_name};
  return std::string(blocks[i / n]) + std::to_string(i % n + 1);
}

// Runs the closed loop from the plant state x0 and the controller's current data (reset it with
// the first measurement before, see Controller::reset). out must be resized to opt.steps with
// the controller's state size beforehand: no allocation happens here. Throws ArgumentError if
// the initial states are not within ±state_bound, and DivergenceError when a plant or controller
// state leaves [−state_bound, state_bound] or is not finite.
template <class PlantT, class ControllerT>
void simulate_into(const PlantT& plant, typename PlantT::Data& pd, const ControllerT& ctrl,
                   typename ControllerT::Data& cd, const typename PlantT::State& x0, const SimulationOptions& opt,
                   const DisturbanceSignal& w_signal, Trajectory<PlantT>& out) {
  using JointVec = typename PlantT::JointVec;
  using State = typename PlantT::State;
  using Disturbance = typename PlantT::Disturbance;
  const int n = plant.nv();
  const int nx = plant.state_size();
  const int nc = ctrl.state_size();
  const std::int64_t nw = 3 * n;

  // The run starts inside the region it is held to (states finite and within ±state_bound).
  if (const int i = first_out_of_bounds(x0, opt.state_bound); i >= 0)
    check::fail("x0", plant_state_label<PlantT>(i, n) + " = " + check::show(x0[i]),
                "the initial plant state must be finite and within state_bound = " + check::show(opt.state_bound));
  if (const int i = first_out_of_bounds(ctrl.state(cd), opt.state_bound); i >= 0)
    check::fail("controller_state0", ctrl.state_label(i) + " = " + check::show(ctrl.state(cd)[i]),
                "the initial controller state must be finite and within state_bound = " + check::show(opt.state_bound));

  const double dt = opt.dt;
  const double tc = opt.control_every * dt;
  const ImplementationEffects& fx = opt.effects;
  const Measurement measure(fx);
  const int delay = fx.delay;
  const JointVec& q_d = ctrl.target();
  const JointVec& tau_eq = ctrl.equilibrium_torque();
  State x = x0;
  JointVec tau = tau_eq, u = JointVec::Zero(n), y(n), computed(n), idle = tau_eq;
  plant.saturate(idle);  // what the actuator holds until the first delayed torque arrives
  Disturbance w = Disturbance::Zero(nw);
  double t_tick = 0.0, h = dt;  // the last tick's (real) time and the plant step until the next
  std::int64_t row_tick = 0;    // its row

  // The tick of row k (k a multiple of control_every): measure, step the controller, apply the
  // torque due now (formulation §11: the implemented loop).
  auto control = [&](std::int64_t k) {
    const std::int64_t tick = k / opt.control_every;
    y = q_d + x.template segment<PlantT::dof>(0, n) + w.template segment<PlantT::dof>(0, n);
    measure.apply(y, tick);
    out.c.row(k) = ctrl.state(cd).transpose();
    try {
      computed = ctrl.step(cd, y, tc);
    } catch (const ArgumentError& e) {
      // A controller refuses its period as "dt"; what the caller gave is dt·control_every.
      if (e.name() != "dt" || opt.control_every == 1) throw;
      throw ArgumentError("dt*control_every", e.value(), e.rule());
    }
    plant.saturate(computed);
    if (delay == 0) {
      tau = computed;
    } else {
      out.pending.row(tick % (delay + 1)) = computed.transpose();
      if (tick >= delay)
        tau = out.pending.row((tick - delay) % (delay + 1)).transpose();
      else
        tau = idle;
    }
    u = tau - tau_eq;
    if (fx.jittered()) {
      const double next = (static_cast<double>(tick + 1) + effects::tick_offset(fx, tick + 1)) * tc;
      t_tick = (static_cast<double>(tick) + effects::tick_offset(fx, tick)) * tc;
      h = (next - t_tick) / opt.control_every;
      row_tick = k;
    }
  };
  auto record = [&](std::int64_t k) {
    out.t[k] = fx.jittered() ? t_tick + static_cast<double>(k - row_tick) * h : static_cast<double>(k) * dt;
    out.x.row(k) = x.transpose();
    out.y.row(k) = y.transpose();
    out.u.row(k) = u.transpose();
    out.tau.row(k) = tau.transpose();
  };
  auto check = [&](std::int64_t k) {
    const int bad_x = first_out_of_bounds(x, opt.state_bound);
    const int bad_c = bad_x < 0 ? first_out_of_bounds(ctrl.state(cd), opt.state_bound) : -1;
    if (bad_x < 0 && bad_c < 0) return;
    const std::string label = bad_x >= 0 ? plant_state_label<PlantT>(bad_x, n) : ctrl.state_label(bad_c);
    const double value = bad_x >= 0 ? x[bad_x] : ctrl.state(cd)[bad_c];
    std::vector<double> last(static_cast<std::size_t>(nx + nc));
    for (int i = 0; i < nx; ++i) last[i] = out.x(k - 1, i);
    for (int i = 0; i < nc; ++i) last[nx + i] = out.c(k - 1, i);
    throw DivergenceError(static_cast<double>(k) * dt, label, value, std::move(last));  // (nominal time)
  };

  for (std::int64_t k = 0; k < opt.steps; ++k) {
    if (w_signal.data != nullptr) {
      const std::int64_t row = w_signal.rows == 1 ? 0 : k;
      w = Eigen::Map<const Disturbance>(w_signal.data + row * nw, nw);
    }
    if (k % opt.control_every == 0) {
      control(k);
    } else {
      out.c.row(k) = out.c.row(k - 1);
    }
    record(k);
    plant.step(pd, q_d, x, tau, w, h);
    check(k + 1);
  }
  if (opt.steps % opt.control_every == 0) {
    control(opt.steps);  // the torque that would be applied at t_N
  } else {
    out.c.row(opt.steps) = out.c.row(opt.steps - 1);
  }
  record(opt.steps);
}

}  // namespace nlhinf
