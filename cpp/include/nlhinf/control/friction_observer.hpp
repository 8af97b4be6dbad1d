// Friction-observer compensation + PD + gravity from the measured position only, in the style of
// Canudas de Wit, Olsson, Åström & Lischinsky (1995): a controller (control/controller.hpp)
// built on a nominal Plant<Arm, Friction>, whose friction model (Dahl or LuGre) is the observer.
//
//   v̂   = (y − y_f)(1 − e^{−h/T_f})/h         filtered derivative (control/filtered_derivative.hpp), y_f(0) = y(0)
//   ŝ'  = friction rate at (v̂, ŝ) with b in the w2 channel,   b = −K_o (y − q_d)
//         Dahl:  ŝ' = σ1 v̂ − σ1 |v̂| ŝ / FC + b          (ŝ = F̂d [N m])
//         LuGre: ŝ' = v̂ − σ0 |v̂| ŝ / g(v̂) + b/σ0         (ŝ = ẑ [rad]; b is a force rate, as w2)
//   F̂   = the model's friction torque at (v̂, ŝ, ŝ')      (Dahl: fv v̂ + F̂d; LuGre: σ0 ẑ + σ1 ŝ' + σ2 v̂)
//   τ    = clip(G(y) + Kp (q_d − y) − Kd v̂ + F̂, ±torque_limit)
//
// The observer is driven by the estimated velocity (no velocity is measured). The correction b is
// Canudas de Wit's −k e: at rest (v̂ = 0) it integrates the measured error into F̂, so K_o > 0
// gives the compensator integral action; K_o = 0 is the open observer. K_o is in N m/(rad s) for
// both models (b enters as a friction force rate).
//
// Over a controller period h, v̂ and b are held and ŝ advances by the exact solution of the linear
// equation ŝ' = r v̂ − a ŝ + b (a = the decay rate at v̂): for LuGre the model's own exponential
// update (friction/lugre.hpp advance_at, with v0 = v1 = v̂), for Dahl the same closed form: each
// model's advance_held (friction/concept.hpp). Stable for any stiffness (LuGre σ0 = 1e5 gives
// a·h ≫ 1 while sliding). The state is (y_f, ŝ), 2n. A stateless friction model has nothing to
// observe: the observer refuses it at compile time (fit a Dahl or LuGre model to such a plant).
#pragma once

#include <algorithm>
#include <cmath>
#include <string>

#include "nlhinf/control/controller.hpp"
#include "nlhinf/control/filtered_derivative.hpp"
#include "nlhinf/friction/concept.hpp"
#include "nlhinf/plant.hpp"

namespace nlhinf {

template <class PlantT>
class FrictionObserverPd {
 public:
  using Nominal = PlantT;
  using Friction = typename PlantT::Friction;
  static constexpr int dof = PlantT::dof;
  using JointVec = typename PlantT::JointVec;
  using State = Vec<times(2, dof)>;
  static_assert(Friction::has_state, "the friction observer needs a friction model with a state (Dahl, LuGre)");

  struct Data {
    State s;  // (y_f, ŝ)
    JointVec tau, v_hat, b, s_hat, s_dot, F;
    typename PlantT::Arm::Data arm;
    explicit Data(const FrictionObserverPd& c)
        : s(State::Zero(2 * c.nv())),
          tau(c.nv()),
          v_hat(c.nv()),
          b(c.nv()),
          s_hat(c.nv()),
          s_dot(c.nv()),
          F(c.nv()),
          arm(c.nominal_.arm().createData()) {
      s.head(c.nv()) = c.q_d_;
    }
  };

