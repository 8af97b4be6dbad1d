// PID with anti-windup from the measured position only: a controller (control/controller.hpp)
// and the industrial baseline for a manipulator joint.
//
//   τ_u = g(y) + Kp (q_d − y) + I − Kd v̂,      τ = clip(τ_u, ±torque_limit)
//   v̂  = (y − y_f)(1 − e^{−h/T_f})/h   (filtered derivative, control/filtered_derivative.hpp; y_f(0) = y(0))
//   I   = the integral term [N m]: per controller period h (y held, sampled at the period's start)
//         none:              I ← I + h Ki e
//         back_calculation:  I ← I + h Ki e + (1 − e^{−h/T_t}) (τ − τ_u)
//         conditional:       I ← I + h Ki e unless the joint is saturated (τ ≠ τ_u) and Ki e
//                            has the sign of τ_u − τ (integrating would push deeper into the limit)
//   with e = q_d − y, the measured error (so with a sensor bias w0 the joint settles at
//   q_d − w0: no output feedback can do better).
//
// g(y): gravity compensation G(y) (measured), G(q_d) (target, a constant feed-forward) or none.
// Back-calculation (Åström & Hägglund) pulls τ_u back towards the limit with the tracking time
// constant T_t; the factor 1 − e^{−h/T_t} keeps the discrete update stable for any h/T_t, and
// T_t = +inf switches it off. While a joint sits at its limit with a bounded error, I stays
// bounded: it converges to the value where h Ki e = (1 − e^{−h/T_t})(τ_u − τ).
// The state is (y_f, I), 2n entries; I(0) = 0 at reset. The equilibrium torque (the recorded
// u = τ − τ_eq) is G(q_d) of the controller's arm, whatever the gravity mode.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>

#include "nlhinf/control/controller.hpp"
#include "nlhinf/control/filtered_derivative.hpp"

namespace nlhinf {

enum class AntiWindup { none, back_calculation, conditional };
enum class GravityCompensation { none, target, measured };

template <class ArmT>
class Pid {
 public:
  static constexpr int dof = ArmT::dof;
  using JointVec = Vec<dof>;
  using State = Vec<times(2, dof)>;

  struct Data {
    State s;  // (y_f, I)
    JointVec tau, g;
    typename ArmT::Data arm;
    explicit Data(const Pid& c)
        : s(State::Zero(2 * c.nv())), tau(c.nv()), g(JointVec::Zero(c.nv())), arm(c.arm_.createData()) {
      s.head(c.nv()) = c.q_d_;
    }
  };

  // q_d target (n); kp, ki, kd ≥ 0 [N m/rad, N m/(rad s), N m s/rad]; tf > 0 derivative filter
  // time constant [s]; torque_limit > 0 (+inf: none) [N m]; tt > 0 (+inf: off) tracking time
  // constant of back-calculation [s]; each per joint. Throws ArgumentError naming the argument.
  Pid(ArmT arm, const JointVec& q_d, const JointVec& kp, const JointVec& ki, const JointVec& kd, const JointVec& tf,
      const JointVec& torque_limit, AntiWindup anti_windup, const JointVec& tt, GravityCompensation gravity)
      : arm_(std::move(arm)),
        q_d_(q_d),
        kp_(kp),
        ki_(ki),
        kd_(kd),
        tf_(tf),
        limit_(torque_limit),
        tt_(tt),
        anti_windup_(anti_windup),
        gravity_(gravity) {
    const int n = arm_.nv();
    for (const auto& [a, name] : {std::pair{&q_d_, "q_d"},
                                  {&kp_, "kp"},
                                  {&ki_, "ki"},
                                  {&kd_, "kd"},
                                  {&tf_, "tf"},
                                  {&limit_, "torque_limit"},
                                  {&tt_, "tt"}})
      check::size(*a, n, 1, name);
    check::finite_entries(q_d_, "q_d");
    check::nonnegative_entries(kp_, "kp");
    check::nonnegative_entries(ki_, "ki");
    check::nonnegative_entries(kd_, "kd");
    check::positive_entries(tf_, "tf");
    check::limits(limit_, "torque_limit");
    check::limits(tt_, "tt");
    auto d = arm_.createData();
    tau_eq_ = arm_.gravity(d, q_d_);
  }

  int nv() const { return arm_.nv(); }
  int state_size() const { return 2 * nv(); }
  std::string state_label(int i) const { return block_label("", {"y_f", "I"}, nv(), i); }
  Data createData() const { return Data(*this); }
  const JointVec& target() const { return q_d_; }
  const JointVec& equilibrium_torque() const { return tau_eq_; }

  // y_f = y0 (no derivative kick), I = 0.
  void reset(Data& d, const JointVec& y0) const {
    d.s.head(nv()) = y0;
    d.s.tail(nv()).setZero();
  }

  const JointVec& step(Data& d, const JointVec& y, double h) const {
    const int n = nv();
    if (gravity_ == GravityCompensation::measured)
      d.g = arm_.gravity(d.arm, y);
    else if (gravity_ == GravityCompensation::target)
      d.g = tau_eq_;
    for (int i = 0; i < n; ++i) {
      double& y_f = d.s[i];
      double& I = d.s[n + i];
      const double e = q_d_[i] - y[i];
      const double v_hat = filtered_derivative::rate(y[i], y_f, tf_[i], h);
      const double tau_u = d.g[i] + kp_[i] * e + I - kd_[i] * v_hat;
      const double tau = std::min(std::max(tau_u, -limit_[i]), limit_[i]);
      d.tau[i] = tau;
      const double di = h * ki_[i] * e;
      switch (anti_windup_) {
        case AntiWindup::none:
          I += di;
          break;
        case AntiWindup::back_calculation:
          I += di - std::expm1(-h / tt_[i]) * (tau - tau_u);
          break;
        case AntiWindup::conditional:
          if (tau == tau_u || di * (tau_u - tau) < 0.0) I += di;
          break;
      }
      y_f = filtered_derivative::advance(y[i], y_f, tf_[i], h);
    }
    return d.tau;
  }

  const State& state(const Data& d) const { return d.s; }
  void set_state(Data& d, const Eigen::Ref<const Eigen::VectorXd>& s) const {
    check_controller_state(s, state_size(), "controller_state");
    d.s = s;
  }

  const ArmT& arm() const { return arm_; }
  const JointVec& kp() const { return kp_; }
  const JointVec& ki() const { return ki_; }
  const JointVec& kd() const { return kd_; }
  const JointVec& tf() const { return tf_; }
  const JointVec& torque_limit() const { return limit_; }
  const JointVec& tt() const { return tt_; }
  AntiWindup anti_windup() const { return anti_windup_; }
  GravityCompensation gravity() const { return gravity_; }

 private:
  ArmT arm_;
  JointVec q_d_, kp_, ki_, kd_, tf_, limit_, tt_, tau_eq_;
  AntiWindup anti_windup_;
  GravityCompensation gravity_;
};

}  // namespace nlhinf
