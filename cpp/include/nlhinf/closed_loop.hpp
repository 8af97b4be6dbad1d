// Plant + regulator: the continuous-time closed loop and the sampled-data simulator.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <vector>

#include "nlhinf/divergence.hpp"
#include "nlhinf/regulator.hpp"

namespace nlhinf {

template <class Arm>
struct ClosedLoop {
  using PlantT = Plant<Arm>;
  using RegulatorT = Regulator<Arm>;
  static constexpr int n = PlantT::n;
  static constexpr int nx = PlantT::nx;
  static constexpr int nw = PlantT::nw;
  static constexpr int nX = 2 * nx;  // (x, ξ)
  using State = Vec<nX>;
  using Disturbance = typename PlantT::Disturbance;

  // Continuous-time closed loop (x, ξ)' with u = −g2(ξ)ᵀPξ applied without hold and
  // y = q_d + e + w0 (formulation §2, §7).
  static void rhs(const PlantT& plant, const RegulatorT& reg, const State& X,
                  const Disturbance& w, State& dX) {
    const typename PlantT::State x = X.template head<nx>();
    const typename PlantT::State xi = X.template tail<nx>();
    const typename PlantT::JointVec y =
        reg.target() + x.template head<n>() + w.template head<n>();
    typename PlantT::JointVec u;
    typename PlantT::State dx, dxi;
    reg.rhs(xi, y, dxi, &u);  // ξ̇ and u(ξ) from one M⁻¹(q̂)
    plant.rhs(reg.target(), x, reg.torque(u), w, dx);
    dX.template head<nx>() = dx;
    dX.template tail<nx>() = dxi;
  }
};

struct SimulationOptions {
  double dt = 1e-3;           // plant step [s], > 0
  std::int64_t steps = 20000; // number of plant steps, ≥ 0
  int control_every = 1;      // controller period = control_every · dt, ≥ 1
  double state_bound = 1e6;   // |any state| beyond this stops the run
};

// Disturbance w = (w0, w1, w2) over a run: one row held over all steps (rows == 1) or one row
// per plant step, held on [t_k, t_{k+1}). Row-major data, nw columns; not owned.
struct DisturbanceSignal {
  const double* data = nullptr;  // nullptr: no disturbance
  std::int64_t rows = 0;
};

// Samples at t_k = k·dt, k = 0..steps. Row-major so each row is one sample.
template <class Arm>
struct Trajectory {
  static constexpr int n = Arm::dof;
  static constexpr int nx = 3 * n;
  template <int C>
  using Rows = Eigen::Matrix<double, Eigen::Dynamic, C, C == 1 ? Eigen::ColMajor : Eigen::RowMajor>;
  Eigen::VectorXd t;
  Rows<nx> x;       // plant state (e, v, F)
  Rows<nx> xi;      // regulator state used for the control held from t_k
  Rows<n> u;        // control held on [t_k, t_{k+1})
  Rows<n> tau;      // applied torque G(q_d) + u
  Rows<2 * n> z;    // controlled output [u; ρ e] (28)

  void resize(std::int64_t steps) {
    const Eigen::Index rows = static_cast<Eigen::Index>(steps + 1);
    t.resize(rows);
    x.resize(rows, nx);
    xi.resize(rows, nx);
    u.resize(rows, n);
    tau.resize(rows, n);
    z.resize(rows, 2 * n);
  }
};

// Runs the sampled-data closed loop. At each controller tick t_k: y_k = q(t_k) + w0, u_k from
// the regulator state before its update (zero-order hold until the next tick), then ξ advances
// one RK4 step over the controller period. The plant advances by RK4 steps of dt with u_k and
// the disturbance row held. The regulator's current state is ξ(0); it is left at the final ξ.
// Throws DivergenceError when any state leaves [−state_bound, state_bound] or is not finite.
// out must be resized to opt.steps beforehand (no allocation happens here).
template <class Arm>
void simulate_into(const Plant<Arm>& plant, Regulator<Arm>& reg,
                   const typename Plant<Arm>::State& x0, const SimulationOptions& opt,
                   const DisturbanceSignal& w_signal, Trajectory<Arm>& out) {
  using PlantT = Plant<Arm>;
  constexpr int n = PlantT::n;
  constexpr int nx = PlantT::nx;
  constexpr int nw = PlantT::nw;
  using JointVec = typename PlantT::JointVec;
  using State = typename PlantT::State;
  using Disturbance = typename PlantT::Disturbance;

  const double dt = opt.dt;
  const double tc = opt.control_every * dt;
  const JointVec& q_d = reg.target();
  State x = x0;
  State xi_used = reg.state();
  JointVec u = JointVec::Zero();
  JointVec tau = reg.torque(u);
  Disturbance w = Disturbance::Zero();
  Rk4<nx> rk4;

  auto record = [&](std::int64_t k) {
    out.t[k] = static_cast<double>(k) * dt;
    out.x.row(k) = x.transpose();
    out.xi.row(k) = xi_used.transpose();
    out.u.row(k) = u.transpose();
    out.tau.row(k) = tau.transpose();
    out.z.row(k).template head<n>() = u.transpose();
    out.z.row(k).template tail<n>() = reg.rho() * x.template head<n>().transpose();
  };
  auto check = [&](std::int64_t k) {
    const int bad_x = first_out_of_bounds(x, opt.state_bound);
    const int bad_xi = bad_x < 0 ? first_out_of_bounds(reg.state(), opt.state_bound) : -1;
    if (bad_x < 0 && bad_xi < 0) return;
    const int index = bad_x >= 0 ? bad_x : nx + bad_xi;
    const double value = bad_x >= 0 ? x[bad_x] : reg.state()[bad_xi];
    std::vector<double> last(2 * nx);
    for (int i = 0; i < nx; ++i) {
      last[i] = out.x(k - 1, i);
      last[nx + i] = out.xi(k - 1, i);
    }
    throw DivergenceError(static_cast<double>(k) * dt, closed_loop_label(index, n), value,
                          std::move(last));
  };

  for (std::int64_t k = 0; k < opt.steps; ++k) {
    if (w_signal.data != nullptr) {
      const std::int64_t row = w_signal.rows == 1 ? 0 : k;
      w = Eigen::Map<const Disturbance>(w_signal.data + row * nw);
    }
    if (k % opt.control_every == 0) {
      const JointVec y = q_d + x.template head<n>() + w.template head<n>();
      xi_used = reg.state();
      u = reg.step(y, tc);
      tau = reg.torque(u);
    }
    record(k);
    rk4.step([&](const State& s, State& ds) { plant.rhs(q_d, s, tau, w, ds); }, x, dt);
    check(k + 1);
  }
  if (opt.steps % opt.control_every == 0) {  // the control that would be applied at t_N
    xi_used = reg.state();
    u = reg.control(xi_used);
    tau = reg.torque(u);
  }
  record(opt.steps);
}

}  // namespace nlhinf