  // nominal: the controller's model (arm for G, friction for the observer); q_d target (n);
  // kp, kd ≥ 0; tf > 0 [s]; ko ≥ 0 observer gain; torque_limit > 0 (+inf: none); each per joint.
  // Throws ArgumentError naming the argument.
  FrictionObserverPd(PlantT nominal, const JointVec& q_d, const JointVec& kp, const JointVec& kd, const JointVec& tf,
                     const JointVec& ko, const JointVec& torque_limit)
      : nominal_(std::move(nominal)), q_d_(q_d), kp_(kp), kd_(kd), tf_(tf), ko_(ko), limit_(torque_limit) {
    const int n = nominal_.nv();
    for (const auto& [a, name] :
         {std::pair{&q_d_, "q_d"}, {&kp_, "kp"}, {&kd_, "kd"}, {&tf_, "tf"}, {&ko_, "ko"}, {&limit_, "torque_limit"}})
      check::size(*a, n, 1, name);
    check::finite_entries(q_d_, "q_d");
    check::nonnegative_entries(kp_, "kp");
    check::nonnegative_entries(kd_, "kd");
    check::positive_entries(tf_, "tf");
    check::nonnegative_entries(ko_, "ko");
    check::limits(limit_, "torque_limit");
    auto d = nominal_.arm().createData();
    tau_eq_ = nominal_.arm().gravity(d, q_d_);
  }

  int nv() const { return nominal_.nv(); }
  int state_size() const { return 2 * nv(); }
  std::string state_label(int i) const {
    const int n = nv();
    return i < n ? "y_f" + std::to_string(i + 1)
                 : std::string(Friction::state_name) + "_hat" + std::to_string(i - n + 1);
  }
  Data createData() const { return Data(*this); }
  const JointVec& target() const { return q_d_; }
  const JointVec& equilibrium_torque() const { return tau_eq_; }

  // y_f = y0 (no derivative kick), ŝ = 0.
  void reset(Data& d, const JointVec& y0) const {
    d.s.head(nv()) = y0;
    d.s.tail(nv()).setZero();
  }

  const JointVec& step(Data& d, const JointVec& y, double h) const {
    const int n = nv();
    const auto& f = nominal_.friction();
    for (int i = 0; i < n; ++i) {
      d.v_hat[i] = filtered_derivative::rate(y[i], d.s[i], tf_[i], h);
      d.b[i] = -ko_[i] * (y[i] - q_d_[i]);
    }
    d.s_hat = d.s.tail(n);
    f.evaluate(d.v_hat, d.s_hat, d.b, d.s_dot, d.F);  // F̂ at the sample
    d.tau = nominal_.arm().gravity(d.arm, y);
    for (int i = 0; i < n; ++i) {
      const double tau = d.tau[i] + kp_[i] * (q_d_[i] - y[i]) - kd_[i] * d.v_hat[i] + d.F[i];
      d.tau[i] = std::min(std::max(tau, -limit_[i]), limit_[i]);
      d.s[n + i] = f.advance_held(i, d.v_hat[i], d.b[i], h, d.s_hat[i]);
      d.s[i] = filtered_derivative::advance(y[i], d.s[i], tf_[i], h);
    }
    return d.tau;
  }

  const State& state(const Data& d) const { return d.s; }
  void set_state(Data& d, const Eigen::Ref<const Eigen::VectorXd>& s) const {
    check_controller_state(s, state_size(), "controller_state");
    d.s = s;
  }

  // F̂ and v̂ the controller uses at the measurement y from its state s (2n) with period h,
  // without stepping: for analysis (the F̂ a run applied is this at each recorded state).
  void estimate(Data& d, const State& s, const JointVec& y, double h, JointVec& v_hat, JointVec& F_hat) const {
    const int n = nv();
    for (int i = 0; i < n; ++i) {
      v_hat[i] = filtered_derivative::rate(y[i], s[i], tf_[i], h);
      d.b[i] = -ko_[i] * (y[i] - q_d_[i]);
    }
    d.s_hat = s.tail(n);
    nominal_.friction().evaluate(v_hat, d.s_hat, d.b, d.s_dot, F_hat);
  }

  const PlantT& nominal() const { return nominal_; }
  const JointVec& kp() const { return kp_; }
  const JointVec& kd() const { return kd_; }
  const JointVec& tf() const { return tf_; }
  const JointVec& ko() const { return ko_; }
  const JointVec& torque_limit() const { return limit_; }

 private:
  PlantT nominal_;
  JointVec q_d_, kp_, kd_, tf_, ko_, limit_, tau_eq_;
};

}  // namespace nlhinf
