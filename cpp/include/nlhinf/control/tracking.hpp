// Tracking<Arm, Inner>: a regulator about q_d made to follow a point-to-point move r(t) from q0 to
// q_d. A controller (control/controller.hpp) wrapping any other one of the same joints.
//
//   r(t) = q0 + (q_d − q0) s(t/T),  s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on [0, 1], 1 after   (minimum jerk)
//   y_in = y − r(t) + q_d                  the inner controller sees the tracking error q − r as
//                                          an error about its own target q_d
//   τ = sat( τ_in(y_in) + τ_ff(t) )
//   τ_ff = M(r) r̈ + C(r, ṙ) ṙ + G(r) − G(q_d) + fv ṙ + FC sign(ṙ)    (feed-forward on; else 0)
//
// τ_ff is the model's inverse dynamics along r (rigid body and the model friction's steady
// state) less G(q_d), which every inner controller of the registry already supplies at rest
// (its equilibrium torque). For t ≥ T, r = q_d, ṙ = r̈ = 0 and τ_ff = 0: the loop is the inner
// regulator's own. The move's clock is the last state entry ("t_ref"), so a step undone by
// checked_step also undoes the clock. The inner controller clips its own torque; the sum is
// clipped again here (so its anti-windup sees only its own part).
#pragma once

#include <cmath>
#include <string>

#include "nlhinf/control/controller.hpp"

namespace nlhinf {

// The minimum-jerk profile s(τ) and its first two derivatives in τ (τ clamped to [0, 1]).
struct MinimumJerk {
  double s, ds, dds;
  static MinimumJerk at(double tau) {
    if (tau <= 0.0) return {0.0, 0.0, 0.0};
    if (tau >= 1.0) return {1.0, 0.0, 0.0};
    const double t2 = tau * tau, t3 = t2 * tau;
    return {t3 * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2),
            60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2)};
  }
};

template <class ArmT, class Inner>
class Tracking {
 public:
  static constexpr int dof = Inner::dof;
  using JointVec = Vec<dof>;

  struct Data {
    typename Inner::Data inner;
    typename ArmT::Data arm;
    double t = 0.0;
    JointVec r, dr, ddr, y_in, tau;
    mutable Eigen::VectorXd state;  // (inner state, t), assembled by state()
    explicit Data(const Tracking& c)
        : inner(c.inner_.createData()),
          arm(c.arm_.createData()),
          r(c.q0_),
          dr(JointVec::Zero(c.nv())),
          ddr(JointVec::Zero(c.nv())),
          y_in(c.nv()),
          tau(c.nv()),
          state(c.state_size()) {}
  };

  // inner: the regulator about q_d (its target()); arm: the model's rigid body; q0 the move's
  // start; duration T > 0 [s]; feedforward: add τ_ff; fv ≥ 0, fc ≥ 0 the model friction's
  // steady state (viscous, Coulomb) per joint; torque_limit > 0 (+inf: none) per joint.
  Tracking(Inner inner, ArmT arm, const JointVec& q0, double duration, bool feedforward, const JointVec& fv,
           const JointVec& fc, const JointVec& torque_limit)
      : inner_(std::move(inner)),
        arm_(std::move(arm)),
        q0_(q0),
        T_(duration),
        feedforward_(feedforward),
        fv_(fv),
        fc_(fc),
        limit_(torque_limit) {
    const int n = inner_.nv();
    if (arm_.nv() != n) check::fail("arm", std::to_string(arm_.nv()) + " joints", "must have the controller's joints");
    for (const auto& [a, name] : {std::pair{&q0_, "q0"}, {&fv_, "fv"}, {&fc_, "fc"}, {&limit_, "torque_limit"}})
      check::size(*a, n, 1, name);
    check::finite_entries(q0_, "q0");
    check::positive(T_, "duration");
    if (!std::isfinite(T_)) check::fail("duration", check::show(T_), "must be finite");
    check::nonnegative_entries(fv_, "fv");
    check::nonnegative_entries(fc_, "fc");
    check::limits(limit_, "torque_limit");
    auto d = arm_.createData();
    g_d_ = arm_.gravity(d, inner_.target());
  }

  int nv() const { return inner_.nv(); }
  int state_size() const { return inner_.state_size() + 1; }
  std::string state_label(int i) const { return i < inner_.state_size() ? inner_.state_label(i) : "t_ref"; }
  Data createData() const { return Data(*this); }
  const JointVec& target() const { return inner_.target(); }
  const JointVec& equilibrium_torque() const { return inner_.equilibrium_torque(); }

  // The reference at time t (r, ṙ, r̈ into d).
  void reference(Data& d, double t) const {
    const MinimumJerk m = MinimumJerk::at(t / T_);
    const JointVec& q_d = inner_.target();
    for (int i = 0; i < nv(); ++i) {
      const double step = q_d[i] - q0_[i];
      d.r[i] = q0_[i] + step * m.s;
      d.dr[i] = step * m.ds / T_;
      d.ddr[i] = step * m.dds / (T_ * T_);
    }
  }

  void reset(Data& d, const JointVec& y0) const {
    d.t = 0.0;
    reference(d, 0.0);
    d.y_in = y0 - d.r + inner_.target();
    inner_.reset(d.inner, d.y_in);
  }

  const JointVec& step(Data& d, const JointVec& y, double dt) const {
    reference(d, d.t);
    d.y_in = y - d.r + inner_.target();
    d.tau = inner_.step(d.inner, d.y_in, dt);
    if (feedforward_ && d.t < T_) {
      d.tau.noalias() += arm_.mass(d.arm, d.r) * d.ddr;
      d.tau.noalias() += arm_.coriolis(d.arm, d.r, d.dr) * d.dr;
      d.tau += arm_.gravity(d.arm, d.r) - g_d_;
      for (int i = 0; i < nv(); ++i) d.tau[i] += fv_[i] * d.dr[i] + fc_[i] * ((d.dr[i] > 0.0) - (d.dr[i] < 0.0));
    }
    for (int i = 0; i < nv(); ++i) d.tau[i] = std::min(std::max(d.tau[i], -limit_[i]), limit_[i]);
    d.t += dt;
    return d.tau;
  }

  const Eigen::VectorXd& state(const Data& d) const {
    Eigen::VectorXd& s = d.state;  // preallocated: no allocation
    const int ni = inner_.state_size();
    s.head(ni) = inner_.state(d.inner);
    s[ni] = d.t;
    return d.state;
  }
  void set_state(Data& d, const Eigen::Ref<const Eigen::VectorXd>& s) const {
    check_controller_state(s, state_size(), "state");
    const int ni = inner_.state_size();
    if (!(s[ni] >= 0.0)) check::fail("state", "t_ref = " + check::show(s[ni]), "the move's clock must be >= 0");
    inner_.set_state(d.inner, s.head(ni));
    d.t = s[ni];
  }

  const Inner& inner() const { return inner_; }
  const JointVec& q0() const { return q0_; }
  double duration() const { return T_; }
  bool feedforward() const { return feedforward_; }
  const JointVec& fv() const { return fv_; }
  const JointVec& fc() const { return fc_; }
  const JointVec& torque_limit() const { return limit_; }

 private:
  Inner inner_;
  ArmT arm_;
  JointVec q0_;
  double T_;
  bool feedforward_;
  JointVec fv_, fc_, limit_, g_d_;
};

}  // namespace nlhinf
