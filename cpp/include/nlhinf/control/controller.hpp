// The controller concept: what the simulator, the batch and a real-time loop need of a
// controller. Model/Data as everywhere in the core: the controller object is constant (gains,
// design, its model of the plant); its state and workspace live in a Data made by createData().
//
//   static constexpr int dof;                        joints (Dynamic: run time)
//   using JointVec = Vec<dof>;
//   using Data = …;
//   Data createData() const;
//   int nv() const;                                  joints at run time
//   int state_size() const;                          size of the controller state
//   std::string state_label(int i) const;            name of state component i (e.g. "xi_e1")
//   const JointVec& target() const;                  the set point q_d
//   const JointVec& equilibrium_torque() const;      τ that holds q_d in its model (G(q_d)); the
//                                                    recorded control is u = τ − this
//   void reset(Data&, const JointVec& y0) const;     initial state from the first measurement
//   const JointVec& step(Data&, const JointVec& y, double dt) const;
//                                                    the torque τ to hold on [t, t + dt) from the
//                                                    measured absolute position y = q + w0 at t,
//                                                    then the state advanced to t + dt
//   const auto& state(const Data&) const;            the state (state_size() entries)
//   void set_state(Data&, const Eigen::Ref<const Eigen::VectorXd>&) const;
//
// step() must not allocate. Implementations: HinfRegulator (control/hinf_regulator.hpp),
// PdGravity (control/pd_gravity.hpp); AnyController (control/any_controller.hpp) hides which.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

#include "nlhinf/check.hpp"
#include "nlhinf/types.hpp"

namespace nlhinf {

// The state_label() of a controller whose state is blocks of n entries: "<prefix><block><j>".
inline std::string block_label(const char* prefix, std::initializer_list<const char*> blocks, int n, int i) {
  const char* block = *(blocks.begin() + i / n);
  return std::string(prefix) + block + std::to_string(i % n + 1);
}

// A fault of a checked real-time step (see checked_step): the measurement or the result was not
// finite or left the bound. The controller's state is as it was before the call.
class ControllerFault : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// step() for a real-time loop that must never pass a non-finite torque to the motors: refuses
// a measurement that is not finite or beyond ±bound, and undoes a step whose torque is not
// finite or whose state leaves ±bound, throwing ControllerFault (the state is then the one
// before the call). saved: a vector of state_size() entries, made once by the caller (so the
// step allocates nothing).
template <class C, class JointVec>
const JointVec& checked_step(const C& ctrl, typename C::Data& d, Eigen::VectorXd& saved, const JointVec& y, double dt,
                             double bound) {
  for (Eigen::Index i = 0; i < y.size(); ++i)
    if (!(std::abs(y[i]) <= bound))
      throw ControllerFault("y" + std::to_string(i + 1) + " = " + check::show(y[i]) +
                            (std::isfinite(y[i]) ? " is beyond the bound " + check::show(bound) : " is not finite") +
                            "; the controller state is unchanged");
  saved = ctrl.state(d);
  const JointVec& tau = ctrl.step(d, y, dt);
  const auto& s = ctrl.state(d);
  std::string what;
  for (Eigen::Index i = 0; i < tau.size() && what.empty(); ++i)
    if (!std::isfinite(tau[i]))
      what = "torque tau" + std::to_string(i + 1) + " = " + check::show(tau[i]) + " is not finite";
  for (Eigen::Index i = 0; i < s.size() && what.empty(); ++i)
    if (!(std::abs(s[i]) <= bound))
      what = "state " + ctrl.state_label(static_cast<int>(i)) + " = " + check::show(s[i]) +
             (std::isfinite(s[i]) ? " left the bound " + check::show(bound) : " is not finite");
  if (!what.empty()) {
    ctrl.set_state(d, saved);
    throw ControllerFault(what + " after the step; the step was undone (the controller state is unchanged)");
  }
  return tau;
}

// Checks an initial controller state given from outside (its size and finiteness).
template <class Derived>
void check_controller_state(const Eigen::MatrixBase<Derived>& s, int size, const char* name = "controller_state") {
  check::size(s, size, 1, name);
  check::finite_entries(s, name);
}

}  // namespace nlhinf
