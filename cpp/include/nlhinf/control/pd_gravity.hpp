// PD + gravity compensation from the measured position only: a controller (control/controller.hpp)
// and the simplest sensible baseline for a manipulator (Takegaki–Arimoto).
//
//   τ = G(y) + Kp (q_d − y) − Kd v̂,     v̂ = (y − y_f)/T_f,   ẏ_f = (y − y_f)/T_f
//
// v̂ is the filtered derivative s/(T_f s + 1) of y; its state y_f starts at y(0) (reset), so there
// is no derivative kick. y_f advances by the exact zero-order-hold update over each period. τ is
// clipped to ±torque_limit (no integrator, so nothing winds up).
#pragma once

#include <cmath>
#include <limits>

#include "nlhinf/control/controller.hpp"

namespace nlhinf {

template <class ArmT>
class PdGravity {
 public:
  static constexpr int dof = ArmT::dof;
  using JointVec = Vec<dof>;

  struct Data {
    JointVec y_f, tau;
    typename ArmT::Data arm;
    explicit Data(const PdGravity& c) : y_f(c.q_d_), tau(c.nv()), arm(c.arm_.createData()) {}
  };

  // q_d target (n); kp ≥ 0 [N m/rad], kd ≥ 0 [N m s/rad], tf > 0 filter time constant [s],
  // torque_limit > 0 (+inf: none), each per joint.
  PdGravity(ArmT arm, const JointVec& q_d, const JointVec& kp, const JointVec& kd, const JointVec& tf,
            const JointVec& torque_limit)
      : arm_(std::move(arm)), q_d_(q_d), kp_(kp), kd_(kd), tf_(tf), limit_(torque_limit) {
    const int n = arm_.nv();
    for (const auto& [a, name] :
         {std::pair{&q_d_, "q_d"}, {&kp_, "kp"}, {&kd_, "kd"}, {&tf_, "tf"}, {&limit_, "torque_limit"}})
      check::size(*a, n, 1, name);
    check::finite_entries(q_d_, "q_d");
    check::nonnegative_entries(kp_, "kp");
    check::nonnegative_entries(kd_, "kd");
    check::positive_entries(tf_, "tf");
    check::limits(limit_, "torque_limit");
    auto d = arm_.createData();
    tau_eq_ = arm_.gravity(d, q_d_);
  }

  int nv() const { return arm_.nv(); }
  int state_size() const { return nv(); }
  std::string state_label(int i) const { return "y_f" + std::to_string(i + 1); }
  Data createData() const { return Data(*this); }
  const JointVec& target() const { return q_d_; }
  const JointVec& equilibrium_torque() const { return tau_eq_; }

  void reset(Data& d, const JointVec& y0) const { d.y_f = y0; }

  const JointVec& step(Data& d, const JointVec& y, double dt) const {
    d.tau = arm_.gravity(d.arm, y);
    for (int i = 0; i < nv(); ++i) {
      const double v_hat = (y[i] - d.y_f[i]) / tf_[i];
      d.tau[i] += kp_[i] * (q_d_[i] - y[i]) - kd_[i] * v_hat;
      d.tau[i] = std::min(std::max(d.tau[i], -limit_[i]), limit_[i]);
      d.y_f[i] = y[i] + (d.y_f[i] - y[i]) * std::exp(-dt / tf_[i]);
    }
    return d.tau;
  }

  const JointVec& state(const Data& d) const { return d.y_f; }
  void set_state(Data& d, const Eigen::Ref<const Eigen::VectorXd>& y_f) const {
    check_controller_state(y_f, state_size(), "y_f0");
    d.y_f = y_f;
  }

  const ArmT& arm() const { return arm_; }
  const JointVec& kp() const { return kp_; }
  const JointVec& kd() const { return kd_; }
  const JointVec& tf() const { return tf_; }
  const JointVec& torque_limit() const { return limit_; }

 private:
  ArmT arm_;
  JointVec q_d_, kp_, kd_, tf_, limit_, tau_eq_;
};

}  // namespace nlhinf
